"""Tick harness: run trees on given sensor histories in Taichi, without physics (backend agreement).

Runtime stage, for tests and ``btc``-level debugging. Example e runs tree e on
robot 0 of simulation slot e, with random numbers keyed as the reference
interpreter's ``tick(seed=seed, sim=sims[e], robot=0, tick=t)``. All examples
go through one kernel launch per tick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from btlang.ast import Node
from btlang.interpreter import Sensors
from runtime.config import MAX_ROBOTS, Limits, SimConfig
from runtime.simulator import Simulator


@dataclass
class HarnessTick:
    status: int
    left: np.float32
    right: np.float32
    regs: dict[str, tuple[np.float32, np.float32]]
    acting: int


def _sensor_arrays(
    histories: list[list[Sensors]], t: int, slots: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    sens = np.zeros((slots, 1, 4, 2), np.float32)
    prox = np.zeros((slots, 1, 8), np.float32)
    blue = np.zeros((slots, 1), np.int32)
    for e, hist in enumerate(histories):
        s = hist[min(t, len(hist) - 1)]
        sens[e, 0] = [s.vblue, s.vup, s.vattr, s.vprox]
        prox[e, 0] = s.prox
        blue[e, 0] = int(s.blue[0]) | (int(s.blue[1]) << 1) | (int(s.blue[2]) << 2)
    return sens, prox, blue


def run_histories(
    trees: list[Node],
    histories: list[list[Sensors]],
    seed: int = 0,
    sims: list[int] | None = None,
    backend: str = "bytecode",
    slots: int = 64,
) -> list[list[HarnessTick]]:
    """Per example, per tick: what the Taichi backend computed."""
    n = len(trees)
    assert n == len(histories) and n <= slots
    sims = list(range(n)) if sims is None else list(sims)
    config = SimConfig(robots=1, limits=Limits(max_robots=MAX_ROBOTS))
    sim = Simulator(config, max_sims=slots, backend=backend)
    sim.reset(np.asarray(sims, np.uint32), seed)
    sim.load(trees, np.arange(n))
    mod = sim.mod
    out: list[list[HarnessTick]] = [[] for _ in range(n)]
    for t in range(max(len(h) for h in histories)):
        sens, prox, blue = _sensor_arrays(histories, t, sim.max_sims)
        mod.sens.from_numpy(sens)
        mod.prox.from_numpy(prox)
        mod.blue.from_numpy(blue)
        mod.tick_controllers(n, 1, sim.seed, t)
        status, acting = mod.status.to_numpy(), mod.acting.to_numpy()
        wheels, wreg = mod.wheels.to_numpy(), mod.wreg.to_numpy()
        for e in range(n):
            if t < len(histories[e]):
                regs = {
                    "vgoal": (wreg[e, 0, 0, 0], wreg[e, 0, 0, 1]),
                    "vscr": (wreg[e, 0, 1, 0], wreg[e, 0, 1, 1]),
                }
                out[e].append(
                    HarnessTick(int(status[e, 0]), wheels[e, 0, 0], wheels[e, 0, 1], regs, int(acting[e, 0]))
                )
    return out
