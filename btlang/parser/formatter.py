"""The formatter: a file's canonical text with its comments between top-level forms kept (parser stage).

Canonical form is ``btlang.parser.printer``'s. A comment block directly above a define or the root
stays with it, blocks separated by a blank line stay as paragraphs, and a comment on a form's last
line stays on it. Comments inside a tree cannot be kept: ``find_comments`` reports where they are,
and ``btc fmt`` warns or refuses. btlang has no strings, so every ``;`` starts a comment.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from btlang.parser.parser import parse_program
from btlang.parser.printer import program_forms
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
