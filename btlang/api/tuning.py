"""Tuning a tree's constants (``btlang.tune``; docs/api.md, docs/analysis.md).

``btc tune`` as a function: the same ``btlang.analysis.tune.plan_tuning`` and ``run_tuning``
(CMA-ES on common random numbers, then the original and the tuned tree on the same fresh
scenarios, compared with Welch's t-test: the paper's section 4.3, Table 3), with the same
defaults. This module checks what a caller passes and returns the result as a ``Tuned``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from btlang.analysis.tune import COMPARE_RUNS, COMPARE_SEED, EVALS, SIGMA, SIMS
from btlang.api import arguments as check
from btlang.ast import Node
from runtime.config import SimConfig

if TYPE_CHECKING:
    from btlang.analysis.tune import Comparison
    from btlang.analysis.tune import Generation as CMAGeneration

__all__ = ["Tuned", "tune"]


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


def _argument(name: str) -> str:
    """A setting as ``tune``'s caller gives it (the swarm size is the config's)."""
    return "config.robots" if name == "robots" else name


def tune(tree: Node, config: SimConfig | None = None, *, nodes: Sequence[int] | None = None,
         evals: int = EVALS, sims: int = SIMS, popsize: int | None = None, sigma: float = SIGMA,
         seed: int = 0, single_weight: float = 0.0, resample: bool = False,
         compare_seed: int = COMPARE_SEED, compare_runs: int = COMPARE_RUNS, arch: str = "cpu",
         engine: str = "local", address: str | None = None,
         progress: Callable[[CMAGeneration], None] | None = None) -> Tuned:
    """``tree``'s constants tuned with CMA-ES for the swarm fitness in ``config``'s world
    (default ``SimConfig()``: nine robots, 60 s), as ``btc tune`` does.

    ``nodes``: tune only these nodes' constants (``btc show`` numbers; default all). Every
    candidate is scored on the same ``sims`` scenarios of ``seed`` (``resample``: new ones each
    generation), for ``evals`` evaluations in generations of ``popsize`` (default cma's) from a
    step ``sigma`` (in units of each constant's scale); the objective is (1 - w) f(swarm) +
    w f(one robot) with w = ``single_weight``. Then both trees run on ``compare_runs`` fresh
    scenarios of ``compare_seed`` (never the tuning seed). ``engine``: ``local`` (in this
    process) or ``ray`` (each generation's candidates and the comparison in chunks as Ray tasks,
    on a local Ray or the cluster at ``address``): the same result. ``progress`` is called after
    each CMA-ES generation. Raises ``UsageError`` for bad settings and ``BtlangError`` for a tree
    without constants to tune or an ``address`` that does not answer."""
    from btlang.analysis.tune import plan_tuning, run_tuning

    check.tree("tree", tree)
    world = check.world(config)
    if nodes is not None:
        nodes = [check.whole("each node", k) for k in nodes]
    if popsize is not None:
        check.whole("popsize", popsize)
    plan = plan_tuning(tree, world.robots, nodes=nodes, evals=check.whole("evals", evals),
                       sims=check.whole("sims", sims), popsize=popsize,
                       sigma=check.number("sigma", sigma, 1e-12, 1e6),
                       seed=check.whole("seed", seed, low=0, high=2**32 - 2),
                       single_weight=check.number("single_weight", single_weight, 0.0, 1.0),
                       resample=bool(resample),
                       compare_seed=check.whole("compare_seed", compare_seed, low=0, high=2**32 - 2),
                       compare_runs=check.whole("compare_runs", compare_runs), name=_argument)
    check.reachable_engine(engine, address)  # before any simulation
    done = run_tuning(plan, world, arch=arch, on_generation=progress, engine=engine, address=address)
    rows = tuple((c.name, c.code, c.value, v) for c, v in zip(plan.constants, done.tuned, strict=True))
    return Tuned(done.tree, tree, rows, done.before, done.after, done.comparison, tuple(done.result.history),
                 done.result.evals, plan.popsize)
