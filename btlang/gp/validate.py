"""A checker for trees built in code: typed by the node table, keys unique.

``check_tree`` returns human-readable problems (empty when valid): an unknown
node, arguments that do not match the signature (child, writable or readable
register or register component, number kind and range), a probabilistic node without a positive key,
a key on another node, a key used twice, and, when given, a size or depth
above a limit. The genetic operators' tests use it on every result.
"""

from __future__ import annotations

from btlang.ast import Node, depth, iter_with_paths, node_count
from btlang.nodes import (
    NODES,
    PARAM_RANGES,
    READABLE,
    READABLE_COMPONENTS,
    WRITABLE,
    WRITABLE_COMPONENTS,
    param_in_range,
)


def _check_arg(code: str, arg: object) -> str | None:
    if code == "C":
        return None if isinstance(arg, Node) else f"expected a child tree, found {arg!r}"
    if isinstance(arg, Node):
        return f"expected {code}, found a tree"
    if code == "W":
        return None if arg in WRITABLE else f"expected a writable register, found {arg!r}"
    if code == "V":
        return None if arg in READABLE else f"expected a register, found {arg!r}"
    if code == "X":
        return None if arg in WRITABLE_COMPONENTS else f"expected a writable component, found {arg!r}"
    if code == "S":
        return None if arg in READABLE_COMPONENTS else f"expected a register component, found {arg!r}"
    want = int if code == "N" else float
    if type(arg) is not want:
        return f"expected {code} as {want.__name__}, found {arg!r}"
    if not param_in_range(code, arg):  # type: ignore[arg-type]
        lo, hi = PARAM_RANGES[code]
        return f"{code} = {arg!r} outside [{lo}, {hi}]"
    return None


def _check_node(n: Node) -> list[str]:
    if n.op not in NODES:
        return [f"unknown node {n.op!r}"]
    kind = NODES[n.op]
    sig = kind.signature
    problems = []
    fixed = [c for c in sig if c != "C+"]
    n_extra = len(n.args) - len(fixed)
    if n_extra < 0 or (n_extra > 0 and not kind.variadic) or (kind.variadic and n_extra < 1):
        return [f"{n.op} ({' '.join(sig)}) has {len(n.args)} arguments"]
    codes: list[str] = []
    for c in sig:
        codes.extend(["C"] * n_extra if c == "C+" else [c])
    for i, (code, arg) in enumerate(zip(codes, n.args, strict=True)):
        err = _check_arg(code, arg)
        if err:
            problems.append(f"{n.op} argument {i + 1}: {err}")
    if kind.stochastic and not (type(n.key) is int and n.key >= 1):
        problems.append(f"{n.op} needs a positive integer key, has {n.key!r}")
    if not kind.stochastic and n.key is not None:
        problems.append(f"{n.op} is not probabilistic but has key {n.key!r}")
    return problems


def check_tree(tree: object, size_limit: int | None = None, max_depth: int | None = None) -> list[str]:
    """Problems of ``tree`` as messages ``PATH: problem`` (path of child indices);
    an empty list when the tree is valid."""
    if not isinstance(tree, Node):
        return [f"not a Node: {tree!r}"]
    problems: list[str] = []
    seen: dict[int, tuple[int, ...]] = {}
    for path, n in iter_with_paths(tree):
        where = "/" + "/".join(map(str, path))
        problems.extend(f"{where}: {p}" for p in _check_node(n))
        if n.key is not None and n.op in NODES and NODES[n.op].stochastic:
            if n.key in seen:
                problems.append(f"{where}: key {n.key} already used at /{'/'.join(map(str, seen[n.key]))}")
            else:
                seen[n.key] = path
        if problems and len(problems) > 50:
            break
    if not problems:
        if size_limit is not None and node_count(tree) > size_limit:
            problems.append(f"/: {node_count(tree)} nodes, above the limit of {size_limit}")
        if max_depth is not None and depth(tree) > max_depth:
            problems.append(f"/: depth {depth(tree)}, above the limit of {max_depth}")
    return problems
