"""Clustering real-swarm segments on their behaviour metrics with a self-organising map (``btc som``,
the paper's section 4.1 and Figure 2a; docs/analysis.md).

The selected segments (real fitness f above a threshold, with a trajectory log) are rows of an
n x 5 matrix of the metrics ``METRICS``. Each column is standardised over those n segments
(z = (x - mean) / std, the population std; a column with zero std becomes 0). A MiniSom map of
ROWS x COLS cells (rectangular, Gaussian neighbourhood, MiniSom's asymptotic decay of learning rate
and sigma) starts from weights drawn from the samples and is trained for a number of single-sample
updates, the samples presented in a shuffled order; both draws come from the seed, so a seed gives
one map. Each segment falls in the cell of its best-matching unit (Euclidean distance, first
cell on ties); cells are numbered row by row from 1 (cell = row * COLS + col + 1).

``map_runs`` is the whole of ``btc som`` and ``btlang.som`` below their arguments and output:
read the runs' segments, select them (noting the ones left out), train the map; ``cell_rows`` and
``member_rows`` are the command's two tables.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from btlang.analysis.metrics import METRICS, UNITS
from btlang.analysis.progress import progress
from btlang.analysis.segments import SegmentRecord, is_run, run_segments
from btlang.analysis.tables import Row
from btlang.errors import BtlangError

DEFAULT_SIGMA = 1.0  # MiniSom's defaults
DEFAULT_LEARNING_RATE = 0.5
ITERATIONS_PER_CELL = 500  # the default training length: 500 updates per map cell (Kohonen's rule)
DEFAULT_MIN_FITNESS = 0.1  # the paper: the segments with f > 0.1
MAX_CELLS = 10_000  # a bigger map than segments to put in it is a typing error, and slow
CELL_COLUMNS = ("cell", "row", "col", "n", "f", *METRICS)
MEMBER_COLUMNS = ("cell", "run", "segment", "f", "controllers")


def standardise(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(z, mean, std)`` of an n x m matrix, column by column: z = (x - mean) / std with the
    population std (ddof 0); a column of zero std gives z = 0."""
    x = np.asarray(values, np.float64)
    if x.ndim != 2 or x.shape[0] == 0:
        raise BtlangError("standardising needs a non-empty n x m matrix")
    mean = x.mean(axis=0)
    std = x.std(axis=0)
    z = np.divide(x - mean, std, out=np.zeros_like(x), where=std > 0)
    return z, mean, std


def default_grid(n: int) -> tuple[int, int]:
    """About 5 * sqrt(n) cells (a common rule of thumb), as square as can be, rows <= cols."""
    cells = max(4, round(5 * math.sqrt(max(n, 1))))
    rows = max(2, math.isqrt(cells))
    return rows, math.ceil(cells / rows)


def default_iterations(rows: int, cols: int) -> int:
    return ITERATIONS_PER_CELL * rows * cols


def grid_problem(rows: int, cols: int) -> str | None:
    """What is wrong with a map of rows x cols cells, or None."""
    if rows < 1 or cols < 1 or rows * cols < 2:
        return "a map needs at least 1 row, 1 column and 2 cells"
    if rows * cols > MAX_CELLS:
        return f"a map of at most {MAX_CELLS} cells"
    return None


@dataclass(frozen=True)
class Cell:
    """One map cell and the segments that fell in it."""

    number: int  # 1 .. rows * cols, row by row
    row: int  # 0 = the top row of the figure
    col: int
    members: tuple[int, ...]  # indices into the map's segments
    mean_f: float | None  # None for an empty cell
    mean_metrics: dict[str, float] | None  # raw metric means (units of ``UNITS``)
    mean_z: dict[str, float] | None  # standardised metric means


def cell_summaries(cells: Sequence[int], f: Sequence[float], raw: np.ndarray, z: np.ndarray,
                   rows: int, cols: int) -> list[Cell]:
    """Every cell of a rows x cols map, given each sample's cell number (1-based), real fitness,
    raw and standardised metrics: its members and their means."""
    out = []
    fs = np.asarray(f, np.float64)
    for number in range(1, rows * cols + 1):
        members = tuple(i for i, c in enumerate(cells) if c == number)
        row, col = divmod(number - 1, cols)
        if not members:
            out.append(Cell(number, row, col, (), None, None, None))
            continue
        idx = list(members)
        out.append(Cell(number, row, col, members, float(fs[idx].mean()),
                        dict(zip(METRICS, map(float, raw[idx].mean(axis=0)), strict=True)),
                        dict(zip(METRICS, map(float, z[idx].mean(axis=0)), strict=True))))
    return out


def train(z: np.ndarray, rows: int, cols: int, iterations: int, seed: int = 0,
          sigma: float = DEFAULT_SIGMA, learning_rate: float = DEFAULT_LEARNING_RATE,
          advance: Callable[[int], None] | None = None) -> np.ndarray:
    """The trained weights (rows x cols x m) of a MiniSom map on the samples ``z`` (n x m): weights
    start as samples drawn with the seed, then ``iterations`` single-sample updates in a shuffled
    order (``iterations`` mod n of each sample, the order drawn with the seed); ``advance(k)`` is
    told of every k updates done."""
    import warnings

    from minisom import MiniSom

    data = np.asarray(z, np.float64)
    with warnings.catch_warnings():  # MiniSom warns of a sigma large for the map; the user chose it
        warnings.simplefilter("ignore")
        som = MiniSom(rows, cols, data.shape[1], sigma=sigma, learning_rate=learning_rate,
                      neighborhood_function="gaussian", topology="rectangular", random_seed=seed)
    som.random_weights_init(data)
    order = np.arange(iterations) % len(data)
    np.random.default_rng(seed).shuffle(order)
    step = 1000
    for t, i in enumerate(order):
        som.update(data[i], som.winner(data[i]), t, iterations)
        if advance is not None and (t + 1) % step == 0:
            advance(step)
    if advance is not None and iterations % step:
        advance(iterations % step)
    return np.asarray(som.get_weights(), np.float64).copy()


def winners(weights: np.ndarray, z: np.ndarray) -> list[int]:
    """The cell number (1-based, row by row) of each sample's best-matching unit: the cell whose
    weights are nearest (Euclidean), the first such cell on a tie."""
    w = np.asarray(weights, np.float64)
    flat = w.reshape(-1, w.shape[-1])
    d = np.linalg.norm(np.asarray(z, np.float64)[:, None, :] - flat[None, :, :], axis=-1)
    return [int(k) + 1 for k in d.argmin(axis=1)]


@dataclass(frozen=True)
class SomMap:
    """A trained map of the selected segments."""

    rows: int
    cols: int
    segments: tuple[SegmentRecord, ...]
    raw: np.ndarray  # n x 5, the metrics in ``METRICS`` order
    z: np.ndarray  # n x 5, standardised
    mean: np.ndarray  # 5, the standardisation
    std: np.ndarray
    weights: np.ndarray  # rows x cols x 5
    cell_of: tuple[int, ...]  # each segment's cell number
    iterations: int
    seed: int
    sigma: float
    learning_rate: float

    @property
    def f(self) -> list[float]:
        return [float(s.f_real) for s in self.segments]  # type: ignore[arg-type]

    def cells(self) -> list[Cell]:
        return cell_summaries(self.cell_of, self.f, self.raw, self.z, self.rows, self.cols)

    def quantization_error(self) -> float:
        """The mean distance from each (standardised) segment to its cell's weights."""
        flat = self.weights.reshape(-1, self.weights.shape[-1])
        d = [np.linalg.norm(self.z[i] - flat[c - 1]) for i, c in enumerate(self.cell_of)]
        return float(np.mean(d))


@dataclass(frozen=True)
class Selection:
    """The segments chosen for the map, and those left out."""

    chosen: tuple[SegmentRecord, ...]  # f > the threshold, finite metrics
    without_log: tuple[SegmentRecord, ...]  # f > the threshold, but the run kept no log
    not_finite: tuple[SegmentRecord, ...]  # f > the threshold, a metric NaN (a one-tick log)
    considered: int  # segments read in all


def select(records: Sequence[SegmentRecord], min_fitness: float) -> Selection:
    """The segments with real fitness f > ``min_fitness`` (a segment without f is left out) that
    have all five metrics finite; those above the threshold without a log or with a non-finite
    metric are kept apart, to be noted."""
    above = [s for s in records
             if s.f_real is not None and math.isfinite(s.f_real) and s.f_real > min_fitness]
    measured = [s for s in above if s.metrics is not None]
    chosen = tuple(s for s in measured if all(math.isfinite(s.metrics[m]) for m in METRICS))  # type: ignore[index]
    odd = tuple(s for s in measured if s not in chosen)
    without = tuple(s for s in above if s.metrics is None)
    return Selection(chosen, without, odd, len(records))


def cluster(segments: Sequence[SegmentRecord], rows: int, cols: int, iterations: int, seed: int = 0,
            sigma: float = DEFAULT_SIGMA, learning_rate: float = DEFAULT_LEARNING_RATE,
            advance: Callable[[int], None] | None = None) -> SomMap:
    """Standardise the segments' metrics, train a rows x cols map on them and place each."""
    if not segments:
        raise BtlangError("no segments to cluster")
    raw = np.array([[s.metrics[m] for m in METRICS] for s in segments  # type: ignore[index]
                    ], np.float64)
    z, mean, std = standardise(raw)
    weights = train(z, rows, cols, iterations, seed, sigma, learning_rate, advance)
    return SomMap(rows, cols, tuple(segments), raw, z, mean, std, weights, tuple(winners(weights, z)),
                  iterations, seed, sigma, learning_rate)


def wedge_radii(cell_z: dict[str, float], z: np.ndarray) -> dict[str, float]:
    """A cell's wedge radii in [0, 1]: each metric's standardised cell mean mapped linearly from
    [min, max] of that metric over the selected segments (0 where they all agree)."""
    lo, hi = z.min(axis=0), z.max(axis=0)
    out = {}
    for k, m in enumerate(METRICS):
        span = hi[k] - lo[k]
        out[m] = float(np.clip((cell_z[m] - lo[k]) / span, 0.0, 1.0)) if span > 0 else 0.0
    return out


def draw(som: SomMap, path: str, title: str | None = None) -> None:
    """The map as the paper's Figure 2a: one square per cell, coloured by the mean real fitness of
    its segments (empty cells light grey), with one wedge per metric in a fixed sector (radius
    ``wedge_radii``), the cell number and member count; written to ``path`` (.png or .svg)."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Circle, Patch, Rectangle, Wedge

    from btlang.analysis.figures import COLOURS, new_figure, save_figure

    cells = som.cells()
    means = [c.mean_f for c in cells if c.mean_f is not None]
    lo, hi = min(means), max(means)
    if hi - lo < 1e-12:
        lo, hi = lo - 0.5, hi + 0.5
    norm = Normalize(lo, hi)
    cmap = colormaps["viridis"]
    sector = 360.0 / len(METRICS)
    width = 1.2 * som.cols + 2.2
    height = 1.2 * som.rows + 1.4
    with new_figure(width=width, height=height) as (fig, ax):
        ax.grid(False)
        for c in cells:
            x, y = c.col, som.rows - 1 - c.row
            face = "#e6e6e6" if c.mean_f is None else cmap(norm(c.mean_f))
            ax.add_patch(Rectangle((x, y), 1, 1, facecolor=face, edgecolor="white", linewidth=2))
            centre = (x + 0.5, y + 0.47)
            ax.add_patch(Circle(centre, 0.38, fill=False, edgecolor="white", linewidth=0.6, alpha=0.7))
            if c.mean_z is not None:
                radii = wedge_radii(c.mean_z, som.z)
                for k, m in enumerate(METRICS):
                    start = 90.0 + k * sector
                    ax.add_patch(Wedge(centre, 0.38 * radii[m], start, start + sector,
                                       facecolor=COLOURS[k], edgecolor="white", linewidth=0.5))
            ax.text(x + 0.05, y + 0.95, str(c.number), ha="left", va="top", fontsize=7, color="black",
                    bbox={"boxstyle": "round,pad=0.1", "facecolor": "white", "alpha": 0.6, "linewidth": 0})
            ax.text(x + 0.95, y + 0.05, f"n={len(c.members)}", ha="right", va="bottom", fontsize=6,
                    color="black",
                    bbox={"boxstyle": "round,pad=0.1", "facecolor": "white", "alpha": 0.6, "linewidth": 0})
        ax.set_xlim(0, som.cols)
        ax.set_ylim(0, som.rows)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        for side in ax.spines.values():
            side.set_visible(False)
        bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, fraction=0.05, pad=0.02)
        bar.set_label("mean segment fitness f")
        handles = [Patch(facecolor=COLOURS[k], label=m) for k, m in enumerate(METRICS)]
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=len(METRICS),
                  frameon=False, title="wedge radius: the cell's mean standardised metric (min..max)")
        ax.set_title(title or f"SOM of {len(som.segments)} segments ({som.rows}x{som.cols} cells)")
        save_figure(fig, path)


# -- the command: runs in, a map and its tables out ------------------------------------------------

def read_runs(paths: Sequence[str], bar: bool = True) -> list[SegmentRecord]:
    """Every segment of the runs (each named as given), every path checked before any is read;
    with ``bar``, a progress bar over the runs (on a terminal)."""
    for path in paths:
        if not Path(path).exists():
            raise BtlangError(f"{path}: no such file or directory")
        if not is_run(path):
            raise BtlangError(f"{path}: not a run directory (no run.sqlite in it)")
    records: list[SegmentRecord] = []
    with progress(len(paths), "reading runs", None if bar else False) as advance:
        for path in paths:
            segments = run_segments(path)
            if not segments:
                raise BtlangError(f"{path}: the run has no real-swarm segments (run with the real swarm on)")
            records += segments
            advance()
    return records


def skipped_notes(chosen: Selection, min_fitness: float) -> list[str]:
    """A line for each kind of segment above the threshold that the map leaves out."""
    notes = []
    for skipped, why in ((chosen.without_log, "whose run kept no log"),
                         (chosen.not_finite, "with a metric that is not a number")):
        if skipped:
            listed = ", ".join(f"{s.run} {s.segment}" for s in skipped)
            notes.append(f"skipped {len(skipped)} segment(s) with f > {min_fitness:g} {why}: {listed}")
    return notes


def clusterable(chosen: Selection, min_fitness: float, runs: int) -> tuple[SegmentRecord, ...]:
    """The chosen segments; a BtlangError saying why when there are none."""
    if not chosen.chosen:
        above = len(chosen.without_log) + len(chosen.not_finite)
        if above:
            raise BtlangError(f"none of the {above} segment(s) with f > {min_fitness:g} has "
                              "measurable metrics (a trajectory log logs/segment_NN.npz of 2+ ticks)")
        raise BtlangError(f"no segment has f > {min_fitness:g} (of {chosen.considered} segment(s) "
                          f"in {runs} run(s))")
    return chosen.chosen


def map_runs(paths: Sequence[str], min_fitness: float = DEFAULT_MIN_FITNESS,
             grid: tuple[int, int] | None = None, iterations: int | None = None, seed: int = 0,
             sigma: float = DEFAULT_SIGMA, learning_rate: float = DEFAULT_LEARNING_RATE,
             note: Callable[[str], None] | None = None, bars: bool = True) -> SomMap:
    """The map of the runs' segments with f > ``min_fitness`` (``btc som``): ``grid`` (rows, cols)
    defaults to ``default_grid``, ``iterations`` to ``default_iterations``; ``note(line)`` is told
    of the segments left out before the training; ``bars``: progress bars (on a terminal)."""
    chosen = select(read_runs(paths, bars), min_fitness)
    if note is not None:
        for line in skipped_notes(chosen, min_fitness):
            note(line)
    segments = clusterable(chosen, min_fitness, len(paths))
    rows, cols = grid or default_grid(len(segments))
    iterations = iterations or default_iterations(rows, cols)
    with progress(iterations, "training the map", None if bars else False) as advance:
        return cluster(segments, rows, cols, iterations, seed, sigma, learning_rate, advance)


def controller_ids(segment: SegmentRecord) -> list[int]:
    """The distinct smallest individual ids of the segment's robots' trees, ascending."""
    return sorted({int(k) for k in segment.ids if k is not None})


def member_rows(trained: SomMap) -> list[Row]:
    """``MEMBER_COLUMNS`` of every clustered segment, cell by cell (``controllers``: a list)."""
    return [{"cell": c.number, "run": s.run, "segment": s.segment, "f": s.f_real,
             "controllers": controller_ids(s)}
            for c in trained.cells() for s in (trained.segments[i] for i in c.members)]


def cell_rows(trained: SomMap) -> list[Row]:
    """``CELL_COLUMNS`` of every cell: its place, members, mean f and mean raw metrics."""
    return [{"cell": c.number, "row": c.row, "col": c.col, "n": len(c.members), "f": c.mean_f,
             **(c.mean_metrics or dict.fromkeys(METRICS))} for c in trained.cells()]


def figure_title(trained: SomMap, min_fitness: float) -> str:
    return (f"SOM of {len(trained.segments)} segments with f > {min_fitness:g} "
            f"({trained.rows}x{trained.cols} cells)")


def description(trained: SomMap, min_fitness: float) -> dict[str, Any]:
    """The map's settings and standardisation, as ``btc som --json`` records them."""
    return {"map": {"rows": trained.rows, "cols": trained.cols, "iterations": trained.iterations,
                    "seed": trained.seed, "sigma": trained.sigma, "learning_rate": trained.learning_rate,
                    "min_fitness": min_fitness, "quantization_error": trained.quantization_error()},
            "standardisation": {"mean": dict(zip(METRICS, trained.mean.tolist(), strict=True)),
                                "std": dict(zip(METRICS, trained.std.tolist(), strict=True))},
            "units": UNITS}
