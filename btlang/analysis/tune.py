"""Tuning a tree's constants (the paper's section 4.3, Table 3; docs/analysis.md).

A tree's *tunable constants* are its real-valued parameters (node-table kinds K, A and P, found
through ``btlang.gp.operators.arg_codes`` as the genetic operators find them), numbered by node as
``btc show`` numbers nodes (preorder from 1) and by argument position within the node (from 1).
``substitute`` puts a vector of values in their places (rounded to ``DIGITS`` significant digits
and clipped to the kind's legal range, so the tree that was scored is the tree that is printed).

``cma_maximise`` is the kept optimiser: CMA-ES (``cma``) on standardised variables
x_i = value_i / scale_i, scale_i = max(|original_i|, ``SCALE_FLOOR[kind]``), inside the legal
ranges, seeded, stopped after a budget of evaluations. ``SwarmObjective`` is the swarm fitness it
tunes for: every candidate of every generation on the same ``sims`` scenarios (common random
numbers: tuning seed, scenario ids 0..sims-1; with ``resample``, generation g on ids
g*sims .. (g+1)*sims-1 instead), (1-w)·mean f_raw(R robots) + w·mean f_raw(1 robot); its
simulations run in this process or, split into chunks of candidates and scenario ranges, as Ray
tasks (``Fitness``), with the same numbers.
``compare`` is the before/after verdict: Welch's t-test (scipy) on fresh runs.

``plan_tuning`` and ``run_tuning`` are a whole tuning, as ``btc tune`` and ``btlang.tune`` both
run it: the settings checked (``TunePlan``), then CMA-ES on the swarm objective and the fresh
comparison of the original and the tuned tree (``Tuning``). The defaults (``EVALS``, ``SIMS``,
``SIGMA``, ``COMPARE_SEED``, ``COMPARE_RUNS``) are both callers'.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from btlang.ast import Node, iter_preorder
from btlang.errors import BtlangError, UsageError
from btlang.gp.operators import arg_codes
from btlang.nodes import PARAM_RANGES

TUNABLE_KINDS = ("K", "A", "P")  # real constants, angles, probabilities (N, a count, is not tuned)
SCALE_FLOOR = {"K": 1.0, "A": 10.0, "P": 0.1}  # the smallest unit a variable is standardised by
DIGITS = 4  # significant digits kept in tuned values
UNITS = {"K": "", "A": "degrees", "P": "probability"}


@dataclass(frozen=True)
class Constant:
    """One tunable constant: the ``arg``-th argument (from 1) of node ``node`` (preorder from 1,
    ``btc show``'s numbering), of kind ``code`` (K, A or P), with its value in the tree."""

    node: int
    arg: int
    code: str
    op: str
    value: float

    @property
    def name(self) -> str:
        return f"node {self.node} arg {self.arg}"

    @property
    def bounds(self) -> tuple[float, float]:
        lo, hi = PARAM_RANGES[self.code]
        return float(lo), float(hi)

    @property
    def scale(self) -> float:
        return max(abs(self.value), SCALE_FLOOR[self.code])


def tunable_constants(tree: Node, nodes: Sequence[int] | None = None) -> list[Constant]:
    """The tree's tunable constants in preorder (argument order within a node); with ``nodes``
    (``btc show`` numbers), only those of these nodes. A BtlangError for a node number outside the
    tree or a chosen node without constants."""
    flat = list(iter_preorder(tree))
    if nodes is not None:
        for k in nodes:
            if not 1 <= k <= len(flat):
                raise BtlangError(f"--nodes {k}: the tree has {len(flat)} nodes (btc show numbers them 1..)")
    chosen = None if nodes is None else set(nodes)
    out: list[Constant] = []
    for i, n in enumerate(flat, start=1):
        if chosen is not None and i not in chosen:
            continue
        found = [Constant(i, j, code, n.op, float(a)) for j, (code, a) in
                 enumerate(zip(arg_codes(n), n.args, strict=True), start=1) if code in TUNABLE_KINDS]
        if chosen is not None and not found:
            raise BtlangError(f"--nodes {i}: node {i} ({n.op}) has no constants to tune")
        out.extend(found)
    return out


def round_value(code: str, x: float, digits: int = DIGITS) -> float:
    """``x`` to ``digits`` significant digits, clipped to kind ``code``'s legal range (no -0)."""
    if not math.isfinite(x):
        raise ValueError(f"non-finite constant {x!r}")
    lo, hi = PARAM_RANGES[code]
    if x != 0.0:
        x = round(x, digits - 1 - math.floor(math.log10(abs(x))))
    return min(max(float(x), float(lo)), float(hi)) + 0.0


def substitute(tree: Node, constants: Sequence[Constant], values: Sequence[float],
               rounded: bool = True) -> Node:
    """``tree`` with each constant replaced by its value (``rounded``: by ``round_value``); every
    other argument, node and randomness key is kept (unchanged subtrees are the same objects)."""
    if len(constants) != len(values):
        raise ValueError(f"{len(values)} values for {len(constants)} constants")
    where: dict[int, dict[int, float]] = {}
    for c, v in zip(constants, values, strict=True):
        where.setdefault(c.node, {})[c.arg] = round_value(c.code, float(v)) if rounded else float(v)
    counter = [0]

    def walk(n: Node) -> Node:
        counter[0] += 1
        mine = where.get(counter[0])
        args = list(n.args)
        changed = False
        for i, a in enumerate(n.args):
            new: Node | float
            if isinstance(a, Node):
                new = walk(a)
            elif mine is not None and i + 1 in mine:
                new = mine[i + 1]
            else:
                continue
            if new is not a:
                args[i] = new
                changed = True
        return n.with_args(tuple(args)) if changed else n

    return walk(tree)


# -- the optimiser -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Generation:
    """One CMA-ES generation: evaluations so far, the best and mean objective of its candidates,
    the step size, and the distribution mean (in the caller's units)."""

    evals: int
    best: float
    mean: float
    sigma: float
    centre: tuple[float, ...]


@dataclass
class OptimResult:
    """The tuned values (the final distribution mean, in the caller's units), the best candidate
    seen with its objective, the history, and why the loop ended."""

    values: list[float]
    best_values: list[float]
    best_objective: float
    evals: int
    history: list[Generation] = field(default_factory=list)
    stop: str = ""


def cma_maximise(objective: Callable[[np.ndarray, int], np.ndarray], x0: Sequence[float],
                 scales: Sequence[float], bounds: Sequence[tuple[float, float]], *, evals: int,
                 seed: int, sigma0: float = 0.5, popsize: int | None = None,
                 on_generation: Callable[[Generation], None] | None = None) -> OptimResult:
    """Maximise ``objective(values [popsize, n], generation) -> [popsize]`` with CMA-ES, searching
    x = values / scales from x0 / scales with step ``sigma0`` inside ``bounds`` (caller's units),
    for at most ``evals`` evaluations (whole generations: it stops before one would exceed the
    budget, but always runs one). ``seed`` (>= 0) makes it reproducible (cma's seed is seed + 1:
    cma reads 0 as "from the clock")."""
    import cma

    scale = np.asarray(scales, dtype=np.float64)
    start = np.asarray(x0, dtype=np.float64) / scale
    n = len(start)
    if n == 0:
        raise BtlangError("there are no constants to tune")
    if seed < 0:
        raise ValueError("seed must be >= 0")
    lo = [b[0] / s for b, s in zip(bounds, scale, strict=True)]
    hi = [b[1] / s for b, s in zip(bounds, scale, strict=True)]
    opts: dict[str, Any] = {"seed": seed + 1, "verbose": -9, "bounds": [lo, hi], "maxfevals": evals,
                            "verb_log": 0, "verb_disp": 0, "tolfun": 0, "tolfunhist": 0, "tolx": 1e-9}
    if popsize is not None:
        opts["popsize"] = popsize
    if n == 1:  # cma 4.5 fails on a bounded one-dimensional problem: add a variable nothing reads
        start = np.append(start, 0.0)
        opts["bounds"] = [lo + [-1.0], hi + [1.0]]
    es = cma.CMAEvolutionStrategy(list(start), sigma0, opts)
    history: list[Generation] = []
    best_x: np.ndarray = start[:n].copy()
    best_f = -math.inf
    generation = 0
    while True:
        if generation and es.countevals + es.popsize > evals:
            stop = "budget"
            break
        stopped = es.stop()
        if stopped:
            stop = ", ".join(str(k) for k in stopped)
            break
        xs = np.asarray(es.ask(), dtype=np.float64)
        values = xs[:, :n] * scale
        f = np.asarray(objective(values, generation), dtype=np.float64).reshape(-1)
        if len(f) != len(xs) or not np.all(np.isfinite(f)):
            raise BtlangError("the objective gave a missing or non-finite value")
        es.tell(list(xs), list(-f))
        k = int(np.argmax(f))
        if f[k] > best_f:
            best_f, best_x = float(f[k]), values[k].copy()
        centre = np.asarray(es.result.xfavorite, dtype=np.float64)[:n] * scale
        gen = Generation(int(es.countevals), float(f[k]), float(np.mean(f)), float(es.sigma),
                         tuple(float(v) for v in centre))
        history.append(gen)
        if on_generation is not None:
            on_generation(gen)
        generation += 1
    centre = np.asarray(es.result.xfavorite, dtype=np.float64)[:n] * scale
    return OptimResult([float(v) for v in centre], [float(v) for v in best_x], best_f,
                       int(es.countevals), history, stop)


# -- the swarm objective -----------------------------------------------------------------------

def batch_fitness(simulator: Any, trees: Sequence[Node], runs: int, seed: int, first: int = 0
                  ) -> np.ndarray:
    """f_raw [len(trees), runs]: every tree on scenarios first..first+runs-1 under ``seed`` (the
    same scenarios for every tree), as few launches of ``simulator`` as its size allows."""
    trees = list(trees)
    per = min(simulator.max_trees, simulator.max_sims // runs)  # trees per launch (0: a tree needs several)
    out = np.empty((len(trees), runs), dtype=np.float64)
    if per:  # whole trees per launch
        for lo in range(0, len(trees), per):
            part = trees[lo:lo + per]
            tos = np.repeat(np.arange(len(part)), runs)
            ids = np.tile(np.arange(first, first + runs, dtype=np.uint32), len(part))
            res = simulator.evaluate(part, tos, ids, seed)
            out[lo:lo + len(part)] = np.asarray(res.f_raw, dtype=np.float64).reshape(len(part), runs)
        return out
    for k, t in enumerate(trees):  # more runs than one launch holds: one tree at a time, in chunks
        for lo in range(0, runs, simulator.max_sims):
            hi = min(runs, lo + simulator.max_sims)
            ids = np.arange(first + lo, first + hi, dtype=np.uint32)
            res = simulator.evaluate([t], np.zeros(hi - lo, np.int64), ids, seed)
            out[k, lo:hi] = res.f_raw
    return out


class SwarmObjective:
    """The tuning objective of candidate trees, generation by generation: every candidate runs on
    scenarios 0..sims-1 under ``seed`` (common random numbers: a deterministic objective); with
    ``resample``, generation g's candidates share scenarios g*sims .. (g+1)*sims-1 instead (a new
    draw each generation, common within it), scored
    (1-w)·mean f_raw(swarm) + w·mean f_raw(one robot). ``fitness(robots, trees, runs, seed,
    first)`` gives the f_raw [len(trees), runs] of the trees in swarms of ``robots`` on scenarios
    first..first+runs-1 (a ``Fitness``: here or on Ray)."""

    def __init__(self, fitness: Callable[[int, Sequence[Node], int, int, int], np.ndarray], robots: int,
                 sims: int, seed: int, single_weight: float = 0.0, resample: bool = False):
        if not 0.0 <= single_weight <= 1.0:
            raise ValueError("single_weight must be in [0, 1]")
        self.fitness = fitness
        self.robots = robots
        self.sims = sims
        self.seed = seed
        self.single_weight = single_weight
        self.resample = resample
        self.simulations = 0

    def __call__(self, trees: Sequence[Node], generation: int) -> np.ndarray:
        first = generation * self.sims if self.resample else 0
        w = self.single_weight
        total = np.zeros(len(trees))
        for robots, weight in ((self.robots, 1.0 - w), (1, w)):
            if weight == 0.0:
                continue
            f = self.fitness(robots, trees, self.sims, self.seed, first)
            self.simulations += f.size
            total += weight * f.mean(axis=1)
        return total


RAY_TASKS_PER_CPU = 2  # chunks per CPU of the cluster for each batch (a generation, the comparison)


class Fitness:
    """f_raw [len(trees), runs] of ``trees`` in swarms of ``robots`` on scenarios first..first+runs-1
    under ``seed`` in ``world``, in simulators of ``slots`` simulations and ``max_trees`` trees
    (one per swarm size): here (``session`` None), or split into chunks of trees and of scenario
    ranges, each run by a worker of ``session`` (a ``btlang.evolution.ray_engine.RaySession``), put back
    in order. The same numbers either way: a simulation's randomness is keyed by (seed, scenario
    id, robot, tick), not by the batch it runs in."""

    def __init__(self, world: Any, slots: int, max_trees: int, arch: str = "cpu", session: Any = None):
        self.world = world
        self.slots = slots
        self.max_trees = max_trees
        self.arch = arch
        self.session = session

    def __call__(self, robots: int, trees: Sequence[Node], runs: int, seed: int, first: int = 0
                 ) -> np.ndarray:
        from dataclasses import replace

        head = (replace(self.world, robots=robots), self.slots, self.max_trees, self.arch)
        trees = list(trees)
        if self.session is None:
            return fitness_chunk(*head, trees, runs, seed, first)
        pieces = split_batch(len(trees), runs, RAY_TASKS_PER_CPU * self.session.cpus)
        chunks = [(*head, trees[a:b], hi - lo, seed, first + lo) for a, b, lo, hi in pieces]
        out = np.empty((len(trees), runs), dtype=np.float64)
        for (a, b, lo, hi), f in zip(pieces, self.session.map(fitness_chunk, chunks), strict=True):
            out[a:b, lo:hi] = f
        return out


def split_batch(trees: int, runs: int, parts: int) -> list[tuple[int, int, int, int]]:
    """About ``parts`` pieces ``(a, b, lo, hi)`` of a batch of ``trees`` x ``runs`` simulations, in
    order: trees a..b-1 on runs lo..hi-1. Groups of whole trees, and each tree's runs in ranges too
    when there are fewer trees than parts."""
    groups = np.array_split(np.arange(trees), min(trees, parts))
    ranges = np.array_split(np.arange(runs), min(runs, -(-parts // trees)))
    return [(int(g[0]), int(g[-1]) + 1, int(r[0]), int(r[-1]) + 1) for g in groups for r in ranges]


def fitness_chunk(world: Any, slots: int, max_trees: int, arch: str, trees: list[Node], runs: int,
                  seed: int, first: int) -> np.ndarray:
    """``batch_fitness`` of ``trees`` in ``world`` on scenarios first..first+runs-1, in the
    simulator of ``slots`` simulations and ``max_trees`` trees (one per process and configuration,
    compiled once): what ``Fitness`` runs here, and each of its Ray tasks."""
    from runtime.simulator import shared

    return batch_fitness(shared(world, slots, arch=arch, max_trees=max_trees), trees, runs, seed, first)


# -- the comparison --------------------------------------------------------------------------

@dataclass(frozen=True)
class Comparison:
    """Before/after on the same fresh runs: means, sample stds (ddof 1), 95% half-widths of the
    means, and Welch's t (after minus before) with its two-sided p."""

    n: int
    mean_before: float
    std_before: float
    ci95_before: float
    mean_after: float
    std_after: float
    ci95_after: float
    t: float
    p: float


def compare(before: Sequence[float] | np.ndarray, after: Sequence[float] | np.ndarray) -> Comparison:
    """Welch's unequal-variance t-test of ``after`` against ``before`` (scipy.stats.ttest_ind)."""
    from scipy import stats

    from btlang.stats import mean_ci95

    b = np.asarray(before, dtype=np.float64).reshape(-1)
    a = np.asarray(after, dtype=np.float64).reshape(-1)
    if len(a) < 2 or len(b) < 2:
        raise BtlangError("a comparison needs at least 2 runs of each tree")
    mb, sb, cb = mean_ci95(b)
    ma, sa, ca = mean_ci95(a)
    res = stats.ttest_ind(a, b, equal_var=False)
    return Comparison(len(b), mb, sb, cb, ma, sa, ca, float(res.statistic), float(res.pvalue))


# -- a tuning, start to end (btc tune and btlang.tune) ---------------------------------------

EVALS = 240  # CMA-ES evaluations: 30 generations of 8 for a four-constant tree
SIMS = 256  # scenarios per evaluation (benchmarks/tune.py: better than 128 sims x 480 evals)
SIGMA = 1.0  # initial CMA step, in units of each constant's scale
COMPARE_SEED = 1000003  # the fresh comparison's scenarios (never the tuning seed)
COMPARE_RUNS = 1000
MAX_LAUNCH = 16384  # simulations of one launch (popsize * sims), as runtime.api.MAX_BATCH


@dataclass(frozen=True)
class TunePlan:
    """A checked tuning (``plan_tuning``): the tree, its constants to tune, the swarm size the
    objective is for and every optimiser and comparison setting, ``popsize`` decided."""

    tree: Node
    constants: tuple[Constant, ...]
    nodes: tuple[int, ...] | None
    robots: int
    evals: int
    sims: int
    popsize: int
    sigma: float
    seed: int
    single_weight: float
    resample: bool
    compare_seed: int
    compare_runs: int

    @property
    def generations(self) -> int:
        """Whole CMA-ES generations the budget holds."""
        return self.evals // self.popsize


@dataclass(frozen=True, eq=False)
class Tuning:
    """What ``run_tuning`` found: the tuned tree and values (``tuned``, one per constant), f_raw of
    the original (``before``) and the tuned tree (``after``) on the same fresh scenarios, their
    ``comparison``, the 1-robot one (``single``; None unless asked for), the optimiser's result and
    the simulations spent."""

    plan: TunePlan
    tree: Node
    tuned: tuple[float, ...]
    before: np.ndarray
    after: np.ndarray
    comparison: Comparison
    single: Comparison | None
    result: OptimResult
    simulations: int


def _named(name: str) -> str:
    return name


def _population(popsize: int | None, n_constants: int, sims: int, evals: int,
                name: Callable[[str], str]) -> int:
    size = popsize or 4 + int(3 * math.log(n_constants))  # cma's default
    if size < 2:
        raise UsageError(f"{name('popsize')} must be at least 2, got {size}")
    if size * sims > MAX_LAUNCH:
        raise UsageError(f"{name('popsize')} * {name('sims')} ({size} * {sims}) must be at most {MAX_LAUNCH} "
                         "simulations per generation")
    if evals < size:
        raise UsageError(f"{name('evals')} ({evals}) must hold one generation of {size} candidates")
    return size


def plan_tuning(tree: Node, robots: int, *, nodes: Sequence[int] | None = None, evals: int = EVALS,
                sims: int = SIMS, popsize: int | None = None, sigma: float = SIGMA, seed: int = 0,
                single_weight: float = 0.0, resample: bool = False, compare_seed: int = COMPARE_SEED,
                compare_runs: int = COMPARE_RUNS, source: str | None = None,
                name: Callable[[str], str] = _named) -> TunePlan:
    """The tuning of ``tree``'s constants (those of ``nodes``, default all) for a swarm of
    ``robots``, checked before any simulation: a BtlangError for bad ``nodes`` or a tree without
    constants (``source`` names the tree), then a UsageError for a bad setting, each named by
    ``name(setting)`` (``btc tune`` names its flags). ``popsize`` None is cma's default."""
    from runtime.config import MAX_ROBOTS

    constants = tunable_constants(tree, nodes)
    if not constants:
        raise BtlangError(f"{source + ': ' if source else ''}the tree has no constants to tune")
    if not 1 <= robots <= MAX_ROBOTS:
        raise UsageError(f"{name('robots')} must be 1..{MAX_ROBOTS}, got {robots}")
    if seed == compare_seed:
        raise UsageError(f"{name('seed')} and {name('compare_seed')} must differ (both {seed}): the "
                         "comparison runs on scenarios the tuning never saw")
    if compare_runs < 2:
        raise UsageError(f"{name('compare_runs')} must be at least 2 (Welch's t-test), got {compare_runs}")
    size = _population(popsize, len(constants), sims, evals, name)
    return TunePlan(tree, tuple(constants), None if nodes is None else tuple(nodes), robots, evals, sims,
                    size, float(sigma), seed, float(single_weight), resample, compare_seed, compare_runs)


def run_tuning(plan: TunePlan, world: Any, *, arch: str = "cpu", single: bool = False,
               on_generation: Callable[[Generation], None] | None = None, engine: str = "local",
               address: str | None = None) -> Tuning:
    """Tune as ``plan`` says, in ``world`` (a ``runtime.config.SimConfig``; each swarm size is
    ``world`` with that many robots): CMA-ES on common random numbers, then the original and the
    tuned tree on ``plan.compare_runs`` fresh scenarios of ``plan.compare_seed``; with ``single``
    (and a single-robot weight on a larger swarm) also on one robot. ``on_generation`` is called
    after each CMA-ES generation. With ``engine="ray"`` each generation's candidates, and the
    comparison, run in chunks as Ray tasks (``Fitness``), in one Ray session for the whole tuning
    (a local Ray, or the cluster at ``address``): the same tuning as here."""
    slots, trees = plan.popsize * plan.sims, plan.popsize
    if engine != "ray":
        return _tune(plan, Fitness(world, slots, trees, arch), single, on_generation)
    from btlang.evolution.ray_engine import ray_session

    with ray_session(address) as session:
        return _tune(plan, Fitness(world, slots, trees, arch, session), single, on_generation)


def _tune(plan: TunePlan, fitness: Fitness, single: bool,
          on_generation: Callable[[Generation], None] | None) -> Tuning:
    """``run_tuning`` with the simulations of ``fitness``."""
    tree, constants = plan.tree, plan.constants
    objective = SwarmObjective(fitness, plan.robots, plan.sims, plan.seed, plan.single_weight,
                               resample=plan.resample)

    def score(values: np.ndarray, generation: int) -> np.ndarray:
        return objective([substitute(tree, constants, v) for v in values], generation)

    result = cma_maximise(score, [c.value for c in constants], [c.scale for c in constants],
                          [c.bounds for c in constants], evals=plan.evals, seed=plan.seed, sigma0=plan.sigma,
                          popsize=plan.popsize, on_generation=on_generation)
    tuned_tree = substitute(tree, constants, result.values)
    tuned = tuple(c.value for c in tunable_constants(tuned_tree, plan.nodes))
    before, after = _fresh(fitness, plan.robots, plan, tuned_tree)
    one = None
    if single and plan.single_weight and plan.robots != 1:
        one = compare(*_fresh(fitness, 1, plan, tuned_tree))
    fresh = 2 * plan.compare_runs * (2 if one is not None else 1)
    return Tuning(plan, tuned_tree, tuned, before, after, compare(before, after), one, result,
                  objective.simulations + fresh)


def _fresh(fitness: Fitness, robots: int, plan: TunePlan, tuned: Node) -> tuple[np.ndarray, np.ndarray]:
    """f_raw of the original and the tuned tree on the comparison's fresh scenarios (where the
    tuning ran: on Ray, its chunks too)."""
    f = fitness(robots, [plan.tree, tuned], plan.compare_runs, plan.compare_seed)
    return f[0], f[1]
