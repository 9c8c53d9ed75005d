"""Trajectory equivalence: the check that a reduction changed nothing (analysis stage).

As docs/reducer.md defines it: run two trees with the same robots, seconds and seeds, log the
poses of all objects and every sensor input and actuator output at every tick
(``runtime.trajlog.TrajectoryLog``), and report identical or the first
divergence. Values compare exactly, except that +0 equals -0 (no observer in
btlang can tell them apart) and NaN equals NaN.

The comparison works on any object with the log's arrays as attributes, so it
is tested on logs built by hand; a ``Logger`` (``runtime.api.trajectory_logger``)
runs the simulator.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from btlang.ast import Node
from btlang.errors import BtlangError

# Compared in this order at equal ticks: the state first, then what the robots
# sensed, then what they did. Index 0 of poses/frisbee is the start, before tick 0.
STATE_QUANTITIES = ("poses", "frisbee")
PER_TICK_QUANTITIES = ("vblue", "vup", "vattr", "vprox", "prox", "blue", "wheels", "relocated")
QUANTITIES = STATE_QUANTITIES + PER_TICK_QUANTITIES
OPTIONAL_QUANTITIES = ("status",)  # the root status: compared only when asked (--status)
DEFAULT_SEEDS = 5
DEFAULT_ROBOTS = 9
DEFAULT_SECONDS = 60.0


@dataclass(frozen=True)
class Divergence:
    seed: int
    tick: int  # index along the log's time axis
    robot: int | None  # None for quantities of the whole arena (frisbee, relocated)
    quantity: str
    a: object
    b: object

    def describe(self) -> str:
        who = f"robot {self.robot}" if self.robot is not None else "arena"
        return (f"diverged: seed {self.seed}, tick {self.tick}, {who}, {self.quantity}: "
                f"{_fmt(self.a)} vs {_fmt(self.b)}")


def _fmt(v: object) -> str:
    arr = np.asarray(v)
    if arr.ndim == 0:
        return repr(arr.item())
    return "[" + ", ".join(repr(x) for x in arr.ravel().tolist()) + "]"


def _differs(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Element-wise 'not the same value' (+0 == -0, NaN == NaN)."""
    if x.dtype.kind == "f" or y.dtype.kind == "f":
        return ~((x == y) | (np.isnan(x) & np.isnan(y)))
    return x != y


def first_divergence(a: object, b: object, seed: int = 0,
                     quantities: Sequence[str] = QUANTITIES) -> Divergence | None:
    """The earliest tick at which two logs differ (then the lowest robot and the
    first quantity in ``quantities`` order), or None when they agree everywhere."""
    best: Divergence | None = None
    for q in quantities:
        xa, xb = getattr(a, q, None), getattr(b, q, None)
        if xa is None and xb is None:
            continue
        if xa is None or xb is None:
            raise BtlangError(f"only one trajectory log has {q!r}")
        xa, xb = np.asarray(xa), np.asarray(xb)
        if xa.shape != xb.shape:
            t = min(len(xa), len(xb))
            d = Divergence(seed, t, None, q + " (length)", xa.shape, xb.shape)
        else:
            bad = _differs(xa, xb)
            if not bad.any():
                continue
            idx = np.argwhere(bad)[0]
            t = int(idx[0])
            robot = int(idx[1]) if xa.ndim >= 2 and q not in ("frisbee",) else None
            sel = (t, robot) if robot is not None else (t,)
            d = Divergence(seed, t, robot, q, xa[sel], xb[sel])
        if best is None or (d.tick, d.robot or 0) < (best.tick, best.robot or 0):
            best = d
    return best


Logger = Callable[[Node, int], object]


def compare_trees(a: Node, b: Node, seeds: Sequence[int], log: Logger,
                  quantities: Sequence[str] = QUANTITIES) -> Divergence | None:
    """Simulate both trees with each seed (``log(tree, seed)`` gives a log) and
    return the first divergence, or None."""
    for s in seeds:
        d = first_divergence(log(a, s), log(b, s), s, quantities)
        if d is not None:
            return d
    return None


def group_equivalent(trees: Sequence[Node], seeds: Sequence[int], log: Logger,
                     quantities: Sequence[str] = QUANTITIES) -> list[list[int]]:
    """Sort trees into groups that behave identically over every seed (indices
    into ``trees``, groups in order of their first member). Each tree is
    simulated once per seed and compared with each group's first member."""
    logs = [[log(t, s) for s in seeds] for t in trees]
    groups: list[list[int]] = []
    for i, li in enumerate(logs):
        for g in groups:
            lj = logs[g[0]]
            pairs = zip(li, lj, seeds, strict=True)
            if all(first_divergence(x, y, s, quantities) is None for x, y, s in pairs):
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


# -- single-robot check with the reference interpreter ---------------------------------
def tick_trace(tree: Node, history: Sequence, seed: int = 0, robot: int = 0, tick0: int = 0) -> list[tuple]:
    """(root status, left wheel, right wheel) of one robot for every tick of a
    sensor history (``btlang.interpreter.Sensors`` per tick)."""
    from btlang.interpreter import Interpreter

    it = Interpreter(tree)
    state = it.new_state()
    out = []
    for t, s in enumerate(history):
        r = it.tick(state, s, seed=seed, sim=0, robot=robot, tick=tick0 + t)
        out.append((r.status, float(r.left), float(r.right)))
    return out


def tick_difference(a: Node, b: Node, history: Sequence, seed: int = 0, tick0: int = 0) -> str | None:
    """The first tick at which two trees differ in root status or wheel speeds
    on one robot's sensor history, described; None when they agree."""
    ta = tick_trace(a, history, seed, tick0=tick0)
    tb = tick_trace(b, history, seed, tick0=tick0)
    for t, (x, y) in enumerate(zip(ta, tb, strict=True)):
        if x != y:
            return f"tick {t}: (status, left, right) {x} vs {y}"
    return None
