"""Looking inside one tree: tick it by hand, find the code it never ran, see the simulator it
compiles to (``btlang.tick``, ``coverage``, ``generated_code``; docs/api.md).

``btc tick``, ``btc coverage`` and ``btc compile`` without the terminal: the same functions below
the CLI (``btlang.analysis.ticks``, ``btlang.analysis.coverage``,
``runtime.world.tree_module_source``), so each gives what its command prints for the same inputs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from btlang.analysis.coverage import DEFAULT_SIMS
from btlang.analysis.ticks import Tick, sensor_inputs, ticked
from btlang.api import arguments as check
from btlang.ast import Node, node_count
from btlang.errors import UsageError
from runtime.config import MAX_ROBOTS, PROFILES, SimConfig
from runtime.world import COMPILE_SLOTS

if TYPE_CHECKING:
    import numpy as np

__all__ = ["Coverage", "Tick", "coverage", "generated_code", "tick"]

ORIGIN = "<tree>"  # what the header of generated_code names the tree


def tick(tree: Node, sensors: Mapping[str, Any] | Sequence[Mapping[str, Any]], *, ticks: int | None = None,
         seed: int = 0) -> list[Tick]:
    """``tree`` ticked by the reference interpreter on one robot (``btc tick``): a ``Tick`` per
    tick, as ``btc tick --json`` prints them (``Tick.data()``; ``str()``: its text line).

    ``sensors``: one tick's sensor values (a dict, used for every tick) or a list of them (one
    per tick, the last one held), with ``btc tick --sensors``'s keys and checks: ``vblue``,
    ``vup``, ``vattr``, ``vprox`` (``[x, y]``), ``prox`` (8 IR readings in [0, 1]), ``blue`` (3
    flags); missing values are zero, except ``vup`` = [1, 0]. ``ticks``: how many (default one per
    entry); ``seed``: of ``prob``/``ifprob``. Raises ``UsageError`` for bad arguments and
    ``BtlangError`` for bad sensor values (``btc tick``'s message, naming ``sensors``)."""
    check.tree("tree", tree)
    if not isinstance(sensors, (Mapping, list, tuple)):
        raise UsageError("sensors must be a dict of sensor values or a list of them, "
                         f"got {type(sensors).__name__}")
    if ticks is not None:
        check.whole("ticks", ticks)
    check.seed("seed", seed)
    return list(ticked(tree, sensor_inputs(sensors, "sensors"), ticks, seed))


@dataclass(frozen=True, eq=False)
class Coverage:
    """What ``coverage`` returns. ``tree``: the tree as simulated (with the prefix when
    ``evolved``); ``counts``: int64 [nodes], each preorder node's ticks summed over robots, control
    steps and simulations (read-only); ``never_ticked``: the topmost never-ticked subtrees,
    ``(preorder index, subtree)``; ``dead_nodes`` (the nodes in them) of ``nodes``; ``text``: what
    ``btc coverage`` prints (``str()``), with the sound reduction's node counts beside."""

    tree: Node
    config: SimConfig
    sims: int
    seed: int
    counts: np.ndarray
    never_ticked: tuple[tuple[int, Node], ...]
    text: str

    @property
    def nodes(self) -> int:
        return node_count(self.tree)

    @property
    def dead_nodes(self) -> int:
        return sum(node_count(n) for _, n in self.never_ticked)

    def __str__(self) -> str:
        return self.text

    def __repr__(self) -> str:
        return (f"Coverage({self.dead_nodes} of {self.nodes} nodes never ticked over {self.sims} "
                f"simulations, {len(self.never_ticked)} subtrees)")


def _world(config: Any, robots: Any, seconds: float | None = None) -> SimConfig:
    """``config`` (default ``SimConfig()``) with ``robots`` and ``seconds``, where given, in place
    of its own."""
    world = check.world(config)
    changes: dict[str, Any] = {}
    if robots is not None:
        changes["robots"] = check.whole("robots", robots, high=MAX_ROBOTS)
    if seconds is not None:
        changes["seconds"] = check.number("seconds", seconds, 0.0, check.MAX_SECONDS)
    return replace(world, **changes) if changes else world


def coverage(tree: Node, *, sims: int = DEFAULT_SIMS, robots: int | None = None,
             seconds: float | None = None, seed: int = 0, evolved: bool = False,
             config: SimConfig | None = None) -> Coverage:
    """Which nodes of ``tree`` were never ticked over ``sims`` simulations (``btc coverage``):
    scenarios 0..sims-1 under ``seed``, on the bytecode backend, in ``config``'s world (default
    ``SimConfig()``: nine robots, 60 s) with ``robots`` and ``seconds`` in place of its own when
    given. ``evolved``: ``tree`` is only the evolved part and runs under the prefix. A node never
    ticked is empirical dead code: it may still run in other scenarios (``reduce`` removes only
    what never can). Raises ``UsageError`` for bad arguments and ``BtlangError`` for a world the
    simulator refuses."""
    from btlang.analysis.coverage import never_ticked, report, tick_counts
    from btlang.ast import with_prefix

    check.tree("tree", tree)
    check.whole("sims", sims)
    world = _world(config, robots, seconds)
    check.seed("seed", seed)
    full = with_prefix(tree) if check.flag("evolved", evolved) else tree
    counts = tick_counts(full, world, sims, seed)
    counts.setflags(write=False)
    return Coverage(full, world, sims, seed, counts, tuple(never_ticked(full, counts)),
                    "\n".join(report(full, counts, sims)))


def generated_code(tree: Node, *, robots: int | None = None, profile: str | None = None,
                   sims: int = COMPILE_SLOTS, config: SimConfig | None = None) -> str:
    """The specialised Taichi simulator module for ``tree`` that ``btc compile`` writes: the
    physics and sensors of ``config``'s world (default ``SimConfig()``; ``robots`` and ``profile``,
    ``fast`` or ``reality``, in place of its own when given) with ``sims`` simulation slots and
    one ``ti.func`` per tree node, under a header naming the tree ``<tree>`` and the
    configuration. Importable after ``ti.init``. A model's physics are relative to a profile: for
    a config with them, choose the profile in the config (``SimConfig(profile=...).with_model(m)``,
    as ``btc compile --profile P --model FILE`` does). Raises ``UsageError`` for bad arguments."""
    from runtime.world import tree_module_source

    check.tree("tree", tree)
    if profile is not None and profile not in PROFILES:
        known = ", ".join(map(repr, sorted(PROFILES)))
        raise UsageError(f"profile must be one of {known}, got {profile!r:.40}")
    world = _world(config, robots)
    if profile is not None:
        if world.physics_override is not None:
            raise UsageError("profile cannot replace the profile of a config whose physics a model "
                             "overrides: give the profile first, SimConfig(profile=...).with_model(model)")
        world = replace(world, profile=profile)
    return tree_module_source(tree, world, check.whole("sims", sims), ORIGIN)
