"""``btc report RUN [-o report.html] [--no-sim]``: one self-contained HTML page about a run.

The page (``btlang.analysis.report``): settings, EA fitness per island, the real-swarm segments
(Table 2) and their metrics, the champion's fresh fitness, the champion as evolved and reduced,
its explanation, trails, and the studies found in ``RUN/analysis/``. Every asset is inline, so it
opens offline in any browser. The run is only read; the page is written atomically.
"""

from __future__ import annotations

import argparse

from btlang.analysis.progress import stoppable
from btlang.outputs import guard_page, write_text_atomic


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN", help="a run directory (holding run.sqlite)")
    parser.add_argument("-o", "--output", metavar="HTML", default="report.html",
                        help="page to write (default report.html)")
    parser.add_argument("--no-sim", action="store_true",
                        help="skip the one simulation of the champion (its trails); the run's last "
                             "segment log is still drawn")


def run(args: argparse.Namespace) -> int:
    from btlang.analysis.report import build_report
    from btlang.analysis.segments import run_directory
    from btlang.evolution.store import DB_NAME

    directory = run_directory(args.run)
    guard_page(args.output, directory, [args.run, str(directory / DB_NAME)], "the report")
    page = build_report(directory, simulate=not args.no_sim)
    with stoppable():
        write_text_atomic(args.output, page)
    print(f"wrote {args.output}")
    return 0
