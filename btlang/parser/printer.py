"""The canonical printer: a tree back to btlang text.

Canonical form: nodes without arguments bare (``avoiding``), numbers in their
shortest round-tripping form (integral values without a decimal point,
``-0`` kept), ``:key`` on every probabilistic node, and a node that does not fit
on one line within ``width`` columns broken with each child on its own line,
indented two spaces, except that its leading bare children stay on its first
line (``(sel avoiding`` then the evolved tree below). ``print(parse(s))`` is idempotent and
``parse(print(t)) == t``.
"""

from __future__ import annotations

import math

from btlang.ast import IdentityCache, Node, Program

WIDTH = 88


def format_number(x: float | int) -> str:
    if isinstance(x, bool):
        raise TypeError("bool is not a btlang number")
    if isinstance(x, int):
        return str(x)
    if not math.isfinite(x):
        raise ValueError(f"non-finite number {x!r} cannot be printed")
    if x == 0.0:
        return "-0" if math.copysign(1.0, x) < 0 else "0"
    if x.is_integer() and abs(x) < 1e16:
        return str(int(x))
    return repr(float(x))


def node_label(node: Node) -> str:
    """One node on its own, without its children: its operator, parameters and key
    (``movcv vgoal 1 39``), as ``btc show``'s outline and the replay's tree list it."""
    parts = [node.op]
    for a in node.params:
        parts.append(a if isinstance(a, str) else format_number(a))
    if node.key is not None:
        parts.append(f":key {node.key}")
    return " ".join(parts)


def _flat(node: Node, names: dict[Node, str]) -> str:
    if not names:
        return _flat_plain(node)
    if node in names:
        return names[node]
    return _join(node, [_flat(a, names) if isinstance(a, Node) else a for a in node.args])


_PLAIN: IdentityCache[str] = IdentityCache(1 << 16)  # node -> its one-line text


def _flat_plain(node: Node) -> str:
    """One-line text without defines, cached by identity (``IdentityCache``): evolution prints
    every new tree, and most of its subtrees are the very objects of trees printed before."""
    text = _PLAIN.get(node)
    if text is None:
        text = _join(node, [_flat_plain(a) if isinstance(a, Node) else a for a in node.args])
        _PLAIN.put(node, text)
    return text


def _join(node: Node, args: list) -> str:
    """``node`` on one line, its child arguments already printed (``args``: texts for the
    children, the parameters themselves)."""
    parts = [node.op]
    for a, original in zip(args, node.args, strict=True):
        parts.append(a if isinstance(original, Node) or isinstance(a, str) else format_number(a))
    if node.key is not None:
        parts.append(f":key {node.key}")
    if len(parts) == 1:
        return node.op
    return "(" + " ".join(parts) + ")"


def _pretty(node: Node, indent: int, width: int, names: dict[Node, str], out: list[str]) -> None:
    """Append the lines of ``node`` (first line without indentation) to ``out``."""
    flat = _flat(node, names)
    if indent + len(flat) <= width or not node.children or node in names:
        out.append(flat)
        return
    head = [node.op]
    for a in node.args:
        if not isinstance(a, Node):
            head.append(a if isinstance(a, str) else format_number(a))
    if node.key is not None:
        head.append(f":key {node.key}")
    kids = node.children
    first = 0  # leading bare children stay on the head line: (sel avoiding
    while first < len(kids) - 1 and (not kids[first].args or kids[first] in names):
        head.append(_flat(kids[first], names))
        first += 1
    out.append("(" + " ".join(head))
    pad = " " * (indent + 2)
    for c in kids[first:]:
        sub: list[str] = []
        _pretty(c, indent + 2, width, names, sub)
        out.append(pad + sub[0])
        out.extend(sub[1:])
    out[-1] += ")"


def to_text(tree: Node, width: int = WIDTH, defines: tuple[tuple[str, Node], ...] = ()) -> str:
    """The canonical text of a tree (no trailing newline). With ``defines``, any
    subtree equal to a define's body prints as the define's name."""
    names = {body: name for name, body in defines}
    lines: list[str] = []
    _pretty(tree, 0, width, names, lines)
    return "\n".join(lines)


def program_forms(program: Program, width: int = WIDTH, keep_defines: bool = False) -> list[str]:
    """The canonical text of each top-level form, in file order: the defines
    (only with ``keep_defines``), then the root."""
    if not keep_defines:
        return [to_text(program.root, width)]
    parts = []
    earlier: tuple[tuple[str, Node], ...] = ()
    for name, body in program.defines:
        body_text = to_text(body, width - 2, earlier)
        lines = body_text.split("\n")
        if len(lines) == 1 and len(name) + len(body_text) + 9 <= width:
            parts.append(f"(define {name} {body_text})")
        else:
            parts.append(f"(define {name}\n" + "\n".join("  " + ln for ln in lines) + ")")
        earlier = earlier + ((name, body),)
    parts.append(to_text(program.root, width, earlier))
    return parts


def program_to_text(program: Program, width: int = WIDTH, keep_defines: bool = False) -> str:
    """A whole file, ending in a newline. Defines are printed (and used) only
    with ``keep_defines``; otherwise the root is printed fully expanded."""
    return "\n\n".join(program_forms(program, width, keep_defines)) + "\n"
