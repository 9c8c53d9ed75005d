"""Taichi twins of ``btlang.f32math`` and ``btlang.rng`` (code generation stage).

Every generated kernel (bytecode interpreter, specialised trees, physics) uses
these ``ti.func``s, so Taichi computes exactly what the reference interpreter
computes in numpy float32: the same polynomial ``atan2``, the same saturation,
the same ``max``/``min`` tie rules as Python's builtins, and the same PCG hash.
``tests/test_codegen_lib.py`` checks them bit for bit against numpy.

Import this module only after ``ti.init`` (``runtime.taichi_env.ensure_init``).
"""

import taichi as ti

from btlang import f32math as fm

PI = float(fm.PI)
HALF_PI = float(fm.HALF_PI)
RAD_TO_DEG = float(fm.RAD_TO_DEG)
REG_LIMIT = float(fm.REG_LIMIT)
A0, A1, A2, A3, A4, A5 = (float(c) for c in fm.ATAN_COEFFS)
TWO_OVER_PI = float(fm.TWO_OVER_PI)
P0, P1, P2 = (float(c) for c in fm.HALF_PI_PARTS)
S0, S1, S2 = (float(c) for c in fm.SIN_COEFFS)
C0, C1, C2 = (float(c) for c in fm.COS_COEFFS)


@ti.func
def pcg(v: ti.u32) -> ti.u32:
    state = v * ti.u32(747796405) + ti.u32(2891336453)
    word = ((state >> ((state >> ti.u32(28)) + ti.u32(4))) ^ state) * ti.u32(277803737)
    return (word >> ti.u32(22)) ^ word


@ti.func
def hash_key(seed: ti.u32, sim: ti.u32, robot: ti.u32, tick: ti.u32, channel: ti.u32) -> ti.u32:
    h = pcg(channel)
    h = pcg(tick + h)
    h = pcg(robot + h)
    h = pcg(sim + h)
    return pcg(seed + h)


@ti.func
def rand01(seed: ti.u32, sim: ti.u32, robot: ti.u32, tick: ti.u32, channel: ti.u32) -> ti.f32:
    """A float32 in [0, 1) with 24 random bits, as ``btlang.rng.rand01``."""
    h = hash_key(seed, sim, robot, tick, channel)
    return ti.cast(h >> ti.u32(8), ti.f32) * ti.f32(1.0 / 16777216.0)


@ti.func
def py_max(a: ti.f32, b: ti.f32) -> ti.f32:
    """Python's ``max(a, b)``: ``a`` unless ``b > a`` (keeps the sign of zero)."""
    r = a
    if b > a:
        r = b
    return r


@ti.func
def py_min(a: ti.f32, b: ti.f32) -> ti.f32:
    """Python's ``min(a, b)``: ``a`` unless ``b < a``."""
    r = a
    if b < a:
        r = b
    return r


@ti.func
def clamp(v: ti.f32, lo: ti.f32, hi: ti.f32) -> ti.f32:
    return py_min(py_max(v, lo), hi)


@ti.func
def sat(v: ti.f32) -> ti.f32:
    return py_min(py_max(v, ti.f32(-REG_LIMIT)), ti.f32(REG_LIMIT))


@ti.func
def norm(x: ti.f32, y: ti.f32) -> ti.f32:
    return ti.sqrt(x * x + y * y)


@ti.func
def atan2(y: ti.f32, x: ti.f32) -> ti.f32:
    """``f32math.atan2``: the fixed polynomial, in (-pi, pi], atan2(0, 0) = 0."""
    ax = ti.abs(x)
    ay = ti.abs(y)
    mx = py_max(ax, ay)
    mn = py_min(ax, ay)
    r = ti.f32(0.0)
    if mx != 0.0:
        a = mn / mx
        s = a * a
        p = ti.f32(A0)
        p = p * s + ti.f32(A1)
        p = p * s + ti.f32(A2)
        p = p * s + ti.f32(A3)
        p = p * s + ti.f32(A4)
        p = p * s + ti.f32(A5)
        r = p * a
        if ay > ax:
            r = ti.f32(HALF_PI) - r
        if x < 0.0:
            r = ti.f32(PI) - r
        if y < 0.0:
            r = -r
    return r


@ti.func
def angle_deg(x: ti.f32, y: ti.f32) -> ti.f32:
    return atan2(y, x) * ti.f32(RAD_TO_DEG)


@ti.func
def cos_sin(theta: ti.f32):
    """``f32math.cos_sin``: (cos, sin) of an angle in radians from float32 operations only."""
    k = ti.floor(theta * ti.f32(TWO_OVER_PI) + ti.f32(0.5))  # nearest multiple of pi/2, ties up
    r = theta - k * ti.f32(P0)
    r = r - k * ti.f32(P1)
    r = r - k * ti.f32(P2)
    z = r * r
    ps = ti.f32(S0)
    ps = ps * z + ti.f32(S1)
    ps = ps * z + ti.f32(S2)
    sn = ps * z * r + r
    pc = ti.f32(C0)
    pc = pc * z + ti.f32(C1)
    pc = pc * z + ti.f32(C2)
    cs = pc * z * z - ti.f32(0.5) * z + ti.f32(1.0)
    q = ti.cast(k, ti.i32) & 3
    c = cs
    s = sn
    if q == 1:
        c = -sn
        s = cs
    elif q == 2:
        c = -cs
        s = -sn
    elif q == 3:
        c = sn
        s = -cs
    return ti.Vector([c, s], ti.f32)
