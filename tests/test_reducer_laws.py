# ruff: noqa: E501  (the law table reads best one law per line)
"""Every reducer law: a one-line positive case, the nearest negative case, and
the law's two sides ticking identically inside random contexts."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from btlang.ast import Node, iter_with_paths, replace_subtree
from btlang.parser import parse, to_text
from btlang.reducer import RULES, reduce_tree, rule_named
from btlang.reducer.equiv import tick_difference
from btlang.reducer.rules import SHAPE_RULES
from btlang.testing import sensor_histories, trees

B = "bfront"
MOVE = "(movcv vgoal 1 0)"

# rule name -> (positive tree, what it becomes, nearest tree the law must not touch or None)
EXAMPLES: dict[str, tuple[str | Node, str, str | Node | None]] = {
    "invert-invert": ("(invert (invert bfront))", "bfront", "(invert bfront)"),
    "invert-successd": ("(invert (successd bfront))", "(failured bfront)", "(invert (repeat 2 bfront))"),
    "invert-failured": ("(invert (failured bfront))", "(successd bfront)", "(invert (successd bfront))"),
    "successd-successd": ("(successd (successd bleft))", "(successd bleft)", "(successd (failured bleft))"),
    "failured-failured": ("(failured (failured bleft))", "(failured bleft)", "(failured (successd bleft))"),
    "successd-of-failured": ("(successd (failured bleft))", "(successd bleft)", "(failured (successd bleft))"),
    "successd-of-invert": ("(successd (invert bleft))", "(successd bleft)", "(invert (successd bleft))"),
    "failured-of-successd": ("(failured (successd bleft))", "(failured bleft)", "(successd (failured bleft))"),
    "failured-of-invert": ("(failured (invert bleft))", "(failured bleft)", "(invert (failured bleft))"),
    "successd-pass": (f"(successd {MOVE})", MOVE, "(successd bfront)"),
    "failured-pass": ("(failured avoiding)", "avoiding", f"(failured {MOVE})"),
    "invert-running": (f"(invert (seq {MOVE} running))", f"(seq {MOVE} running)", "(invert avoiding)"),
    "repeat-1": ("(repeat 1 (seqm bfront running))", "(seqm bfront running)", "(repeat 2 (seqm bfront running))"),
    "repeat-never-succeeds": (f"(repeat 3 (seq {MOVE} avoiding))", f"(seq {MOVE} avoiding)",
                              "(repeat 3 (sel bfront avoiding))"),
    "repeat-repeat": ("(repeat 2 (repeat 4 bfront))", "(repeat 8 bfront)", "(repeat 3 (repeat 4 bfront))"),
    "prob-1": ("(prob 1 :key 1)", "success", "(prob 0.999 :key 1)"),
    "prob-0": ("(prob 0 :key 1)", "failure", "(prob 0.001 :key 1)"),
    "rotav-0": ("(rotav vgoal vblue -0)", "(movv vgoal vblue)", "(rotav vgoal vblue 0.01)"),
    "rotav-zero-vector": ("(rotav vgoal vzero 45)", "(movv vgoal vzero)", "(rotav vgoal vup 45)"),
    "movcv-0": ("(movcv vgoal -0 30)", "(movv vgoal vzero)", "(movcv vgoal 0.001 30)"),
    "addv-zero-right": ("(addv vgoal vattr vzero)", "(movv vgoal vattr)", "(addv vgoal vattr vup)"),
    "addv-zero-left": ("(addv vgoal vzero vattr)", "(movv vgoal vattr)", "(addv vgoal vup vattr)"),
    "mulas-0": ("(mulas vgoal vblue 0)", "success", "(mulas vgoal vblue 0.001)"),
    "mulas-zero-vector": ("(mulas vgoal vzero 3)", "success", "(mulas vgoal vup 3)"),
    "movv-self": ("(movv vgoal vgoal)", "success", "(movv vgoal vscr)"),
    "maddc-zero-factor": ("(maddc vgoal.x vblue.y vfwd.y -20.7)", "(maddc vgoal.x vblue.y vfwd.y 0)",
                          "(maddc vgoal.x vblue.y vfwd.x -20.7)"),
    "maddc-zero-k": ("(maddc vgoal.y vprox.x vup.y -0)", "(maddc vgoal.y vprox.x vzero.x 0)",
                     "(maddc vgoal.y vprox.x vup.y 0.001)"),
    "maddc-self": ("(maddc vscr.y vscr.y vzero.x 0)", "success", "(maddc vscr.y vscr.x vzero.x 0)"),
    "write-to-dead-register": (f"(seq (movv vscr vblue) {MOVE})", f"(seq success {MOVE})",
                               "(seq (movv vscr vblue) (mulas vgoal vscr 2))"),
    "unwritten-register-is-zero": (f"(sel (ifanglt vscr 30) {MOVE})", f"(sel (ifanglt vzero 30) {MOVE})",
                                   "(sel (ifanglt vscr 30) (movv vscr vblue))"),
    "fold-constant": ("(seq bfront (prob 0.5 :key 1) failure)", "failure", f"(seq bfront {MOVE} failure)"),
    "seq-flatten": ("(seq bfront (seq bleft bright))", "(seq bfront bleft bright)", "(seq bfront (seqm bleft bright))"),
    "sel-flatten": ("(sel bfront (sel bleft bright))", "(sel bfront bleft bright)", "(sel bfront (selm bleft bright))"),
    "seqm-flatten": ("(seqm bfront (seqm bleft running) bright)", "(seqm bfront bleft running bright)",
                     "(seqm bfront (seq bleft running) bright)"),
    "selm-flatten": ("(selm bfront (selm bleft running) bright)", "(selm bfront bleft running bright)",
                     "(selm bfront (sel bleft running) bright)"),
    "seqm-to-seq": ("(seqm avoiding bfront)", "(seq avoiding bfront)", "(seqm bfront avoiding)"),
    "selm-to-sel": ("(selm avoiding bfront)", "(sel avoiding bfront)", "(selm bfront avoiding)"),
    "seq-dead-write": (f"(seq {MOVE} (movv vscr vblue) (movv vgoal vattr))", "(seq (movv vscr vblue) (movv vgoal vattr))",
                       f"(seq {MOVE} bfront (movv vgoal vattr))"),
    "seqm-dead-write": (f"(seqm running {MOVE} (rotav vgoal vup 30))", "(seqm running (rotav vgoal vup 30))",
                        f"(seqm running {MOVE} (mulas vgoal vup 30))"),
    "seq-known-again": ("(seq (ifanglt vattr 30) (movv vscr vblue) (ifanglt vattr 30) bleft)",
                        "(seq (ifanglt vattr 30) (movv vscr vblue) success bleft)",
                        "(seq (ifanglt vgoal 30) (movv vgoal vblue) (ifanglt vgoal 30) bleft)"),
    "sel-known-again": ("(sel (prob 0.5 :key 4) bleft (prob 0.5 :key 4))", "(sel (prob 0.5 :key 4) bleft failure)",
                        "(sel (prob 0.5 :key 4) bleft (prob 0.5 :key 5))"),
    "sel-avoiding-fails-later": ("(sel avoiding (seq bfront (repeat 2 avoiding)))", "(sel avoiding (seq bfront (repeat 2 failure)))",
                                 "(selm avoiding (seq bfront (repeat 2 avoiding)))"),
}
for _k, _unit, _other, _pass_name, _may_pass in (
    ("seq", "success", "failure", "nonsuccess", MOVE),
    ("seqm", "success", "failure", "nonsuccess", MOVE),
    ("sel", "failure", "success", "nonfailure", "avoiding"),
    ("selm", "failure", "success", "nonfailure", "avoiding"),
):
    EXAMPLES[f"{_k}-empty"] = (Node(_k, ()), _unit, None)
    EXAMPLES[f"{_k}-single"] = (Node(_k, (Node("bfront"),)), "bfront", f"({_k} bfront bleft)")
    EXAMPLES[f"{_k}-drop-{_unit}"] = (f"({_k} bfront {_unit} bleft)", f"({_k} bfront bleft)",
                                      f"({_k} bfront {_other} bleft)")
    EXAMPLES[f"{_k}-cut-after-{_pass_name}"] = (f"({_k} bfront running bleft)", f"({_k} bfront running)",
                                                f"({_k} bfront {_may_pass} bleft)")
    EXAMPLES[f"{_k}-dedup"] = (f"({_k} bleft (ifanglt vattr 30) (ifanglt vattr 30) bright)",
                               f"({_k} bleft (ifanglt vattr 30) bright)",
                               f"({_k} bleft (repeat 2 bright) (repeat 2 bright))")

# One more negative case per condition of a guard that has several (rule -> (condition, tree)):
# each tree meets every condition of the guard but the one named, so a guard that forgets
# that condition rewrites it. (Conditions that only stop a rule from rewriting a node into
# itself, such as "K is not already 0" or "x is not a constant", have no case: the driver does
# not count a rewrite that changes nothing, so forgetting them changes no result.)
GUARD_NEGATIVES: dict[str, list[tuple[str, str]]] = {
    "write-to-dead-register": [
        ("the register is read by a query", f"(seq (movv vscr vblue) (ifanglt vscr 30) {MOVE})"),
        ("the written component is read", f"(seq (maddc vscr.x vblue.y vzero.x 0) (maddc vgoal.x vscr.x vzero.x 1) {MOVE})"),
        ("the component reaches vgoal through a chain",
         "(seq (maddc vscr.y vblue.x vzero.x 0) (maddc vscr.x vscr.y vzero.x 1) (maddc vgoal.x vscr.x vzero.x 1))"),
    ],
    "unwritten-register-is-zero": [
        ("the read component is written", f"(sel (maddc vgoal.x vscr.x vzero.x 1) (maddc vscr.x vblue.x vzero.x 0) {MOVE})"),
        ("the register is written by a later node", f"(seq (ifanglt vscr 30) (addv vgoal vscr vup) (movv vscr vblue) {MOVE})"),
    ],
    "fold-constant": [
        ("more than one status", "(seq bfront (prob 0.5 :key 1))"),
    ],
    "seq-dedup": [("the twins write", "(seq bleft (movv vscr vblue) (movv vscr vblue) bright)")],
    "sel-dedup": [("the twins have memory", "(sel bleft (seqm bfront bright) (seqm bfront bright))")],
    "seq-dead-write": [
        ("a child in between reads the register", "(seq (movv vgoal vblue) (successd (ifanglt vgoal 30)) (movv vgoal vattr))"),
        ("the later write leaves a component", "(seq (movv vgoal vblue) (maddc vgoal.x vattr.x vzero.x 0))"),
        ("the later write reads the register", "(seq (movv vgoal vblue) (addv vgoal vgoal vattr))"),
        ("the first is not a write", "(seq (successd bfront) (movv vgoal vattr))"),
        ("a child in between may fail", "(seq (movv vgoal vblue) (ifanglt vattr 30) (movv vgoal vattr))"),
    ],
    "seq-known-again": [
        ("the copy has memory", "(seq (repeat 2 bfront) bleft (repeat 2 bfront))"),
    ],
    "sel-known-again": [("a child in between writes what it reads",
                         "(sel (ifanglt vscr 30) (movv vscr vblue) (ifanglt vscr 30))")],
    "repeat-repeat": [("N*M is 10", "(repeat 2 (repeat 5 bfront))")],
}

CONTEXT_RULES = {"write-to-dead-register", "unwritten-register-is-zero"}


def _tree(x: str | Node) -> Node:
    return x if isinstance(x, Node) else parse(x)


def _only(name: str) -> list:
    return [rule_named(name), *SHAPE_RULES]


def test_every_law_has_an_example():
    assert {r.name for r in RULES} == set(EXAMPLES)


def test_law_names_are_unique_and_documented():
    names = [r.name for r in RULES]
    assert len(names) == len(set(names))
    assert all(r.law for r in RULES)


def test_the_law_table_in_the_docs_is_the_rule_table():
    """docs/reducer.md's table, row for row, is what RULES says (every name, pattern,
    replacement, guard and law text; ``btc reduce --explain`` prints the same law texts)."""
    from btlang.reducer.report import law_table

    text = (Path(__file__).resolve().parents[1] / "docs" / "reducer.md").read_text(encoding="utf-8")
    section = text.split("\n## Laws\n", 1)[1].split("\n#", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    assert rows == law_table()


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_positive_case(name):
    pos, want, _ = EXAMPLES[name]
    r = reduce_tree(_tree(pos), rules=_only(name))
    assert r.fired[name] >= 1
    assert to_text(r.tree) == to_text(_tree(want))


@pytest.mark.parametrize("name", sorted(n for n, e in EXAMPLES.items() if e[2] is not None))
def test_negative_case(name):
    neg = _tree(EXAMPLES[name][2])  # type: ignore[arg-type]
    r = reduce_tree(neg, rules=_only(name))
    assert r.fired[name] == 0
    assert r.tree == neg


@pytest.mark.parametrize("name, condition", [(n, c) for n, cases in sorted(GUARD_NEGATIVES.items())
                                             for c, _ in cases])
def test_every_guard_condition_has_a_negative_case(name, condition):
    tree = _tree(dict(GUARD_NEGATIVES[name])[condition])
    r = reduce_tree(tree, rules=_only(name))
    assert r.fired[name] == 0, condition
    assert r.tree == tree


def _embed(context: Node, part: Node, choice: int) -> Node:
    leaves = [p for p, n in iter_with_paths(context) if not n.children]
    return replace_subtree(context, leaves[choice % len(leaves)], part)


@pytest.mark.parametrize("name", sorted(EXAMPLES))
@settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck))
@given(context=trees(max_leaves=8), choice=st.integers(0, 100), history=sensor_histories(3, 10),
       seed=st.integers(0, 2**31 - 1), tick0=st.integers(0, 10_000))
def test_sides_agree_in_random_context(name, context, choice, history, seed, tick0):
    pos, want, _ = EXAMPLES[name]
    before = _embed(context, _tree(pos), choice)
    if name in CONTEXT_RULES:  # the law's guard reads the whole tree: let the driver decide
        after = reduce_tree(before, rules=_only(name)).tree
    else:
        after = _embed(context, _tree(want), choice)
    assert tick_difference(before, after, history, seed, tick0) is None, (to_text(before), to_text(after))
