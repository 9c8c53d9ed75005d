"""``btc som RUN...``: cluster the real-swarm segments of runs on their five behaviour metrics with a
self-organising map, as the paper's Figure 2a (section 4.1; docs/analysis.md)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from btlang.analysis import som
from btlang.analysis.metrics import METRICS, UNITS
from btlang.analysis.progress import stoppable
from btlang.analysis.som import DEFAULT_MIN_FITNESS
from btlang.analysis.tables import format_table
from btlang.cli.analysis_options import add_output_arguments, check_outputs, write_outputs
from btlang.cli.arguments import positive_int, seed
from btlang.errors import UsageError, shown


def grid(text: str) -> tuple[int, int]:
    """``ROWSxCOLS``, e.g. 3x4 (argparse type)."""
    parts = text.lower().split("x")
    try:
        rows, cols = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ROWSxCOLS such as 3x4, got {text!r}") from None
    problem = som.grid_problem(rows, cols)
    if problem is not None:
        raise argparse.ArgumentTypeError(f"{problem}, got {text!r}")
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


def _note(line: str) -> None:
    print(shown(f"btc som: note: {line}"), file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    if args.sigma <= 0 or args.learning_rate <= 0:
        raise UsageError("--sigma and --learning-rate must be positive")
    if len({Path(p).resolve() for p in args.runs}) != len(args.runs):
        raise UsageError("a run is given more than once")
    check_outputs(args, args.runs)
    with stoppable():
        trained = som.map_runs(args.runs, args.min_fitness, args.grid, args.iterations, args.seed, args.sigma,
                               args.learning_rate, note=_note)
    members = som.member_rows(trained)
    print(f"segments by cell ({len(trained.segments)} segments with f > {args.min_fitness:g}, "
          f"{trained.rows}x{trained.cols} map, {trained.iterations} updates, seed {args.seed}):")
    print(format_table([dict(m, controllers=" ".join(map(str, m["controllers"]))) for m in members],
                       som.MEMBER_COLUMNS))
    print()
    units = ", ".join(f"{m} [{UNITS[m]}]" for m in METRICS)
    write_outputs(args, som.cell_rows(trained), som.CELL_COLUMNS,
                  draw=lambda path: som.draw(trained, path, som.figure_title(trained, args.min_fitness)),
                  title=f"cells: mean f and mean metrics ({units}); quantization error "
                        f"{trained.quantization_error():.4f}",
                  members=members, **som.description(trained, args.min_fitness))
    return 0
