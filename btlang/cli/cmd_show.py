"""``btc show FILE [--format outline|dot]``: a tree for people to read.

``outline`` is a numbered listing like the paper's Figure 2: one node per line,
its parameters after it, children indented two spaces under their parent.
Line N is the node with preorder index N-1, the index that ``btc tick``'s
``acting`` column, trajectory logs and ``btc coverage`` use. ``dot`` is a
Graphviz digraph (``btc show FILE --format dot | dot -Tsvg > tree.svg``); its
node ids are the same preorder indices. Both are ``btlang.parser.outline``'s
(``btlang.outline``, ``btlang.to_dot``).
"""

from __future__ import annotations

import argparse
import sys

from btlang.parser import parse_file
from btlang.parser.outline import dot_lines, outline_lines


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="a btlang file ('-' for stdin)")
    parser.add_argument("--format", choices=("outline", "dot"), default="outline", help="default: outline")


def run(args: argparse.Namespace) -> int:
    tree = parse_file(args.file).root
    lines = outline_lines(tree) if args.format == "outline" else dot_lines(tree)
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
