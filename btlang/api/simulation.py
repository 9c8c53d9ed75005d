"""Simulating trees and measuring what they did (``btlang.simulate``, ``metrics``, ``draw_trails``;
docs/api.md).

``simulate`` is ``btc sim`` returning arrays: every simulation's fitness ``f_raw`` (scenario ids
0..sims-1 under one seed, so ``btc sim FILE --sims N --seed S`` prints the same figures) and, on
request, the full trajectory logs of the first few simulations. The simulator compiles once per
process and world (seconds); later calls with an equal ``SimConfig`` reuse it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, overload

import numpy as np

from btlang.api import arguments as check
from btlang.ast import Node
from btlang.errors import UsageError
from runtime.config import SimConfig
from runtime.trajlog import TrajectoryLog

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["SimConfig", "Simulation", "TrajectoryLog", "draw_trails", "metrics", "simulate"]

MAX_LOGS = 64  # logged simulations per call: each is a separate run of 60 s by default


@dataclass(frozen=True, eq=False)
class Simulation:
    """One tree's simulations: what ``simulate`` returns per tree.

    ``fitness``: float64 [sims], f_raw of scenario k at index k (the frisbee's progress toward
    -x relative to one robot driving flat out for the whole run; docs/runtime.md).
    ``sum_dx``: float32 [sims], the frisbee's summed x movement (m). ``logs``: the
    ``TrajectoryLog`` of scenarios 0..L-1 when ``logs=L`` was asked for. The arrays are
    read-only. ``mean``, ``std`` (population, ddof 0), ``median`` and ``ci95`` (the 95%
    half-width of the mean, NaN for one simulation) are ``btc sim --json``'s figures."""

    tree: Node
    config: SimConfig
    seed: int
    backend: str
    fitness: np.ndarray
    sum_dx: np.ndarray
    logs: tuple[TrajectoryLog, ...] = ()

    @property
    def sims(self) -> int:
        return int(self.fitness.shape[0])

    @property
    def mean(self) -> float:
        return float(np.mean(self.fitness))

    @property
    def std(self) -> float:
        return float(np.std(self.fitness))

    @property
    def median(self) -> float:
        return float(np.median(self.fitness))

    @property
    def ci95(self) -> float:
        from btlang.stats import mean_ci95

        return mean_ci95(self.fitness)[2]

    def __repr__(self) -> str:
        ci = f"{self.ci95:.4f}" if math.isfinite(self.ci95) else "-"
        return (f"Simulation(fitness {self.mean:+.4f} ± {ci} (95%) over {self.sims} sims, "
                f"seed {self.seed}, {self.config.robots} robots x {self.config.seconds:g} s, "
                f"{len(self.logs)} logs)")


@overload
def simulate(trees: Node, config: SimConfig | None = ..., *, sims: int = ..., seed: int = ...,
             logs: int = ..., backend: str = ..., arch: str = ...) -> Simulation: ...
@overload
def simulate(trees: Sequence[Node], config: SimConfig | None = ..., *, sims: int = ..., seed: int = ...,
             logs: int = ..., backend: str = ..., arch: str = ...) -> list[Simulation]: ...
def simulate(trees: Node | Sequence[Node], config: SimConfig | None = None, *, sims: int = 1, seed: int = 0,
             logs: int = 0, backend: str = "bytecode", arch: str = "cpu") -> Simulation | list[Simulation]:
    """Run each tree on every robot of ``config``'s world (default ``SimConfig()``: nine robots,
    60 s, the fast physics profile, random starts) in ``sims`` scenarios (ids 0..sims-1) under
    ``seed``, as ``btc sim`` does. A tree runs as given: an evolved tree needs its
    ``(sel avoiding ...)`` prefix (run champions and ``best.bt`` files carry it).

    Returns a ``Simulation`` for one tree, a list of them (same order) for a list of trees.
    ``logs=L`` also records the full trajectory of scenarios 0..L-1 (at most ``sims``; one more
    run each). ``backend``: ``bytecode`` or ``specialised``; ``arch``: ``cpu``, ``cuda`` or
    ``vulkan``. Raises ``UsageError`` for bad arguments and ``BtlangError`` for a world or
    arch the simulator refuses."""
    from runtime import api

    single = isinstance(trees, Node)
    batch: list[Node]
    if isinstance(trees, Node):
        batch = [trees]
    elif isinstance(trees, Sequence) and not isinstance(trees, (str, bytes)) and trees:
        batch = [check.tree(f"trees[{i}]", t) for i, t in enumerate(trees)]
    else:
        raise UsageError(f"trees must be a tree or a non-empty list of trees, got {type(trees).__name__}")
    world = check.world(config)
    check.whole("sims", sims)
    check.seed("seed", seed)
    check.whole("logs", logs, low=0, high=min(sims, MAX_LOGS))
    out = []
    for tree in batch:
        res = api.simulate(tree, world, sims=sims, seed=seed, backend=backend, arch=arch)
        recorded = tuple(api.log_trajectory(tree, world, seed=seed, scenario=k, backend=backend, arch=arch)
                         for k in range(logs))
        out.append(Simulation(tree, world, seed, backend, _frozen(res.f_raw, np.float64),
                              _frozen(res.sum_dx, np.float32), recorded))
    return out[0] if single else out


def _frozen(values: np.ndarray, dtype: type) -> np.ndarray:
    a: np.ndarray = np.array(values, dtype=dtype)
    a.setflags(write=False)
    return a


def metrics(log: TrajectoryLog | str | os.PathLike[str]) -> dict[str, float]:
    """The paper's five behaviour metrics of one trajectory log (a ``TrajectoryLog``, for example
    from ``simulate(..., logs=1).logs[0]``, or the path of a ``.npz`` log), as ``btc metrics
    LOG`` prints them: ``energy`` (m/s), ``push`` and ``loiter`` (fractions of the swarm),
    ``coop`` (0..1) and ``accel`` (m/s²); docs/analysis.md defines them."""
    from btlang.analysis.metrics import Geometry, behaviour_metrics
    from btlang.analysis.segments import log_metrics

    if not isinstance(log, TrajectoryLog):
        return log_metrics(check.path("log", log))
    world = SimConfig()
    default = Geometry(world.robot.radius, world.arena.frisbee_radius, world.dt)
    return behaviour_metrics(log.poses, log.frisbee, log.wheels, Geometry.of_log(log.meta, default))


def draw_trails(log: TrajectoryLog, ax: Axes | None = None, *, labels: Mapping[int, str] | None = None,
                title: str | None = None) -> Axes:
    """Draw ``log``'s robot and frisbee trails (the paper's Figure 3, ``btc render``) on the
    matplotlib axes ``ax`` (default: a new figure's) and return the axes. Each mark is coloured
    by the tree node acting then; ``labels`` names those nodes in the legend (default: each
    node's text, from the tree the log records)."""
    from btlang.analysis.trails import draw_trails as draw
    from btlang.analysis.trails import node_labels

    check.instance("log", log, TrajectoryLog, "simulate(..., logs=1).logs[0]")
    if ax is None:
        import matplotlib.pyplot as plt

        ax = plt.subplots(figsize=(8, 6.4))[1]
    chosen: Any = node_labels(log) if labels is None else labels
    draw(ax, log, chosen, title)
    return ax
