"""The canonical printer: parse(print(t)) == t, printing is idempotent at every
width, numbers round-trip exactly, and a library prints back with its defines."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.ast import Node, make
from btlang.parser import format_number, parse, parse_program, program_to_text, to_text
from btlang.testing import trees

ROUND_TRIP = settings(max_examples=150, deadline=None)


@ROUND_TRIP
@given(trees())
def test_parse_of_print_is_the_tree(tree: Node):
    assert parse(to_text(tree)) == tree


@ROUND_TRIP
@given(trees(), st.integers(20, 120))
def test_printing_is_idempotent_at_any_width(tree: Node, width: int):
    text = to_text(tree, width)
    assert parse(text) == tree
    assert to_text(parse(text), width) == text


@ROUND_TRIP
@given(trees())
def test_numbers_keep_their_sign_bits(tree: Node):
    """Node equality says -0 == 0; the text must still keep the sign."""
    again = parse(to_text(tree))

    def signs(n: Node) -> list:
        out = [math.copysign(1.0, a) for a in n.args if isinstance(a, float)]
        for c in n.children:
            out += signs(c)
        return out

    assert signs(again) == signs(tree)


def test_equal_trees_that_differ_in_a_zeros_sign_each_print_their_own_text():
    """The printer (and evolution's tree_text) cache texts; -0 == 0 must not share one."""
    from btlang.evolution.individual import tree_text

    for first, second in (("0", "-0"), ("-0", "0")):
        a = parse(f"(seq (mulas vgoal vblue {first}) bfront)")
        b = parse(f"(seq (mulas vgoal vblue {second}) bfront)")
        assert a == b
        for show in (to_text, tree_text):
            assert (show(a), show(b)) == (f"(seq (mulas vgoal vblue {first}) bfront)",
                                          f"(seq (mulas vgoal vblue {second}) bfront)")


@pytest.mark.parametrize(
    ("written", "canonical"),
    [
        ("-3", "-3"),
        ("0.25", "0.25"),
        ("1e-3", "0.001"),
        ("+2.5E+2", "250"),
        ("-0", "-0"),
        ("-0.0", "-0"),
        ("0", "0"),
        (".5", "0.5"),
        ("7.", "7"),
        ("1E2", "100"),
        ("12.3", "12.3"),
        ("0.1", "0.1"),
        ("1e-7", "1e-07"),
        ("-999.9999999999999", "-999.9999999999999"),
        ("0.30000000000000004", "0.30000000000000004"),
    ],
)
def test_number_spellings_print_canonically(written: str, canonical: str):
    tree = parse(f"(mulas vgoal vblue {written})")
    value = tree.args[2]
    assert format_number(value) == canonical
    assert to_text(tree) == f"(mulas vgoal vblue {canonical})"
    assert float(canonical) == float(written)
    assert math.copysign(1, float(canonical)) == math.copysign(1, value)


# Subnormal doubles are left out here: once ti.init has run, the process flushes them to zero
# (FTZ/DAZ), so even Python's float("2.2e-313") reads 0.0 in the full test run. They are checked
# in a fresh interpreter instead (test_subnormal_constants_round_trip_in_a_process_without_taichi).
_FINITE = {"allow_subnormal": False}


@settings(max_examples=300, deadline=None)
@given(
    st.one_of(
        st.floats(-1000, 1000, **_FINITE),
        st.floats(-1000, 1000, width=32, **_FINITE),
        st.floats(-1e-30, 1e-30, **_FINITE),
    )
)
def test_any_legal_constant_round_trips_exactly(x: float):
    text = format_number(x)
    back = parse(f"(mulas vgoal vblue {text})").args[2]
    assert back == x and math.copysign(1, back) == math.copysign(1, x)
    assert format_number(back) == text


SUBNORMAL_SCRIPT = r"""
import math
from hypothesis import given, settings, strategies as st
from btlang.parser import parse
from btlang.parser.printer import format_number

TINY = 2.2250738585072014e-308  # the smallest normal double
TINY32 = 1.1754942106924411e-38  # the smallest normal float32
assert 5e-324 != 0.0, "this process flushes subnormals"


@settings(max_examples=300, deadline=None, database=None)
@given(st.one_of(st.floats(-TINY, TINY, allow_subnormal=True), st.floats(-TINY32, TINY32, width=32),
                 st.sampled_from([5e-324, -5e-324, 1e-45, -1.4e-45])))
def check(x):
    text = format_number(x)
    back = parse(f"(mulas vgoal vblue {text})").args[2]
    assert back == x and math.copysign(1, back) == math.copysign(1, x), (x, text, back)
    assert format_number(back) == text


check()
print("ok")
"""


def test_subnormal_constants_round_trip_in_a_process_without_taichi():
    """Subnormals, left out above, in a fresh interpreter where Taichi has not set flush-to-zero."""
    import subprocess
    import sys
    from pathlib import Path

    done = subprocess.run([sys.executable, "-c", SUBNORMAL_SCRIPT], cwd=Path(__file__).resolve().parents[1],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


def test_counts_print_as_integers():
    assert to_text(make("repeat", 3, make("success"))) == "(repeat 3 success)"


def test_non_finite_numbers_cannot_be_printed():
    with pytest.raises(ValueError):
        format_number(math.inf)


def test_long_nodes_break_one_child_per_line_with_leading_leaves_on_the_head():
    tree = parse("(sel avoiding (seq bfront (movcv vgoal 1 0) (mulas vgoal vblue 12.3)) (movcv vgoal 1 39))")
    assert to_text(tree, width=40) == (
        "(sel avoiding\n"
        "  (seq bfront\n"
        "    (movcv vgoal 1 0)\n"
        "    (mulas vgoal vblue 12.3))\n"
        "  (movcv vgoal 1 39))"
    )


def test_keys_are_always_printed():
    assert to_text(parse("(prob 0.5)")) == "(prob 0.5 :key 1)"


LIBRARY = """\
(define go (movcv vgoal 1 0))
(define coin (prob 0.5))
(define seek (seq bfront coin go))
(sel avoiding (sel seek (seq coin (movcv vgoal 1 90))))
"""


def test_library_prints_with_its_defines_and_reads_back():
    program = parse_program(LIBRARY)
    text = program_to_text(program, keep_defines=True)
    assert text == (
        "(define go (movcv vgoal 1 0))\n\n"
        "(define coin (prob 0.5 :key 1))\n\n"
        "(define seek (seq bfront coin go))\n\n"
        "(sel avoiding (sel seek (seq coin (movcv vgoal 1 90))))\n"
    )
    again = parse_program(text)
    assert again.defines == program.defines and again.root == program.root


def test_library_expanded_has_no_defines():
    text = program_to_text(parse_program(LIBRARY))
    assert "define" not in text and parse(text) == parse(LIBRARY)


@ROUND_TRIP
@given(trees(max_leaves=8), trees(max_leaves=8))
def test_random_libraries_round_trip(body: Node, other: Node):
    source = f"(define a {to_text(body)})\n(define b (seq a {to_text(other)}))\n(sel a b)\n"
    program = parse_program(source)
    text = program_to_text(program, keep_defines=True)
    again = parse_program(text)
    assert again.root == program.root and again.defines == program.defines
    assert program_to_text(again, keep_defines=True) == text
