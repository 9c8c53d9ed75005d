"""The reducer's pattern language: variables, runs, literals, replacement building."""

from __future__ import annotations

import pytest

from btlang.ast import Node
from btlang.errors import BtlangError
from btlang.parser import parse, to_text
from btlang.reducer.patterns import build, match, parse_pattern


def matches(pattern: str, tree: str) -> list[dict]:
    return list(match(parse_pattern(pattern), parse(tree)))


def test_variable_runs_enumerate_every_split():
    found = matches("(seq ?xs... success ?ys...)", "(seq bfront success bleft success)")
    assert [(len(b["xs"]), len(b["ys"])) for b in found] == [(1, 2), (3, 0)]


def test_repeated_variable_needs_equal_values():
    assert matches("(seq ?xs... ?x ?x ?ys...)", "(seq bleft bfront bfront)")
    assert not matches("(seq ?xs... ?x ?x ?ys...)", "(seq bleft bfront bleft)")
    assert matches("(movv ?w ?w)", "(movv vscr vscr)") and not matches("(movv ?w ?w)", "(movv vscr vgoal)")


def test_number_literals_match_by_value_including_negative_zero():
    assert matches("(rotav ?w ?v 0)", "(rotav vgoal vblue -0)")
    assert not matches("(rotav ?w ?v 0)", "(rotav vgoal vblue 1e-30)")
    assert matches("(repeat 1 ?x)", "(repeat 1 bfront)") and not matches("(repeat 1 ?x)", "(repeat 2 bfront)")


def test_node_patterns_ignore_keys_and_registers_match_themselves():
    assert matches("(prob 1)", "(prob 1 :key 7)")
    assert matches("(addv ?w ?v vzero)", "(addv vgoal vup vzero)")
    assert not matches("(addv ?w ?v vzero)", "(addv vgoal vzero vup)")


def test_build_substitutes_runs_and_keeps_subject_nodes():
    (b,) = matches("(seq ?xs... (seq ?ys...) ?zs...)", "(seq bfront (seq (prob 0.5 :key 3) bleft) bright)")
    out = build(parse_pattern("(seq ?xs... ?ys... ?zs...)"), b)
    assert isinstance(out, Node)
    assert to_text(out) == "(seq bfront (prob 0.5 :key 3) bleft bright)"


@pytest.mark.parametrize("bad", ["(seq ?x", "(nosuch ?x)", "(seq ?x) extra", "(seq Bad)"])
def test_bad_patterns_are_errors(bad):
    with pytest.raises(BtlangError):
        parse_pattern(bad)


def test_a_run_variable_used_twice_matches_an_equal_run():
    found = matches("(seq ?kids... ?kids...)", "(seq bfront bleft bfront bleft)")
    assert [tuple(to_text(n) for n in b["kids"]) for b in found] == [("bfront", "bleft")]
    assert not matches("(seq ?kids... ?kids...)", "(seq bfront bleft bfront bright)")
    assert not matches("(seq ?kids... ?kids...)", "(seq bfront bleft bfront)")


def test_fixed_arguments_after_a_run_bound_its_length():
    found = matches("(seq ?xs... ?a ?b)", "(seq bfront bleft bright success)")
    assert [(len(b["xs"]), to_text(b["a"]), to_text(b["b"])) for b in found] == [(2, "bright", "success")]
    found = matches("(seq ?xs... ?a ?ys...)", "(seq bfront bleft bright)")
    assert [(len(b["xs"]), to_text(b["a"]), len(b["ys"])) for b in found] == \
        [(0, "bfront", 2), (1, "bleft", 1), (2, "bright", 0)]
    assert not matches("(seq ?xs... ?a ?b ?c ?d)", "(seq bfront bleft bright)")


def test_a_number_variable_used_twice_compares_values():
    assert matches("(movcv ?w ?k ?k)", "(movcv vgoal 30 30)")
    assert not matches("(movcv ?w ?k ?k)", "(movcv vgoal 30 -30)")
    assert matches("(movcv ?w ?k ?k)", "(movcv vgoal 0 -0)")


@pytest.mark.parametrize(("text", "message"), [
    ("(seq ?x", "bad pattern '(seq ?x': unbalanced parentheses"),
    ("(seq ?x) ?y", "bad pattern '(seq ?x) ?y': trailing tokens"),
    ("(frob ?x)", "bad pattern '(frob ?x)': unknown node 'frob'"),
    ("(seq ?x vgoal.q)", "bad pattern '(seq ?x vgoal.q)': unknown word 'vgoal.q'"),
])
def test_bad_patterns_say_what_is_wrong(text, message):
    with pytest.raises(BtlangError) as err:
        parse_pattern(text)
    assert str(err.value) == message


def test_three_runs_split_two_children_every_way_and_missing_arguments_do_not_match():
    found = matches("(seq ?xs... ?ys... ?zs...)", "(seq bfront bleft)")
    assert sorted((len(b["xs"]), len(b["ys"]), len(b["zs"])) for b in found) == \
        [(0, 0, 2), (0, 1, 1), (0, 2, 0), (1, 0, 1), (1, 1, 0), (2, 0, 0)]
    assert not matches("(seq ?x ?y ?z)", "(seq bfront bleft)")
