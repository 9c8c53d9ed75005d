"""The facts a Node caches about its subtree (sizes, keys) against walks of the tree.

Evolution reads node counts, leaf counts and randomness keys millions of times per run, so
``Node`` computes them once from its children's. The oracles here walk the tree from
scratch; keys are scattered over any node (probabilistic or not, duplicated or missing)
so that every branch of the key bookkeeping is exercised.
"""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from btlang.ast import (
    Node,
    assign_keys,
    iter_preorder,
    iter_with_paths,
    keys_in,
    leaf_count,
    node_count,
    nth_path,
)
from btlang.nodes import NODES
from btlang.testing import trees


def rekeyed(tree: Node, draw) -> Node:
    """``tree`` with keys drawn node by node: a probabilistic node mostly gets one of a few
    keys (so duplicates are common) and sometimes none; any other node mostly none."""

    def walk(n: Node) -> Node:
        if NODES[n.op].stochastic:
            key = draw(st.sampled_from([1, 2, 3, 1, 2, 3, None]))
        else:
            key = draw(st.sampled_from([None] * 9 + [2]))
        return Node(n.op, tuple(walk(a) if isinstance(a, Node) else a for a in n.args), key)

    return walk(tree)


def walked_keys_unique(tree: Node) -> bool:
    """Every probabilistic node keyed, every other node unkeyed, no key twice."""
    seen: list[int] = []
    for n in iter_preorder(tree):
        if NODES[n.op].stochastic != (n.key is not None):
            return False
        if n.key is not None:
            seen.append(n.key)
    return len(seen) == len(set(seen))


@given(tree=trees(max_leaves=40))
def test_node_and_leaf_counts_are_those_of_a_walk(tree):
    nodes = list(iter_preorder(tree))
    assert node_count(tree) == len(nodes)
    assert leaf_count(tree) == sum(1 for n in nodes if not n.children)


@given(tree=trees(max_leaves=40), data=st.data())
def test_keys_and_their_uniqueness_are_those_of_a_walk(tree, data):
    tree = rekeyed(tree, data.draw)
    assert keys_in(tree) == {n.key for n in iter_preorder(tree) if n.key is not None}
    assert tree._keys_unique == walked_keys_unique(tree)


@given(tree=trees(max_leaves=40), data=st.data())
def test_unique_keys_are_a_fixed_point_and_anything_else_is_repaired(tree, data):
    tree = rekeyed(tree, data.draw)
    fixed = assign_keys(tree, unique=True)
    assert walked_keys_unique(fixed)
    if walked_keys_unique(tree):
        assert fixed is tree  # the fast path hands back the very same value
    else:
        assert fixed != tree
    assert assign_keys(fixed, unique=True) is fixed


@given(tree=trees(max_leaves=40))
def test_nth_path_numbers_leaves_and_inner_nodes_in_preorder(tree):
    paths = list(iter_with_paths(tree))
    leaves = [p for p, n in paths if not n.children]
    inner = [p for p, n in paths if n.children]
    assert [nth_path(tree, k, leaf=True) for k in range(len(leaves))] == leaves
    assert [nth_path(tree, k, leaf=False) for k in range(len(inner))] == inner


def test_flatten_answers_for_the_tree_it_is_given_not_an_equal_one():
    """flatten remembers recent trees; equal trees can still differ (0.0 == -0.0), so each tree
    gets its own nodes back."""
    from btlang.ast import flatten
    from btlang.parser import parse

    plus, minus = parse("(movcv vgoal 1 0)"), parse("(movcv vgoal 1 -0)")
    assert plus == minus  # why a cache keyed by equality would be wrong
    for _ in range(2):
        assert flatten(plus)[0].node is plus and flatten(minus)[0].node is minus
    assert str(flatten(minus)[0].node.args[2]) == "-0.0"
