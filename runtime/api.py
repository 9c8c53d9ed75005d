"""Convenience entry points to the simulator (runtime stage): what the CLI, reducer and evolution call.

Each function takes the world as one ``SimConfig`` (swarm size, seconds, physics profile, start
poses and, through ``SimConfig.with_model``, a model file's overrides), built once by the
caller, and builds (or reuses, per process and configuration) a ``Simulator``. How the
controller runs (``backend``, ``arch``) is passed beside it. The tree runs as given: evolved
trees must already carry the ``(sel avoiding ...)`` prefix (``btlang.ast.with_prefix``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from btlang.ast import Node
from runtime.config import SimConfig
from runtime.simulator import EvalResult, Simulator, shared
from runtime.trajlog import TrajectoryLog

DEFAULT_WORLD = SimConfig()  # nine robots, 60 s, the fast profile, random starts, the built-in model
# More simulations than this run in batches of this size: memory stays bounded whatever --sims
# asks for, and every simulation's result is the same (randomness is keyed by seed and scenario).
MAX_BATCH = 16384


def batch_simulator(config: SimConfig, sims: int, backend: str = "bytecode", arch: str = "cpu",
                    count_ticks: bool = False, robot_slots: int | None = None) -> Simulator:
    """The shared simulator for batches of up to ``sims`` simulations of ``config`` (its size
    rounded up to its capacity class, ``runtime.simulator.capacity``), or, with ``robot_slots``,
    the one for every swarm size up to it: ``config`` with ``robot_slots`` robots, each batch's
    size given at its reset."""
    world = config if robot_slots is None else replace(config, robots=robot_slots)
    return shared(world, sims, backend=backend, arch=arch, count_ticks=count_ticks,
                  robot_slots=robot_slots)


def simulate(
    tree: Node,
    config: SimConfig = DEFAULT_WORLD,
    *,
    sims: int = 1,
    seed: int = 0,
    backend: str = "bytecode",
    arch: str = "cpu",
    robot_slots: int | None = None,
    done: Callable[[int], None] | None = None,
) -> EvalResult:
    """Run ``tree`` on every robot in ``sims`` scenarios (ids 0..sims-1) of ``config``'s world,
    ``MAX_BATCH`` at a time (``done(n)``, if given, is told of each batch's ``n`` as it ends).

    ``robot_slots`` (at least ``config.robots``): run it in the module built for every swarm size up
    to that many robots, which calls for other sizes share (``btc scale``); the same results."""
    batch = min(sims, MAX_BATCH)
    sim = batch_simulator(config, batch, backend, arch, robot_slots=robot_slots)
    parts = []
    for first in range(0, sims, batch):
        ids = np.arange(first, min(first + batch, sims))
        parts.append(sim.evaluate([tree], np.zeros(len(ids), np.int64), ids, seed, robots=config.robots))
        if done is not None:
            done(len(ids))
    if len(parts) == 1:
        return parts[0]
    return EvalResult(np.concatenate([p.sum_dx for p in parts]), np.concatenate([p.f_raw for p in parts]),
                      parts[0].seconds)


def trajectory_logger(
    config: SimConfig = DEFAULT_WORLD, backend: str = "bytecode"
) -> Callable[[Node, int], TrajectoryLog]:
    """``log(tree, seed)``: one logged simulation (scenario 0) of ``config``'s world per call, for
    ``btlang.reducer.equiv``'s checks."""

    def log(tree: Node, seed: int) -> TrajectoryLog:
        return log_trajectory(tree, config, seed=seed, backend=backend)

    return log


def log_trajectory(
    tree: Node,
    config: SimConfig = DEFAULT_WORLD,
    *,
    seed: int = 0,
    scenario: int = 0,
    backend: str = "bytecode",
    arch: str = "cpu",
) -> TrajectoryLog:
    """The full per-tick log of one simulation of ``tree`` (scenario ``scenario``)."""
    sim = batch_simulator(config, 1, backend, arch)
    sim.reset(np.array([scenario]), seed)
    sim.load([tree], np.zeros(1, np.int64))
    log = sim.run_logged(config.ticks)
    from btlang.parser import to_text

    log.meta["tree"] = to_text(tree)
    return log


def tick_counts(
    tree: Node, config: SimConfig = DEFAULT_WORLD, *, sims: int = 16, seed: int = 0
) -> np.ndarray:
    """int64 per preorder node of ``tree``: ticks summed over robots, control steps and sims
    (scenarios 0..sims-1, bytecode backend on the CPU)."""
    from btlang.ast import node_count

    batch = min(sims, MAX_BATCH)
    sim = batch_simulator(config, batch, "bytecode", "cpu", count_ticks=True)
    total = np.zeros(node_count(tree), np.int64)
    for first in range(0, sims, batch):
        ids = np.arange(first, min(first + batch, sims))
        sim.reset(ids, seed)
        sim.load([tree], np.zeros(len(ids), np.int64))
        sim.zero_counts()
        sim.run(config.ticks)
        total += sim.tick_counts()[0, : node_count(tree)]
    return total
