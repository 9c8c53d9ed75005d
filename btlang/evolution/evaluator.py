"""Fitness of evolved trees in the swarm simulator (docs/runtime.md, docs/evolution.md).

``SimulatorEvaluator`` is the EA's ``evaluate(trees, scenario_ids) -> f_evo`` function:
each evolved tree runs under the fixed prefix ``(sel avoiding EVOLVED)`` on every robot
of one simulation of its scenario; the result is
``runtime.fitness.evo_fitness(f_raw, sum_dx, node_count(evolved), budget)``. The
simulator is compiled once; a call only uploads the trees (identical trees are uploaded
once and shared through ``tree_of_sim``). The in-process driver passes ALL islands'
trees in one call, so one generation is one simulator launch (or a few, when more
simulations are asked for than ``max_sims``). The simulator's robot, arena, controller
and physics numbers are those of ``config.simulation()`` (the run's model applied).

With ``fitness`` (a function of one ``btlang.evolution.episode.Episode``, ``btlang.evolve(...,
fitness=f)``) the batch runs tick by tick, recorded (``Simulator.run_recorded``: the same
simulations, bit for bit), and each simulation's fitness is ``f(episode)`` instead of f_evo.
Without it nothing of this is done: the default path is one launch per batch, as before.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

import numpy as np

from btlang.ast import Node, node_count, with_prefix
from btlang.evolution.config import EAConfig
from btlang.evolution.episode import Fitness, episodes, score

if TYPE_CHECKING:
    from runtime.simulator import Recording, Simulator


def batches(trees: list[Node], max_sims: int, max_trees: int) -> Iterator[tuple[int, int]]:
    """(lo, hi) slices of ``trees`` in order, each at most ``max_sims`` long with at most
    ``max_trees`` distinct trees (what one simulator launch holds)."""
    lo = 0
    while lo < len(trees):
        hi = lo
        seen: set[Node] = set()
        while hi < len(trees) and hi - lo < max_sims and (trees[hi] in seen or len(seen) < max_trees):
            seen.add(trees[hi])
            hi += 1
        yield lo, hi
        lo = hi


def run_simulator(config: EAConfig, max_sims: int, start: str) -> Simulator:
    """A ``Simulator`` with the run's robots, seconds, profile, model, backend and arch, for
    ``max_sims`` simulations of at most ``islands * pop`` distinct trees (a generation never
    holds more, whatever the evaluations per individual). The EA's evaluator and the fresh step
    build theirs here, so that with the same ``max_sims`` they share one compiled module."""
    from runtime.simulator import Simulator

    return Simulator(config.simulation(start), max_sims, backend=config.backend, arch=config.arch,
                     max_trees=min(max_sims, config.islands * config.pop))


class SimulatorEvaluator:
    def __init__(self, config: EAConfig, max_sims: int, fitness: Fitness | None = None):
        self.config = config
        self.max_sims = int(max_sims)
        self.simulator = run_simulator(config, self.max_sims, config.start)
        self.budget = config.derating_budget
        self.fitness = fitness  # None: the paper's f_evo
        self.simulations = 0  # simulations run so far
        self.seconds = 0.0  # wall time spent in the simulator

    def __call__(self, trees: list[Node], scenario_ids: np.ndarray) -> np.ndarray:
        from runtime.fitness import evo_fitness

        scenarios = np.asarray(scenario_ids, dtype=np.uint32)
        if len(trees) != len(scenarios):
            raise ValueError(f"{len(trees)} trees for {len(scenarios)} scenarios")
        out = np.empty(len(trees), dtype=np.float64)
        for lo, hi in batches(trees, self.max_sims, self.simulator.max_trees):
            out[lo:hi] = self._batch(trees[lo:hi], scenarios[lo:hi], evo_fitness)
        return out

    def _batch(
        self, trees: list[Node], scenarios: np.ndarray,
        evo_fitness: Callable[[np.ndarray, np.ndarray, np.ndarray, int], float | np.ndarray],
    ) -> np.ndarray:
        unique: dict[Node, int] = {}
        tree_of_sim = np.array([unique.setdefault(t, len(unique)) for t in trees], dtype=np.int32)
        full = [with_prefix(t) for t in unique]
        if self.fitness is not None:
            return self._scored(trees, full, tree_of_sim, scenarios, self.fitness)
        start = time.perf_counter()
        result = self.simulator.evaluate(full, tree_of_sim, scenarios, self.config.seed)
        self.seconds += time.perf_counter() - start
        self.simulations += len(trees)
        counts = np.array([node_count(t) for t in trees], dtype=np.float64)
        f_evo = evo_fitness(result.f_raw, result.sum_dx, counts, self.budget)
        return np.asarray(f_evo, dtype=np.float64)

    def _scored(self, trees: list[Node], full: list[Node], tree_of_sim: np.ndarray, scenarios: np.ndarray,
                fitness: Fitness) -> np.ndarray:
        """``fitness`` of each simulation of the batch, from its recorded run."""
        start = time.perf_counter()
        recording = recorded_run(self.simulator, full, tree_of_sim, scenarios, self.config.seed)
        self.seconds += time.perf_counter() - start
        self.simulations += len(trees)
        return score(fitness, episodes(recording, trees, self.simulator.config, self.budget))


def recorded_run(simulator: Simulator, full: list[Node], tree_of_sim: np.ndarray, scenarios: np.ndarray,
                 seed: int) -> Recording:
    """``simulator.evaluate``'s simulations, recorded tick by tick (``Simulator.run_recorded``)."""
    simulator.reset(scenarios, seed)
    simulator.load(full, tree_of_sim)
    return simulator.run_recorded(simulator.config.ticks)
