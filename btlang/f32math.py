"""Float32 arithmetic shared, operation for operation, by every backend.

The reference interpreter computes in numpy float32 scalars, and the Taichi
backends in ``ti.f32`` with ``fast_math=False``; both are IEEE-754 single
precision, so sums, products, quotients and square roots agree bit for bit. The
only transcendental a tree needs at run time is an angle, so btlang defines its
own ``atan2`` as a fixed polynomial built from those operations instead of
calling two different libms. Angles given as constants (``movcv``, ``rotav``) are
turned into float32 cos/sin on the host, once.

Error bounds against exact math (measured over dense sweeps; checked by
tests/test_f32math.py):

- ``atan2``: below 2e-6 rad absolute for any finite float32 inputs (measured
  1.96e-6: the polynomial's own error plus float32 rounding).
- ``angle_deg``: below 1.2e-4 degrees (the ``atan2`` error times 180/pi, plus
  rounding).
- ``norm``: relative error below 2 float32 ulps (2**-23; measured 1.84 ulps) while
  the larger square is a normal float32 (hypot >= 1e-18) and no square overflows
  (components below 1.8e19); registers saturate at ``REG_LIMIT``, well inside.
- ``cos_sin_deg``: each of cos and sin within 2**-25 absolute of the exact value
  (half a float32 ulp just below 1: correct rounding to float32); multiples of 90
  degrees exact.
- ``sat`` and ``clamp``: exact (they only compare).

Every function here has a Taichi twin in ``btlang.codegen.taichi_lib``.
"""

from __future__ import annotations

import math

import numpy as np

f32 = np.float32

PI = f32(3.14159265358979)
HALF_PI = f32(1.57079632679490)
RAD_TO_DEG = f32(57.2957795130823)
REG_LIMIT = f32(1.0e6)  # every register write saturates each component to +-REG_LIMIT
# atan(a) on [0, 1] as a * poly(a*a), highest coefficient first
ATAN_COEFFS = tuple(
    f32(c) for c in (-0.01172120, 0.05265332, -0.11643287, 0.19354346, -0.33262347, 0.99997726)
)


def atan2(y: np.float32, x: np.float32) -> np.float32:
    """Angle of (x, y) in radians, in (-pi, pi]; atan2(0, 0) = 0.

    Signed zeros are ignored: (x, -0.0) has the angle of (x, +0.0).
    """
    ax = abs(x)
    ay = abs(y)
    mx = max(ax, ay)
    mn = min(ax, ay)
    if mx == f32(0.0):
        return f32(0.0)
    a = f32(mn / mx)
    s = f32(a * a)
    p = ATAN_COEFFS[0]
    for c in ATAN_COEFFS[1:]:
        p = f32(f32(p * s) + c)
    r = f32(p * a)
    if ay > ax:
        r = f32(HALF_PI - r)
    if x < f32(0.0):
        r = f32(PI - r)
    if y < f32(0.0):
        r = f32(-r)
    return r


def angle_deg(x: np.float32, y: np.float32) -> np.float32:
    return f32(atan2(y, x) * RAD_TO_DEG)


def norm(x: np.float32, y: np.float32) -> np.float32:
    return f32(np.sqrt(f32(f32(x * x) + f32(y * y))))


def sat(v: np.float32) -> np.float32:
    """Saturate a register component to [-REG_LIMIT, REG_LIMIT]."""
    return min(max(f32(v), -REG_LIMIT), REG_LIMIT)


def clamp(v: np.float32, lo: np.float32, hi: np.float32) -> np.float32:
    return min(max(v, lo), hi)


def cos_sin_deg(angle: float) -> tuple[np.float32, np.float32]:
    """Host-side float32 cos and sin of a constant angle in degrees.

    Multiples of 90 degrees are exact (cos 90 is 0, not 6e-17), so rotating by
    a right angle is an exact swap.
    """
    a = float(angle) % 360.0
    exact = {0.0: (1.0, 0.0), 90.0: (0.0, 1.0), 180.0: (-1.0, 0.0), 270.0: (0.0, -1.0)}
    if a in exact:
        c, s = exact[a]
    else:
        r = math.radians(a)
        c, s = math.cos(r), math.sin(r)
    return f32(c), f32(s)
