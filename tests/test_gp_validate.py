"""The tree checker: valid trees pass, and each kind of defect is reported."""

from __future__ import annotations

import pytest
from hypothesis import given, settings

from btlang.ast import Node, make, with_prefix
from btlang.gp import check_tree
from btlang.parser import parse
from btlang.testing import trees


@settings(max_examples=50, deadline=None)
@given(tree=trees())
def test_parser_valid_trees_pass(tree):
    assert check_tree(tree) == []
    assert check_tree(with_prefix(tree)) == []


def test_a_written_tree_passes():
    text = "(sel avoiding (seqm (repeat 3 (prob 0.5 :key 7)) (mulas vgoal vblue 12.3) (movcv vgoal 1 39)))"
    assert check_tree(parse(text)) == []


@pytest.mark.parametrize(
    "tree, fragment",
    [
        (Node("dance"), "unknown node"),
        (make("seq", make("success")), "arguments"),
        (make("invert", make("success"), make("failure")), "arguments"),
        (make("movv", "vblue", "vup"), "writable register"),
        (make("movv", "vgoal", "vnope"), "expected a register"),
        (make("movv", "vgoal", make("success")), "found a tree"),
        (make("invert", "vgoal"), "child tree"),
        (make("movcv", "vgoal", 2000.0, 0.0), "outside"),
        (make("movcv", "vgoal", 1.0, 270.0), "outside"),
        (make("movcv", "vgoal", float("nan"), 0.0), "outside"),
        (make("repeat", 10, make("success")), "outside"),
        (make("repeat", 2.0, make("success")), "as int"),
        (make("movcv", "vgoal", 1, 0.0), "as float"),
        (make("prob", 0.5), "key"),
        (make("prob", 0.5, key=0), "key"),
        (make("bfront", key=3), "not probabilistic"),
        (make("seq", make("prob", 0.5, key=1), make("prob", 0.2, key=1)), "already used"),
    ],
)
def test_defects_are_reported(tree, fragment):
    problems = check_tree(tree)
    assert problems, "the defect is found"
    assert any(fragment in p for p in problems), problems


def test_limits_are_checked_when_given():
    tree = parse("(seq (invert bfront) success)")
    assert check_tree(tree, size_limit=4, max_depth=3) == []
    assert "nodes, above the limit" in check_tree(tree, size_limit=3)[0]
    assert "depth 3" in check_tree(tree, max_depth=2)[0]


def test_problems_name_the_path():
    tree = make("seq", make("success"), make("invert", make("movv", "vzero", "vup")))
    assert check_tree(tree)[0].startswith("/1/0: movv argument 1")


def test_non_node_is_reported():
    assert check_tree("seq") != []
