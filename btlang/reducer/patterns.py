"""A small pattern language for rewrite rules, in btlang's own S-expression syntax.

A pattern is a btlang tree with holes (reducer stage, like egg's ``rewrite!``):

- ``(op arg...)`` or a bare ``op`` matches a node of that kind; its arguments
  (children, registers and numbers, in signature order) are matched in order.
  A node pattern matches any randomness key; keys live on the subject, and a
  rule that keeps a probabilistic node keeps it through a variable.
- ``?x`` matches one argument (a subtree, a register or a number); a variable
  used twice must match equal values.
- ``?xs...`` matches a run of zero or more arguments.
- a register name (``vzero``), a register component (``vzero.x``) or a number
  (``0``, ``1``) matches itself;
  numbers compare by value, so ``0`` matches both ``0`` and ``-0``.

Replacements are patterns too: variables are substituted and literal nodes are
built. A built composite may briefly have fewer than two children; the rules
``seq-single``/``seq-empty`` and friends put it back into shape.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass

from btlang.ast import Node
from btlang.errors import BtlangError
from btlang.nodes import NODES, READABLE_COMPONENTS, REGISTERS

Bindings = dict[str, object]

_TOKEN_RE = re.compile(r"\s*(?:(\()|(\))|(\?[a-z_][a-z0-9_]*(?:\.\.\.)?)|([^\s()]+))")


@dataclass(frozen=True)
class Var:
    name: str
    many: bool = False  # ?xs... matches a run of arguments


@dataclass(frozen=True)
class NodePat:
    op: str
    args: tuple  # of Var | NodePat | str | float



def _tokens(text: str) -> list[str]:
    out: list[str] = []
    pos = 0
    text = text.strip()
    while pos < len(text):
        m = _TOKEN_RE.match(text, pos)
        if not m or m.end() == pos:
            raise BtlangError(f"bad pattern {text!r} at {pos}")
        out.append(next(g for g in m.groups() if g is not None))
        pos = m.end()
        while pos < len(text) and text[pos].isspace():
            pos += 1
    return out


def parse_pattern(text: str) -> Var | NodePat | str | float:
    toks = _tokens(text)
    try:
        pat, i = _parse(toks, 0, text)
    except IndexError:
        raise BtlangError(f"bad pattern {text!r}: unbalanced parentheses") from None
    if i != len(toks):
        raise BtlangError(f"bad pattern {text!r}: trailing tokens")
    return pat


def _atom(tok: str, text: str) -> Var | NodePat | str | float:
    if tok.startswith("?"):
        many = tok.endswith("...")
        return Var(tok[1:-3] if many else tok[1:], many)
    if tok in NODES:
        return NodePat(tok, ())
    if tok in REGISTERS or tok in READABLE_COMPONENTS:
        return tok
    try:
        return float(tok)
    except ValueError:
        raise BtlangError(f"bad pattern {text!r}: unknown word {tok!r}") from None


def _parse(toks: list[str], i: int, text: str) -> tuple[Var | NodePat | str | float, int]:
    tok = toks[i]
    if tok != "(":
        return _atom(tok, text), i + 1
    head = toks[i + 1]
    if head not in NODES:
        raise BtlangError(f"bad pattern {text!r}: unknown node {head!r}")
    i += 2
    args = []
    while toks[i] != ")":
        a, i = _parse(toks, i, text)
        args.append(a)
    return NodePat(head, tuple(args)), i + 1


# -- matching -------------------------------------------------------------------
def _same(a: object, b: object) -> bool:
    if isinstance(a, Node) or isinstance(b, Node):
        return a == b
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return float(a) == float(b)  # type: ignore[arg-type]


def match(pat: object, subject: object, b: Bindings | None = None) -> Iterator[Bindings]:
    """Every way ``subject`` matches ``pat`` (extending bindings ``b``)."""
    b = {} if b is None else b
    if isinstance(pat, Var):
        if pat.name in b:
            if _same(b[pat.name], subject):
                yield b
            return
        yield {**b, pat.name: subject}
        return
    if isinstance(pat, NodePat):
        if not isinstance(subject, Node) or subject.op != pat.op:
            return
        yield from _match_args(pat.args, 0, subject.args, 0, b)
        return
    if isinstance(pat, str):
        if subject == pat:
            yield b
        return
    if isinstance(subject, (int, float)) and not isinstance(subject, bool) and float(subject) == pat:
        yield b


def _match_args(pats: tuple, i: int, args: tuple, j: int, b: Bindings) -> Iterator[Bindings]:
    if i == len(pats):
        if j == len(args):
            yield b
        return
    p = pats[i]
    if isinstance(p, Var) and p.many:
        if p.name in b:
            run = b[p.name]
            assert isinstance(run, tuple)
            if args[j : j + len(run)] == run:
                yield from _match_args(pats, i + 1, args, j + len(run), b)
            return
        fixed_after = sum(1 for q in pats[i + 1 :] if not (isinstance(q, Var) and q.many))
        for end in range(j, len(args) - fixed_after + 1):
            yield from _match_args(pats, i + 1, args, end, {**b, p.name: tuple(args[j:end])})
        return
    if j >= len(args):
        return
    for b2 in match(p, args[j], b):
        yield from _match_args(pats, i + 1, args, j + 1, b2)


# -- building -------------------------------------------------------------------
def build(pat: object, b: Bindings) -> object:
    """The replacement ``pat`` with variables from ``b`` substituted."""
    if isinstance(pat, Var):
        return b[pat.name]
    if isinstance(pat, NodePat):
        args: list = []
        for a in pat.args:
            if isinstance(a, Var) and a.many:
                args.extend(b[a.name])  # type: ignore[arg-type]
            else:
                args.append(build(a, b))
        return Node(pat.op, tuple(args))
    return pat


def variables(pat: object) -> set[str]:
    if isinstance(pat, Var):
        return {pat.name}
    if isinstance(pat, NodePat):
        out: set[str] = set()
        for a in pat.args:
            out |= variables(a)
        return out
    return set()
