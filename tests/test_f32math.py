"""btlang.f32math against independent oracles (Python's math, numpy float64) within the
error bounds documented in the module docstring, with a little headroom.

A polynomial coefficient of ``atan2`` nudged so that its error grows 1000x (to ~2e-3 rad)
fails these tests; the bounds below sit within ~1.3x of the measured worst cases.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from btlang.f32math import REG_LIMIT, angle_deg, atan2, clamp, cos_sin, cos_sin_deg, norm, sat

f32 = np.float32

ATAN2_BOUND = 2.5e-6  # documented: below 2e-6 rad
ANGLE_DEG_BOUND = 1.5e-4  # documented: below 1.2e-4 degrees
NORM_REL_BOUND = 3 * 2.0**-24  # documented: below 2 ulps (2**-23)
COS_SIN_BOUND = 2.0**-24  # documented: within 2**-25
RAD_COS_SIN_BOUND = 1.2e-7  # documented: within 1e-7 for |theta| <= 2 pi

# Subnormals excluded: once ti.init has run in the process (other tests), the CPU may flush
# them to zero, and float32 arithmetic on them is not what the bounds are about.
F32 = st.floats(width=32, allow_nan=False, allow_infinity=False, allow_subnormal=False)
UNIT_ANGLES = st.floats(-math.pi, math.pi)
PI_F32 = float(f32(math.pi))
TWO_PI_F32 = float(np.nextafter(f32(2 * math.pi), f32(0)))  # the float32 just inside 2 pi


def oracle_atan2(y: np.float32, x: np.float32) -> float:
    """math.atan2 on the float32 inputs, signed zeros ignored as f32math documents."""
    return math.atan2(float(y) + 0.0, float(x) + 0.0)  # -0.0 + 0.0 == +0.0


@settings(max_examples=2000, deadline=None)
@given(F32, F32)
@example(f32(0.0), f32(0.0))
@example(f32(0.0), f32(-1.0))
@example(f32(-0.0), f32(-1.0))
@example(f32(1.0), f32(1.0))
@example(f32(-0.659271), f32(-0.7519054))  # near the measured worst case
def test_atan2_matches_math_within_bound(y, x):
    got = atan2(f32(y), f32(x))
    assert isinstance(got, np.float32)
    assert abs(float(got) - oracle_atan2(f32(y), f32(x))) <= ATAN2_BOUND, (y, x, got)
    assert -PI_F32 <= got <= PI_F32


@settings(max_examples=2000, deadline=None)
@given(UNIT_ANGLES, st.floats(-30, 30))
def test_atan2_over_the_circle_at_any_scale(theta, log_r):
    """Directions sampled uniformly, at radii from 1e-30 to 1e30 (random float pairs are
    mostly far from the unit circle's hard spots)."""
    r = 10.0**log_r
    x, y = f32(r * math.cos(theta)), f32(r * math.sin(theta))
    assert abs(float(atan2(y, x)) - oracle_atan2(y, x)) <= ATAN2_BOUND, (theta, x, y)


def test_atan2_dense_sweep_of_the_circle():
    """A deterministic sweep, so the bound is checked near its worst case on every run."""
    worst = 0.0
    for i in range(20001):
        theta = -math.pi + 2 * math.pi * i / 20000
        x, y = f32(math.cos(theta)), f32(math.sin(theta))
        worst = max(worst, abs(float(atan2(y, x)) - oracle_atan2(y, x)))
    assert worst <= ATAN2_BOUND
    assert worst > 1e-7  # the oracle really is independent: the polynomial is not exact


@settings(max_examples=1000, deadline=None)
@given(UNIT_ANGLES, st.floats(-12, 6))
def test_angle_deg_matches_math_within_bound(theta, log_r):
    r = 10.0**log_r
    x, y = f32(r * math.cos(theta)), f32(r * math.sin(theta))
    got = angle_deg(x, y)
    assert isinstance(got, np.float32)
    assert abs(float(got) - math.degrees(oracle_atan2(y, x))) <= ANGLE_DEG_BOUND, (theta, x, y)


@settings(max_examples=2000, deadline=None)
@given(F32.filter(lambda v: abs(v) <= 1e19), F32.filter(lambda v: abs(v) <= 1e19))
@example(f32(3.0), f32(4.0))
@example(f32(REG_LIMIT), f32(-REG_LIMIT))
def test_norm_matches_hypot_within_bound(x, y):
    want = math.hypot(float(f32(x)), float(f32(y)))
    got = norm(f32(x), f32(y))
    assert isinstance(got, np.float32)
    if want >= 1e-18:  # the larger square is a normal float32
        assert abs(float(got) - want) <= NORM_REL_BOUND * want, (x, y, got, want)
    else:
        assert float(got) <= 1e-18


@settings(max_examples=2000, deadline=None)
@given(st.floats(-1e5, 1e5))
@example(0.0)
@example(45.0)
@example(-30.0)
@example(359.999)
def test_cos_sin_deg_matches_numpy_within_bound(angle):
    c, s = cos_sin_deg(angle)
    assert isinstance(c, np.float32) and isinstance(s, np.float32)
    rad = np.deg2rad(np.float64(angle))  # numpy's float64 cos/sin, no reduction mod 360
    assert abs(float(c) - float(np.cos(rad))) <= COS_SIN_BOUND, (angle, c)
    assert abs(float(s) - float(np.sin(rad))) <= COS_SIN_BOUND, (angle, s)


@given(st.integers(-40, 40))
def test_cos_sin_deg_is_exact_at_right_angles(k):
    want = {0: (1.0, 0.0), 1: (0.0, 1.0), 2: (-1.0, 0.0), 3: (0.0, -1.0)}[k % 4]
    assert tuple(map(float, cos_sin_deg(90.0 * k))) == want


@given(st.floats(width=32, allow_nan=False))
@example(1e6)
@example(-1e6)
@example(1e6 + 1)
@example(math.inf)
@example(-math.inf)
def test_sat_is_a_clamp_to_the_register_limit(v):
    got = sat(f32(v))
    v32 = float(f32(v))
    assert float(got) == min(max(v32, -1.0e6), 1.0e6)
    assert -REG_LIMIT <= got <= REG_LIMIT


@given(F32, F32, F32)
def test_clamp_is_exact(v, a, b):
    lo, hi = min(a, b), max(a, b)
    got = clamp(f32(v), f32(lo), f32(hi))
    assert float(got) == min(max(float(f32(v)), float(f32(lo))), float(f32(hi)))
    assert lo <= float(got) <= hi


@settings(max_examples=2000)
@given(st.floats(-TWO_PI_F32, TWO_PI_F32, width=32, allow_subnormal=False))
@example(0.0)
@example(float(f32(math.pi / 4)))
@example(float(f32(math.pi)))
@example(float(f32(-math.pi)))
@example(1e-30)
def test_cos_sin_matches_math_within_bound(theta):
    c, s = cos_sin(f32(theta))
    assert isinstance(c, np.float32) and isinstance(s, np.float32)
    assert abs(float(c) - math.cos(theta)) <= RAD_COS_SIN_BOUND, theta
    assert abs(float(s) - math.sin(theta)) <= RAD_COS_SIN_BOUND, theta


def test_cos_sin_dense_sweep_through_every_quadrant():
    thetas = np.linspace(-2 * math.pi, 2 * math.pi, 20001).astype(np.float32)
    worst = max(
        max(abs(float(c) - math.cos(float(t))), abs(float(s) - math.sin(float(t))))
        for t in thetas
        for c, s in [cos_sin(t)]
    )
    assert worst <= RAD_COS_SIN_BOUND
