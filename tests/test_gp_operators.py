"""Crossover and the three mutations: typed results within the size limit, inputs
unchanged, signatures kept by point mutation, determinism per seed; plus
``fresh_keys`` and ``memfree``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.ast import Node, get_subtree, iter_preorder, iter_with_paths, make, node_count, replace_subtree
from btlang.gp import (
    check_tree,
    crossover,
    fresh_keys,
    memfree,
    mutate_params,
    mutate_point,
    mutate_subtree,
    ramped_half_and_half,
)
from btlang.gp.operators import arg_codes
from btlang.parser import parse, to_text
from btlang.testing import trees

SEEDS = st.integers(0, 2**32 - 1)
FEW = settings(max_examples=30, deadline=None)


def assert_valid(tree, size_limit=256):
    assert check_tree(tree, size_limit=size_limit) == []
    assert parse(to_text(tree)) == tree


def unkeyed(tree: Node) -> Node:
    return Node(tree.op, tuple(unkeyed(a) if isinstance(a, Node) else a for a in tree.args))


def shape(tree: Node):
    """Everything but the node names: paths, signatures and parameters."""
    return [(p, n.kind.signature, n.params) for p, n in iter_with_paths(tree)]


@FEW
@given(a=trees(), b=trees(), seed=SEEDS)
def test_crossover_grafts_a_subtree_of_b_into_a(a, b, seed):
    text_a, text_b = to_text(a), to_text(b)
    child = crossover(np.random.default_rng(seed), a, b)
    assert_valid(child)
    assert (to_text(a), to_text(b)) == (text_a, text_b)
    target = unkeyed(child)
    ua = unkeyed(a)
    subs_b = {unkeyed(n) for n in iter_preorder(b)}
    assert any(
        replace_subtree(ua, path, s) == target for path, _ in iter_with_paths(ua) for s in subs_b
    ), "the child is a with one subtree replaced by one of b's"
    assert child == crossover(np.random.default_rng(seed), a, b)


@FEW
@given(a=trees(max_leaves=40), b=trees(max_leaves=40), seed=SEEDS, limit=st.integers(1, 60))
def test_crossover_respects_the_size_limit(a, b, seed, limit):
    child = crossover(np.random.default_rng(seed), a, b, size_limit=limit)
    assert node_count(child) <= limit or child == a


def test_crossover_keeps_the_hosts_keys():
    a = make("seq", make("prob", 0.5, key=1), make("prob", 0.25, key=2), make("bfront"))
    b = make("sel", make("ifprob", "vblue", 2.0, key=1), make("success"))
    rng = np.random.default_rng(0)
    for _ in range(50):
        child = crossover(rng, a, b)
        assert_valid(child)
        for n in iter_preorder(child):
            if n.op == "prob":  # a's own probabilistic nodes keep their streams
                assert n.key == {0.5: 1, 0.25: 2}[n.params[0]]


@FEW
@given(tree=trees(), seed=SEEDS, p=st.sampled_from([0.05, 0.5, 1.0]))
def test_mutate_params_changes_only_parameters(tree, seed, p):
    text = to_text(tree)
    mutant = mutate_params(np.random.default_rng(seed), tree, p)
    assert_valid(mutant)
    assert to_text(tree) == text
    assert [(path, n.op, n.key) for path, n in iter_with_paths(mutant)] == [
        (path, n.op, n.key) for path, n in iter_with_paths(tree)
    ]
    assert mutant == mutate_params(np.random.default_rng(seed), tree, p)


def test_mutate_params_p0_is_identity_and_p1_moves_registers_and_counts():
    tree = parse("(repeat 1 (seq (movv vgoal vblue) (addv vscr vup vzero)))")
    assert mutate_params(np.random.default_rng(0), tree, 0.0) == tree
    mutant = mutate_params(np.random.default_rng(0), tree, 1.0)
    assert mutant.params == (2,)  # N=1 can only step up
    for (_, old), (_, new) in zip(iter_with_paths(tree), iter_with_paths(mutant), strict=True):
        for code, x, y in zip(arg_codes(old), old.args, new.args, strict=True):
            if code in ("W", "V"):
                assert x != y


def test_mutate_params_steps_are_gaussian_and_clipped():
    rng = np.random.default_rng(5)
    tree = make("movcv", "vgoal", 0.0, 179.0)
    ks, angles = [], []
    for _ in range(400):
        m = mutate_params(rng, tree, 1.0)
        ks.append(m.params[1])
        angles.append(m.params[2])
    assert 3.5 < np.std(ks) < 6.5  # 0.1 of the K generation range (50)
    assert max(angles) == 180.0 and min(angles) > 179.0 - 180.0
    p_tree = make("prob", 0.99, key=1)
    assert all(0.0 <= mutate_params(rng, p_tree, 1.0).params[0] <= 1.0 for _ in range(100))


@FEW
@given(tree=trees(), seed=SEEDS, p=st.sampled_from([0.05, 0.5, 1.0]))
def test_mutate_point_keeps_signatures_and_arguments(tree, seed, p):
    text = to_text(tree)
    mutant = mutate_point(np.random.default_rng(seed), tree, p)
    assert_valid(mutant)
    assert to_text(tree) == text
    assert shape(mutant) == shape(tree)
    assert mutant == mutate_point(np.random.default_rng(seed), tree, p)


def test_mutate_point_p1_replaces_every_node_that_has_a_partner():
    tree = parse("(seq (iflenlt vblue 0.5) (invert bfront) (movcv vgoal 1 0))")
    mutant = mutate_point(np.random.default_rng(1), tree, 1.0)
    ops = [n.op for n in iter_preorder(mutant)]
    assert ops[0] in ("sel", "seqm", "selm")
    assert ops[1] == "ifprob" and ops[2] in ("successd", "failured") and ops[3] != "bfront"
    assert ops[4] == "movcv"  # no other kind has signature W K A
    assert_valid(mutant)  # ifprob got a key


@FEW
@given(tree=trees(), seed=SEEDS, limit=st.integers(1, 80))
def test_mutate_subtree_is_valid_and_within_the_limit(tree, seed, limit):
    mutant = mutate_subtree(np.random.default_rng(seed), tree, size_limit=limit)
    assert check_tree(mutant) == []
    assert node_count(mutant) <= limit or mutant == tree
    assert mutant == mutate_subtree(np.random.default_rng(seed), tree, size_limit=limit)


def test_mutate_subtree_replaces_one_subtree():
    tree = ramped_half_and_half(np.random.default_rng(2), 10)[8]
    rng = np.random.default_rng(9)
    changed = 0
    for _ in range(20):
        mutant = mutate_subtree(rng, tree)
        assert_valid(mutant)
        changed += mutant != tree
        # some path p where mutant == tree with get_subtree(mutant, p) grafted at p
        assert any(
            _try_path(mutant, tree, path) for path, _ in iter_with_paths(tree)
        )
    assert changed >= 15


def _try_path(mutant, tree, path):
    try:
        new = get_subtree(mutant, path)
    except IndexError:
        return False
    return unkeyed(replace_subtree(tree, path, new)) == unkeyed(mutant)


def test_fresh_keys_makes_keys_unique_and_keeps_the_first():
    tree = make(
        "seq",
        make("prob", 0.1, key=4),
        make("prob", 0.2, key=4),
        make("ifprob", "vup", 1.0),
        make("prob", 0.3, key=1),
    )
    fixed = fresh_keys(tree)
    assert [n.key for n in iter_preorder(fixed)][1:] == [4, 2, 3, 1]
    assert check_tree(fixed) == []
    assert fresh_keys(fixed) == fixed


@pytest.mark.parametrize("n, expected", [(3, 1 - 3 / 256), (128, 0.5), (256, 0.0), (300, 1 - 300 / 256)])
def test_memfree_is_the_free_fraction_of_the_budget(n, expected):
    tree = make("seq", *[make("success")] * (n - 1))
    assert node_count(tree) == n
    assert memfree(tree) == pytest.approx(expected)
    assert memfree(make("success"), budget=4) == 0.75


@settings(max_examples=5, deadline=None)
@given(seed=SEEDS)
def test_many_generations_of_variation_stay_valid_and_bounded(seed):
    rng = np.random.default_rng(seed)
    limit = 64
    pop = ramped_half_and_half(rng, 24, size_limit=limit)
    for _ in range(15):
        nxt = []
        for _ in range(len(pop)):
            a, b = pop[int(rng.integers(len(pop)))], pop[int(rng.integers(len(pop)))]
            t = crossover(rng, a, b, size_limit=limit)
            t = mutate_params(rng, t, 0.1)
            t = mutate_point(rng, t, 0.1)
            t = mutate_subtree(rng, t, size_limit=limit)
            nxt.append(t)
        pop = nxt
    for t in pop:
        assert check_tree(t, size_limit=limit) == []
        assert parse(to_text(t)) == t
