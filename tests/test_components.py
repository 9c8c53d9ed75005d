# ruff: noqa: E501  (the error-message table reads best one case per line)
"""Register components (kinds X and S), the constant register vfwd and the node maddc
through every stage the node table drives: table, parser and printer, reference
interpreter (against float32 arithmetic written out here), bytecode encoding, the
simulator template's register constants, the random-tree generator and the genetic
operators."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import find, given, settings
from hypothesis import strategies as st

from btlang.ast import Node, iter_preorder, make
from btlang.codegen import bytecode
from btlang.gp import check_tree, mutate_params, ramped_half_and_half
from btlang.interpreter import Interpreter, Sensors
from btlang.nodes import (
    CONSTANT_REGISTERS,
    NODES,
    READABLE_COMPONENTS,
    REGISTERS,
    SENSOR_REGISTERS,
    WRITABLE_COMPONENTS,
    ZERO_COMPONENTS,
    split_component,
)
from btlang.parser import parse, to_text
from btlang.testing import trees

f32 = np.float32
TEMPLATE = Path(__file__).parent.parent / "runtime" / "world_template.py"
LIMIT = f32(1e6)
finite32 = st.floats(-2e6, 2e6, allow_nan=False, allow_infinity=False, width=32)
small32 = st.floats(-50, 50, allow_nan=False, allow_infinity=False, width=32)


# -- the table -----------------------------------------------------------------
def test_vfwd_is_a_constant_register_after_vzero():
    names = list(REGISTERS)
    assert names[:7] == ["vgoal", "vscr", "vblue", "vup", "vattr", "vprox", "vzero"]  # indices kept
    assert names[7] == "vfwd" and REGISTERS["vfwd"].index == 7
    assert not REGISTERS["vfwd"].writable and REGISTERS["vfwd"].value == (1.0, 0.0)
    assert CONSTANT_REGISTERS == ("vzero", "vfwd")
    assert SENSOR_REGISTERS == ("vblue", "vup", "vattr", "vprox")


def test_component_names():
    assert WRITABLE_COMPONENTS == ("vgoal.x", "vgoal.y", "vscr.x", "vscr.y")
    assert len(READABLE_COMPONENTS) == 16 and "vfwd.x" in READABLE_COMPONENTS
    assert set(ZERO_COMPONENTS) == {"vzero.x", "vzero.y", "vfwd.y"}
    assert split_component("vprox.y") == ("vprox", 1)
    for bad in ("vprox", "vprox.z", "vblu.x", "vgoal.x.y", ".x"):
        with pytest.raises(ValueError):
            split_component(bad)


def test_maddc_row():
    k = NODES["maddc"]
    assert k.signature == ("X", "S", "S", "K") and k.group == "action" and k.writes and k.is_leaf


# -- parser and printer ----------------------------------------------------------
def test_components_parse_and_print_back():
    text = "(seq (maddc vscr.y vfwd.x vzero.y -0) (maddc vgoal.x vscr.y vattr.y 1e-3))"
    tree = parse(text)
    assert tree.children[0].args == ("vscr.y", "vfwd.x", "vzero.y", -0.0)
    assert to_text(tree) == "(seq (maddc vscr.y vfwd.x vzero.y -0) (maddc vgoal.x vscr.y vattr.y 0.001))"
    assert parse(to_text(tree)) == tree
    assert parse("(iflenlt vfwd 2)").args == ("vfwd", 2.0)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("(maddc vgoal.x vblu.y vup.x 1)", "found 'vblu.y', a component of unknown register 'vblu' (did you mean 'vblue'?)"),
        ("(maddc vgoal.x vblue.z vup.x 1)", "found 'vblue.z': a component is '.x' or '.y'"),
        ("(maddc vgoal.x vblue.xy vup.x 1)", "found 'vblue.xy': a component is '.x' or '.y'"),
        ("(maddc vfwd.x vblue.y vup.x 1)", "must be a writable component (vgoal.x, vgoal.y, vscr.x, vscr.y), "
                                           "found read-only component 'vfwd.x'"),
        ("(maddc vgoal vblue.y vup.x 1)", "found register 'vgoal' (write 'vgoal.x' or 'vgoal.y' for one component)"),
        ("(maddc vblue vblue.y vup.x 1)", "found read-only register 'vblue'"),
        ("(maddc vgoal.x vblue.y vup 1)", "argument 3 of 'maddc' must be a component"),
        ("(maddc vgoal.x vblue.y 2 1)", "found number '2'"),
        ("(maddc vgoal.x vblue.y vup.x vup.y)", "argument 4 of 'maddc' must be a number, found component 'vup.y'"),
        ("(maddc vgoal.x vblue.y vup.x 1001)", "must be a number in [-1000, 1000], found 1001"),
        ("(movv vscr vfwd.x)", "found component 'vfwd.x' (this argument takes a whole register)"),
        ("(movv vgoal.y vfwd)", "must be a writable register (vgoal, vscr), found component 'vgoal.y'"),
        ("(movv vfwd vup)", "found read-only register 'vfwd'"),
        ("(seq vgoal.x bfront)", "expected a tree, found component 'vgoal.x'"),
        ("(define vscr.y success)\nsuccess", "cannot define 'vscr.y': it is a register component"),
        ("(maddc vgoal.x vblue.y vup.x)", "'maddc' expects 4 arguments (X S S K), found 3"),
    ],
)
def test_component_errors(text, fragment):
    from btlang.errors import ParseError

    with pytest.raises(ParseError) as err:
        parse(text, "f.bt")
    assert fragment in str(err.value)


# -- reference interpreter -------------------------------------------------------
def _sensors(blue, up, attr, prox) -> Sensors:
    return Sensors(vblue=blue, vup=up, vattr=attr, vprox=prox)


vec32 = st.tuples(finite32, finite32).map(lambda v: (f32(v[0]), f32(v[1])))
SENSOR_VECS = st.tuples(vec32, vec32, vec32, vec32)


def _value(name: str, regs: dict, sens: Sensors) -> np.float32:
    reg, i = name.split(".")
    j = "xy".index(i)
    if reg in regs:
        return regs[reg][j]
    if reg == "vzero":
        return f32(0.0)
    if reg == "vfwd":
        return f32(1.0) if j == 0 else f32(0.0)
    return getattr(sens, reg)[j]


@settings(max_examples=200, deadline=None)
@given(
    x=st.sampled_from(WRITABLE_COMPONENTS),
    s1=st.sampled_from(READABLE_COMPONENTS),
    s2=st.sampled_from(READABLE_COMPONENTS),
    k=st.one_of(st.sampled_from([0.0, -0.0, 1.0, -20.7, 6.55, 1000.0]), st.floats(-1000, 1000)),
    start=st.tuples(vec32, vec32),
    vecs=SENSOR_VECS,
)
def test_maddc_is_product_then_sum_saturated_and_keeps_the_other_component(x, s1, s2, k, start, vecs):
    sens = _sensors(*vecs)
    interp = Interpreter(parse(f"(maddc {x} {s1} {s2} {k!r})"))
    state = interp.new_state()
    state.regs = {"vgoal": tuple(np.clip(start[0], -LIMIT, LIMIT)), "vscr": tuple(np.clip(start[1], -LIMIT, LIMIT))}
    before = dict(state.regs)
    r = interp.tick(state, sens)
    prod = np.multiply(f32(k), _value(s2, before, sens), dtype=np.float32)
    want = np.clip(np.add(_value(s1, before, sens), prod, dtype=np.float32), -LIMIT, LIMIT)
    reg, comp = x.split(".")
    j = "xy".index(comp)
    assert r.status == 0
    assert r.regs[reg][j] == want
    assert r.regs[reg][1 - j] == before[reg][1 - j]  # bit for bit: the other component untouched
    assert np.signbit(r.regs[reg][1 - j]) == np.signbit(before[reg][1 - j])
    other = "vscr" if reg == "vgoal" else "vgoal"
    assert r.regs[other] == before[other]
    assert r.acting == (0 if reg == "vgoal" else -1)


def test_maddc_saturates_and_a_vgoal_component_write_acts():
    text = "(seq (movcv vgoal 1 90) (maddc vgoal.x vfwd.x vup.x 1000) (maddc vscr.y vzero.x vfwd.x -1))"
    r = Interpreter(parse(text))
    out = r.tick(r.new_state(), Sensors(vup=(f32(5000.0), f32(0.0))))
    assert out.regs["vgoal"] == (LIMIT, f32(1.0))  # 1 + 1000*5000 saturates; y kept from movcv
    assert out.regs["vscr"] == (f32(0.0), f32(-1.0))
    assert out.acting == 2  # the maddc writing vgoal.x, not the vscr one after it


def test_vfwd_reads_as_straight_ahead():
    r = Interpreter(parse("(seq (movv vgoal vfwd) (rotav vscr vfwd 90))"))
    out = r.tick(r.new_state(), Sensors())
    assert out.regs["vgoal"] == (1.0, 0.0) and out.regs["vscr"] == (0.0, 1.0)
    assert (out.left, out.right) == (f32(0.13), f32(0.13))
    for text, status in (("(ifanglt vfwd 0.5)", 0), ("(ifanglt vfwd 0)", 1), ("(iflenlt vfwd 1)", 1),
                         ("(iflenlt vfwd 1.0000001)", 0)):
        interp = Interpreter(parse(text))
        assert interp.tick(interp.new_state(), Sensors()).status == status, text


# -- bytecode encoding and the simulator's register constants ----------------------
def test_bytecode_encodes_components_as_register_and_component_bits():
    code, arg, num, _ = bytecode._encode(parse("(maddc vgoal.y vblue.x vup.y 2)"), 8, 4)
    assert code[0, 0] == NODES["maddc"].opcode
    assert list(arg[0]) == [0, 2, 3, 0b101]
    assert list(num[0]) == [2.0, 0.0, 0.0]
    _, arg, num, _ = bytecode._encode(parse("(maddc vscr.x vfwd.y vscr.y -0.5)"), 8, 4)
    assert list(arg[0]) == [1, 7, 1, 0b110] and num[0, 0] == f32(-0.5)
    _, arg, _, _ = bytecode._encode(parse("(addv vscr vfwd vzero)"), 8, 4)
    assert list(arg[0]) == [1, 7, 6, 0]


def test_world_module_register_constants_come_from_the_table():
    """The template reads registers by index: writable ones first, then sensors, then vzero and vfwd
    (``read_reg``); the generated CONSTANTS give it the node table's indices, never copies."""
    from runtime.config import SimConfig
    from runtime.world import constants

    consts = constants(SimConfig(), 4, 4)
    writable = [r for r in REGISTERS.values() if r.writable]
    assert [r.index for r in writable] == list(range(consts["N_WREG"]))
    assert [REGISTERS[n].index for n in SENSOR_REGISTERS] == list(
        range(consts["N_WREG"], consts["N_WREG"] + consts["N_SENS"]))
    assert consts["VZERO"] == REGISTERS["vzero"].index == consts["N_WREG"] + consts["N_SENS"]
    assert consts["VFWD"] == REGISTERS["vfwd"].index
    text = TEMPLATE.read_text()
    fixed = text[text.index("# ==== END CONSTANTS"):]
    assert not re.search(r"^(N_WREG|N_SENS|VZERO|VFWD|SUCCESS|FAILURE|RUNNING|N_IR) =", fixed, re.M)
    read_reg = text[text.index("def read_reg"): text.index("def write_reg")]
    assert "idx == VFWD" in read_reg and "vec2(1.0, 0.0)" in read_reg


# -- the random-tree generator (used by round-trip, agreement, reducer tests) ----------
def test_the_tree_generator_draws_maddc_components_and_vfwd():
    def has(pred):
        return lambda t: any(pred(n) for n in iter_preorder(t))

    settings_ = settings(max_examples=2000, database=None)
    wanted = has(lambda n: n.op == "maddc" and n.args[0].endswith(".y") and n.args[2].startswith("vfwd"))
    t = find(trees(), wanted, settings=settings_)
    assert check_tree(t) == []
    find(trees(), has(lambda n: n.op == "maddc" and n.args[0].startswith("vscr")), settings=settings_)
    find(trees(), has(lambda n: "vfwd" in n.params), settings=settings_)


# -- genetic operators -------------------------------------------------------------
def test_generation_uses_maddc_with_writable_targets_only():
    pop = ramped_half_and_half(np.random.default_rng(3), 600)
    seen = [n for t in pop for n in iter_preorder(t) if n.op == "maddc"]
    assert len(seen) > 20
    assert {n.args[0] for n in seen} == set(WRITABLE_COMPONENTS)
    assert {n.args[1] for n in seen} | {n.args[2] for n in seen} == set(READABLE_COMPONENTS)
    assert any("vfwd" in n.params for t in pop for n in iter_preorder(t))
    for t in pop:
        assert check_tree(t) == []


def test_parameter_mutation_moves_components_within_their_kind():
    tree = make("maddc", "vgoal.x", "vblue.y", "vup.x", -20.7)
    rng = np.random.default_rng(11)
    xs, s1s = set(), set()
    for _ in range(300):
        m = mutate_params(rng, tree, 1.0)
        assert check_tree(m) == []
        x, s1, s2, k = m.args
        assert x != "vgoal.x" and x in WRITABLE_COMPONENTS
        assert s1 != "vblue.y" and s2 != "vup.x" and s1 in READABLE_COMPONENTS and s2 in READABLE_COMPONENTS
        assert k != -20.7
        xs.add(x)
        s1s.add(s1)
    assert xs == set(WRITABLE_COMPONENTS) - {"vgoal.x"}
    assert s1s == set(READABLE_COMPONENTS) - {"vblue.y"}


@pytest.mark.parametrize(
    "tree, fragment",
    [
        (make("maddc", "vblue.x", "vup.x", "vup.y", 1.0), "expected a writable component"),
        (make("maddc", "vgoal", "vup.x", "vup.y", 1.0), "expected a writable component"),
        (make("maddc", "vgoal.x", "vup", "vup.y", 1.0), "expected a register component"),
        (make("maddc", "vgoal.x", "vup.z", "vup.y", 1.0), "expected a register component"),
        (make("movv", "vgoal", "vup.x"), "expected a register"),
        (make("maddc", "vgoal.x", "vup.x", "vup.y", 2000.0), "outside"),
    ],
)
def test_check_tree_reports_bad_components(tree, fragment):
    problems = check_tree(tree)
    assert any(fragment in p for p in problems), problems


def test_point_mutation_has_no_partner_for_maddc():
    from btlang.gp import mutate_point

    tree = Node("maddc", ("vgoal.x", "vblue.y", "vup.x", 1.0))
    assert mutate_point(np.random.default_rng(0), tree, 1.0) == tree


def test_cos_of_the_paper_angle_is_float32_of_the_double():
    # the oracle the paper-tree tests use for (1, angle C): host-side float32 cos/sin
    interp = Interpreter(parse("(rotav vgoal vfwd 39)"))
    r = interp.tick(interp.new_state(), Sensors())
    assert r.regs["vgoal"] == (f32(math.cos(math.radians(39))), f32(math.sin(math.radians(39))))
