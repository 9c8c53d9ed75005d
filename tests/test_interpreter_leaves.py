"""Actions, queries, avoiding and constants on one robot's blackboard; register
saturation; randomness; and properties over random trees and sensor histories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings

from btlang.ast import Node, assign_keys
from btlang.config import DEFAULT_CONTROLLER
from btlang.interpreter import Interpreter, Sensors, TickResult
from btlang.nodes import FAILURE, NODES, RUNNING, SUCCESS
from btlang.parser import parse, to_text
from btlang.rng import NODE_CHANNEL_BASE, rand01
from btlang.testing import sensor_histories, trees

f32 = np.float32


def vec(x: float, y: float) -> tuple[np.float32, np.float32]:
    return f32(x), f32(y)


def tick(text: str, sensors: Sensors | None = None, ticks: int = 1, seed: int = 0) -> TickResult:
    interp = Interpreter(parse(text))
    state = interp.new_state()
    result = None
    for t in range(ticks):
        result = interp.tick(state, sensors or Sensors(), seed=seed, tick=t)
    assert result is not None
    return result


def test_every_node_kind_in_the_table_ticks():
    """The interpreter raises for a kind it has no semantics for: tick one of each, with every
    argument kind filled and success children, for several ticks (memory nodes resume)."""
    vals = {"W": "vgoal", "V": "vblue", "X": "vgoal.y", "S": "vblue.x", "K": 1.0, "A": 30.0, "P": 0.5, "N": 2}
    for kind in NODES.values():
        args = (*(vals[a] for a in kind.params), *(Node("success") for _ in range(kind.n_children_min)))
        tree = assign_keys(Node(kind.name, args))
        assert tick(to_text(tree), ticks=3).status in (SUCCESS, FAILURE, RUNNING), kind.name


def test_movcv_writes_a_polar_constant():
    r = tick("(movcv vgoal 2 90)")
    assert r.status == SUCCESS and r.regs["vgoal"] == (0.0, 2.0)
    r = tick("(movcv vscr 1 39)")
    assert r.regs["vscr"] == (f32(math.cos(math.radians(39))), f32(math.sin(math.radians(39))))
    assert r.regs["vgoal"] == (0.0, 0.0)


def test_movv_copies_a_register():
    r = tick("(movv vscr vattr)", Sensors(vattr=vec(0.25, -3)))
    assert r.regs["vscr"] == vec(0.25, -3)


def test_mulas_accumulates_across_ticks():
    r = tick("(mulas vgoal vup 0.5)", Sensors(vup=vec(1, -2)), ticks=3)
    assert r.regs["vgoal"] == (1.5, -3.0)


def test_rotav_by_a_right_angle_is_an_exact_swap():
    r = tick("(rotav vgoal vblue 90)", Sensors(vblue=vec(1, 2)))
    assert r.regs["vgoal"] == (-2.0, 1.0)
    r = tick("(rotav vgoal vblue -180)", Sensors(vblue=vec(1, 2)))
    assert r.regs["vgoal"] == (-1.0, -2.0)


def test_addv_adds_two_registers():
    r = tick("(addv vscr vblue vup)", Sensors(vblue=vec(1, 2), vup=vec(0.5, -4)))
    assert r.regs["vscr"] == (1.5, -2.0)


def test_register_writes_saturate_at_one_million():
    r = tick("(mulas vgoal vup 1000)", Sensors(vup=vec(800, -800)), ticks=1)
    assert r.regs["vgoal"] == (800000.0, -800000.0)
    r = tick("(mulas vgoal vup 1000)", Sensors(vup=vec(800, -800)), ticks=5)
    assert r.regs["vgoal"] == (1e6, -1e6)
    r = tick("(addv vscr vattr vattr)", Sensors(vattr=vec(9e5, -9e5)))
    assert r.regs["vscr"] == (1e6, -1e6)


def test_writable_registers_persist_and_start_at_zero():
    r = tick("(seq (mulas vscr vup 1) (movv vgoal vscr))", Sensors(vup=vec(1, 0)), ticks=4)
    assert r.regs == {"vgoal": (4.0, 0.0), "vscr": (4.0, 0.0)}


@pytest.mark.parametrize(
    ("v", "angle", "status"),
    [
        ((0, 0), 180, FAILURE),  # zero vector has no angle
        ((1, 0), 0, FAILURE),  # 0 < 0 is false
        ((1, 0), 0.001, SUCCESS),
        ((-1, 0), 180, FAILURE),  # angle 180 is not < 180
        ((-1, -0.0), 180, FAILURE),  # signed zero ignored: still 180
        ((-1, -1e-3), 180, SUCCESS),  # just below -180 wraps to about -179.94
        ((0, -1), -89.99, SUCCESS),
        ((0, 1), 90, FAILURE),
    ],
)
def test_ifanglt(v, angle, status):
    assert tick(f"(ifanglt vattr {angle})", Sensors(vattr=vec(*v))).status == status


@pytest.mark.parametrize(
    ("v", "k", "status"),
    [
        ((0.3, 0.4), 0.5, FAILURE),
        ((0.3, 0.4), 0.5000001, SUCCESS),
        ((0, 0), 0, FAILURE),
        ((0, 0), 1e-9, SUCCESS),
    ],
)
def test_iflenlt(v, k, status):
    assert tick(f"(iflenlt vattr {k})", Sensors(vattr=vec(*v))).status == status


def test_bfront_needs_blue_straight_ahead():
    assert tick("bfront", Sensors(vblue=vec(1, 0))).status == SUCCESS
    assert tick("bfront", Sensors(vblue=vec(0.99, 0.01))).status == FAILURE
    assert tick("bfront", Sensors(vblue=vec(0, 0))).status == FAILURE
    assert tick("bfront", Sensors(vblue=vec(-1, 0))).status == FAILURE


def test_bleft_and_bright_read_the_camera_thirds():
    assert tick("bleft", Sensors(blue=(True, False, False))).status == SUCCESS
    assert tick("bleft", Sensors(blue=(False, True, True))).status == FAILURE
    assert tick("bright", Sensors(blue=(False, False, True))).status == SUCCESS
    assert tick("bright", Sensors(blue=(True, True, False))).status == FAILURE


def test_constants():
    assert [tick(c).status for c in ("success", "failure", "running")] == [SUCCESS, FAILURE, RUNNING]


def test_avoiding_fires_above_the_threshold_and_points_away_from_obstacles():
    prox = (f32(0.5),) + (f32(0.0),) * 7
    r = tick("(sel avoiding (movcv vgoal 1 0))", Sensors(prox=prox, vprox=vec(0.3, -0.2)))
    assert (r.status, r.regs["vgoal"], r.acting) == (RUNNING, (-0.3, 0.2), 1)


def test_avoiding_at_exactly_the_threshold_does_not_fire():
    threshold = f32(DEFAULT_CONTROLLER.avoid_threshold)
    prox = (f32(0.0),) * 7 + (threshold,)
    r = tick("(sel avoiding (movcv vgoal 1 0))", Sensors(prox=prox, vprox=vec(0.1, 0)))
    assert (r.status, r.regs["vgoal"], r.acting) == (SUCCESS, (1.0, 0.0), 2)
    prox = (f32(0.0),) * 7 + (np.nextafter(threshold, f32(1)),)
    assert tick("avoiding", Sensors(prox=prox)).status == RUNNING


def test_acting_is_the_last_node_that_wrote_vgoal():
    r = tick("(seq (movcv vgoal 1 0) (movcv vscr 1 0) (mulas vgoal vscr 1) (movv vscr vgoal))")
    assert r.acting == 3
    assert tick("(movcv vscr 1 0)").acting == -1


def test_prob_draws_from_its_key_channel():
    seed, p = 7, 0.3
    interp = Interpreter(parse("(prob 0.3 :key 5)"))
    state = interp.new_state()
    for t in range(200):
        status = interp.tick(state, Sensors(), seed=seed, sim=2, robot=3, tick=t).status
        expected = rand01(seed, 2, 3, t, NODE_CHANNEL_BASE + 5) < f32(p)
        assert status == (SUCCESS if expected else FAILURE)


def test_prob_zero_and_one_are_certain_and_half_is_fair():
    assert {tick("(prob 0)", ticks=1, seed=s).status for s in range(300)} == {FAILURE}
    assert {tick("(prob 1)", ticks=1, seed=s).status for s in range(300)} == {SUCCESS}
    wins = sum(tick("(prob 0.5)", seed=s).status == SUCCESS for s in range(2000))
    assert 900 < wins < 1100


def test_two_keys_give_independent_draws():
    a = [tick("(prob 0.5 :key 1)", seed=s).status for s in range(400)]
    b = [tick("(prob 0.5 :key 2)", seed=s).status for s in range(400)]
    assert a != b and 150 < sum(x == y for x, y in zip(a, b, strict=True)) < 250


def test_ifprob_scales_with_the_vector_length():
    zero = [tick("(ifprob vattr 5)", Sensors(vattr=vec(0, 0)), seed=s).status for s in range(200)]
    sure = [tick("(ifprob vattr 5)", Sensors(vattr=vec(0.2, 0)), seed=s).status for s in range(200)]
    assert set(zero) == {FAILURE} and set(sure) == {SUCCESS}
    quarter = Sensors(vattr=vec(0, 0.25))
    half = sum(tick("(ifprob vattr 2)", quarter, seed=s).status == SUCCESS for s in range(2000))
    assert 900 < half < 1100


@settings(max_examples=60, deadline=None)
@given(trees(max_leaves=16), sensor_histories(max_ticks=8))
def test_any_tree_on_any_inputs_gives_valid_outputs(tree, history):
    interp = Interpreter(tree)
    state, twin = interp.new_state(), interp.new_state()
    n_nodes = len(interp.flat)
    vmax = f32(DEFAULT_CONTROLLER.v_max)
    for t, sensors in enumerate(history):
        r = interp.tick(state, sensors, seed=3, tick=t)
        again = Interpreter(tree).tick(twin, sensors, seed=3, tick=t)
        assert (r.status, r.left, r.right, r.regs, r.acting) == (
            again.status, again.left, again.right, again.regs, again.acting
        )
        assert r.status in (SUCCESS, FAILURE, RUNNING)
        assert -vmax <= r.left <= vmax and -vmax <= r.right <= vmax
        for x, y in r.regs.values():
            assert abs(x) <= 1e6 and abs(y) <= 1e6
        assert r.acting == -1 or (0 <= r.acting < n_nodes and interp.flat[r.acting].node.op in WRITERS)


WRITERS = {"movcv", "movv", "mulas", "rotav", "addv", "maddc", "avoiding"}
