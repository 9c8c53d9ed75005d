"""Tuning a tree's constants (``btlang.tune``; docs/api.md, docs/analysis.md).

``btc tune`` as a function: CMA-ES on common random numbers (``btlang.analysis.tune``), then the
original and the tuned tree on the same fresh scenarios, compared with Welch's t-test (the
paper's section 4.3, Table 3). The defaults are ``btc tune``'s.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from btlang.api import arguments as check
from btlang.ast import Node
from btlang.errors import BtlangError, UsageError
from runtime.config import MAX_ROBOTS, SimConfig

if TYPE_CHECKING:
    from btlang.analysis.tune import Comparison
    from btlang.analysis.tune import Generation as CMAGeneration

__all__ = ["Tuned", "tune"]

# btc tune's defaults (btlang/cli/cmd_tune.py; tests/test_api.py holds the two together)
EVALS = 240
SIMS = 256
SIGMA = 1.0
COMPARE_SEED = 1000003
COMPARE_RUNS = 1000
MAX_LAUNCH = 16384  # simulations of one launch (popsize * sims)


@dataclass(frozen=True, eq=False)
class Tuned:
    """What ``tune`` returns. ``constants``: ``(name, kind, original, tuned)`` per tuned constant
    (name: ``node N arg A``, ``btc show``'s node numbers; kind: K, A or P). ``before`` and
    ``after``: f_raw of the original and the tuned tree on the same ``compare_runs`` fresh
    scenarios; ``comparison``: their means, stds and 95% half-widths and Welch's t and p
    (``p``). ``history``: the CMA-ES generations (evaluations so far, best and mean objective)."""

    tree: Node
    original: Node
    constants: tuple[tuple[str, str, float, float], ...]
    before: np.ndarray
    after: np.ndarray
    comparison: Comparison
    history: tuple[CMAGeneration, ...]
    evals: int
    popsize: int

    @property
    def p(self) -> float:
        return self.comparison.p


def _popsize(popsize: int | None, n_constants: int, sims: int, evals: int) -> int:
    import math

    if popsize is None:
        size = 4 + int(3 * math.log(n_constants))  # cma's default
    else:
        size = check.whole("popsize", popsize, low=2)
    if size * sims > MAX_LAUNCH:
        raise UsageError(f"popsize * sims ({size} * {sims}) must be at most {MAX_LAUNCH} simulations "
                         "per generation")
    if evals < size:
        raise UsageError(f"evals ({evals}) must hold one generation of {size} candidates")
    return size


def tune(tree: Node, config: SimConfig | None = None, *, nodes: Sequence[int] | None = None,
         evals: int = EVALS, sims: int = SIMS, popsize: int | None = None, sigma: float = SIGMA,
         seed: int = 0, single_weight: float = 0.0, resample: bool = False,
         compare_seed: int = COMPARE_SEED, compare_runs: int = COMPARE_RUNS, arch: str = "cpu",
         progress: Callable[[CMAGeneration], None] | None = None) -> Tuned:
    """``tree``'s constants tuned with CMA-ES for the swarm fitness in ``config``'s world
    (default ``SimConfig()``: nine robots, 60 s), as ``btc tune`` does.

    ``nodes``: tune only these nodes' constants (``btc show`` numbers; default all). Every
    candidate is scored on the same ``sims`` scenarios of ``seed`` (``resample``: new ones each
    generation), for ``evals`` evaluations in generations of ``popsize`` (default cma's) from a
    step ``sigma`` (in units of each constant's scale); the objective is (1 - w) f(swarm) +
    w f(one robot) with w = ``single_weight``. Then both trees run on ``compare_runs`` fresh
    scenarios of ``compare_seed`` (never the tuning seed). ``progress`` is called after each
    CMA-ES generation. Raises ``UsageError`` for bad settings and ``BtlangError`` for a tree
    without constants to tune."""
    from btlang.analysis.tune import (
        SwarmObjective,
        batch_fitness,
        cma_maximise,
        compare,
        substitute,
        tunable_constants,
    )
    from runtime.simulator import Simulator

    check.tree("tree", tree)
    world = SimConfig() if config is None else check.instance("config", config, SimConfig,
                                                              "btlang.SimConfig(...)")
    if nodes is not None:
        nodes = [check.whole("each node", k) for k in nodes]
    check.whole("evals", evals)
    check.whole("sims", sims)
    check.number("sigma", sigma, 1e-12, 1e6)
    check.whole("seed", seed, low=0, high=2**32 - 2)
    check.whole("compare_seed", compare_seed, low=0, high=2**32 - 2)
    check.whole("compare_runs", compare_runs, low=2)
    check.number("single_weight", single_weight, 0.0, 1.0)
    if seed == compare_seed:
        raise UsageError(f"seed and compare_seed must differ (both {seed}): the comparison runs on "
                         "scenarios the tuning never saw")
    if world.robots > MAX_ROBOTS:
        raise UsageError(f"the swarm must be 1..{MAX_ROBOTS} robots, got {world.robots}")
    constants = tunable_constants(tree, nodes)
    if not constants:
        raise BtlangError("the tree has no constants to tune")
    size = _popsize(popsize, len(constants), sims, evals)
    simulators: dict[int, Simulator] = {}

    def simulator(robots: int) -> Simulator:
        if robots not in simulators:
            simulators[robots] = Simulator(replace(world, robots=robots), size * sims, arch=arch,
                                           max_trees=size)
        return simulators[robots]

    objective = SwarmObjective(simulator, world.robots, sims, seed, single_weight, resample=resample)

    def score(values: np.ndarray, generation: int) -> np.ndarray:
        return objective([substitute(tree, constants, v) for v in values], generation)

    result = cma_maximise(score, [c.value for c in constants], [c.scale for c in constants],
                          [c.bounds for c in constants], evals=evals, seed=seed, sigma0=float(sigma),
                          popsize=size, on_generation=progress)
    tuned_tree = substitute(tree, constants, result.values)
    tuned = [c.value for c in tunable_constants(tuned_tree, nodes)]
    fresh = batch_fitness(simulator(world.robots), [tree, tuned_tree], compare_runs, compare_seed)
    rows = tuple((c.name, c.code, c.value, v) for c, v in zip(constants, tuned, strict=True))
    before, after = (np.array(f, dtype=np.float64) for f in fresh)
    return Tuned(tuned_tree, tree, rows, before, after, compare(before, after), tuple(result.history),
                 result.evals, size)
