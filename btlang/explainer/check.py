"""``btc explain --check N``: confirm a law against the reference interpreter (docs/explain.md).

Draws N random sensor histories of T ticks, every value from the range a robot's sensors give
(``SensorModel``: the IR angles and the camera's vblue table come from the caller, as the CLI
takes them from ``runtime.config.RobotModel``), with edge cases mixed in: zero vectors, readings
exactly at the avoid threshold, every set of lit camera thirds, vblue exactly straight ahead,
axis-aligned vup, large vattr. Each history is ticked by the interpreter (on the reduced tree the
law states, and on the tree as given where the reducer changed it) and by the law: the one
behaviour whose conditions hold (exactly one must) gives the registers, the status, the acting
node and the next memory; the law keeps its own registers and memory from tick to tick. The
comparison is exact float32 equality (``==``, so -0 equals 0): the law's formulas are evaluated
one float32 operation at a time in the interpreter's order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from btlang import f32math as fm
from btlang.config import DEFAULT_CONTROLLER, ControllerConfig
from btlang.explainer import expr as ex
from btlang.explainer.law import WRITABLE_COMPONENTS, Behaviour, Inputs, Law, holds
from btlang.interpreter import Interpreter, Sensors, motor_law
from btlang.nodes import SENSOR_REGISTERS, components_of
from btlang.rng import NODE_CHANNEL_BASE, rand01

f32 = np.float32
Vec = tuple[np.float32, np.float32]


@dataclass(frozen=True)
class SensorModel:
    """What the drawn sensors derive from: the eight IR angles (degrees) and vblue for each set
    of lit camera thirds (index: bits 1 left, 2 centre, 4 right)."""

    ir_angles: tuple[float, ...]
    blue_vectors: tuple[tuple[float, float], ...]


def _vprox(prox: tuple[np.float32, ...], model: SensorModel) -> Vec:
    x = y = f32(0.0)
    for p, q in zip(prox, model.ir_angles, strict=True):
        c, s = fm.cos_sin_deg(q)
        x = f32(x + f32(p * c))
        y = f32(y + f32(p * s))
    return x, y


def _unit(rng: np.random.Generator) -> Vec:
    c, s = fm.cos_sin(f32(rng.uniform(-np.pi, np.pi)))
    return c, s


def draw_sensors(rng: np.random.Generator, model: SensorModel, threshold: float) -> Sensors:
    thr = f32(threshold)
    mode = rng.integers(4)
    prox = []
    for _ in range(8):
        r = rng.integers(6) if mode else rng.integers(3)  # mode 0: nothing above the threshold
        prox.append((f32(0.0), thr, f32(rng.uniform(0.0, float(thr))), f32(rng.random()), f32(1.0),
                     f32(np.nextafter(thr, f32(1.0))))[r])
    readings = tuple(prox)
    vprox = _vprox(readings, model)
    r = rng.integers(8)
    if r == 0:
        vprox = (f32(0.0), f32(0.0))
    elif r == 1:
        vprox = (f32(rng.uniform(-8, 8)), f32(rng.uniform(-8, 8)))
    bits = int(rng.integers(8))
    blue = (bool(bits & 1), bool(bits & 2), bool(bits & 4))
    vx, vy = model.blue_vectors[bits]
    vblue: Vec = (f32(vx), f32(vy))
    r = rng.integers(10)
    if r == 0:
        vblue = (f32(1.0), f32(0.0))
    elif r == 1:
        vblue = _unit(rng)
    elif r == 2:
        vblue = (f32(rng.uniform(-1, 1)), f32(0.0) if rng.random() < 0.5 else f32(rng.uniform(-1, 1)))
    r = rng.integers(6)
    vup = ((f32(1.0), f32(0.0)), (f32(-1.0), f32(0.0)), (f32(0.0), f32(1.0)), (f32(0.0), f32(-1.0)))[r] \
        if r < 4 else _unit(rng)
    r = rng.integers(6)
    if r == 0:
        vattr: Vec = (f32(0.0), f32(0.0))
    elif r == 1:
        vattr = (f32(rng.uniform(-1e6, 1e6)), f32(rng.uniform(-1e6, 1e6)))
    else:
        ax = ay = f32(0.0)
        for _ in range(int(rng.integers(1, 6))):
            ux, uy = _unit(rng)
            ax, ay = f32(ax + ux), f32(ay + uy)
        vattr = (ax, ay)
    return Sensors(vblue=vblue, vup=vup, vattr=vattr, vprox=vprox, prox=readings, blue=blue)


@dataclass
class LawState:
    regs: dict[str, np.float32]
    memory: dict[int, int]


@dataclass(frozen=True)
class LawTick:
    behaviour: Behaviour | None
    regs: dict[str, np.float32]
    status: int
    acting: int
    memory: dict[int, int]
    left: np.float32
    right: np.float32
    problem: str = ""  # no behaviour, or several, apply


def _inputs(law: Law, state: LawState, s: Sensors, seed: int, tick: int) -> Inputs:
    values: dict[str, np.float32] = {}
    for reg in SENSOR_REGISTERS:
        x, y = components_of(reg)
        v = getattr(s, reg)
        values[x], values[y] = f32(v[0]), f32(v[1])
    for c in WRITABLE_COMPONENTS:
        values["prev." + c] = state.regs[c]
    draws = {k: rand01(seed, 0, 0, tick, NODE_CHANNEL_BASE + k) for k in law.keys}
    return Inputs(values, tuple(s.prox), tuple(s.blue), draws)  # type: ignore[arg-type]


def law_tick(law: Law, state: LawState, s: Sensors, seed: int, tick: int,
             config: ControllerConfig = DEFAULT_CONTROLLER) -> LawTick:
    """One tick of the law: the behaviour that applies, and what it leaves; updates ``state``."""
    inp = _inputs(law, state, s, seed, tick)
    memo: dict[object, bool] = {}

    def h(c: object) -> bool:
        p = c.pred  # type: ignore[attr-defined]
        if p not in memo:
            memo[p] = holds(p, inp)
        return memo[p] == c.holds  # type: ignore[attr-defined]

    chosen = [b for b in law.behaviours
              if all(state.memory.get(i, 0) == m for i, m in b.state) and all(h(c) for c in b.conditions)]
    if len(chosen) != 1:
        names = ", ".join(b.name for b in chosen) or "none"
        zero = f32(0.0)
        return LawTick(None, dict(state.regs), -1, -1, dict(state.memory), zero, zero,
                       f"the behaviours whose conditions hold are {names}: exactly one must")
    b = chosen[0]
    regs = {c: ex.evaluate(b.writes[c], inp.values) for c in WRITABLE_COMPONENTS}
    state.regs = regs
    state.memory.update(dict(b.next_state))
    left, right = motor_law((regs["vgoal.x"], regs["vgoal.y"]), config)
    return LawTick(b, dict(regs), b.status, b.acting, dict(state.memory), left, right)


@dataclass(frozen=True)
class Counterexample:
    history: int
    tick: int
    seed: int  # the random-number seed of the history (btc tick --seed)
    sensors: tuple[Sensors, ...]  # the history up to and including the tick
    what: str  # which value differs
    interpreter: str
    law: str


@dataclass(frozen=True)
class CheckResult:
    histories: int
    ticks: int
    counterexample: Counterexample | None

    @property
    def ok(self) -> bool:
        return self.counterexample is None


def _fmt(x: np.float32) -> str:
    return np.format_float_positional(f32(x), unique=True, trim="-")


def _vec(regs: dict[str, np.float32], reg: str) -> str:
    x, y = components_of(reg)
    return f"({_fmt(regs[x])}, {_fmt(regs[y])})"


def check_law(law: Law, histories: int, ticks: int, seed: int, model: SensorModel,
              config: ControllerConfig = DEFAULT_CONTROLLER) -> CheckResult:
    rng = np.random.default_rng(seed)
    reduced = Interpreter(law.tree, config)
    original = Interpreter(law.original, config) if law.reduced else None
    for h in range(histories):
        hseed = (seed + h) % 2**32
        st = reduced.new_state()
        st0 = original.new_state() if original else None
        ls = LawState({c: f32(0.0) for c in WRITABLE_COMPONENTS}, {})
        seen: list[Sensors] = []
        for t in range(ticks):
            s = draw_sensors(rng, model, config.avoid_threshold)
            seen.append(s)
            r = reduced.tick(st, s, seed=hseed, tick=t)
            lt = law_tick(law, ls, s, hseed, t, config)

            def fail(what: str, a: str, b: str, h: int = h, t: int = t, hseed: int = hseed,
                     seen: tuple[Sensors, ...] = tuple(seen)) -> CheckResult:
                return CheckResult(histories, ticks, Counterexample(h, t, hseed, seen, what, a, b))

            if lt.problem:
                return fail("behaviour", "-", lt.problem)
            name = lt.behaviour.name if lt.behaviour else "-"
            iregs = {c: r.regs[c.split(".")[0]][int(c.endswith(".y"))] for c in WRITABLE_COMPONENTS}
            for reg in ("vgoal", "vscr"):
                if any(iregs[c] != lt.regs[c] for c in components_of(reg)):
                    return fail(reg, _vec(iregs, reg), f"{_vec(lt.regs, reg)} (by {name})")
            if (r.left, r.right) != (lt.left, lt.right):
                return fail("wheels", f"({_fmt(r.left)}, {_fmt(r.right)})",
                            f"({_fmt(lt.left)}, {_fmt(lt.right)}) (by {name})")
            if r.status != lt.status or r.acting != lt.acting:
                return fail("status and acting node", f"status {r.status} acting {r.acting}",
                            f"status {lt.status} acting {lt.acting} (by {name})")
            for i in law.memory_nodes:
                if st.memory.get(i, 0) != lt.memory.get(i, 0):
                    return fail(f"memory of node {i + 1}", str(st.memory.get(i, 0)), str(lt.memory.get(i, 0)))
            if original is not None and st0 is not None:
                r0 = original.tick(st0, s, seed=hseed, tick=t)
                if r0.regs["vgoal"] != r.regs["vgoal"] or (r0.left, r0.right) != (r.left, r.right):
                    g = r0.regs["vgoal"]
                    return fail("vgoal of the tree as given (the reducer changed it)",
                                f"({_fmt(g[0])}, {_fmt(g[1])})", _vec(lt.regs, "vgoal"))
    return CheckResult(histories, ticks, None)


def sensors_json(s: Sensors) -> dict[str, object]:
    """One tick's sensors as ``btc tick --sensors`` reads them (every value given)."""

    def num(x: np.float32) -> float:
        return float(_fmt(x))

    return {
        "vblue": [num(s.vblue[0]), num(s.vblue[1])], "vup": [num(s.vup[0]), num(s.vup[1])],
        "vattr": [num(s.vattr[0]), num(s.vattr[1])], "vprox": [num(s.vprox[0]), num(s.vprox[1])],
        "prox": [num(p) for p in s.prox], "blue": [int(b) for b in s.blue],
    }
