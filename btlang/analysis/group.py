"""Functional grouping of the controllers of a run's real-swarm segment (``btc runs group``, the
paper's section 4.1: "tree 807914 is functionally identical to 806768"; docs/analysis.md).

The segment's robots each ran an evolved tree; its distinct controllers are the distinct tree
texts, each named by the smallest id of an individual with that text and counted by how many
robots ran it. Each controller is simulated under the fixed prefix ``(sel avoiding ...)`` as a
homogeneous swarm in the run's in-swarm world (``EAConfig.reality()``: its robots, model,
``real_profile`` and ``real_start``, ``swap_every`` seconds unless told otherwise), once per seed,
and the trajectory logs are compared tick by tick (``btlang.reducer.equiv.group_equivalent``:
every pose, sensor input and wheel output identical, +0 = -0, NaN = NaN). Controllers with
identical logs over every seed form one group; groups are in order of their first member,
controllers ordered by robots (most first), then id. ``group_rows``, ``title`` and ``description``
are what ``btc runs group`` prints and writes (``btlang.group_controllers`` gives the same).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from btlang.errors import BtlangError

COLUMNS = ("group", "id", "robots")

if TYPE_CHECKING:
    from runtime.config import SimConfig


@dataclass(frozen=True)
class Controller:
    """One distinct evolved tree of a segment."""

    id: int | None  # the smallest individual id with this tree (None: no individual has it)
    tree: str  # the evolved part, as the store keeps it
    robots: int  # how many of the segment's robots ran it


@dataclass(frozen=True)
class SegmentControllers:
    run: str
    segment: int
    f_real: float | None
    controllers: tuple[Controller, ...]
    world: SimConfig  # the run's in-swarm world


@dataclass(frozen=True)
class Grouping:
    segment: SegmentControllers
    world: SimConfig  # the world simulated (the run's, with any overrides)
    seeds: tuple[int, ...]
    groups: tuple[tuple[Controller, ...], ...]
    backend: str = "bytecode"
    status: bool = False  # the robots' root statuses were compared too


def read_segment(run: str, segment: int | None = None) -> SegmentControllers:
    """The distinct controllers of segment ``segment`` (default: the last) of the run in ``run``,
    with the run's in-swarm world; the store is only read."""
    from btlang.analysis.segments import is_run
    from btlang.evolution.config import EAConfig
    from btlang.evolution.store import RunStore

    if not Path(run).exists():
        raise BtlangError(f"{run}: no such file or directory")
    if not is_run(run):
        if any(Path(run).glob("island-*/run.sqlite")):
            raise BtlangError(f"{run}: holds the stores of islands (btc island), which run no real swarm: "
                              "there are no segments to group")
        raise BtlangError(f"{run}: not a run directory (no run.sqlite in it)")
    store = RunStore.open(run)
    try:
        rows = store.segments()
        if not rows:
            raise BtlangError(f"{run}: the run has no real-swarm segments (run with the real swarm on)")
        numbers = [int(r["segment"]) for r in rows]
        if segment is None:
            row = rows[-1]
        else:
            found = [r for r in rows if int(r["segment"]) == segment]
            if not found:
                raise BtlangError(f"{run}: no segment {segment} (segments {min(numbers)}..{max(numbers)})")
            row = found[0]
        counts = Counter(str(t) for t in row["trees"])
        if not counts:
            raise BtlangError(f"{run}: segment {row['segment']} records no controllers")
        found_ids = {t: store.first_id_of_tree(t) for t in counts}
        world = EAConfig.from_dict(store.config).reality()
    finally:
        store.close(status=None)
    controllers = sorted((Controller(found_ids[t], t, n) for t, n in counts.items()), key=_order)
    f = row["f_real"]
    return SegmentControllers(run, int(row["segment"]), None if f is None else float(f), tuple(controllers),
                              world)


def _order(c: Controller) -> tuple[Any, ...]:
    return (-c.robots, c.id is None, c.id or 0, c.tree)


def group(segment: SegmentControllers, seeds: Sequence[int], seconds: float | None = None,
          robots: int | None = None, backend: str = "bytecode", status: bool = False,
          advance: Callable[[int], None] | None = None) -> Grouping:
    """Sort the segment's controllers into functionally identical groups over ``seeds``, in the
    run's world (``seconds`` and ``robots`` replace its numbers when given); ``advance(1)`` is
    told of every simulation done. ``status``: the robots' root statuses must agree too."""
    from btlang.ast import with_prefix
    from btlang.parser import parse
    from btlang.reducer import equiv
    from runtime.api import trajectory_logger

    changes: dict[str, Any] = {k: v for k, v in (("seconds", seconds), ("robots", robots)) if v is not None}
    world = replace(segment.world, **changes) if changes else segment.world
    trees = []
    for c in segment.controllers:
        name = f"{segment.run}#{c.id if c.id is not None else 'segment ' + str(segment.segment)}"
        trees.append(with_prefix(parse(c.tree, name)))
    log = trajectory_logger(world, backend)

    def counted(tree: Any, seed: int) -> object:
        out = log(tree, seed)
        if advance is not None:
            advance(1)
        return out

    quantities = equiv.QUANTITIES + (equiv.OPTIONAL_QUANTITIES if status else ())
    indices = equiv.group_equivalent(trees, list(seeds), counted, quantities)
    groups = tuple(tuple(segment.controllers[i] for i in g) for g in indices)
    return Grouping(segment, world, tuple(seeds), groups, backend, status)


def group_rows(found: Grouping) -> list[dict[str, Any]]:
    """The table ``btc runs group`` prints: one row per controller, group by group."""
    return [{"group": k, "id": c.id, "robots": c.robots} for k, g in enumerate(found.groups, 1) for c in g]


def title(found: Grouping) -> str:
    """The line ``btc runs group`` prints above its table."""
    segment, world = found.segment, found.world
    f = "-" if segment.f_real is None else f"{segment.f_real:.4f}"
    robots = sum(c.robots for c in segment.controllers)
    return (f"segment {segment.segment} of {segment.run} (f {f}): "
            f"{len(segment.controllers)} distinct controller(s) on {robots} robots, "
            f"{len(found.groups)} functional group(s) over {len(found.seeds)} seeds "
            f"({world.robots} robots, {world.seconds:g} s, {world.profile} profile, {world.start} start)")


def description(found: Grouping) -> dict[str, Any]:
    """What ``btc runs group --json`` holds beside its table, in its order: ``run``, ``segment``,
    ``f_real``, ``seeds``, ``groups`` (each with its robots and its controllers' id, robots and
    tree) and ``world`` (robots, seconds, profile, start, backend, status)."""
    segment, world = found.segment, found.world
    groups = [{"group": k, "robots": sum(c.robots for c in g),
               "controllers": [{"id": c.id, "robots": c.robots, "tree": c.tree} for c in g]}
              for k, g in enumerate(found.groups, 1)]
    return {"run": segment.run, "segment": segment.segment, "f_real": segment.f_real,
            "seeds": list(found.seeds), "groups": groups,
            "world": {"robots": world.robots, "seconds": world.seconds, "profile": world.profile,
                      "start": world.start, "backend": found.backend, "status": found.status}}
