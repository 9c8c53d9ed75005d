"""Scalar float32 expressions: what a behaviour writes into a register component.

An ``Expr`` is an immutable tree over the tick's inputs (sensor components such as
``vblue.y``, the writable registers as they were at the start of the tick, ``prev.vgoal.x``)
and constants (a tree's numbers, named ``A``, ``B``, ...; the float32 cos and sin of a
constant angle; plain numbers such as the 1 of ``vfwd``). Each operation is one float32
operation, in the reference interpreter's order (``btlang.interpreter``), so evaluating an
expression with ``evaluate`` gives the interpreter's value bit for bit.

The constructors simplify only where the result is exactly the same float32 value for every
input the law admits (all finite): ``x*1 = x``, ``x*0 = 0``, ``x+0 = x``, ``x-0 = x``,
``0-x = -x``, ``-(-x) = x`` (signed zeros are not told apart: every later use of a register,
the motor law and the queries ignore the sign of a zero), and ``sat(x) = x`` where interval
bounds, widened by a relative float32 rounding margin per operation, prove
``|x| <= REG_LIMIT``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from btlang import f32math as fm
from btlang.parser import format_number

f32 = np.float32
LIMIT = float(fm.REG_LIMIT)
_WIDEN = 1e-6  # relative, per operation: more than a float32 rounding (2**-24)

# The range of every input component, over the sensor values a robot can see (docs/explain.md):
# vblue and vup are unit vectors or zero, vprox sums eight readings in [0, 1] times unit vectors,
# vattr (a sum over neighbours) and the registers are bounded only by the register limit.
INPUT_BOUNDS: dict[str, tuple[float, float]] = {
    "vblue": (-1.0, 1.0),
    "vup": (-1.0, 1.0),
    "vprox": (-8.0, 8.0),
    "vattr": (-LIMIT, LIMIT),
    "vgoal": (-LIMIT, LIMIT),
    "vscr": (-LIMIT, LIMIT),
}

# Expression kinds
CONST = "const"  # a number: ``label`` is a parameter name ("B"), "cos C" / "sin C", or "" (plain)
SENSOR = "sensor"  # ``name`` is a sensor component, "vblue.y"
PREV = "prev"  # ``name`` is a writable component at the start of the tick, "vgoal.x"
ADD, SUB, MUL, NEG, SAT = "add", "sub", "mul", "neg", "sat"


@dataclass(frozen=True)
class Expr:
    op: str
    args: tuple[Expr, ...] = ()
    name: str = ""  # SENSOR and PREV: the component; CONST: the parameter ("B") or ""
    value: float = 0.0  # CONST: its float32 value (as a Python float)
    fn: str = ""  # CONST: "" for the number itself, "cos" or "sin" for those of an angle
    text: str = ""  # CONST: the number as written in the tree ("-20.7"), for printing
    lo: float = field(default=0.0, compare=False, repr=False)
    hi: float = field(default=0.0, compare=False, repr=False)

    @property
    def is_const(self) -> bool:
        return self.op == CONST

    @property
    def plain(self) -> bool:
        """A number with no name (a folded constant such as vfwd's 1)."""
        return self.op == CONST and not self.name

    def __repr__(self) -> str:
        return show(self)


def number(value: float | np.float32) -> Expr:
    """A plain float32 number, printed in its shortest float32 form (0.1, not 0.10000000149)."""
    v = float(f32(value))
    text = np.format_float_positional(f32(value), unique=True, trim="-")
    return Expr(CONST, value=v, text=text, lo=v, hi=v)


def param(name: str, value: float, fn: str = "") -> Expr:
    """The tree's number ``value`` named ``name``; with ``fn`` ("cos", "sin"), the host's float32
    cos or sin of that angle in degrees (``f32math.cos_sin_deg``)."""
    if fn:
        c, s = fm.cos_sin_deg(value)
        v = float(c if fn == "cos" else s)
    else:
        v = float(f32(value))
    return Expr(CONST, name=name, value=v, fn=fn, text=format_number(float(value)), lo=v, hi=v)


def sensor(component: str) -> Expr:
    lo, hi = INPUT_BOUNDS[component.split(".")[0]]
    return Expr(SENSOR, name=component, lo=lo, hi=hi)


def prev(component: str) -> Expr:
    lo, hi = INPUT_BOUNDS[component.split(".")[0]]
    return Expr(PREV, name=component, lo=lo, hi=hi)


def _widen(lo: float, hi: float) -> tuple[float, float]:
    m = _WIDEN * max(abs(lo), abs(hi)) + 1e-30
    return lo - m, hi + m


def _zero(e: Expr) -> bool:
    return e.op == CONST and e.value == 0.0 and not e.fn


def _one(e: Expr) -> bool:
    return e.op == CONST and e.value == 1.0 and not e.fn


def add(a: Expr, b: Expr) -> Expr:
    if _zero(b) and not b.name:
        return a
    if _zero(a) and not a.name:
        return b
    if a.plain and b.plain:
        return number(f32(f32(a.value) + f32(b.value)))
    lo, hi = _widen(a.lo + b.lo, a.hi + b.hi)
    return Expr(ADD, (a, b), lo=lo, hi=hi)


def sub(a: Expr, b: Expr) -> Expr:
    if _zero(b) and not b.name:
        return a
    if _zero(a) and not a.name:
        return neg(b)
    if a.plain and b.plain:
        return number(f32(f32(a.value) - f32(b.value)))
    lo, hi = _widen(a.lo - b.hi, a.hi - b.lo)
    return Expr(SUB, (a, b), lo=lo, hi=hi)


def mul(a: Expr, b: Expr) -> Expr:
    """a*b; a named constant is kept (``1*x`` with 1 a tree parameter stays, so the law names it)."""
    for k, x in ((a, b), (b, a)):
        if k.plain and _one(k):
            return x
        if k.plain and _zero(k):
            return number(0.0)
    if a.plain and b.plain:
        return number(f32(f32(a.value) * f32(b.value)))
    products = (a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi)
    lo, hi = _widen(min(products), max(products))
    return Expr(MUL, (a, b), lo=lo, hi=hi)


def neg(a: Expr) -> Expr:
    if a.op == NEG:
        return a.args[0]
    if a.plain:
        return number(-f32(a.value))
    return Expr(NEG, (a,), lo=-a.hi, hi=-a.lo)


def sat(a: Expr) -> Expr:
    """Saturation to +-REG_LIMIT, dropped where the bounds prove it does nothing."""
    if -LIMIT <= a.lo and a.hi <= LIMIT:
        return a
    return Expr(SAT, (a,), lo=max(a.lo, -LIMIT), hi=min(a.hi, LIMIT))


# -- evaluation ---------------------------------------------------------------------------


def evaluate(e: Expr, inputs: Mapping[str, np.float32]) -> np.float32:
    """The float32 value; ``inputs`` maps "vblue.y" (sensors) and "prev.vgoal.x" (registers)."""
    op = e.op
    if op == CONST:
        return f32(e.value)
    if op == SENSOR:
        return inputs[e.name]
    if op == PREV:
        return inputs["prev." + e.name]
    if op == ADD:
        return f32(evaluate(e.args[0], inputs) + evaluate(e.args[1], inputs))
    if op == SUB:
        return f32(evaluate(e.args[0], inputs) - evaluate(e.args[1], inputs))
    if op == MUL:
        return f32(evaluate(e.args[0], inputs) * evaluate(e.args[1], inputs))
    if op == NEG:
        return f32(-evaluate(e.args[0], inputs))
    if op == SAT:
        return fm.sat(evaluate(e.args[0], inputs))
    raise ValueError(f"unknown expression {op!r}")


def transform_consts(e: Expr, fn: Callable[[Expr], Expr]) -> Expr:
    """``e`` with every constant ``c`` replaced by ``fn(c)`` (no re-simplification: the law stays
    the same shape, which is what a mutated law for testing the checker needs)."""
    if e.op == CONST:
        return fn(e)
    if not e.args:
        return e
    return replace(e, args=tuple(transform_consts(a, fn) for a in e.args))


def to_json(e: Expr) -> dict[str, object]:
    if e.op == CONST:
        out: dict[str, object] = {"op": "const", "value": e.value}
        if e.name:
            out["param"] = e.name
            out["number"] = float(e.text)
        if e.fn:
            out["fn"] = e.fn
        return out
    if e.op in (SENSOR, PREV):
        return {"op": e.op, "name": e.name}
    return {"op": e.op, "args": [to_json(a) for a in e.args]}


# -- printing -----------------------------------------------------------------------------

_PREC = {ADD: 1, SUB: 1, MUL: 2, NEG: 3}


def _const_text(e: Expr, names: bool) -> str:
    if e.fn:
        return f"{e.fn}({e.name})" if names else f"{e.fn}({e.text}°)"
    if e.name and names:
        return e.name
    return e.text


def _prec(e: Expr, names: bool) -> int:
    if _negative_const(e, names):
        return 3  # like a unary minus
    return _PREC.get(e.op, 4)


def _negative_const(e: Expr, names: bool) -> bool:
    return e.op == CONST and not e.fn and (not names or not e.name) and e.text.startswith("-")


def show(e: Expr, names: bool = True) -> str:
    """Readable infix text: ``vblue.y + B·vup.x`` (``names``) or ``vblue.y - 20.7·vup.x``; constant
    angles as ``cos(C)`` or ``cos(39°)``; registers at the start of the tick as ``prev.vgoal.x``."""
    op = e.op
    if op == CONST:
        return _const_text(e, names)
    if op == SENSOR:
        return e.name
    if op == PREV:
        return "prev." + e.name
    if op == SAT:
        return f"sat({show(e.args[0], names)})"
    if op == NEG:
        inner = e.args[0]
        s = show(inner, names)
        return f"-({s})" if _prec(inner, names) < 3 else f"-{s}"
    a, b = e.args
    p = _PREC[op]
    left = show(a, names)
    if _prec(a, names) < p:
        left = f"({left})"
    if op in (ADD, SUB) and b.op == MUL and _negative_const(b.args[0], names):
        # a + (-k)·x reads as a − k·x (the same value: IEEE a + (-k)x = a - kx)
        k = b.args[0]
        rest = show(b.args[1], names)
        if _prec(b.args[1], names) <= 2:
            rest = f"({rest})"
        sign = "-" if op == ADD else "+"
        return f"{left} {sign} {k.text[1:]}·{rest}"
    right = show(b, names)
    if _prec(b, names) <= p:
        right = f"({right})"
    if op == MUL:
        return f"{left}·{right}"
    return f"{left} {'+' if op == ADD else '-'} {right}"


def show_vector(x: Expr, y: Expr, names: bool = True) -> str:
    """A register's two components as one vector formula where they have one shape
    (``(1, ∠C) + D·vblue``), else as the pair ``(x, y)``."""
    v = _vector(x, y, names)
    if v is not None:
        return v[0]
    return f"({show(x, names)}, {show(y, names)})"


def _vector(x: Expr, y: Expr, names: bool) -> tuple[str, int] | None:
    """(text, precedence) of the vector whose components are x and y, or None."""
    if x.op == y.op and x.op in (SENSOR, PREV):
        rx, cx = x.name.split(".")
        ry, cy = y.name.split(".")
        if rx == ry and (cx, cy) == ("x", "y"):
            return ("prev." if x.op == PREV else "") + rx, 4
        return None
    if x.op == CONST and y.op == CONST:
        if x.fn == "cos" and y.fn == "sin" and x.name == y.name:
            angle = x.name if names else f"{x.text}°"
            return f"(1, ∠{angle})", 4
        if not x.fn and not y.fn and not x.name and not y.name:
            return f"({x.text}, {y.text})", 4
        return None
    if x.op != y.op:
        return None
    if x.op == MUL:
        k, a = x.args
        k2, b = y.args
        if k.is_const and k == k2:
            if a.op == CONST and b.op == CONST and a.fn == "cos" and b.fn == "sin" and a.name == b.name:
                angle = a.name if names else f"{a.text}°"
                return f"({show(k, names)}, ∠{angle})", 4
            inner = _vector(a, b, names)
            if inner is None:
                return None
            text = inner[0] if inner[1] > 2 else f"({inner[0]})"
            kt = show(k, names)
            if _prec(k, names) < 3:
                kt = f"({kt})"
            return f"{kt}·{text}", 2
        return None
    if x.op == NEG:
        inner = _vector(x.args[0], y.args[0], names)
        if inner is None:
            return None
        return (f"-{inner[0]}" if inner[1] >= 3 else f"-({inner[0]})"), 3
    if x.op == SAT:
        inner = _vector(x.args[0], y.args[0], names)
        return None if inner is None else (f"sat({inner[0]})", 4)
    if x.op in (ADD, SUB):
        left = _vector(x.args[0], y.args[0], names)
        right = _vector(x.args[1], y.args[1], names)
        if left is None or right is None:
            return None
        lt = left[0] if left[1] >= 1 else f"({left[0]})"
        rt = right[0] if right[1] > 1 else f"({right[0]})"
        return f"{lt} {'+' if x.op == ADD else '-'} {rt}", 1
    return None
