"""Flags and output shared by the analysis commands (``btc metrics``, ``som``, ``perturb``,
``scale``, ``tune``, ``runs group``): a printed table, ``--json PATH`` and ``--csv PATH`` copies of
it, and a figure (``-o FIG``, .png or .svg), each written whole and never over an input or a run's
files (docs/analysis.md)."""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from typing import Any

from btlang.analysis.figures import figure_format
from btlang.analysis.progress import stoppable
from btlang.analysis.tables import Row, format_table, write_csv, write_json
from btlang.errors import UsageError
from btlang.outputs import guard_output


def add_output_arguments(parser: argparse.ArgumentParser, figure: str | None) -> None:
    """``--json``, ``--csv`` and, when the command draws, ``-o/--output`` (default ``figure``)."""
    if figure is not None:
        parser.add_argument("-o", "--output", metavar="FIG", default=figure,
                            help=f"figure to write, .png or .svg (default {figure})")
        parser.add_argument("--no-figure", action="store_true", help="print and write tables only")
    parser.add_argument("--json", metavar="PATH", help="also write the table as JSON")
    parser.add_argument("--csv", metavar="PATH", help="also write the table as CSV")


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    """``--engine local|ray`` and ``--address``: where a study's simulations run (the same
    numbers either way; docs/evolution.md, "Experiments")."""
    parser.add_argument("--engine", choices=("local", "ray"), default="local",
                        help="local: in this process (default); ray: in chunks as Ray tasks")
    parser.add_argument("--address", metavar="ADDR",
                        help="with --engine ray: join the Ray cluster at ADDR instead of a local Ray")


def check_engine(args: argparse.Namespace) -> None:
    """Bad usage: --address without --engine ray; an --address that does not answer: bad input."""
    if args.address and args.engine != "ray":
        raise UsageError("--address needs --engine ray")
    if args.address:
        from btlang.evolution.ray_engine import check_address

        check_address(args.address)


def check_outputs(args: argparse.Namespace, inputs: Sequence[str | None]) -> None:
    """Refuse bad output paths (bad usage) before any work is done."""
    output = None if getattr(args, "no_figure", True) else getattr(args, "output", None)
    if output is not None:
        figure_format(output)
    paths = [p for p in (output, args.json, args.csv) if p is not None]
    if len({os.path.abspath(p) for p in paths}) < len(paths):
        raise UsageError(f"the outputs must name different files, got {' and '.join(paths)}")
    for path in paths:
        guard_output(path, inputs)
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise UsageError(f"{path}: its folder {folder} does not exist")


def write_outputs(args: argparse.Namespace, rows: Sequence[Row], columns: Sequence[str],
                  draw: Callable[[str], None] | None = None, title: str | None = None,
                  digits: int = 4, **extra: Any) -> None:
    """Print the table, write ``--json``/``--csv`` and (``draw(path)``) the figure, saying what was
    written."""
    if title:
        print(title)
    print(format_table(rows, columns, digits))
    with stoppable():  # SIGTERM while writing stops as Ctrl-C does (each file is whole or absent)
        if draw is not None and not getattr(args, "no_figure", True):
            draw(args.output)  # first: drawing is what most often fails
            print(f"wrote {args.output}")
        if args.json:
            write_json(args.json, rows, columns, **extra)
            print(f"wrote {args.json}")
        if args.csv:
            write_csv(args.csv, rows, columns)
            print(f"wrote {args.csv}")
