"""The real-swarm segments of runs clustered on a self-organising map (``btlang.som``; docs/api.md,
docs/analysis.md).

``btc som`` without the terminal: the same ``btlang.analysis.som.map_runs`` (read the runs'
segments, keep those with f above the threshold and a log, standardise their five behaviour
metrics, train a MiniSom map), so ``som(runs, min_fitness=F, grid=(R, C), seed=S)`` gives the
cells and members of ``btc som RUNS --min-fitness F --grid RxC --seed S``, row for row.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from btlang.analysis.metrics import METRICS
from btlang.analysis.segments import SegmentRecord
from btlang.analysis.som import DEFAULT_LEARNING_RATE, DEFAULT_MIN_FITNESS, DEFAULT_SIGMA, Cell, SomMap
from btlang.api import arguments as check
from btlang.api.runs import Run
from btlang.errors import UsageError

__all__ = ["SOM", "som"]


@dataclass(frozen=True, eq=False)
class SOM:
    """What ``som`` returns: a map of ``rows`` x ``cols`` cells (numbered row by row from 1)
    trained for ``iterations`` updates. ``segments``: the segments clustered (run, segment, f_real,
    each robot's tree and controller id, metrics), ``cell_of``: each one's cell; ``cells``: every
    cell (number, row, col, members: indices into ``segments``, mean f and mean metrics, None
    when empty); ``notes``: the segments with f above ``min_fitness`` left out (no log, or a metric
    not a number), as ``btc som`` notes them. ``table()``: ``btc som``'s cell rows; ``members()``:
    its member rows; ``figure(path)``: the paper's Figure 2a (.png or .svg)."""

    rows: int
    cols: int
    iterations: int
    seed: int
    sigma: float
    learning_rate: float
    min_fitness: float
    segments: tuple[SegmentRecord, ...]
    cell_of: tuple[int, ...]
    cells: tuple[Cell, ...]
    notes: tuple[str, ...]
    _map: SomMap = field(repr=False)

    @property
    def quantization_error(self) -> float:
        """The mean distance of each standardised segment from its cell's weights."""
        return self._map.quantization_error()

    @property
    def mean(self) -> dict[str, float]:
        """Each metric's mean over ``segments`` (the standardisation, with ``std``)."""
        return dict(zip(METRICS, self._map.mean.tolist(), strict=True))

    @property
    def std(self) -> dict[str, float]:
        """Each metric's population std over ``segments`` (0: the metric is 0 in every z)."""
        return dict(zip(METRICS, self._map.std.tolist(), strict=True))

    def table(self) -> list[dict[str, Any]]:
        """``btc som``'s cell rows (its ``--json`` ``rows``): ``cell``, ``row``, ``col``, ``n``,
        ``f`` and the five mean metrics, None for an empty cell."""
        from btlang.analysis.som import cell_rows

        return cell_rows(self._map)

    def members(self) -> list[dict[str, Any]]:
        """``btc som``'s member rows (its ``--json`` ``members``), cell by cell: ``cell``,
        ``run``, ``segment``, ``f`` and ``controllers`` (the distinct smallest ids of the robots'
        trees, ascending)."""
        from btlang.analysis.som import member_rows

        return member_rows(self._map)

    def figure(self, path: str | os.PathLike[str]) -> None:
        """Write the paper's Figure 2a (``btc som -o``) to ``path`` (.png or .svg)."""
        from btlang.analysis.som import draw, figure_title

        where = check.figure_path(path)
        draw(self._map, where, figure_title(self._map, self.min_fitness))

    def __repr__(self) -> str:
        return (f"SOM({len(self.segments)} segments with f > {self.min_fitness:g} on {self.rows}x{self.cols} "
                f"cells, {self.iterations} updates, seed {self.seed}: quantization error "
                f"{self.quantization_error:.4f})")


def _paths(runs: Any) -> list[str]:
    """Each run's directory as given (a ``Run``'s own)."""
    one = isinstance(runs, (Run, str, os.PathLike))
    if not one and (not isinstance(runs, Sequence) or isinstance(runs, bytes) or not runs):
        raise UsageError("runs must be a run (a Run or its directory) or a non-empty list of them, "
                         f"got {type(runs).__name__}")
    paths = [str(r.directory) if isinstance(r, Run) else check.path("each run", r)
             for r in ([runs] if one else runs)]
    if len({Path(p).resolve() for p in paths}) != len(paths):
        raise UsageError("a run is given more than once")
    return paths


def _grid(grid: Any) -> tuple[int, int] | None:
    from btlang.analysis.som import grid_problem

    if grid is None:
        return None
    if not isinstance(grid, (tuple, list)) or len(grid) != 2 or not all(type(n) is int for n in grid):
        raise UsageError(f"grid must be (rows, cols), two whole numbers, got {grid!r:.40}")
    problem = grid_problem(grid[0], grid[1])
    if problem is not None:
        raise UsageError(f"grid: {problem}, got {tuple(grid)}")
    return (grid[0], grid[1])


def som(runs: Run | str | os.PathLike[str] | Sequence[Run | str | os.PathLike[str]], *,
        min_fitness: float = DEFAULT_MIN_FITNESS, grid: tuple[int, int] | None = None,
        iterations: int | None = None, sigma: float = DEFAULT_SIGMA,
        learning_rate: float = DEFAULT_LEARNING_RATE, seed: int = 0) -> SOM:
    """The real-swarm segments of ``runs`` (a run, a ``Run`` or its directory, or a list of them:
    their segments pooled) clustered on their five behaviour metrics with a self-organising map,
    the paper's section 4.1 and Figure 2a, as ``btc som`` does: the segments with real fitness f >
    ``min_fitness`` (the paper's 0.1) and a trajectory log, each metric standardised over them, on
    a MiniSom map of ``grid`` (rows, cols; default about 5·sqrt(n) cells for n segments) trained
    for ``iterations`` updates (default 500 per cell) from neighbourhood radius ``sigma`` and
    ``learning_rate``, its start and sample order drawn with ``seed``. Raises ``UsageError`` for
    bad arguments and ``BtlangError`` (``btc som``'s message) for a path that is not a run, a run
    without real-swarm segments, or no segment to cluster."""
    from btlang.analysis.som import map_runs

    paths = _paths(runs)
    threshold = check.finite("min_fitness", min_fitness)
    chosen_grid = _grid(grid)
    if iterations is not None:
        check.whole("iterations", iterations)
    radius = check.positive("sigma", sigma)
    rate = check.positive("learning_rate", learning_rate)
    check.seed("seed", seed)
    notes: list[str] = []
    trained = map_runs(paths, threshold, chosen_grid, iterations, seed, radius, rate, note=notes.append,
                       bars=False)
    return SOM(trained.rows, trained.cols, trained.iterations, seed, radius, rate, threshold,
               trained.segments, trained.cell_of, tuple(trained.cells()), tuple(notes), trained)
