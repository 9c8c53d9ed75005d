"""Parser behaviour that the mutation run of the parser's modules showed untested (issue 17):
exact messages (file:line:col) at the edges of the grammar, the default file name, the key's
bound, the size bound of the nodes and of the bytes read."""

from __future__ import annotations

import io

import pytest

from btlang.ast import node_count
from btlang.errors import ParseError
from btlang.parser import decode, parse
from btlang.parser.parser import MAX_SOURCE_BYTES, MAX_TREE_NODES, read_bounded, read_source

TOO_LARGE = "error: file is larger than 8 MiB, the most a btlang file may hold"
REG = "(REG.x or REG.y, REG one of vgoal, vscr, vblue, vup, vattr, vprox, vzero, vfwd)"
X = "argument 1 of 'maddc' must be a writable component (vgoal.x, vgoal.y, vscr.x, vscr.y)"
S2 = f"argument 2 of 'maddc' must be a component {REG}"
KEY_BOUND = "':key' must be a positive integer below 2^31"
K2 = "argument 2 of 'movcv' must be a number"


def error_of(source: str | bytes, filename: str = "f.bt") -> str:
    with pytest.raises(ParseError) as err:
        parse(source, filename)
    return str(err.value)


def test_parse_error_without_a_file_name_names_input_and_carries_its_message():
    err = ParseError("bad thing", "ab\ncd", 4)
    assert str(err) == "<input>:2:2: error: bad thing"
    assert err.args == ("bad thing",)
    assert repr(err) == "ParseError('bad thing')"


def test_decode_without_a_file_name_names_input():
    with pytest.raises(ParseError) as err:
        decode(b"ab\xff")
    assert str(err.value) == "<input>:1:3: error: file is not valid UTF-8: invalid byte 0xff"


@pytest.mark.parametrize(("source", "message"), [
    # the file ends where a define's name, or a key's number, should be
    ("(define", "1:8: error: expected a name after 'define', found end of file"),
    ("(prob 0.5 :key", "1:15: error: expected a positive integer after ':key', found end of file"),
    ("(prob 0.5 :key x)", "1:16: error: expected a positive integer after ':key', found name 'x'"),
    ("(prob 0.5\n  :key (success))", "2:8: error: expected a positive integer after ':key', found '('"),
    # a define's own '(' is the one left open
    ("\n(define a\n  success", "3:10: error: expected ')' to close '(' at 2:1, found end of file"),
    ("(prob 0.5 :key 2147483648)", f"1:16: error: {KEY_BOUND}, found 2147483648"),
    ("(prob 0.5 :key 4294967296)", f"1:16: error: {KEY_BOUND}, found 4294967296"),
])
def test_edges_of_defines_and_keys(source, message):
    assert error_of(source) == f"f.bt:{message}"


def test_the_largest_key_is_two_to_the_31_minus_one():
    assert parse("(prob 0.5 :key 2147483647)").key == 2**31 - 1
    assert parse("(seq (prob 0.5 :key 62) (prob 0.5 :key 63))").args[1].key == 63


@pytest.mark.parametrize(("source", "message"), [
    ("(maddc vzero vblue.x vup.y 2)", f"1:8: error: {X}, found read-only register 'vzero'"),
    ("(maddc\n  vblue vblue.x vup.y 2)", f"2:3: error: {X}, found read-only register 'vblue'"),
    ("(maddc vgoal.x vgoalx vup.y 2)",
     f"1:16: error: {S2}, found unknown component 'vgoalx' (did you mean 'vgoal.x'?)"),
    ("(maddc vgoal.x frob vup.y 2)", f"1:16: error: {S2}, found unknown component 'frob'"),
    ("(maddc vgoal.x (success) vup.y 2)", f"1:16: error: {S2}, found a tree"),
    ("(movcv vgoal frob 0)", f"1:14: error: {K2}, found name 'frob'"),
    ("(movcv vgoal vgoal.x 0)", f"1:14: error: {K2}, found component 'vgoal.x'"),
    ("(movcv vgoal vgoal 0)", f"1:14: error: {K2}, found register 'vgoal'"),
    ("(movcv vgoal (success) 0)", f"1:14: error: {K2}, found a tree"),
    ("(movcv vgoal nan 0)", f"1:14: error: {K2}, found 'nan' (numbers must be finite)"),
    ("(bfront (success))", "1:9: error: 'bfront' takes no arguments, found a tree"),
])
def test_what_an_argument_error_says_was_found(source, message):
    assert error_of(source) == f"f.bt:{message}"


def _sized_tree(last_children: int) -> str:
    """A root of 1 + 99001 + (1 + last_children) nodes, the defines expanded."""
    a = "(sel" + " success" * 999 + ")"  # 1000 nodes
    b = "(sel" + " a" * 99 + ")"  # 99001 nodes
    e = "(sel" + " success" * last_children + ")"
    return f"(define a {a})\n(define b {b})\n(define e {e})\n(sel b e)"


def test_a_tree_of_exactly_the_most_nodes_parses():
    assert MAX_TREE_NODES == 100_000
    assert node_count(parse(_sized_tree(997))) == MAX_TREE_NODES
    assert error_of(_sized_tree(998)) == (
        "f.bt:4:1: error: this 'sel' has 100001 nodes with its defines expanded; at most 100000 are supported"
    )


class _Endless:
    """An endless stream, such as /dev/zero: reading it to its end never returns."""

    def read(self, size: int | None = -1) -> bytes:
        if size is None or size < 0:
            raise AssertionError("read an endless stream to its end")
        return b"\0" * size


def test_an_endless_stream_is_read_only_up_to_the_bound():
    with pytest.raises(ParseError) as err:
        read_bounded(_Endless(), "z.bt")  # type: ignore[arg-type]
    assert str(err.value) == f"z.bt:1:1: {TOO_LARGE}"
    assert err.value.source == ""


def test_too_large_files_and_standard_input_are_named(tmp_path, monkeypatch):
    big = b" " * (MAX_SOURCE_BYTES + 1)
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(big)))
    with pytest.raises(ParseError) as err:
        read_source("-")
    assert str(err.value) == f"<stdin>:1:1: {TOO_LARGE}"
    path = tmp_path / "big.bt"
    path.write_bytes(big)
    with pytest.raises(ParseError) as err:
        read_source(str(path))
    assert str(err.value) == f"{path}:1:1: {TOO_LARGE}"


@pytest.mark.parametrize(("source", "message"), [
    # a malformed token is named whole, from its first character, wherever it stands
    ("12abc", "1:1: error: malformed token '12abc'"),
    ("(repeat 12x)", "1:9: error: malformed token '12x'"),
    ("(seq (12x))", "1:7: error: malformed token '12x'"),
    ("(repeat 2X success)", "1:9: error: malformed token '2X'"),
    ("(seq bfront\n  (", "2:4: error: expected ')' to close '(' at 2:3, found end of file"),
])
def test_malformed_tokens_and_a_last_open_paren(source, message):
    assert error_of(source) == f"f.bt:{message}"


@pytest.mark.parametrize(("source", "message"), [
    ("(define a", "1:10: error: expected a tree, found end of file"),
    ("(define d success)\n(seq (d x) success)",
     "2:9: error: expected ')' after 'd' (a define takes no arguments), found name 'x'"),
])
def test_a_define_without_a_body_and_a_define_given_arguments(source, message):
    assert error_of(source) == f"f.bt:{message}"


def test_a_key_too_large_for_a_float_is_reported_and_tokenize_names_input():
    from btlang.parser.tokenizer import tokenize

    assert error_of("(prob 0.5 :key 1e999)") == f"f.bt:1:16: error: {KEY_BOUND}, found 1e999"
    with pytest.raises(ParseError) as err:
        tokenize("\n Abc")
    assert str(err.value) == "<input>:2:2: error: names are lowercase: found 'Abc'"


@pytest.mark.parametrize(("source", "message"), [
    # a ':' that no keyword name follows, and a keyword or a name that runs into a bad character
    ("(prob 0.5 : 3)", "1:11: error: expected a keyword name after ':'"),
    ("(prob 0.5 :key# 3)", "1:11: error: malformed token ':key#'"),
    ("(seq bfront# success)", "1:6: error: malformed token 'bfront#'"),
])
def test_a_colon_alone_and_malformed_keywords_and_names(source, message):
    assert error_of(source) == f"f.bt:{message}"


def test_the_tokens_of_a_line_end_with_an_empty_end_of_file_token():
    from btlang.parser.tokenizer import Token, tokenize

    assert tokenize("(prob 0.5 :key 3) ; c\n") == [
        Token("(", "(", 0), Token("name", "prob", 1), Token("number", "0.5", 6), Token("keyword", ":key", 10),
        Token("number", "3", 15), Token(")", ")", 16), Token("end of file", "", 22),
    ]


@pytest.mark.parametrize(("source", "line"), [
    ("(seq bfront\r\n  frob)", 2),
    ("(seq bfront\r  frob)", 2),
    ("; a comment\r(seq bfront\r\n  frob)\r\n", 3),  # a lone CR ends a comment
])
def test_crlf_and_lone_cr_line_ends_count_as_one_line_end(source, line):
    assert error_of(source) == f"f.bt:{line}:3: error: unknown node or define 'frob'"


def test_parse_program_without_a_file_name_names_input():
    from btlang.parser import parse_program

    with pytest.raises(ParseError) as err:
        parse_program("(seq bfront success)\n)")
    assert str(err.value) == "<input>:2:1: error: unexpected ')' with no matching '('"
