"""Run directories from Python: the runs under folders and the functional groups of a segment's
controllers (``btlang.find_runs``, ``group_controllers``; docs/api.md).

``btc runs list`` and ``btc runs group`` without the terminal: the same functions below the CLI
(``btlang.evolution.listing.list_runs``; ``btlang.analysis.group.read_segment`` and ``group``), so
each gives what its command prints and writes for the same inputs. A damaged store is a warning
kept on the result, where the command prints it on standard error.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from btlang.api import arguments as check
from btlang.api.runs import Run
from btlang.errors import UsageError
from btlang.reducer.equiv import DEFAULT_SEEDS

if TYPE_CHECKING:
    from btlang.analysis.group import Controller, Grouping
    from btlang.evolution.listing import RunEntry
    from runtime.config import SimConfig

__all__ = ["ControllerGroups", "RunListing", "find_runs", "group_controllers"]



@dataclass(frozen=True)
class RunListing:
    """What ``find_runs`` returns: ``runs``, one entry per run directory found, folder by folder in
    sorted order (``btlang.evolution.listing.RunEntry``: ``directory``, ``status``, ``started``,
    ``islands``, ``last_generation``, ``best``, ``individuals``; a store that cannot be read has
    status ``damaged``, its reason in ``problem`` and None for the rest); ``warnings``: those
    reasons, as ``btc runs list`` prints them after ``btc runs: warning:``. Iterating or ``len()``
    goes over ``runs``. ``table()``: the command's rows; ``str()``: what it prints."""

    folders: tuple[str, ...]
    runs: tuple[RunEntry, ...]

    @property
    def warnings(self) -> tuple[str, ...]:
        return tuple(r.problem for r in self.runs if r.problem is not None)

    def __iter__(self) -> Iterator[RunEntry]:
        return iter(self.runs)

    def __len__(self) -> int:
        return len(self.runs)

    def table(self) -> list[dict[str, Any]]:
        """``btc runs list``'s rows, keyed by its columns (``run``, ``status``, ``started``,
        ``islands``, ``last gen``, ``best``, ``individuals``): the entries' figures, None where the
        command prints ``-`` or nothing; ``run`` is the directory as a string."""
        from btlang.evolution.listing import COLUMNS

        return [dict(zip(COLUMNS, (str(r.directory), r.status, r.started, r.islands, r.last_generation,
                                   r.best, r.individuals), strict=True)) for r in self.runs]

    def __str__(self) -> str:
        """The table ``btc runs list`` prints, or with no run found what it says instead."""
        from btlang.evolution.listing import nothing_found, table

        return table(self.runs) if self.runs else nothing_found(self.folders)

    def __repr__(self) -> str:
        return (f"RunListing({len(self.runs)} runs under {', '.join(self.folders)}"
                f"{f', {len(self.warnings)} damaged' if self.warnings else ''})")


def find_runs(*folders: str | os.PathLike[str]) -> RunListing:
    """The runs under ``folders`` (default ``runs``), as ``btc runs list [DIR ...]`` lists them:
    every directory holding a ``run.sqlite`` up to three folders down (hidden ones skipped),
    folder by folder, each store read and left as it is. A store that cannot be read is an entry
    of status ``damaged`` and a warning on the result, and the others are still listed. Raises
    ``BtlangError`` (``FOLDER: no such folder``) for a folder that does not exist, ``UsageError``
    for a folder that is not a path."""
    from btlang.evolution.listing import DEFAULT_FOLDER, list_runs

    paths = tuple(check.path("each folder", f) for f in folders) or (DEFAULT_FOLDER,)
    return RunListing(paths, tuple(list_runs(paths)))


@dataclass(frozen=True, eq=False)
class ControllerGroups:
    """What ``group_controllers`` returns. ``run`` (the directory as given), ``segment``,
    ``f_real``; ``controllers``: the segment's distinct controllers (``id``: the smallest id of an
    individual with that tree, None for none; ``tree``: the evolved part's text; ``robots``: how
    many of the segment's robots ran it), most robots first; ``groups``: the functionally
    identical groups of them, in order of their first member (``ids``: just their ids);
    ``seeds``, ``world`` (the ``SimConfig`` simulated), ``backend``, ``status``. ``table()``:
    ``btc runs group``'s rows (``group``, ``id``, ``robots``); ``data()``: the object its
    ``--json`` writes; ``str()``: what it prints."""

    run: str
    segment: int
    f_real: float | None
    controllers: tuple[Controller, ...]
    groups: tuple[tuple[Controller, ...], ...]
    seeds: tuple[int, ...]
    world: SimConfig
    backend: str
    status: bool

    @property
    def ids(self) -> tuple[tuple[int | None, ...], ...]:
        return tuple(tuple(c.id for c in g) for g in self.groups)

    def _grouping(self) -> Grouping:
        from btlang.analysis.group import Grouping, SegmentControllers

        segment = SegmentControllers(self.run, self.segment, self.f_real, self.controllers, self.world)
        return Grouping(segment, self.world, self.seeds, self.groups, self.backend, self.status)

    def table(self) -> list[dict[str, Any]]:
        """``btc runs group``'s rows, one per controller, group by group: ``group`` (from 1),
        ``id`` and ``robots``."""
        from btlang.analysis.group import group_rows

        return group_rows(self._grouping())

    def data(self) -> dict[str, Any]:
        """The object ``btc runs group --json`` writes: ``columns``, ``rows`` (``table()``), ``run``,
        ``segment``, ``f_real``, ``seeds``, ``groups`` (``group``, ``robots``, ``controllers``: each
        one's ``id``, ``robots`` and ``tree``) and ``world`` (``robots``, ``seconds``,
        ``profile``, ``start``, ``backend``, ``status``)."""
        from btlang.analysis.group import COLUMNS, description
        from btlang.analysis.tables import json_payload

        return json_payload(self.table(), COLUMNS, **description(self._grouping()))

    def __str__(self) -> str:
        """What ``btc runs group`` prints: its header line and table."""
        from btlang.analysis.group import COLUMNS, title
        from btlang.analysis.tables import format_table

        return f"{title(self._grouping())}\n{format_table(self.table(), COLUMNS)}"

    def __repr__(self) -> str:
        return (f"ControllerGroups(segment {self.segment} of {self.run!r}: {len(self.controllers)} "
                f"controllers in {len(self.groups)} groups over {len(self.seeds)} seeds)")


def group_controllers(run: Run | str | os.PathLike[str], *, segment: int | None = None,
                      seeds: int = DEFAULT_SEEDS, first_seed: int = 0, seconds: float | None = None,
                      robots: int | None = None, backend: str = "bytecode",
                      status: bool = False) -> ControllerGroups:
    """Sort the controllers of a real-swarm segment into functionally identical groups, as ``btc
    runs group DIR`` does (docs/analysis.md): segment ``segment`` (default the last) of ``run`` (a
    ``Run`` or its directory); each distinct controller under the fixed prefix simulated as a
    homogeneous swarm once per seed ``first_seed .. first_seed + seeds - 1`` in the run's in-swarm
    world (its robots, ``real_profile``, ``real_start`` and ``swap_every`` seconds; ``seconds`` and
    ``robots`` in place of those when given) on ``backend``, and controllers whose trajectory logs
    agree at every tick of every seed (with ``status``, the robots' root statuses too) in one
    group. The run is only read. Raises ``BtlangError`` with ``btc runs group``'s message for a
    path that is not a run, a run without real-swarm segments, no segment ``segment``, a world the
    simulator refuses or an unknown backend, and ``UsageError`` for a bad argument."""
    from btlang.analysis import group

    if not isinstance(run, (Run, str, os.PathLike)):
        raise UsageError(f"run must be a Run or its directory, got {type(run).__name__}")
    where = str(run.directory) if isinstance(run, Run) else check.path("run", run)
    if segment is not None:
        check.whole("segment", segment)
    check.whole("seeds", seeds)
    check.seed("first_seed", first_seed)
    length = None if seconds is None else \
        check.number("seconds", seconds, check.CONTROL_STEP_S, check.MAX_SECONDS)
    if robots is not None:
        check.whole("robots", robots)
    if not isinstance(backend, str):
        raise UsageError(f"backend must be a str ('bytecode' or 'specialised'), got {type(backend).__name__}")
    check.flag("status", status)
    chosen = list(range(first_seed, first_seed + seeds))
    found = group.group(group.read_segment(where, segment), chosen, length, robots, backend, status)
    s = found.segment
    return ControllerGroups(s.run, s.segment, s.f_real, s.controllers, found.groups, found.seeds, found.world,
                            found.backend, found.status)
