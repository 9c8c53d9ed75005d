"""What the parser builds: bare and parenthesised leaves, typed arguments,
defines expanded where used, randomness keys kept or assigned in preorder."""

from __future__ import annotations

from btlang.ast import make, node_count
from btlang.parser import parse, parse_program


def test_bare_and_parenthesised_leaves_are_the_same_node():
    assert parse("(sel avoiding success)") == parse("(sel (avoiding) (success))")


def test_arguments_are_typed_by_the_node_table():
    tree = parse("(seq (movcv vgoal 1 39) (repeat 3 (mulas vgoal vblue 12.3)))")
    movcv, repeat = tree.children
    assert movcv.args == ("vgoal", 1.0, 39.0)
    assert isinstance(repeat.args[0], int) and repeat.args[0] == 3
    assert repeat.children == (make("mulas", "vgoal", "vblue", 12.3),)


def test_defines_are_expanded_and_kept_in_file_order():
    program = parse_program(
        "(define go (movcv vgoal 1 0))\n(define seek (seq bfront go))\n(sel avoiding seek go)"
    )
    go = make("movcv", "vgoal", 1.0, 0.0)
    seek = make("seq", make("bfront"), go)
    assert program.defines == (("go", go), ("seek", seek))
    assert program.root == make("sel", make("avoiding"), seek, go)
    assert node_count(program.root) == 6  # defines count once per use


def test_a_define_may_be_written_in_parentheses():
    assert parse("(define go (movcv vgoal 1 0))\n(sel avoiding (go))") == parse(
        "(sel avoiding (movcv vgoal 1 0))"
    )


def test_comments_and_whitespace_are_free():
    assert parse("; c\n(sel;x\n avoiding ; y\n\tsuccess) ; z") == parse("(sel avoiding success)")


def test_explicit_keys_are_kept():
    tree = parse("(sel (prob 0.5 :key 9) (ifprob vattr 2 :key 4))")
    assert [c.key for c in tree.children] == [9, 4]


def test_missing_keys_are_the_smallest_unused_in_preorder():
    tree = parse("(sel (prob 0.5) (prob 0.5 :key 1) (seq (prob 0.2) (ifprob vattr 2)))")
    a, b, s = tree.children
    assert (a.key, b.key, s.children[0].key, s.children[1].key) == (2, 1, 3, 4)


def test_keys_in_defines_come_first_and_are_shared_by_every_use():
    program = parse_program("(define coin (prob 0.5))\n(sel (prob 0.1) coin (invert coin))")
    (_, coin), = program.defines
    first, second, third = program.root.children
    assert coin.key == 1 and second == coin and third.children[0] == coin
    assert first.key == 2


def test_a_key_written_later_in_the_file_is_not_given_twice():
    tree = parse("(sel (prob 0.5) (prob 0.5 :key 1))")
    assert [c.key for c in tree.children] == [2, 1]


def test_signed_numbers_and_exponents():
    tree = parse("(seq (movcv vgoal +2.5E+1 -90) (movcv vscr 1e-3 .5) (mulas vgoal vup -0))")
    assert tree.children[0].args[1:] == (25.0, -90.0)
    assert tree.children[1].args[1:] == (0.001, 0.5)
    assert str(tree.children[2].args[2]) == "-0.0"
