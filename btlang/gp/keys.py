"""Randomness keys of evolved trees: every probabilistic node a unique key.

A ``prob``/``ifprob`` node draws its random number on the channel named by its
key (docs/language.md), so two nodes sharing a key would see the same numbers.
Crossover and mutation can bring duplicates or new key-less nodes; ``fresh_keys``
repairs both, keeping every key that is already unique so that an unchanged
node keeps its random stream.
"""

from __future__ import annotations

from btlang.ast import Node, assign_keys, keys_in, replace_subtree


def fresh_keys(tree: Node) -> Node:
    """A tree in which each probabilistic node has a distinct positive key.

    The first node (in preorder) holding a key keeps it; later holders of the
    same key, and probabilistic nodes without one, get the smallest unused
    positive keys in preorder. Keys on non-probabilistic nodes are dropped.
    """
    return assign_keys(tree, unique=True)


def _rekey(n: Node, mapping: dict[int, int]) -> Node:
    args = tuple(_rekey(a, mapping) if isinstance(a, Node) else a for a in n.args)
    key = mapping.get(n.key, n.key) if n.key is not None else None
    if key == n.key and args == n.args:
        return n
    return Node(n.op, args, key)


def graft(tree: Node, path: tuple[int, ...], donor: Node) -> Node:
    """``tree`` with the subtree at ``path`` replaced by ``donor``; donor keys that
    the rest of ``tree`` already uses are renamed, so the host keeps its keys."""
    rest_keys = keys_in(replace_subtree(tree, path, Node("success")))
    donor_keys = keys_in(donor)
    taken = rest_keys | donor_keys
    mapping: dict[int, int] = {}
    candidate = 1
    for k in sorted(donor_keys & rest_keys):
        while candidate in taken:
            candidate += 1
        mapping[k] = candidate
        taken.add(candidate)
    return fresh_keys(replace_subtree(tree, path, _rekey(donor, mapping)))
