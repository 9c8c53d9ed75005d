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
- ``cos_sin``: each of cos and sin within 1e-7 absolute of the exact value for |theta| <= 2 pi
  (measured 7.7e-8 over 620 000 angles; more as |theta| grows, since the reduction subtracts
  float32 multiples of pi/2). The physics turns headings and wheel arcs with it instead of
  each backend's own sin and cos (Vulkan lets a driver's err by up to 2**-11).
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

# cos_sin: theta - k pi/2 in three float32 parts (Cody-Waite: k * part is exact for |k| < 2**10), then
# sin and cos on [-pi/4, pi/4] as odd and even polynomials in r*r (Cephes' sinf/cosf coefficients)
TWO_OVER_PI = f32(0.636619772367581)
HALF_PI_PARTS = (f32(1.5703125), f32(4.837512969970703125e-4), f32(7.54978995489188216e-8))
SIN_COEFFS = tuple(f32(c) for c in (-1.9515295891e-4, 8.3321608736e-3, -1.6666654611e-1))
COS_COEFFS = tuple(f32(c) for c in (2.443315711809948e-5, -1.388731625493765e-3, 4.166664568298827e-2))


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


def cos_sin(theta: np.float32) -> tuple[np.float32, np.float32]:
    """cos and sin of an angle in radians, from float32 operations only."""
    t = f32(theta)
    fk = f32(np.floor(f32(f32(t * TWO_OVER_PI) + f32(0.5))))  # nearest multiple of pi/2, ties up
    k = int(fk)
    r = f32(t - f32(fk * HALF_PI_PARTS[0]))
    r = f32(r - f32(fk * HALF_PI_PARTS[1]))
    r = f32(r - f32(fk * HALF_PI_PARTS[2]))
    z = f32(r * r)
    ps = SIN_COEFFS[0]
    for c in SIN_COEFFS[1:]:
        ps = f32(f32(ps * z) + c)
    sn = f32(f32(f32(ps * z) * r) + r)
    pc = COS_COEFFS[0]
    for c in COS_COEFFS[1:]:
        pc = f32(f32(pc * z) + c)
    cs = f32(f32(f32(f32(pc * z) * z) - f32(f32(0.5) * z)) + f32(1.0))
    q = k & 3
    if q == 0:
        return cs, sn
    if q == 1:
        return f32(-sn), cs
    if q == 2:
        return f32(-cs), f32(-sn)
    return sn, f32(-cs)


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
