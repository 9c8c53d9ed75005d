"""Tokenizer for btlang's S-expressions: the first stage of the front end.

Tokens: ``(``, ``)``, numbers, names (``[a-z_][a-z0-9_.]*``), keywords
(``:name``) and the end of input; ``;`` comments and whitespace are skipped.
Each token carries its start position in the source; line and column are only
computed if an error is raised.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from btlang.errors import ParseError

LPAREN = "("
RPAREN = ")"
NUMBER = "number"
NAME = "name"
KEYWORD = "keyword"
EOF = "end of file"

_NUMBER_RE = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NAME_RE = re.compile(r"[a-z_][a-z0-9_.]*")
_SPACE_RE = re.compile(r"(?:[ \t\r\n\f\v]+|;[^\n]*)+")
_WORD_END_RE = re.compile(r"[^\s();]*")


@dataclass(frozen=True, slots=True)
class Token:
    type: str
    text: str
    pos: int

    def describe(self) -> str:
        """How an error message names this token."""
        if self.type == EOF:
            return "end of file"
        if self.type in (LPAREN, RPAREN):
            return f"'{self.text}'"
        return f"{self.type} '{self.text}'"


def tokenize(source: str, filename: str = "<input>") -> list[Token]:
    tokens: list[Token] = []
    pos = 0
    n = len(source)
    while True:
        m = _SPACE_RE.match(source, pos)
        if m:
            pos = m.end()
        if pos >= n:
            tokens.append(Token(EOF, "", pos))
            return tokens
        ch = source[pos]
        if ch == "(" or ch == ")":
            tokens.append(Token(ch, ch, pos))
            pos += 1
            continue
        if ch == ":":
            m = _NAME_RE.match(source, pos + 1)
            if not m:
                raise ParseError("expected a keyword name after ':'", source, pos, filename)
            pos = _check_word_end(source, m.end(), filename)
            tokens.append(Token(KEYWORD, source[m.start() - 1 : m.end()], m.start() - 1))
            continue
        m = _NUMBER_RE.match(source, pos)
        if m and (ch.isdigit() or ch in "+-."):
            end = _check_word_end(source, m.end(), filename)
            tokens.append(Token(NUMBER, source[pos:end], pos))
            pos = end
            continue
        m = _NAME_RE.match(source, pos)
        if m:
            end = _check_word_end(source, m.end(), filename)
            tokens.append(Token(NAME, source[pos:end], pos))
            pos = end
            continue
        if ch.isalpha() and ch.isupper():
            word = _WORD_END_RE.match(source, pos).group()  # type: ignore[union-attr]
            raise ParseError(f"names are lowercase: found '{word}'", source, pos, filename)
        raise ParseError(f"unexpected character {ch!r}", source, pos, filename)


def _check_word_end(source: str, end: int, filename: str) -> int:
    """A token must be followed by a delimiter; report e.g. ``12abc`` or ``vgoal#``."""
    if end < len(source) and not (source[end].isspace() or source[end] in "();"):
        start = end
        while start > 0 and not (source[start - 1].isspace() or source[start - 1] in "();"):
            start -= 1
        word = _WORD_END_RE.match(source, start).group()  # type: ignore[union-attr]
        raise ParseError(f"malformed token '{word}'", source, start, filename)
    return end
