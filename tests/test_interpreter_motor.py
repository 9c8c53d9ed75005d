"""The motor law (docs/language.md) at its edge angles and for tiny goal vectors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.config import DEFAULT_CONTROLLER, ControllerConfig
from btlang.interpreter import motor_law

f32 = np.float32
VMAX = f32(DEFAULT_CONTROLLER.v_max)


def law(x: float, y: float, cfg: ControllerConfig = DEFAULT_CONTROLLER):
    return motor_law((f32(x), f32(y)), cfg)


@pytest.mark.parametrize(
    ("goal", "wheels"),
    [
        ((1, 0), (VMAX, VMAX)),  # straight ahead: full speed
        ((0, 1), (-VMAX, VMAX)),  # 90 degrees left: spin left in place
        ((0, -1), (VMAX, -VMAX)),  # 90 degrees right: spin right in place
        ((-1, 0), (-VMAX, VMAX)),  # behind: turn = clamp(2) = 1, spin left
        ((-1, -0.0), (-VMAX, VMAX)),  # signed zero ignored: still +180
        ((-1, -1e-6), (VMAX, -VMAX)),  # just right of behind: spin right
        ((5, 0), (VMAX, VMAX)),  # only the direction matters
    ],
)
def test_edge_angles(goal, wheels):
    assert law(*goal) == wheels


def test_forty_five_degrees_turns_while_driving():
    left, right = law(1, 1)
    forward = f32(1 / f32(math.sqrt(2)))
    assert right == VMAX  # forward + turn > 1 is clamped
    assert abs(left - VMAX * (forward - f32(0.5))) < 1e-6


def test_tiny_vectors_stop_the_robot():
    assert law(0, 0) == (0.0, 0.0)
    assert law(9e-7, 0) == (0.0, 0.0)  # below goal_eps
    assert law(1e-30, 1e-30) == (0.0, 0.0)  # squares underflow
    assert law(2e-6, 0) == (VMAX, VMAX)  # above goal_eps: full speed ahead


def test_goal_eps_and_vmax_come_from_the_config():
    cfg = ControllerConfig(v_max=0.5, goal_eps=0.1)
    assert law(0.05, 0, cfg) == (0.0, 0.0)
    assert law(0.2, 0, cfg) == (f32(0.5), f32(0.5))


# btlang.f32math documents atan2's error as below 2e-6 rad; through turn = 2*phi/pi that moves a
# wheel by at most 0.13 * 2/pi * 2e-6 = 1.7e-7, plus a few float32 roundings of values below 1.
WHEEL_TOL = float(VMAX) * (2 / math.pi) * 2e-6 + 4 * 2.0**-24


@settings(max_examples=300, deadline=None)
@given(st.floats(-180, 180))
def test_wheels_follow_the_law_at_any_angle(deg: float):
    r = math.radians(deg)
    x, y = f32(math.cos(r)), f32(math.sin(r))
    left, right = motor_law((x, y))
    phi = math.atan2(float(y), float(x))  # an oracle independent of btlang's polynomial atan2
    forward = max(0.0, float(x) / math.hypot(float(x), float(y)))
    turn = min(max(2 * phi / math.pi, -1.0), 1.0)
    clamp = lambda v: min(max(v, -1.0), 1.0)  # noqa: E731
    assert abs(float(left) - 0.13 * clamp(forward - turn)) < WHEEL_TOL
    assert abs(float(right) - 0.13 * clamp(forward + turn)) < WHEEL_TOL
    assert -VMAX <= left <= VMAX and -VMAX <= right <= VMAX
    if abs(deg) < 90:
        assert left + right > 0  # drives forward while turning toward the goal
    if 0 < deg < 180:
        assert right >= left  # goal on the left: turn left
