"""``btc som RUN...``: cluster the real-swarm segments of runs on their five behaviour metrics with a
self-organising map, as the paper's Figure 2a (section 4.1; docs/analysis.md)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from btlang.analysis.metrics import METRICS, UNITS
from btlang.analysis.segments import SegmentRecord
from btlang.analysis.tables import Row, format_table
from btlang.cli.analysis_options import add_output_arguments, check_outputs, write_outputs
from btlang.cli.arguments import positive_int, seed
from btlang.errors import BtlangError, UsageError, shown

MAX_CELLS = 10_000  # a bigger map than segments to put in it is a typing error, and slow
DEFAULT_MIN_FITNESS = 0.1  # the paper: the segments with f > 0.1


def grid(text: str) -> tuple[int, int]:
    """``ROWSxCOLS``, e.g. 3x4 (argparse type)."""
    parts = text.lower().split("x")
    try:
        rows, cols = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ROWSxCOLS such as 3x4, got {text!r}") from None
    if rows < 1 or cols < 1 or rows * cols < 2:
        raise argparse.ArgumentTypeError(f"a map needs at least 1 row, 1 column and 2 cells, got {text!r}")
    if rows * cols > MAX_CELLS:
        raise argparse.ArgumentTypeError(f"a map of at most {MAX_CELLS} cells, got {text!r}")
    return rows, cols


def real(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return x


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("runs", metavar="RUN", nargs="+",
                        help="run directories (btc evolve with the real swarm); their segments are pooled")
    parser.add_argument("--min-fitness", type=real, default=DEFAULT_MIN_FITNESS, metavar="F",
                        help="cluster the segments with real fitness f > F "
                             f"(default {DEFAULT_MIN_FITNESS:g}, the paper's)")
    parser.add_argument("--grid", type=grid, metavar="ROWSxCOLS",
                        help="map size, e.g. 3x4 (the paper's 12 cells); default about 5*sqrt(n) cells for "
                             "n segments")
    parser.add_argument("--iterations", type=positive_int, metavar="N",
                        help="training updates (default 500 per cell)")
    parser.add_argument("--sigma", type=real, default=1.0, metavar="S",
                        help="initial neighbourhood radius in cells (default 1, MiniSom's)")
    parser.add_argument("--learning-rate", type=real, default=0.5, metavar="A",
                        help="initial learning rate (default 0.5, MiniSom's)")
    parser.add_argument("--seed", type=seed, default=0,
                        help="seed of the map's start and sample order (default 0)")
    add_output_arguments(parser, figure="som.png")


def read_runs(paths: list[str]) -> list[SegmentRecord]:
    """Every segment of the runs, a bar over runs."""
    from btlang.analysis.progress import progress
    from btlang.analysis.segments import is_run, run_segments

    for path in paths:
        p = Path(path)
        if not p.exists():
            raise BtlangError(f"{path}: no such file or directory")
        if not is_run(p):
            raise BtlangError(f"{path}: not a run directory (no run.sqlite in it)")
    records: list[SegmentRecord] = []
    with progress(len(paths), "reading runs") as advance:
        for path in paths:
            segments = run_segments(path)
            if not segments:
                raise BtlangError(f"{path}: the run has no real-swarm segments (run with the real swarm on)")
            records += segments
            advance()
    return records


def _note(skipped: tuple[SegmentRecord, ...], min_fitness: float, why: str) -> None:
    if skipped:
        listed = ", ".join(f"{s.run} {s.segment}" for s in skipped)
        print(shown(f"btc som: note: skipped {len(skipped)} segment(s) with f > {min_fitness:g} {why}: "
                    f"{listed}"), file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    from btlang.analysis import som
    from btlang.analysis.progress import progress, stoppable

    if args.sigma <= 0 or args.learning_rate <= 0:
        raise UsageError("--sigma and --learning-rate must be positive")
    if len({Path(p).resolve() for p in args.runs}) != len(args.runs):
        raise UsageError("a run is given more than once")
    check_outputs(args, args.runs)
    with stoppable():
        records = read_runs(args.runs)
        chosen = som.select(records, args.min_fitness)
        _note(chosen.without_log, args.min_fitness, "whose run kept no log")
        _note(chosen.not_finite, args.min_fitness, "with a metric that is not a number")
        if not chosen.chosen:
            above = len(chosen.without_log) + len(chosen.not_finite)
            if above:
                raise BtlangError(f"none of the {above} segment(s) with f > {args.min_fitness:g} has "
                                  "measurable metrics (a trajectory log logs/segment_NN.npz of 2+ ticks)")
            raise BtlangError(f"no segment has f > {args.min_fitness:g} (of {chosen.considered} segment(s) "
                              f"in {len(args.runs)} run(s))")
        segments = chosen.chosen
        rows, cols = args.grid or som.default_grid(len(segments))
        iterations = args.iterations or som.default_iterations(rows, cols)
        with progress(iterations, "training the map") as advance:
            trained = som.cluster(segments, rows, cols, iterations, args.seed, args.sigma, args.learning_rate,
                                  advance)
    cells = trained.cells()
    members: list[Row] = []
    for c in cells:
        for i in c.members:
            s = trained.segments[i]
            ids = sorted({k for k in s.ids if k is not None})
            members.append({"cell": c.number, "run": s.run, "segment": s.segment, "f": s.f_real,
                            "controllers": " ".join(map(str, ids))})
    print(f"segments by cell ({len(segments)} segments with f > {args.min_fitness:g}, "
          f"{rows}x{cols} map, {iterations} updates, seed {args.seed}):")
    print(format_table(members, ["cell", "run", "segment", "f", "controllers"]))
    print()
    cell_rows: list[Row] = [{"cell": c.number, "row": c.row, "col": c.col, "n": len(c.members), "f": c.mean_f,
                             **(c.mean_metrics or dict.fromkeys(METRICS))} for c in cells]
    units = ", ".join(f"{m} [{UNITS[m]}]" for m in METRICS)
    json_members = [dict(m, controllers=[int(k) for k in str(m["controllers"]).split()]) for m in members]
    write_outputs(args, cell_rows, ["cell", "row", "col", "n", "f", *METRICS],
                  draw=lambda path: som.draw(trained, path, f"SOM of {len(segments)} segments with f > "
                                             f"{args.min_fitness:g} ({rows}x{cols} cells)"),
                  title=f"cells: mean f and mean metrics ({units}); quantization error "
                        f"{trained.quantization_error():.4f}",
                  members=json_members,
                  map={"rows": rows, "cols": cols, "iterations": iterations, "seed": args.seed,
                       "sigma": args.sigma, "learning_rate": args.learning_rate,
                       "min_fitness": args.min_fitness, "quantization_error": trained.quantization_error()},
                  standardisation={"mean": dict(zip(METRICS, trained.mean.tolist(), strict=True)),
                                   "std": dict(zip(METRICS, trained.std.tolist(), strict=True))},
                  units=UNITS)
    return 0
