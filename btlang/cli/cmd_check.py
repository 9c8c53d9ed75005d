"""``btc check FILE...``: validate btlang files (front end only).

Prints ``FILE: ok, N nodes, depth D`` for each good file (defines expanded, so N
is what a robot runs) and the parser's ``FILE:LINE:COL: error: MESSAGE`` on
stderr for each bad one; every file is checked, and the exit code is 1 if any
was bad. ``-`` reads standard input. ``btlang.parser.parse_file`` is the one way
btlang reads a ``.bt`` file.
"""

from __future__ import annotations

import argparse
import sys

from btlang.ast import depth, node_count
from btlang.errors import BtlangError, shown
from btlang.parser import parse_file
from btlang.parser.parser import display_name


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="btlang files ('-' for stdin)")


def run(args: argparse.Namespace) -> int:
    status = 0
    for path in args.files:
        try:
            root = parse_file(path).root
        except BtlangError as e:
            print(shown(str(e)), file=sys.stderr)
            status = 1
            continue
        print(f"{display_name(path)}: ok, {node_count(root)} nodes, depth {depth(root)}")
    return status
