"""``btc reduce FILE [-o OUT] [--explain]``: simplify a tree with identity laws.

Prints the canonical reduced tree (``btlang.parser.to_text``); ``--explain``
first prints, as ``;`` comments, the laws that fired with their counts and the
node counts before and after. The file holds the full tree as the robot runs it
(``--evolved``: the file holds only the evolved part, reduced under the fixed
prefix and printed without it when the prefix survives).
"""

from __future__ import annotations

import argparse
import sys

from btlang.ast import Node, strip_prefix, with_prefix
from btlang.errors import UsageError
from btlang.outputs import guard_output, write_text_atomic
from btlang.parser import parse_file, to_text
from btlang.reducer.driver import DEFAULT_STEP_LIMIT, reduce_tree
from btlang.reducer.report import explain


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="a .bt file")
    p.add_argument("-o", "--output", metavar="OUT", help="write the reduced tree here (atomically)")
    p.add_argument("--explain", action="store_true", help="list the laws that fired and the node counts")
    p.add_argument("--evolved", action="store_true",
                   help="FILE holds only the evolved part: reduce it under (sel avoiding ...)")
    p.add_argument("--step-limit", type=int, default=DEFAULT_STEP_LIMIT, metavar="N",
                   help=f"stop after N rewrites (default {DEFAULT_STEP_LIMIT})")


def read_tree(path: str) -> Node:
    """The root tree of ``path`` (``-``: standard input), read as every command reads a file."""
    return parse_file(path).root


def run(args: argparse.Namespace) -> int:
    if args.step_limit < 0:
        raise UsageError(f"--step-limit must be 0 or more, found {args.step_limit}")
    if args.output:
        guard_output(args.output, [args.file])
    tree = read_tree(args.file)
    full = with_prefix(tree) if args.evolved else tree
    r = reduce_tree(full, step_limit=args.step_limit)
    out = r.tree
    if args.evolved:
        evolved = strip_prefix(out)
        if evolved is not None:
            out = evolved
    text = to_text(out) + "\n"
    if args.explain:
        sys.stdout.write("\n".join(explain(r)) + "\n")
    if args.output:
        write_text_atomic(args.output, text)
    else:
        sys.stdout.write(text)
    return 0
