"""Convenience entry points to the simulator (runtime stage): what the CLI, reducer and evolution call.

Each function builds (or reuses, per process and configuration) a ``Simulator``
and runs the tree as given: evolved trees must already carry the
``(sel avoiding ...)`` prefix (``btlang.ast.with_prefix``). ``model`` is an optional
model-file dict (``runtime.config.load_model``) applied with ``SimConfig.with_model``;
``None`` (the default) is the built-in model.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from btlang.ast import Node
from runtime.config import SimConfig
from runtime.simulator import EvalResult, Simulator
from runtime.trajlog import TrajectoryLog

_SIMS: dict[tuple, Simulator] = {}
MIN_SLOTS = 32  # batches are rounded up to a power of two >= this, so small runs share one compiled module
# More simulations than this run in batches of this size: memory stays bounded whatever --sims
# asks for, and every simulation's result is the same (randomness is keyed by seed and scenario).
MAX_BATCH = 16384


def slots_for(sims: int) -> int:
    slots = MIN_SLOTS
    while slots < sims:
        slots *= 2
    return slots


def _simulator(config: SimConfig, sims: int, backend: str, arch: str, count_ticks: bool = False) -> Simulator:
    key = (config, slots_for(sims), backend, arch, count_ticks)
    sim = _SIMS.get(key)
    if sim is None:
        sim = _SIMS[key] = Simulator(
            config, max_sims=slots_for(sims), backend=backend, arch=arch, count_ticks=count_ticks
        )
    return sim


def simulate(
    tree: Node,
    robots: int = 9,
    seconds: float = 60,
    sims: int = 1,
    seed: int = 0,
    profile: str = "fast",
    backend: str = "bytecode",
    arch: str = "cpu",
    start: str = "random",
    model: dict | None = None,
) -> EvalResult:
    """Run ``tree`` on every robot in ``sims`` scenarios (ids 0..sims-1)."""
    config = SimConfig(robots=robots, seconds=seconds, profile=profile, start=start).with_model(model)
    batch = min(sims, MAX_BATCH)
    sim = _simulator(config, batch, backend, arch)
    parts = []
    for first in range(0, sims, batch):
        ids = np.arange(first, min(first + batch, sims))
        parts.append(sim.evaluate([tree], np.zeros(len(ids), np.int64), ids, seed))
    if len(parts) == 1:
        return parts[0]
    return EvalResult(np.concatenate([p.sum_dx for p in parts]), np.concatenate([p.f_raw for p in parts]),
                      parts[0].seconds)


def trajectory_logger(
    robots: int = 9, seconds: float = 60.0, profile: str = "fast", backend: str = "bytecode",
    model: dict | None = None,
) -> Callable[[Node, int], TrajectoryLog]:
    """``log(tree, seed)``: one logged simulation per call, for ``btlang.reducer.equiv``'s checks
    (``model``: a model file's overrides, from ``runtime.config.load_model``)."""

    def log(tree: Node, seed: int) -> TrajectoryLog:
        return log_trajectory(tree, robots=robots, seconds=seconds, seed=seed, profile=profile,
                              backend=backend, model=model)

    return log


def log_trajectory(
    tree: Node,
    robots: int = 9,
    seconds: float = 60,
    seed: int = 0,
    scenario: int = 0,
    profile: str = "fast",
    backend: str = "bytecode",
    start: str = "random",
    arch: str = "cpu",
    model: dict | None = None,
) -> TrajectoryLog:
    """The full per-tick log of one simulation of ``tree``."""
    config = SimConfig(robots=robots, seconds=seconds, profile=profile, start=start).with_model(model)
    sim = _simulator(config, 1, backend, arch)
    sim.reset(np.array([scenario]), seed)
    sim.load([tree], np.zeros(1, np.int64))
    log = sim.run_logged(config.ticks)
    from btlang.parser import to_text

    log.meta["tree"] = to_text(tree)
    return log


def tick_counts(
    tree: Node,
    sims: int = 16,
    robots: int = 9,
    seconds: float = 60,
    seed: int = 0,
    profile: str = "fast",
    model: dict | None = None,
) -> np.ndarray:
    """int64 per preorder node of ``tree``: ticks summed over robots, control steps and sims."""
    from btlang.ast import node_count

    config = SimConfig(robots=robots, seconds=seconds, profile=profile).with_model(model)
    batch = min(sims, MAX_BATCH)
    sim = _simulator(config, batch, "bytecode", "cpu", count_ticks=True)
    total = np.zeros(node_count(tree), np.int64)
    for first in range(0, sims, batch):
        ids = np.arange(first, min(first + batch, sims))
        sim.reset(ids, seed)
        sim.load([tree], np.zeros(len(ids), np.int64))
        sim.zero_counts()
        sim.run(config.ticks)
        total += sim.tick_counts()[0, : node_count(tree)]
    return total
