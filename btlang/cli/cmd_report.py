"""``btc report RUN [-o report.html] [--no-sim]``: one self-contained HTML page about a run.

The page (``btlang.analysis.report``): settings, EA fitness per island, the real-swarm segments
(Table 2) and their metrics, the champion's fresh fitness, the champion as evolved and reduced,
its explanation, trails, and the studies found in ``RUN/analysis/``. Every asset is inline, so it
opens offline in any browser. The run is only read; the page is written atomically.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from btlang.analysis.progress import stoppable
from btlang.cli.outputs import guard_output, write_text_atomic
from btlang.errors import BtlangError, UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN", help="a run directory (holding run.sqlite)")
    parser.add_argument("-o", "--output", metavar="HTML", default="report.html",
                        help="page to write (default report.html)")
    parser.add_argument("--no-sim", action="store_true",
                        help="skip the one simulation of the champion (its trails); the run's last "
                             "segment log is still drawn")


def check_writable(output: str) -> None:
    """A one-line error, before any work, when ``output`` cannot be written."""
    out = Path(output)
    folder = out.parent if str(out.parent) else Path(".")
    if out.is_dir():
        raise BtlangError(f"{output}: cannot write: it is a folder")
    if not folder.is_dir():
        raise BtlangError(f"{output}: cannot write: no folder {folder}")
    if not os.access(folder, os.W_OK | os.X_OK) or (out.exists() and not os.access(out, os.W_OK)):
        raise BtlangError(f"{output}: cannot write: permission denied")


def run(args: argparse.Namespace) -> int:
    from btlang.analysis.report import build_report
    from btlang.analysis.segments import run_directory
    from btlang.evolution.store import DB_NAME

    directory = run_directory(args.run)
    guard_output(args.output, [args.run, str(directory / DB_NAME)])
    target = Path(os.path.abspath(args.output)).parent
    for inside in (directory / "analysis", directory / "logs"):  # what the report reads: never written
        if target == Path(os.path.abspath(inside)):
            raise UsageError(f"{args.output}: is in the run's {inside.name}/ folder, which the report "
                             "reads; refusing to write there")
    check_writable(args.output)
    page = build_report(directory, simulate=not args.no_sim)
    with stoppable():
        write_text_atomic(args.output, page)
    print(f"wrote {args.output}")
    return 0
