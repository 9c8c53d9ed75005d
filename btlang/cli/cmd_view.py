"""``btc view LOG|RUN [-o replay.html]``: an interactive replay of a swarm in the browser.

LOG is a trajectory log (``btc sim --log``); RUN a run directory, whose real-swarm segment log
is shown (``--segment K``, default the last one kept), each robot with the tree it ran. The page
(``btlang.analysis.replay``, docs/view.md) is one self-contained file, written atomically.
"""

from __future__ import annotations

import argparse

from btlang.analysis.progress import stoppable
from btlang.errors import UsageError
from btlang.outputs import check_writable, guard_output, guard_page, write_text_atomic


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", metavar="LOG|RUN",
                        help="a trajectory log (.npz from `btc sim --log`) or a run directory")
    parser.add_argument("-o", "--output", metavar="HTML", default="replay.html",
                        help="page to write (default replay.html)")
    parser.add_argument("--tree", metavar="FILE",
                        help="LOG only: the tree the robots ran, when the log names none (as run, "
                             "prefix included)")
    parser.add_argument("--segment", metavar="K", type=int,
                        help="RUN only: the real-swarm segment to show (default: the last with a log)")


def run(args: argparse.Namespace) -> int:
    from btlang.analysis.replay import build_page, of_log, of_run, source_run

    directory = source_run(args.source)
    if directory is not None:
        if args.tree is not None:
            raise UsageError("--tree is for a LOG; a run names each robot's tree itself")
        guard_page(args.output, directory, [args.source], "the replay")
        replay = of_run(str(directory), args.segment)
    else:
        if args.segment is not None:
            raise UsageError("--segment is for a RUN directory")
        guard_output(args.output, [args.source, args.tree])
        check_writable(args.output)
        replay = of_log(args.source, args.tree)
    page = build_page(replay)
    with stoppable():
        write_text_atomic(args.output, page)
    print(f"wrote {args.output}")
    return 0
