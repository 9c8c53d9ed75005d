"""The reference interpreter: the plain-Python meaning of a btlang tree.

It ticks one robot's tree on its blackboard (docs/language.md): sensor registers
in, a root status, the writable registers and the wheel speeds out, with the
memory of ``seqm``/``selm``/``repeat`` kept across ticks. Arithmetic is numpy
float32, operation for operation as in the Taichi backends
(``btlang.codegen``), so the three interpreters can be compared bit for bit.

The tree is first flattened to preorder (``btlang.ast.flatten``); memory is indexed by a
node's preorder position, never by node identity (equal subtrees are equal
values).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from btlang import f32math as fm
from btlang.ast import Node, flatten
from btlang.config import DEFAULT_CONTROLLER, ControllerConfig
from btlang.nodes import FAILURE, REGISTERS, RUNNING, SUCCESS, split_component
from btlang.rng import NODE_CHANNEL_BASE, rand01

f32 = np.float32
Vec = tuple[np.float32, np.float32]
ZERO: Vec = (f32(0.0), f32(0.0))


@dataclass
class Sensors:
    """One robot's sensor inputs for one tick (robot frame)."""

    vblue: Vec = ZERO
    vup: Vec = (f32(1.0), f32(0.0))
    vattr: Vec = ZERO
    vprox: Vec = ZERO
    prox: tuple[np.float32, ...] = (f32(0.0),) * 8  # the eight IR readings P_i
    blue: tuple[bool, bool, bool] = (False, False, False)  # camera thirds: left, centre, right


@dataclass
class RobotState:
    """What persists across ticks for one robot: writable registers and node memory."""

    regs: dict[str, Vec] = field(default_factory=lambda: {"vgoal": ZERO, "vscr": ZERO})
    memory: dict[int, int] = field(default_factory=dict)  # preorder index -> child index / count


@dataclass(frozen=True)
class TickResult:
    status: int
    left: np.float32
    right: np.float32
    regs: dict[str, Vec]
    acting: int  # preorder index of the last node that wrote vgoal this tick, or -1


def motor_law(goal: Vec, cfg: ControllerConfig = DEFAULT_CONTROLLER) -> tuple[np.float32, np.float32]:
    """Wheel speeds (left, right) in m/s from the goal vector (docs/language.md).

    cos(phi) is computed as g.x / |g|; phi with ``f32math.atan2``.
    """
    gx, gy = goal
    n = fm.norm(gx, gy)
    if n < f32(cfg.goal_eps):
        return f32(0.0), f32(0.0)
    phi = fm.atan2(gy, gx)
    forward = max(f32(0.0), f32(gx / n))
    turn = fm.clamp(f32(f32(f32(2.0) * phi) / fm.PI), f32(-1.0), f32(1.0))
    one = f32(1.0)
    vmax = f32(cfg.v_max)
    left = f32(vmax * fm.clamp(f32(forward - turn), -one, one))
    right = f32(vmax * fm.clamp(f32(forward + turn), -one, one))
    return left, right


class Interpreter:
    """Ticks one tree for one robot. Create one per tree; keep a ``RobotState`` per robot."""

    def __init__(self, tree: Node, config: ControllerConfig = DEFAULT_CONTROLLER):
        self.tree = tree
        self.flat = flatten(tree)
        self.config = config

    def new_state(self) -> RobotState:
        return RobotState()

    def tick(
        self,
        state: RobotState,
        sensors: Sensors,
        seed: int = 0,
        sim: int = 0,
        robot: int = 0,
        tick: int = 0,
    ) -> TickResult:
        self._state = state
        self._sensors = sensors
        self._key = (seed, sim, robot, tick)
        self._acting = -1
        status = self._tick(0)
        left, right = motor_law(state.regs["vgoal"], self.config)
        return TickResult(status, left, right, dict(state.regs), self._acting)

    # -- registers ---------------------------------------------------------
    def _read(self, name: str) -> Vec:
        if name in self._state.regs:
            return self._state.regs[name]
        value = REGISTERS[name].value
        if value is not None:  # a constant register: vzero, vfwd
            return f32(value[0]), f32(value[1])
        return getattr(self._sensors, name)

    def _read_component(self, name: str) -> np.float32:
        reg, i = split_component(name)
        return self._read(reg)[i]

    def _write(self, name: str, index: int, v: Vec) -> None:
        assert REGISTERS[name].writable
        self._state.regs[name] = (fm.sat(v[0]), fm.sat(v[1]))
        if name == "vgoal":
            self._acting = index

    def _write_component(self, name: str, index: int, x: np.float32) -> None:
        """Write one component (saturated); the other component is untouched."""
        reg, i = split_component(name)
        assert REGISTERS[reg].writable
        old = self._state.regs[reg]
        self._state.regs[reg] = (fm.sat(x), old[1]) if i == 0 else (old[0], fm.sat(x))
        if reg == "vgoal":
            self._acting = index

    def _rand(self, key: int) -> np.float32:
        seed, sim, robot, tick = self._key
        return rand01(seed, sim, robot, tick, NODE_CHANNEL_BASE + key)

    # -- nodes -------------------------------------------------------------
    def _tick(self, i: int) -> int:
        fn = self.flat[i]
        n = fn.node
        op = n.op
        mem = self._state.memory
        if op == "seq" or op == "sel":
            stop, done = n.kind.stop_and_done
            for c in fn.children:
                s = self._tick(c)
                if s == stop or s == RUNNING:
                    return s
            return done
        if op == "seqm" or op == "selm":
            stop, done = n.kind.stop_and_done
            start = mem.get(i, 0)
            for j in range(start, len(fn.children)):
                s = self._tick(fn.children[j])
                if s == RUNNING:
                    mem[i] = j
                    return RUNNING
                if s == stop:
                    mem[i] = 0
                    return s
            mem[i] = 0
            return done
        if op == "invert":
            s = self._tick(fn.children[0])
            return {SUCCESS: FAILURE, FAILURE: SUCCESS}.get(s, s)
        if op == "successd":
            s = self._tick(fn.children[0])
            return SUCCESS if s == FAILURE else s
        if op == "failured":
            s = self._tick(fn.children[0])
            return FAILURE if s == SUCCESS else s
        if op == "repeat":
            count = int(n.args[0])
            s = self._tick(fn.children[0])
            if s == FAILURE:
                mem[i] = 0
                return FAILURE
            if s == RUNNING:
                return RUNNING
            done = mem.get(i, 0) + 1
            if done >= count:
                mem[i] = 0
                return SUCCESS
            mem[i] = done
            return RUNNING
        a = n.args
        if op == "movcv":
            cos_a, sin_a = fm.cos_sin_deg(a[2])
            k = f32(a[1])
            self._write(a[0], i, (f32(k * cos_a), f32(k * sin_a)))
            return SUCCESS
        if op == "movv":
            self._write(a[0], i, self._read(a[1]))
            return SUCCESS
        if op == "mulas":
            w = self._read(a[0])
            v = self._read(a[1])
            k = f32(a[2])
            self._write(a[0], i, (f32(w[0] + f32(k * v[0])), f32(w[1] + f32(k * v[1]))))
            return SUCCESS
        if op == "rotav":
            v = self._read(a[1])
            cos_a, sin_a = fm.cos_sin_deg(a[2])
            x = f32(f32(cos_a * v[0]) - f32(sin_a * v[1]))
            y = f32(f32(sin_a * v[0]) + f32(cos_a * v[1]))
            self._write(a[0], i, (x, y))
            return SUCCESS
        if op == "addv":
            v1 = self._read(a[1])
            v2 = self._read(a[2])
            self._write(a[0], i, (f32(v1[0] + v2[0]), f32(v1[1] + v2[1])))
            return SUCCESS
        if op == "maddc":
            s1 = self._read_component(a[1])
            s2 = self._read_component(a[2])
            k = f32(a[3])
            self._write_component(a[0], i, f32(s1 + f32(k * s2)))
            return SUCCESS
        if op == "ifanglt":
            v = self._read(a[0])
            if v[0] == 0 and v[1] == 0:
                return FAILURE
            return SUCCESS if fm.angle_deg(v[0], v[1]) < f32(a[1]) else FAILURE
        if op == "iflenlt":
            v = self._read(a[0])
            return SUCCESS if fm.norm(v[0], v[1]) < f32(a[1]) else FAILURE
        if op == "ifprob":
            v = self._read(a[0])
            p = fm.clamp(f32(f32(a[1]) * fm.norm(v[0], v[1])), f32(0.0), f32(1.0))
            return SUCCESS if self._rand(n.key or 0) < p else FAILURE
        if op == "prob":
            return SUCCESS if self._rand(n.key or 0) < f32(a[0]) else FAILURE
        if op == "bfront":
            bx, by = self._sensors.vblue
            return SUCCESS if (by == 0 and bx > 0) else FAILURE
        if op == "bleft":
            return SUCCESS if self._sensors.blue[0] else FAILURE
        if op == "bright":
            return SUCCESS if self._sensors.blue[2] else FAILURE
        if op == "avoiding":
            if max(self._sensors.prox) > f32(self.config.avoid_threshold):
                px, py = self._sensors.vprox
                self._write("vgoal", i, (f32(-px), f32(-py)))
                return RUNNING
            return FAILURE
        if op == "success":
            return SUCCESS
        if op == "failure":
            return FAILURE
        if op == "running":
            return RUNNING
        raise ValueError(f"reference interpreter has no semantics for node {op!r}")
