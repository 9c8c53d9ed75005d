"""Property tests of the reducer: for random trees, the reduced tree ticks
identically with the reference interpreter (root status and wheel speeds every
tick) over random multi-tick sensor histories, seeds and tick numbers."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from btlang.ast import iter_preorder, keys_in, node_count, with_prefix
from btlang.nodes import NODES
from btlang.parser import parse, to_text
from btlang.reducer import analysis as an
from btlang.reducer import reduce_evolved, reduce_tree
from btlang.reducer.equiv import tick_difference
from btlang.testing import dataflow_trees, sensor_histories, trees

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
# Leaves that make memory composites resume: running, avoiding and changing sensor queries.
MEMORY_LEAVES = tuple(NODES[n] for n in "bfront bleft running prob movcv success failure avoiding".split())
seeds = st.integers(0, 2**31 - 1)
ticks = st.integers(0, 100_000)


@SETTINGS
@given(trees(max_leaves=30), sensor_histories(4, 16), seeds, ticks)
def test_reduced_tree_ticks_identically(tree, history, seed, tick0):
    r = reduce_tree(tree)
    assert tick_difference(tree, r.tree, history, seed, tick0) is None, (to_text(tree), to_text(r.tree))


@SETTINGS
@given(dataflow_trees(max_leaves=30), sensor_histories(4, 16), seeds, ticks)
def test_reduction_keeps_register_data_flow(tree, history, seed, tick0):
    """Trees where writes are read again (by actions, queries and the motor law)."""
    r = reduce_tree(tree)
    assert tick_difference(tree, r.tree, history, seed, tick0) is None, (to_text(tree), to_text(r.tree))


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(trees(max_leaves=30, leaves=MEMORY_LEAVES), sensor_histories(8, 20), seeds, ticks)
def test_reduction_keeps_running_and_memory_behaviour(tree, history, seed, tick0):
    r = reduce_tree(tree)
    assert tick_difference(tree, r.tree, history, seed, tick0) is None, (to_text(tree), to_text(r.tree))


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(trees(max_leaves=30), sensor_histories(4, 12), seeds)
def test_reduction_under_the_prefix(tree, history, seed):
    r = reduce_evolved(tree)
    assert tick_difference(with_prefix(tree), r.tree, history, seed) is None


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(trees(max_leaves=40))
def test_reduction_is_a_valid_smaller_fixed_point(tree):
    r = reduce_tree(tree)
    out = r.tree
    assert not r.hit_limit
    assert node_count(out) <= node_count(tree)
    assert parse(to_text(out)) == out  # valid arities and argument types
    assert reduce_tree(out).tree == out  # a fixed point
    # rewrites never add reads of writable registers, writes or randomness keys (the
    # driver's whole-tree facts rely on this; reads of the constant vzero may appear)
    assert an.reads(out) - {"vzero"} <= an.reads(tree)
    assert an.writes(out) <= an.writes(tree)
    assert keys_in(out) <= keys_in(tree)
    originals = {(n.key, n.op, n.args) for n in iter_preorder(tree) if n.key is not None}
    for n in iter_preorder(out):
        if n.key is not None:  # a surviving probabilistic node keeps its key and parameters
            assert (n.key, n.op, n.args) in originals


def test_step_limit_is_respected():
    tree = parse("(seq " + " ".join(["success"] * 20) + " bfront)")
    r = reduce_tree(tree, step_limit=3)
    assert r.steps == 3 and r.hit_limit
    assert reduce_tree(tree).tree == parse("bfront")
