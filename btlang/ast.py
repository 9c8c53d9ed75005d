"""The abstract syntax tree: immutable, hashable behaviour-tree values.

A tree is a ``Node``: an operator name from the node table, a tuple of
arguments (child ``Node``s, register names as ``str``, numbers as ``float`` or
``int`` for ``N``), and, for probabilistic nodes, a randomness ``key`` that
survives printing, parsing and reduction (docs/language.md). Passes never edit a
tree; they build new ones. Two equal subtrees are equal values, so per-node
state (memory of ``seqm``/``selm``/``repeat``) is keyed by preorder position,
never by node identity.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Generic, TypeVar

from btlang.nodes import NODES, NodeKind

V = TypeVar("V")

Arg = "Node | str | float | int"


@dataclass(frozen=True, slots=True)
class Node:
    """A behaviour tree (or subtree): node kind ``op``, its arguments (child trees, register
    names, numbers) and, for a probabilistic node, its randomness ``key``. Immutable and hashable."""

    op: str
    args: tuple = ()
    key: int | None = None
    _hash: int = field(default=0, compare=False, repr=False)
    # Facts about the subtree, computed once from the children's (evolution reads them
    # millions of times per run): the child arguments, the node and leaf counts, the
    # randomness keys, and whether the keys are already as ``assign_keys(unique=True)``
    # leaves them (every probabilistic node keyed, no key twice, no key elsewhere).
    _children: tuple = field(default=(), compare=False, repr=False)
    _size: int = field(default=1, compare=False, repr=False)
    _leaves: int = field(default=1, compare=False, repr=False)
    _keys: frozenset = field(default=frozenset(), compare=False, repr=False)
    _keys_unique: bool = field(default=True, compare=False, repr=False)

    def __post_init__(self) -> None:
        setattr_ = object.__setattr__
        setattr_(self, "_hash", hash((self.op, self.args, self.key)))
        kids = tuple(a for a in self.args if isinstance(a, Node))
        setattr_(self, "_children", kids)
        kind = NODES.get(self.op)
        own_ok = (self.key is not None) == (kind is not None and kind.stochastic)
        if not kids:
            if self.key is not None:
                setattr_(self, "_keys", frozenset((self.key,)))
            if not own_ok:
                setattr_(self, "_keys_unique", False)
            return
        setattr_(self, "_size", 1 + sum(c._size for c in kids))
        setattr_(self, "_leaves", sum(c._leaves for c in kids))
        keyed = [c._keys for c in kids if c._keys]
        unique = own_ok and all(c._keys_unique for c in kids)
        if self.key is not None or keyed:
            keys = frozenset().union(*keyed, () if self.key is None else (self.key,))
            unique = unique and len(keys) == sum(map(len, keyed)) + (self.key is not None)
            setattr_(self, "_keys", keys)
        if not unique:
            setattr_(self, "_keys_unique", False)

    def __hash__(self) -> int:
        return self._hash

    @property
    def kind(self) -> NodeKind:
        return NODES[self.op]

    @property
    def children(self) -> tuple[Node, ...]:
        return self._children

    @property
    def params(self) -> tuple:
        return tuple(a for a in self.args if not isinstance(a, Node))

    def with_children(self, children: tuple[Node, ...] | list[Node]) -> Node:
        """A copy with the child arguments replaced, in order (count may change
        for composites)."""
        params = [a for a in self.args if not isinstance(a, Node)]
        return Node(self.op, tuple(params) + tuple(children), self.key)

    def with_args(self, args: tuple) -> Node:
        return Node(self.op, tuple(args), self.key)

    def __repr__(self) -> str:  # compact, for test failures (the canonical text is the printer's)
        parts = [self.op, *(repr(a) if isinstance(a, Node) else str(a)
                            for a in self.args)]
        if self.key is not None:
            parts.append(f":key {self.key}")
        return f"({' '.join(parts)})" if len(parts) > 1 else self.op


@dataclass(frozen=True, slots=True)
class Program:
    """A parsed file: its defines (bodies expanded) and its root tree (expanded)."""

    defines: tuple[tuple[str, Node], ...]
    root: Node


def make(op: str, *args: Node | str | float | int, key: int | None = None) -> Node:
    """Convenience constructor: ``make("seq", make("bfront"), make("success"))``."""
    return Node(op, tuple(args), key)


def iter_preorder(tree: Node) -> Iterator[Node]:
    stack = [tree]
    while stack:
        n = stack.pop()
        yield n
        stack.extend(reversed(n.children))


def iter_with_paths(tree: Node, path: tuple[int, ...] = ()) -> Iterator[tuple[tuple[int, ...], Node]]:
    """(path, node) in preorder; a path is the tuple of child indices from the root."""
    yield path, tree
    for i, c in enumerate(tree.children):
        yield from iter_with_paths(c, path + (i,))


def node_count(tree: Node) -> int:
    return tree._size


def leaf_count(tree: Node) -> int:
    """Nodes without child nodes."""
    return tree._leaves


def nth_path(tree: Node, k: int, leaf: bool) -> tuple[int, ...]:
    """The path of the ``k``-th leaf (``leaf``) or inner node (not ``leaf``) in preorder,
    counting from 0; found through the cached counts, without walking the whole tree."""
    path: list[int] = []
    n = tree
    while True:
        if not n._children:
            if leaf and k == 0:
                return tuple(path)
            raise IndexError(f"no {'leaf' if leaf else 'inner node'} number {k} in the tree")
        if not leaf:
            if k == 0:
                return tuple(path)
            k -= 1
        for i, c in enumerate(n._children):
            count = c._leaves if leaf else c._size - c._leaves
            if k < count:
                path.append(i)
                n = c
                break
            k -= count
        else:
            raise IndexError(f"no {'leaf' if leaf else 'inner node'} number {k} in the tree")


def depth(tree: Node) -> int:
    """Depth in nodes: a leaf has depth 1."""
    kids = tree.children
    return 1 + (max(depth(c) for c in kids) if kids else 0)


def get_subtree(tree: Node, path: tuple[int, ...]) -> Node:
    for i in path:
        tree = tree.children[i]
    return tree


def replace_subtree(tree: Node, path: tuple[int, ...], new: Node) -> Node:
    """A new tree with the subtree at ``path`` replaced by ``new``."""
    if not path:
        return new
    kids = list(tree.children)
    kids[path[0]] = replace_subtree(kids[path[0]], path[1:], new)
    return tree.with_children(kids)


def keys_in(tree: Node) -> set[int]:
    return set(tree._keys)


def assign_keys(tree: Node, unique: bool = False) -> Node:
    """Give every probabilistic node without a key the smallest unused positive
    key, in preorder. Nodes that already have a key keep it.

    With ``unique``, only the first holder (in preorder) of a key keeps it: later
    holders of the same key get fresh keys too, so every probabilistic node draws
    its own random numbers, and keys on other nodes are dropped.
    """
    if unique and tree._keys_unique:
        return tree
    used = {n.key for n in iter_preorder(tree) if n.key is not None and (n.kind.stochastic or not unique)}
    kept: set[int] = set()
    counter = [1]

    def fresh() -> int:
        while counter[0] in used:
            counter[0] += 1
        used.add(counter[0])
        return counter[0]

    def walk(n: Node) -> Node:
        key = n.key
        if unique and not n.kind.stochastic:
            key = None
        elif n.kind.stochastic and (key is None or (unique and key in kept)):
            key = fresh()
        if key is not None:
            kept.add(key)
        new_args = tuple(walk(a) if isinstance(a, Node) else a for a in n.args)
        if key == n.key and new_args == n.args:
            return n
        return Node(n.op, new_args, key)

    return walk(tree)


def with_prefix(evolved: Node) -> Node:
    """The fixed prefix every evolved tree runs under: ``(sel avoiding EVOLVED)``."""
    return Node("sel", (Node("avoiding"), evolved))


def strip_prefix(tree: Node) -> Node | None:
    """The evolved part of ``(sel avoiding X)``, or None if ``tree`` lacks the prefix."""
    if tree.op == "sel" and len(tree.args) == 2 and tree.args[0] == Node("avoiding"):
        second = tree.args[1]
        return second if isinstance(second, Node) else None
    return None


@dataclass(frozen=True)
class FlatNode:
    index: int
    node: Node
    children: tuple[int, ...]


class IdentityCache(Generic[V]):
    """Values computed from nodes, remembered by the node's identity, not by equality (``0.0 ==
    -0.0``, and trees holding them print and run differently). Each entry holds its node, so the
    node's id cannot be reused while cached; once ``size`` entries are held it starts again empty.
    ``get`` answers None for a node not held (so the values cached are never None)."""

    def __init__(self, size: int) -> None:
        self._entries: dict[int, tuple[Node, V]] = {}
        self._size = size

    def get(self, node: Node) -> V | None:
        hit = self._entries.get(id(node))
        return hit[1] if hit is not None and hit[0] is node else None

    def put(self, node: Node, value: V) -> None:
        if len(self._entries) >= self._size:
            self._entries.clear()
        self._entries[id(node)] = (node, value)


_FLAT: IdentityCache[tuple[FlatNode, ...]] = IdentityCache(16)


def flatten(tree: Node) -> tuple[FlatNode, ...]:
    """The tree in preorder, each entry naming its children by preorder index. Remembered for the
    last few tree objects (``IdentityCache``), since the explainer and the outline ask for the same
    tree's nodes one after another."""
    flat = _FLAT.get(tree)
    if flat is None:
        flat = _flatten(tree)
        _FLAT.put(tree, flat)
    return flat


def _flatten(tree: Node) -> tuple[FlatNode, ...]:
    out: list[FlatNode | None] = []

    def walk(n: Node) -> int:
        i = len(out)
        out.append(None)
        kids = tuple(walk(c) for c in n.children)
        out[i] = FlatNode(i, n, kids)
        return i

    walk(tree)
    return tuple(x for x in out if x is not None)
