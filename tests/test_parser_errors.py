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


REG = "(REG.x or REG.y, REG one of vgoal, vscr, vblue, vup, vattr, vprox, vzero, vfwd)"
X = "argument 1 of 'maddc' must be a writable component (vgoal.x, vgoal.y, vscr.x, vscr.y)"
S2 = f"argument 2 of 'maddc' must be a component {REG}"


@pytest.mark.parametrize(("source", "message"), [
    ("(maddc vgoal vblue.x vup.y 2)",
     f"1:8: error: {X}, found register 'vgoal' (write 'vgoal.x' or 'vgoal.y' for one component)"),
    ("(maddc vblue.x vgoal.x vup.y 2)", f"1:8: error: {X}, found read-only component 'vblue.x'"),
    ("(maddc vzero.x vblue.x vup.y 2)", f"1:8: error: {X}, found read-only component 'vzero.x'"),
    ("(maddc 3 vblue.x vup.y 2)", f"1:8: error: {X}, found number '3'"),
    ("(maddc vgoal.x bfront vup.y 2)", f"1:16: error: {S2}, found node 'bfront'"),
    ("(define d success)\n(maddc vgoal.x  d vup.y 2)", f"2:17: error: {S2}, found define 'd'"),
    ("(maddc vgoal.x vblue.x.y vup.y 2)",
     f"1:16: error: {S2}, found 'vblue.x.y': a component is '.x' or '.y' (write 'vblue.x' or 'vblue.y')"),
    ("(maddc vgoal.x vblue.z vup.y 2)",
     f"1:16: error: {S2}, found 'vblue.z': a component is '.x' or '.y' (write 'vblue.x' or 'vblue.y')"),
    ("(maddc vgoal.x vblue vup.y 2)",
     f"1:16: error: {S2}, found register 'vblue' (write 'vblue.x' or 'vblue.y' for one component)"),
    ("(define define success)\nsuccess", "1:9: error: cannot define 'define': it is the keyword 'define'"),
    ("(define bfront success)\nbfront", "1:9: error: cannot define 'bfront': it is a node name"),
    ("(define  vgoal.x success)\nsuccess",
     "1:10: error: cannot define 'vgoal.x': it is a register component"),
    ("(define d (seq bfront success)\nd",
     "2:1: error: expected ')' after the body of define 'd', found name 'd'"),
    ("(define d (seq bfront success))\n(movv vgoal d)",
     "2:13: error: argument 2 of 'movv' must be a register (vgoal, vscr, vblue, vup, vattr, vprox, vzero, "
     "vfwd), found define 'd'"),
    ("(define d (seq bfront success))\n(movv d vblue)",
     "2:7: error: argument 1 of 'movv' must be a writable register (vgoal, vscr), found define 'd'"),
    ("(movv vgoal bfront)", "1:13: error: argument 2 of 'movv' must be a register (vgoal, vscr, vblue, vup, "
     "vattr, vprox, vzero, vfwd), found node 'bfront'"),
])
def test_argument_and_define_errors_name_what_was_found_where(source, message):
    assert error_of(source) == f"f.bt:{message}"


def test_after_a_define_its_name_is_no_longer_the_context():
    """An error in the root after a define is the root's, not the define's."""
    assert error_of("(define d (seq bfront success))\n(seq d (prob 1.5))") == \
        "f.bt:2:14: error: argument 1 of 'prob' must be a probability in [0, 1], found 1.5"
    assert error_of("(define d (seq bfront success))\n(seq d") == \
        "f.bt:2:7: error: expected ')' to close '(' at 2:1, found end of file"
    assert error_of("(define d (seq bfront\n success)\nd") == \
        "f.bt:3:1: error: expected ')' after the body of define 'd', found name 'd'"


@pytest.mark.parametrize(("source", "message"), [
    ("(seq)", "1:5: error: 'seq' expects at least 2 arguments (C C+), found 0"),
    ("(movcv vgoal 1)", "1:15: error: 'movcv' expects 3 arguments (W K A), found 2"),
    ("(movcv vgoal 1 2 3)",
     "1:18: error: too many arguments to 'movcv': it takes 3 arguments (W K A), found an extra number '3'"),
    ("(invert)", "1:8: error: 'invert' expects 1 argument (C), found 0"),
    ("(invert bfront bleft)",
     "1:16: error: too many arguments to 'invert': it takes 1 argument (C), found an extra name 'bleft'"),
    ("(movcv (seq bfront bleft) 1 0)",
     "1:8: error: argument 1 of 'movcv' must be a writable register (vgoal, vscr), found a tree"),
    ("(repeat 2.5 bfront)",
     "1:9: error: argument 1 of 'repeat' must be an integer count from 1 to 9, found 2.5"),
    ("(prob 2)", "1:7: error: argument 1 of 'prob' must be a probability in [0, 1], found 2"),
    ("(sel bfrnt bleft)", "1:6: error: unknown node or define 'bfrnt' (did you mean 'bfront'?)"),
    # the byte-order mark takes no column
    (b"\xef\xbb\xbf(sel \xff)", "1:6: error: file is not valid UTF-8: invalid byte 0xff"),
])
def test_arity_and_value_errors(source, message):
    assert error_of(source) == f"f.bt:{message}"


def test_nesting_through_a_define_counts_levels_exactly():
    body = "(invert " * 99 + "success" + ")" * 99  # 100 levels
    assert parse(f"(define d {body})\n" + "(invert " * 100 + "d" + ")" * 100).op == "invert"  # 200 levels
    message = error_of(f"(define d {body})\n" + "(invert " * 101 + "d" + ")" * 101)
    assert message.endswith("nests the tree deeper than 200 levels, which is not supported")


def test_reading_files_and_standard_input(tmp_path, monkeypatch):
    import io

    from btlang.parser import parse_file
    from btlang.parser.parser import MAX_SOURCE_BYTES, display_name, read_bounded, read_source

    assert display_name("-") == "<stdin>" and display_name("a.bt") == "a.bt"
    exact = b" " * (MAX_SOURCE_BYTES - 7) + b"success"
    assert read_bounded(io.BytesIO(exact), "f.bt") == exact
    with pytest.raises(ParseError) as err:
        read_bounded(io.BytesIO(exact + b" "), "f.bt")
    assert str(err.value) == "f.bt:1:1: error: file is larger than 8 MiB, the most a btlang file may hold"
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(b"(seq bfront success)\n")))
    assert read_source("-") == b"(seq bfront success)\n"
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(b"(seq bfront")))
    with pytest.raises(ParseError, match=r"^<stdin>:1:"):
        parse_file("-")
    (tmp_path / "t.bt").write_text("(sel bfront success)")
    assert parse_file(str(tmp_path / "t.bt")).root.op == "sel"
    with pytest.raises(BtlangError) as err:
        read_source(str(tmp_path))
    assert str(err.value) == f"{tmp_path}: error: is a directory, expected a .bt file"
    with pytest.raises(BtlangError) as err:
        read_source(str(tmp_path / "none.bt"))
    assert str(err.value) == f"{tmp_path / 'none.bt'}: error: cannot read file: No such file or directory"
