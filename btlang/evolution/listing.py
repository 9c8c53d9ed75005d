"""The runs under folders, one summary line each (``btc runs list``, ``btlang.find_runs``).

Every run directory (one holding ``run.sqlite``, ``store.find_runs``: up to three folders deep,
hidden folders skipped) under each folder in turn, in sorted order, read once and left as it is:
status, start time, islands, last generation, best EA fitness, individuals. A store that cannot be
read is listed as ``damaged`` with the reason, and ``warn(reason)`` is told of it at once, so one
damaged store never hides the others.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from btlang.errors import BtlangError, shown
from btlang.evolution.store import RunStore, StoreError, find_runs

DEFAULT_FOLDER = "runs"
COLUMNS = ("run", "status", "started", "islands", "last gen", "best", "individuals")
DAMAGED = "damaged"


@dataclass(frozen=True)
class RunEntry:
    """One run found: ``status`` is the store's (``running``, ``finished``, ``interrupted``,
    ``failed``) or ``damaged``, and then ``problem`` says why and every other figure is None.
    ``last_generation``/``best`` are None before the first generation; ``best`` is the highest EA
    fitness any island recorded."""

    directory: Path
    status: str
    started: str | None = None
    islands: int | None = None
    last_generation: int | None = None
    best: float | None = None
    individuals: int | None = None
    problem: str | None = None

    @property
    def damaged(self) -> bool:
        return self.problem is not None

    def cells(self) -> list[str]:
        """The entry's row as ``btc runs list`` prints it (control characters of a folder's name or
        a store's text shown escaped, ``btlang.errors.shown``)."""
        if self.damaged:
            return [shown(str(self.directory)), DAMAGED, "", "", "", "", ""]
        return [shown(str(self.directory)), shown(str(self.status)), shown(str(self.started)),
                str(self.islands), fmt(self.last_generation), fmt(self.best), str(self.individuals)]


def fmt(x: object, digits: int = 4) -> str:
    """A figure as the ``btc runs`` tables print it: None as ``-``, floats with ``digits``."""
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}f}"
    return str(x)


def aligned(rows: Sequence[Sequence[str]], header: Sequence[str]) -> str:
    """``rows`` right-aligned under ``header``, two spaces apart, no trailing spaces."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True)).rstrip()]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    return "\n".join(lines)


def summary(run_dir: Path) -> RunEntry:
    """The entry of the run in ``run_dir``; a store that cannot be opened is ``damaged``."""
    try:
        store = RunStore.open(run_dir)
    except StoreError as e:
        return RunEntry(run_dir, DAMAGED, problem=str(e))
    try:
        info = store.info()
        gens = store.generations()
        best = max((g["best_fitness"] for g in gens if g["best_fitness"] is not None), default=None)
        last = max((g["generation"] for g in gens), default=None)
        return RunEntry(run_dir, info["status"], info["started"], len(store.island_ids()), last, best,
                        info["individuals"])
    finally:
        store.close(status=None)


def list_runs(folders: Sequence[str | os.PathLike[str]],
              warn: Callable[[str], object] | None = None) -> list[RunEntry]:
    """Every run under each of ``folders`` in turn; ``warn(problem)`` for each damaged store, as it
    is found. A folder that does not exist is a ``BtlangError`` (``FOLDER: no such folder``)."""
    entries = []
    for folder in folders:
        if not Path(folder).is_dir():
            raise BtlangError(f"{os.fspath(folder)}: no such folder")
        for run_dir in find_runs(folder):
            entry = summary(run_dir)
            if entry.problem is not None and warn is not None:
                warn(entry.problem)
            entries.append(entry)
    return entries


def table(entries: Sequence[RunEntry]) -> str:
    """What ``btc runs list`` prints for ``entries`` (at least one)."""
    return aligned([e.cells() for e in entries], COLUMNS)


def nothing_found(folders: Sequence[str | os.PathLike[str]]) -> str:
    """What ``btc runs list`` says when no run is under ``folders``."""
    return shown(f"no runs under {', '.join(str(os.fspath(f)) for f in folders)}")
