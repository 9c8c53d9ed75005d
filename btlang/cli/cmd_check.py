"""``btc check FILE...``: validate btlang files (front end only).

Prints ``FILE: ok, N nodes, depth D`` for each good file (defines expanded, so N
is what a robot runs) and the parser's ``FILE:LINE:COL: error: MESSAGE`` on
stderr for each bad one; every file is checked, and the exit code is 1 if any
was bad. ``-`` reads standard input. ``load_program`` is the one way the CLI
reads a ``.bt`` file.
"""

from __future__ import annotations

import argparse
import sys

from btlang.ast import Program, depth, node_count
from btlang.errors import BtlangError, shown
from btlang.parser import parse_program
from btlang.parser.parser import read_bounded

STDIN = "-"


def read_source(path: str) -> bytes:
    """The bytes of ``path`` (``-``: standard input), or a BtlangError naming the file."""
    if path == STDIN:
        return read_bounded(sys.stdin.buffer, display_name(path))
    try:
        with open(path, "rb") as f:
            return read_bounded(f, path)
    except IsADirectoryError:
        raise BtlangError(f"{path}: error: is a directory, expected a .bt file") from None
    except OSError as e:
        raise BtlangError(f"{path}: error: cannot read file: {e.strerror}") from None


def display_name(path: str) -> str:
    return "<stdin>" if path == STDIN else path


def load_program(path: str) -> Program:
    """Read and parse one file; errors are ``BtlangError`` with file, line and column."""
    return parse_program(read_source(path), display_name(path))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="btlang files ('-' for stdin)")


def run(args: argparse.Namespace) -> int:
    status = 0
    for path in args.files:
        try:
            root = load_program(path).root
        except BtlangError as e:
            print(shown(str(e)), file=sys.stderr)
            status = 1
            continue
        print(f"{display_name(path)}: ok, {node_count(root)} nodes, depth {depth(root)}")
    return status
