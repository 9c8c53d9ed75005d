"""Parser errors beyond the fixture files: exact positions in unusual text, and
that no input whatever makes the parser fail with anything but a ParseError."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.errors import BtlangError, ParseError
from btlang.parser import parse


def error_of(source: str | bytes, filename: str = "f.bt") -> str:
    with pytest.raises(ParseError) as err:
        parse(source, filename)
    return str(err.value)


def test_zero_byte_file_is_an_empty_file():
    assert error_of(b"") == "f.bt:1:1: error: expected a root tree, found an empty file"
    assert error_of("  \n\t\n") == "f.bt:3:1: error: expected a root tree, found an empty file"


def test_non_utf8_on_the_first_line_points_at_the_byte():
    assert error_of(b"(sel \xff)") == "f.bt:1:6: error: file is not valid UTF-8: invalid byte 0xff"


def test_truncated_multibyte_sequence_is_reported():
    # the first two bytes of the three-byte encoding of '→', then end of file
    assert error_of(b"success ; \xe2\x86") == "f.bt:1:11: error: file is not valid UTF-8: invalid byte 0xe2"


def test_columns_count_characters_not_bytes():
    assert error_of("; θθθ\n(sel θ)") == "f.bt:2:6: error: unexpected character 'θ'"


def test_a_tab_counts_as_one_column():
    assert error_of("(sel\tavoiding\tfrob)") == "f.bt:1:15: error: unknown node or define 'frob'"


def test_byte_order_mark_is_not_a_column():
    assert error_of("\ufeff(frob)".encode()) == "f.bt:1:2: error: unknown node or define 'frob'"


def test_unclosed_paren_names_the_innermost_open_one():
    source = "(sel avoiding\n  (seq bfront\n    (movcv vgoal 1 0)"
    assert error_of(source) == "f.bt:3:22: error: expected ')' to close '(' at 2:3, found end of file"


def test_missing_arguments_at_end_of_file_is_an_unclosed_paren():
    expected = "f.bt:1:15: error: expected ')' to close '(' at 1:1, found end of file"
    assert error_of("(movcv vgoal 1") == expected


def test_define_with_no_body():
    assert error_of("(define a)\na") == "f.bt:1:10: error: expected a tree for define 'a', found ')'"


def test_define_name_must_be_a_name():
    assert error_of("(define 3 success)\nsuccess") == (
        "f.bt:1:9: error: expected a name after 'define', found number '3'"
    )


def test_register_name_where_a_register_is_expected_but_a_node_is_written():
    assert error_of("(movv vgoal seq)") == (
        "f.bt:1:13: error: argument 2 of 'movv' must be a register "
        "(vgoal, vscr, vblue, vup, vattr, vprox, vzero, vfwd), found node 'seq'"
    )


def test_parse_error_is_a_btlang_error_with_line_and_column():
    with pytest.raises(BtlangError) as err:
        parse("\n\n   (frob)", "x.bt")
    e = err.value
    assert isinstance(e, ParseError)
    assert (e.filename, e.line, e.column) == ("x.bt", 3, 5)
    assert e.message == "unknown node or define 'frob'"


_ALPHABET = st.sampled_from(
    list("()  \n;:.+-eE0123456789")
    + ["seq", "sel", "movcv", "vgoal", "vblue", "prob", ":key", "define", "a"]
    + ["maddc", "vgoal.x", "vblue.y", "vfwd", "vfwd.x", "vblu.x", "vscr.z", "x", "y"]
)


@settings(max_examples=300, deadline=None)
@given(st.lists(_ALPHABET, max_size=40).map(" ".join))
def test_any_text_parses_or_raises_a_parse_error(text: str):
    try:
        parse(text)
    except ParseError as e:
        assert str(e).startswith("<input>:") and ": error: " in str(e)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=60))
def test_any_bytes_parse_or_raise_a_parse_error(data: bytes):
    try:
        parse(data)
    except ParseError:
        pass


def test_nesting_through_defines_is_limited_too():
    inner = "(invert " * 150 + "success" + ")" * 150
    outer = "(invert " * 60 + "d1" + ")" * 60
    message = error_of(f"(define d1 {inner})\n(define d2 {outer})\nd2")
    assert message == (
        "f.bt:2:492: error: using 'd1' here nests the tree deeper than 200 levels, which is not supported"
    )


def test_depth_counts_tree_levels_whatever_the_leaf_is_written_as():
    """``success`` and ``(success)`` are the same leaf, so they are as deep as each other:
    200 levels parse, 201 do not, either way (and through a define too)."""
    from btlang.ast import depth

    for leaf in ("success", "(success)"):
        ok = "(invert " * 199 + leaf + ")" * 199
        assert depth(parse(ok)) == 200
        too_deep = "(invert " * 200 + leaf + ")" * 200
        expected = "f.bt:1:1601: error: trees nested deeper than 200 levels are not supported"
        assert error_of(too_deep) == expected
        assert depth(parse(f"(define d {leaf})\n" + "(invert " * 199 + "d" + ")" * 199)) == 200
        message = error_of(f"(define d {leaf})\n" + "(invert " * 200 + "d" + ")" * 200)
        assert message.startswith("f.bt:2:1601: error: ") and "deeper than 200 levels" in message
