"""Ramped half-and-half and random trees: typed, within limits, covering every depth
and both methods, deterministic per seed, and covering the whole node table."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.ast import depth, iter_preorder, node_count
from btlang.gp import (
    DEFAULT_GP,
    GPConfig,
    check_tree,
    ramped_half_and_half,
    random_tree,
    random_tree_of_size,
)
from btlang.gp.generate import ramp_depths
from btlang.nodes import GENERATE_RANGES, NODES
from btlang.parser import parse, to_text

POP = ramped_half_and_half(np.random.default_rng(12345), 256)


def assert_valid(tree, size_limit=DEFAULT_GP.size_limit, max_depth=None):
    assert check_tree(tree, size_limit=size_limit, max_depth=max_depth) == []
    assert parse(to_text(tree)) == tree


def test_population_is_valid_and_within_limits():
    assert len(POP) == 256
    for tree in POP:
        assert_valid(tree, max_depth=6)


def test_ramp_covers_every_depth_and_both_methods():
    depths = ramp_depths(6)
    assert depths == (2, 3, 4, 5, 6)
    full = {d: [] for d in depths}
    grow = {d: [] for d in depths}
    for i, tree in enumerate(POP):
        (full if i % 2 == 0 else grow)[depths[(i // 2) % len(depths)]].append(tree)
    for d in depths:
        assert len(full[d]) >= 25 and len(grow[d]) >= 25
        assert all(depth(t) == d for t in full[d]), "a full tree reaches its depth on every branch"
        assert all(2 <= depth(t) <= d for t in grow[d])
    # "full": every leaf sits at the depth limit
    for d in depths:
        for t in full[d]:
            assert _leaf_depths(t) == {d}
    # grow trees are irregular: some leaf above the limit in most deep ones
    assert any(len(_leaf_depths(t)) > 1 for t in grow[6])
    assert {depth(t) for d in depths for t in grow[d]} == set(depths)


def _leaf_depths(tree, level=1):
    if not tree.children:
        return {level}
    return set().union(*(_leaf_depths(c, level + 1) for c in tree.children))


def test_population_covers_the_node_table_and_ranges():
    big = POP + ramped_half_and_half(np.random.default_rng(7), 512)
    seen_ops = {n.op for t in big for n in iter_preorder(t)}
    assert seen_ops == set(NODES), "every node kind, `avoiding` included, is generated"
    composites = [n for t in big for n in iter_preorder(t) if n.kind.variadic]
    assert len(composites) > 1000  # every composite node, not one per kind
    bad = [(n.op, len(n.children)) for n in composites if not 2 <= len(n.children) <= 3]
    assert bad == [], f"{len(bad)} composite nodes with a child count outside 2..3: {bad[:5]}"
    assert {len(n.children) for n in composites} == {2, 3}
    for t in big:
        for n in iter_preorder(t):
            sig = [c for c in n.kind.signature if c not in ("C", "C+")]
            for code, x in zip(sig, n.params, strict=True):
                if code in GENERATE_RANGES:
                    lo, hi = GENERATE_RANGES[code]
                    assert lo <= x <= hi


def test_same_seed_same_population_other_seed_other_population():
    again = ramped_half_and_half(np.random.default_rng(12345), 256)
    assert again == POP
    other = ramped_half_and_half(np.random.default_rng(54321), 256)
    assert other != POP


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    max_depth=st.integers(1, 8),
    method=st.sampled_from(["full", "grow"]),
    size_limit=st.integers(1, 300),
)
def test_random_tree_respects_depth_and_size_limits(seed, max_depth, method, size_limit):
    tree = random_tree(np.random.default_rng(seed), max_depth, method, size_limit)
    assert_valid(tree, size_limit=size_limit, max_depth=max_depth)


def test_size_limit_forces_regrowth():
    rng = np.random.default_rng(3)
    trees = [random_tree(rng, 8, "full", 40) for _ in range(30)]
    assert all(node_count(t) <= 40 for t in trees)
    assert max(depth(t) for t in trees) >= 6


def test_excluded_kinds_are_never_generated():
    config = GPConfig(exclude=("avoiding", "running"))
    trees = ramped_half_and_half(np.random.default_rng(1), 200, config=config)
    ops = {n.op for t in trees for n in iter_preorder(t)}
    assert not ops & {"avoiding", "running"}


def test_random_tree_of_size_hits_the_target():
    for seed in range(3):
        tree = random_tree_of_size(np.random.default_rng(seed), 130, tolerance=3)
        assert abs(node_count(tree) - 130) <= 3
        assert_valid(tree)
