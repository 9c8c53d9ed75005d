"""Edge cases of single laws that mutation testing showed were untested: children that are all
twins or twins only at the end, a stopping child in the middle or first, every child dropped, a
repeat product of exactly 9, a zero factor of 1, and an unknown law's name. Each expected tree is
derived by hand from the law's text."""

from __future__ import annotations

import pytest

from btlang.parser import parse
from btlang.reducer import reduce_tree, rule_named
from btlang.reducer.rules import SHAPE_RULES


def only(name: str, text: str) -> str:
    from btlang.parser import to_text

    return to_text(reduce_tree(parse(text), rules=[rule_named(name), *SHAPE_RULES]).tree)


def test_dedup_when_every_child_is_a_twin():
    assert only("seq-dedup", "(seq bfront bfront)") == "bfront"
    assert only("sel-dedup", "(sel bleft bleft bleft)") == "bleft"


def test_dedup_of_twins_that_end_the_children_after_another_first_child():
    # the pairs the law looks at are neighbours (i, i+1): here only the last two children
    assert only("sel-dedup", "(sel bleft bfront bfront)") == "(sel bleft bfront)"
    assert only("seq-dedup", "(seq bright bleft bfront bfront)") == "(seq bright bleft bfront)"


def test_a_cut_after_a_stopping_child_in_the_middle():
    assert only("seq-cut-after-nonsuccess", "(seq bfront failure bleft bright)") == "(seq bfront failure)"
    cut = only("sel-cut-after-nonfailure", "(sel bfront bleft success bright)")
    assert cut == "(sel bfront bleft success)"


def test_a_cut_after_a_first_child_that_never_lets_the_next_run():
    # no child before the last can pass: the cut's quick test must still let the law look
    assert only("seq-cut-after-nonsuccess", "(seq failure bleft)") == "failure"
    assert only("sel-cut-after-nonfailure", "(sel success bleft)") == "success"


def test_repeats_multiply_up_to_nine():
    assert only("repeat-repeat", "(repeat 3 (repeat 3 bfront))") == "(repeat 9 bfront)"
    assert only("repeat-repeat", "(repeat 2 (repeat 5 bfront))") == "(repeat 2 (repeat 5 bfront))"


def test_a_zero_component_zeroes_any_factor():
    for factor in ("vzero.y 1", "vfwd.y -2.5"):
        component = factor.split()[0]
        assert only("maddc-zero-factor", f"(maddc vgoal.x vblue.x {factor})") == \
            f"(maddc vgoal.x vblue.x {component} 0)"


def test_an_unknown_law_is_named_in_the_error():
    with pytest.raises(KeyError, match="no-such-law"):
        rule_named("no-such-law")


@pytest.mark.parametrize("kind, unit", [("seq", "success"), ("seqm", "success"), ("sel", "failure"),
                                        ("selm", "failure")])
def test_dropping_every_child_leaves_the_empty_composite_that_the_shape_laws_remove(kind, unit):
    # the drop law takes the last child too, (k) is left, and k-empty, a shape law, makes it the unit
    assert only(f"{kind}-drop-{unit}", f"({kind} {unit} {unit})") == unit
