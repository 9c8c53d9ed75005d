"""``btc fmt FILE...``: print btlang files in canonical form, or rewrite them.

Canonical form is ``btlang.parser.printer``'s (bare leaves, shortest numbers,
``:key`` on every probabilistic node, long nodes broken one child per line).
Comments between top-level forms are kept: a comment block directly above a
define or the root stays with it, blocks separated by a blank line stay as
paragraphs. Comments inside a tree cannot be kept; printing warns about them
and ``-i`` refuses to drop them unless ``--drop-comments`` is given.

- ``btc fmt FILE...`` prints each file's canonical text (defines expanded;
  ``--keep-defines`` prints a library with its defines).
- ``btc fmt -i FILE...`` rewrites each file in place, atomically, keeping its
  defines; a bad file is left untouched (message on stderr, exit 1).
- ``btc fmt --check FILE...`` lists the files ``-i`` would change (exit 1 if any).
"""

from __future__ import annotations

import argparse
import os
import sys

from btlang.errors import BtlangError, ParseError, UsageError, shown
from btlang.files import atomic_write
from btlang.parser import decode
from btlang.parser.formatter import canonical_text
from btlang.parser.parser import STDIN, display_name, normalise_newlines, read_source
from btlang.parser.printer import WIDTH


def write_atomically(path: str, text: str) -> None:
    """Replace ``path`` by ``text`` in one step (a temporary file, then ``os.replace``).
    A symbolic link is followed: the file it points to is replaced."""
    real = os.path.realpath(path)
    try:
        os.stat(real)  # fmt -i rewrites a file; it never creates one that vanished meanwhile
        atomic_write(real, text)
    except OSError as e:  # one file that cannot be written: the others still are
        raise BtlangError(f"{path}: error: cannot rewrite file: {e.strerror} (file left unchanged)") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="btlang files ('-' for stdin)")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "-i", "--in-place", action="store_true", help="rewrite the files (atomically; keeps defines)"
    )
    mode.add_argument("--check", action="store_true", help="list files that are not canonical; exit 1 if any")
    parser.add_argument("--keep-defines", action="store_true", help="print defines instead of expanding them")
    parser.add_argument("--drop-comments", action="store_true", help="let -i drop comments inside trees")
    parser.add_argument("--width", type=int, default=WIDTH, help=f"line width (default {WIDTH})")


def _inner_comment_error(source: str, filename: str, pos: int, count: int, severity: str, advice: str) -> str:
    where = ParseError("", source, pos, filename)
    more = f" (and {count - 1} more)" if count > 1 else ""
    return f"{filename}:{where.line}:{where.column}: {severity}: comment inside a tree{more} {advice}"


def format_one(path: str, args: argparse.Namespace) -> bool:
    """Format one file as asked; True if it was already canonical."""
    name = display_name(path)
    raw = decode(read_source(path), name)
    source = normalise_newlines(raw)  # CRLF or CR-only files: comments and lines as LF ones
    rewrite = args.in_place or args.check
    text, comments = canonical_text(source, name, args.width, args.keep_defines or rewrite)
    if comments.inner and not args.check and not (args.in_place and args.drop_comments):
        severity = "error" if args.in_place else "warning"
        advice = (
            "would be lost; move it above the tree or pass --drop-comments (file left unchanged)"
            if args.in_place
            else "is not kept by the canonical form"
        )
        message = _inner_comment_error(source, name, comments.inner[0], len(comments.inner), severity, advice)
        if args.in_place:
            raise BtlangError(message)
        print(message, file=sys.stderr)
    unchanged = text == raw
    if args.check:
        if not unchanged:
            print(shown(f"{name}: not in canonical form"))
    elif args.in_place:
        if not unchanged:
            write_atomically(path, text)
            print(shown(f"{name}: reformatted"))
    else:
        sys.stdout.write(text)
    return unchanged


def run(args: argparse.Namespace) -> int:
    if args.width < 20:
        raise UsageError(f"--width must be at least 20, found {args.width}")
    if args.in_place and STDIN in args.files:
        raise UsageError("-i cannot rewrite standard input ('-')")
    status = 0
    for path in args.files:
        try:
            if not format_one(path, args) and args.check:
                status = 1
        except BtlangError as e:
            print(shown(str(e)), file=sys.stderr)
            status = 1
    return status
