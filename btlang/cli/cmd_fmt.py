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
import re
import sys
from dataclasses import dataclass, field

from btlang.cli.cmd_check import STDIN, display_name, read_source
from btlang.errors import BtlangError, ParseError, UsageError, shown
from btlang.files import atomic_write
from btlang.parser import decode, parse_program
from btlang.parser.parser import normalise_newlines
from btlang.parser.printer import WIDTH, program_forms
from btlang.parser.tokenizer import EOF, LPAREN, RPAREN, tokenize

_COMMENT_RE = re.compile(r";[^\n]*")
_BLANK_LINE_RE = re.compile(r"\n[ \t\r\f\v]*\n")


@dataclass
class Gap:
    """The comments in front of one top-level form (or after the last one)."""

    paragraphs: list[list[str]] = field(default_factory=list)
    attached: bool = False  # the last paragraph sits directly on the form below it


@dataclass
class Comments:
    gaps: list[Gap]  # one per top-level form, then one for the end of the file
    inner: list[int]  # source positions of comments inside a tree
    trailing: dict[int, str] = field(default_factory=dict)  # form -> comment on its last line


def form_spans(source: str) -> list[tuple[int, int]]:
    """(start, end) of every top-level form of a file that parses."""
    spans = []
    level = 0
    start = 0
    for t in tokenize(source):
        if t.type == EOF:
            break
        if level == 0:
            start = t.pos
        if t.type == LPAREN:
            level += 1
        elif t.type == RPAREN:
            level -= 1
        if level == 0:
            spans.append((start, t.pos + len(t.text)))
    return spans


def find_comments(source: str) -> Comments:
    """Sort the file's comments into gaps between forms and comments inside trees.
    btlang has no strings, so every ``;`` starts a comment."""
    spans = form_spans(source)
    gaps = [Gap() for _ in range(len(spans) + 1)]
    inner: list[int] = []
    trailing: dict[int, str] = {}
    prev_end = 0
    form = 0
    for m in _COMMENT_RE.finditer(source):
        while form < len(spans) and spans[form][1] <= m.start():
            prev_end = spans[form][1]
            form += 1
        if form < len(spans) and spans[form][0] < m.start():
            inner.append(m.start())
            continue
        if form > 0 and prev_end == spans[form - 1][1] and "\n" not in source[prev_end : m.start()]:
            trailing[form - 1] = m.group().rstrip()
            prev_end = m.end()
            continue
        gap = gaps[form]
        if not gap.paragraphs or _BLANK_LINE_RE.search(source, prev_end, m.start()):
            gap.paragraphs.append([])
        gap.paragraphs[-1].append(m.group().rstrip())
        prev_end = m.end()
    # a gap's last paragraph is attached when no blank line separates it from its form
    prev_end = 0
    for i, gap in enumerate(gaps[:-1]):
        start = spans[i][0]
        last = _last_comment_end(source, prev_end, start)
        gap.attached = bool(gap.paragraphs) and not _BLANK_LINE_RE.search(source, last, start)
        prev_end = spans[i][1]
    return Comments(gaps, inner, trailing)


def _last_comment_end(source: str, lo: int, hi: int) -> int:
    end = lo
    for m in _COMMENT_RE.finditer(source, lo, hi):
        end = m.end()
    return end


def _render_gap(gap: Gap, form_text: str | None) -> list[str]:
    blocks = ["\n".join(p) for p in gap.paragraphs]
    if form_text is None:
        return blocks
    if gap.attached:
        blocks[-1] = blocks[-1] + "\n" + form_text
    else:
        blocks.append(form_text)
    return blocks


def canonical_text(source: str, filename: str, width: int, keep_defines: bool) -> tuple[str, Comments]:
    """The canonical file text for ``source`` (comments between forms kept)."""
    program = parse_program(source, filename)
    comments = find_comments(source)
    forms = program_forms(program, width, keep_defines)
    n_defines = len(program.defines)
    kept = range(len(forms)) if keep_defines else [n_defines]
    for i, form_index in enumerate(kept):
        if form_index in comments.trailing:
            forms[i] += "  " + comments.trailing[form_index]
    blocks: list[str] = []
    if keep_defines:
        for gap, text in zip(comments.gaps, forms, strict=False):
            blocks.extend(_render_gap(gap, text))
    else:  # defines are expanded: their own comment blocks go with them
        for gap in comments.gaps[:-2]:
            blocks.extend(_render_gap(Gap(gap.paragraphs[:-1] if gap.attached else gap.paragraphs), None))
        blocks.extend(_render_gap(comments.gaps[-2], forms[-1]))
    blocks.extend(_render_gap(comments.gaps[-1], None))
    return "\n\n".join(blocks) + "\n", comments


def write_atomically(path: str, text: str) -> None:
    """Replace ``path`` by ``text`` in one step (a temporary file, then ``os.replace``).
    A symbolic link is followed: the file it points to is replaced."""
    try:
        atomic_write(os.path.realpath(path), text)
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
