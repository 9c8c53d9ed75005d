# ruff: noqa: E501  (the example table reads best one case per line)
"""The reducer with component writes (maddc) and the constant vfwd: the analyses are
sound per component (a write to vgoal.x does not kill vgoal.y; reading vscr.y reads
vscr), and each law that components or vfwd touch has positive and negative cases,
checked against the reference interpreter where it matters."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from btlang.ast import Node
from btlang.interpreter import Interpreter
from btlang.nodes import NODES
from btlang.parser import parse, to_text
from btlang.reducer import analysis as an
from btlang.reducer import reduce_tree, rule_named
from btlang.reducer.equiv import tick_difference
from btlang.reducer.rules import SHAPE_RULES
from btlang.testing import numbers, sensor_histories, sensors, trees

MOVE = "(movcv vgoal 1 0)"
# leaves that make register components flow: component and whole-vector writes and reads
COMPONENT_LEAVES = tuple(NODES[n] for n in "maddc movv movcv mulas bfront running ifanglt iflenlt".split())
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))


def only(name: str, text: str) -> Node:
    return reduce_tree(parse(text), rules=[rule_named(name), *SHAPE_RULES]).tree


# -- analyses ------------------------------------------------------------------------
def test_component_reads_and_writes_count_for_the_register():
    n = parse("(maddc vgoal.x vscr.y vfwd.x 2)")
    assert an.writes(n) == {"vgoal"} and an.reads(n) == {"vscr", "vfwd"}
    assert an.written_components(n) == {"vgoal.x"}
    assert an.written_components(parse("(movv vscr vup)")) == {"vscr.x", "vscr.y"}
    assert an.statuses(n) == {an.S}


def test_liveness_and_written_are_per_component():
    f = an.tree_facts(parse("(seq (maddc vscr.x vblue.y vup.x 2) (maddc vgoal.x vscr.y vup.x 1))"))
    assert f.written == {"vscr.x", "vgoal.x"}
    assert f.live == {"vgoal.x", "vgoal.y", "vscr.y", "vup.x"}
    f = an.tree_facts(parse("(seq (movv vscr vblue) (ifanglt vscr 30) (maddc vgoal.y vattr.x vzero.x 0))"))
    assert {"vscr.x", "vscr.y", "vblue.x", "vblue.y"} <= f.live
    assert "vattr.y" not in f.live and "vattr.x" in f.live


def test_overwrite_is_per_component():
    assert an.overwrites_first(parse("(maddc vgoal.x vblue.y vgoal.y 2)"), "vgoal.x")
    assert not an.overwrites_first(parse("(maddc vgoal.x vgoal.x vup.y 2)"), "vgoal.x")
    assert not an.overwrites_first(parse("(maddc vgoal.y vblue.y vup.y 2)"), "vgoal.x")
    assert an.overwrites_first(parse(MOVE), "vgoal.y")
    assert not an.overwrites_first(parse("(mulas vgoal vblue 2)"), "vgoal.x")


# -- laws in context: (law, positive, result, negative) ----------------------------------
CASES = [
    # a maddc whose target component is dead
    ("write-to-dead-register", f"(seq (maddc vscr.x vblue.y vup.x 2) {MOVE})", f"(seq success {MOVE})",
     "(seq (maddc vscr.x vblue.y vup.x 2) (maddc vgoal.x vscr.x vup.x 1))"),
    ("write-to-dead-register", "(seq (maddc vscr.x vblue.y vup.x 2) (maddc vgoal.x vscr.y vup.x 1))",
     "(seq success (maddc vgoal.x vscr.y vup.x 1))",
     "(seq (maddc vscr.y vblue.y vup.x 2) (ifanglt vscr 30))"),
    ("write-to-dead-register", "(seq (movv vscr vblue) (maddc vgoal.x vattr.x vup.x 1))", "(seq success (maddc vgoal.x vattr.x vup.x 1))",
     "(seq (movv vscr vblue) (maddc vgoal.x vscr.y vup.x 1))"),
    # dead writes: only a later write of the same component(s) that does not read them
    ("seq-dead-write", "(seq (maddc vgoal.x vblue.y vup.x 2) (maddc vgoal.x vprox.x vgoal.y 1))",
     "(maddc vgoal.x vprox.x vgoal.y 1)",
     f"(seq {MOVE} (maddc vgoal.x vblue.y vup.x 2))"),  # a write to vgoal.x does not kill vgoal.y
    ("seq-dead-write", "(seq (maddc vgoal.y vblue.y vup.x 2) success (movv vgoal vblue))", "(seq success (movv vgoal vblue))",
     "(seq (maddc vgoal.x vblue.y vup.x 2) (maddc vgoal.y vblue.x vup.x 1))"),
    ("seq-dead-write", "(seq (maddc vgoal.y vblue.y vup.x 2) (rotav vgoal vfwd 39))", "(rotav vgoal vfwd 39)",
     "(seq (maddc vgoal.x vblue.y vup.x 2) (maddc vgoal.x vgoal.x vup.x 1))"),
    ("seqm-dead-write", "(seqm running (maddc vscr.x vblue.y vup.x 2) (movv vscr vup))", "(seqm running (movv vscr vup))",
     "(seqm running (maddc vscr.x vblue.y vup.x 2) (maddc vgoal.y vscr.x vup.x 1) (movv vscr vup))"),
    # reads of components that nothing writes
    ("unwritten-register-is-zero", "(sel (maddc vgoal.x vscr.y vup.x 2) (maddc vscr.x vblue.y vup.x 1))",
     "(sel (maddc vgoal.x vzero.y vup.x 2) (maddc vscr.x vblue.y vup.x 1))",
     "(seq (maddc vscr.x vblue.y vup.x 1) (movv vgoal vscr))"),  # vscr.x is written: vscr is not zero
    ("unwritten-register-is-zero", "(seq (maddc vgoal.y vscr.x vscr.y -3) (addv vgoal vscr vup))",
     "(seq (maddc vgoal.y vzero.x vzero.y -3) (addv vgoal vzero vup))",
     "(seq (movv vscr vblue) (maddc vgoal.x vscr.y vup.x 2))"),
    # maddc laws
    ("maddc-zero-factor", "(maddc vgoal.y vblue.x vzero.y 1000)", "(maddc vgoal.y vblue.x vzero.y 0)",
     "(maddc vgoal.y vblue.x vscr.y 1000)"),
    ("maddc-zero-k", "(maddc vscr.x vup.y vprox.x 0)", "(maddc vscr.x vup.y vzero.x 0)",
     "(maddc vscr.x vup.y vprox.x 1e-30)"),
    ("maddc-self", "(seq (maddc vgoal.x vgoal.x vzero.x 0) bfront)", "(seq success bfront)",
     "(maddc vgoal.x vgoal.x vzero.x 1)"),
    # vfwd = (1, 0) folds queries only where the float32 comparison is exact
    ("fold-constant", "(seq (ifanglt vfwd 10) bfront)", "(seq success bfront)", "(seq (ifanglt vblue 10) bfront)"),
    ("fold-constant", "(sel (ifanglt vfwd 0) bfront)", "(sel failure bfront)", "(sel (ifanglt vprox 0) bfront)"),
    ("fold-constant", "(sel (iflenlt vfwd 1) bfront)", "(sel failure bfront)", "(sel (iflenlt vup 1) bfront)"),
    ("fold-constant", "(seq (iflenlt vfwd 1.0000001) bfront)", "(seq success bfront)", None),
    ("fold-constant", "(sel (iflenlt vfwd 1.00000001) bfront)", "(sel failure bfront)", None),  # float32 rounds to 1
    ("fold-constant", "(seq (ifprob vfwd 1 :key 1) bfront)", "(seq success bfront)",
     "(seq (ifprob vfwd 0.99 :key 1) bfront)"),
    ("fold-constant", "(seq (ifprob vfwd 0.9999999999 :key 1) bfront)", "(seq success bfront)", None),  # float32 rounds to 1
    # a tiny positive parameter may round to 0 or to a float32 subnormal, which counts as 0
    # or not depending on the FPU's flush-to-zero mode: no single status is claimed
    ("fold-constant", "(seq (iflenlt vzero 1.2e-38) bfront)", "(seq success bfront)",  # >= 2^-126: normal
     "(seq (iflenlt vzero 1e-40) bfront)"),
    ("fold-constant", "(seq (ifanglt vfwd 1.2e-38) bfront)", "(seq success bfront)",
     "(seq (ifanglt vfwd 1e-50) bfront)"),
]


@pytest.mark.parametrize("name, pos, want, neg", CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)])
def test_positive_and_negative_cases(name, pos, want, neg):
    assert to_text(only(name, pos)) == to_text(parse(want))
    if neg is not None:
        assert only(name, neg) == parse(neg)


@pytest.mark.parametrize("name, pos, want, neg", CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)])
@SETTINGS
@given(history=sensor_histories(2, 8), seed=st.integers(0, 2**31 - 1), tick0=st.integers(0, 10_000))
def test_cases_tick_identically(name, pos, want, neg, history, seed, tick0):
    """Both sides under the prefix (avoiding writes vgoal), where vgoal is observed."""
    before = parse(f"(sel avoiding {pos})")
    after = reduce_tree(before, rules=[rule_named(name), *SHAPE_RULES]).tree
    assert tick_difference(before, after, history, seed, tick0) is None


@settings(max_examples=300, deadline=None)
@given(
    op=st.sampled_from(["ifanglt", "iflenlt", "ifprob"]),
    reg=st.sampled_from(["vzero", "vfwd"]),
    data=st.data(),
    s=sensors(),
    seed=st.integers(0, 2**31 - 1),
    tick=st.integers(0, 1000),
)
def test_query_statuses_on_constant_registers_are_sound(op, reg, data, s, seed, tick):
    code = {"ifanglt": "A", "iflenlt": "K", "ifprob": "K"}[op]
    x = data.draw(st.one_of(numbers(code), st.sampled_from([1.0, 1.0000001, 1e-50, -1e-50, 1e-40, 1.2e-38, 2.0**-126, 0.9999999999])))
    node = Node(op, (reg, x), 1 if op == "ifprob" else None)
    interp = Interpreter(node)
    got = interp.tick(interp.new_state(), s, seed=seed, tick=tick).status
    assert got in an.statuses(node)


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(trees(max_leaves=20, leaves=COMPONENT_LEAVES), sensor_histories(3, 10), st.integers(0, 2**31 - 1))
def test_random_component_trees_reduce_to_identical_behaviour(tree, history, seed):
    for t in (tree, Node("sel", (Node("avoiding"), tree))):
        r = reduce_tree(t)
        assert tick_difference(t, r.tree, history, seed) is None, (to_text(t), to_text(r.tree))
