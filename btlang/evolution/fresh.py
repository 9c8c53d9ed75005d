"""Fresh fitness: candidates of a run re-evaluated on held-out scenarios (docs/evolution.md).

The EA's own figure (an island's fittest mean over one or a few noisy evaluations, picked
as the maximum of many) flatters the controllers. The fitness of a controller is its mean
``f_raw`` over held-out scenarios from a seed channel evolution never uses, with a 95%
interval and the start distribution. This module computes it for a run's candidates:

- **candidates** (``candidates(store, config)``): every island's final elite (the
  ``config.elite`` best of its last recorded population by the EA's 95% lower bound, the
  ranking ``Evolution.fittest`` uses), ranked together by that bound, then the champion
  (``best_id``) of every island at every recorded generation, in generation/island order;
  deduplicated by tree text (the first occurrence keeps its id and EA statistics);
- **scenarios**: ids ``0..n-1`` under the simulator seed ``fresh_seed(run seed)`` =
  ``hash_key(seed, 0, 0, 0, FRESH_CHANNEL)`` (a PCG hash on a channel of its own; if that
  ever equalled the run seed, ``^ 1``). The EA simulates only under the run seed itself
  (its scenario ids and the real swarm's scenario are hashes keyed by it), and the
  simulator keys every random draw by (seed, scenario, robot, tick, channel), so no fresh
  run repeats an EA evaluation;
- **settings**: the run's robots, seconds, profile, backend, arch and model file, start
  ``random`` by default (``left``: the in-swarm protocol, x < -0.6 m);
- **fitness**: ``f_raw`` of the tree under the fixed prefix ``(sel avoiding EVOLVED)``
  (no size derating), mean, sample std and the t-interval half-width
  (``btlang.stats.mean_ci95``); a run evolved with a fitness function of its own
  (``btlang.evolve(..., fitness=f)``) is evaluated with it instead: ``f(episode)`` of each
  simulation (``fitness=`` here; ``btlang.evolution.episode``);
- all candidates' ``n`` scenarios go through ONE ``Simulator`` in batches of its
  ``max_sims`` (the EA's ``batch``, so ``btc evolve`` reuses its compiled module);
- **racing**: a run can have a thousand candidates (the paper's defaults: 9 x 64 elites and
  9 x 84 champions), so with more than ``FINALISTS`` (16) every candidate is first screened on
  ``SCREEN`` (32) scenarios of its own, and only the 16 best go on to the full ``n``.

``fresh_evaluate(store, ...)`` runs it and records the result in the store (table
``fresh_evaluations``, one transaction; ``docs/store.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from btlang.ast import Node, with_prefix
from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from btlang.evolution.episode import Fitness, episodes, score
from btlang.evolution.individual import lower_confidence
from btlang.rng import hash_key
from btlang.stats import mean_ci95

if TYPE_CHECKING:
    from btlang.evolution.store import RunStore

FRESH_CHANNEL = 0xF4E5  # hash channel of the fresh-evaluation seed (the EA's: 0x5CE0, 0x5CE1)
DEFAULT_N = 256  # held-out scenarios per candidate (1000 for published figures)
FINALISTS = 16  # candidates that get the full evaluation after the screening race
SCREEN = 32  # scenarios of the screening race
STARTS = ("random", "left")

# simulate(evolved_trees, scenario_ids, seed) -> f_raw per simulation (tests inject a cheap one)
Simulate = Callable[[list[Node], np.ndarray, int], np.ndarray]


def fresh_seed(run_seed: int) -> int:
    """The simulator seed of fresh evaluations of a run with seed ``run_seed`` (never equal to it)."""
    s = hash_key(int(run_seed) & 0xFFFFFFFF, 0, 0, 0, FRESH_CHANNEL) & 0xFFFFFFFF
    return s ^ 1 if s == int(run_seed) else s


@dataclass
class Candidate:
    id: int
    tree: str  # canonical text of the evolved part (no prefix)
    source: str  # "elite island I" or "champion island I generation G"
    ea_fitness: float | None  # the EA's mean fitness (f_evo) when it was found
    ea_n_evals: int | None
    ea_lcb95: float | None = None


@dataclass
class FreshResult:
    id: int
    tree: str
    source: str
    ea_fitness: float | None
    ea_n_evals: int | None
    n: int
    mean: float
    std: float
    ci95: float
    seed: int
    start: str
    robots: int
    seconds: float
    profile: str

    def to_row(self) -> dict:
        return dict(asdict(self), individual_id=self.id)

    @classmethod
    def from_row(cls, row: dict) -> FreshResult:
        def f(x: float | None) -> float:
            return float("nan") if x is None else float(x)

        return cls(int(row["individual_id"]), row["tree"], row["source"], row["ea_fitness"],
                   row["ea_n_evals"], int(row["n"]), f(row["mean"]), f(row["std"]), f(row["ci95"]),
                   int(row["seed"]), row["start"], int(row["robots"]), float(row["seconds"]), row["profile"])

    def fresh_json(self) -> dict:
        def num(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {"mean": num(self.mean), "std": num(self.std), "ci95": num(self.ci95), "n": self.n,
                "seed": self.seed, "start": self.start}

    def describe(self) -> str:
        """``fresh fitness over N held-out runs: +m ± ci (95%), seed S, start X``."""
        return (f"fresh fitness over {self.n} held-out runs: {self.mean:+.4f} ± {self.ci95:.4f} (95%), "
                f"seed {self.seed}, start {self.start}")

    def describe_ea(self) -> str:
        if self.ea_fitness is None:
            return "EA fitness: -"
        return f"EA fitness {self.ea_fitness:+.4f} over {self.ea_n_evals} evaluations"


def candidates(store: RunStore, config: EAConfig) -> list[Candidate]:
    """The run's candidates (see the module docstring), deduplicated by tree."""
    elites: list[Candidate] = []
    for island in store.island_ids():
        pop = [r for r in store.population(island) if r["n_evals"]]
        ranked = sorted(pop, key=lambda r: (lower_confidence(r["n_evals"], r["mean"], r["var"]),
                                            r["mean"] if r["mean"] is not None else -math.inf, -r["id"]),
                        reverse=True)
        for r in ranked[: config.elite]:
            elites.append(Candidate(int(r["id"]), r["tree"], f"elite island {island}", r["mean"],
                                    r["n_evals"], lower_confidence(r["n_evals"], r["mean"], r["var"])))
    elites.sort(key=lambda c: (c.ea_lcb95, c.ea_fitness if c.ea_fitness is not None else -math.inf, -c.id),
                reverse=True)
    champions = [Candidate(int(g["id"]), g["tree"],
                           f"champion island {g['island']} generation {g['generation']}",
                           g["best_fitness"], g["n_evals"]) for g in store.champions()]
    seen: set[str] = set()
    out: list[Candidate] = []
    for c in elites + champions:
        if c.tree not in seen:
            seen.add(c.tree)
            out.append(c)
    return out


def simulator_simulate(config: EAConfig, start: str = "random", max_sims: int | None = None,
                       fitness: Fitness | None = None) -> Simulate:
    """``simulate`` on one ``Simulator`` with the run's settings: f_raw of prefixed trees, or
    ``fitness(episode)`` of each simulation when a fitness function is given."""
    from btlang.evolution.evaluator import batches, recorded_run, run_simulator

    cap = int(max_sims or config.batch)
    simulator = run_simulator(config, cap, start)  # as the EA's evaluator: one compiled module

    def simulate(trees: list[Node], scenarios: np.ndarray, seed: int) -> np.ndarray:
        unique: dict[Node, int] = {}
        tree_of_sim = np.array([unique.setdefault(t, len(unique)) for t in trees], dtype=np.int32)
        full = [with_prefix(t) for t in unique]
        out = np.empty(len(trees), dtype=np.float64)
        for lo, hi in batches(trees, cap, simulator.max_trees):
            part = tree_of_sim[lo:hi]
            used = sorted(set(part.tolist()))
            local = {u: k for k, u in enumerate(used)}
            loaded, tos = [full[u] for u in used], np.array([local[u] for u in part], np.int32)
            if fitness is None:
                out[lo:hi] = simulator.evaluate(loaded, tos, scenarios[lo:hi], seed).f_raw
            else:
                recording = recorded_run(simulator, loaded, tos, scenarios[lo:hi], seed)
                out[lo:hi] = score(fitness, episodes(recording, trees[lo:hi], simulator.config,
                                                     config.derating_budget))
        return out

    return simulate


def evaluate_candidates(cands: list[Candidate], config: EAConfig, n: int = DEFAULT_N, *,
                        start: str = "random", simulate: Simulate | None = None,
                        first: int = 0) -> list[FreshResult]:
    """Each candidate on scenarios first..first+n-1 under ``fresh_seed(config.seed)``, in candidate
    order."""
    from btlang.parser import parse

    if n < 1:
        raise BtlangError("a fresh evaluation needs at least 1 scenario")
    if start not in STARTS:
        raise BtlangError(f"start must be one of {', '.join(STARTS)}, got {start!r}")
    if not cands:
        return []
    seed = fresh_seed(config.seed)
    simulate = simulate or simulator_simulate(config, start)
    trees = [parse(c.tree, f"<candidate {c.id}>") for c in cands]
    all_trees = [t for t in trees for _ in range(n)]
    scenarios = np.tile(np.arange(first, first + n, dtype=np.uint32), len(trees))
    f_raw = np.asarray(simulate(all_trees, scenarios, seed), dtype=np.float64).reshape(len(trees), n)
    results = []
    for c, row in zip(cands, f_raw, strict=True):
        mean, std, ci95 = mean_ci95(row)
        results.append(FreshResult(c.id, c.tree, c.source, c.ea_fitness, c.ea_n_evals, n, mean, std, ci95,
                                   seed, start, config.robots, config.seconds, config.profile))
    return results


def fresh_evaluate(store: RunStore, config: EAConfig | None = None, n: int = DEFAULT_N, *,
                   start: str = "random", simulate: Simulate | None = None, record: bool = True,
                   finalists: int = FINALISTS, screen: int = SCREEN,
                   fitness: Fitness | None = None) -> list[FreshResult]:
    """Evaluate the run's candidates afresh and (``record``) store them; returns the results of
    the full evaluation, best fresh mean first. ``config`` defaults to the store's. ``fitness``:
    the run's own fitness function (``btlang.evolve(..., fitness=f)``), scoring each simulation
    instead of f_raw (ignored when ``simulate`` is given).

    Racing: with more than ``finalists`` candidates, every candidate is first screened on
    ``screen`` scenarios of their own (ids n .. n+screen-1, disjoint from the full evaluation's),
    and only the ``finalists`` best by screening mean get the full ``n`` scenarios (ids 0..n-1,
    so ``btc sim best.bt --sims n --seed SEED`` reproduces the figure exactly). Both evaluations
    are stored; the full one is the newest."""
    config = config or EAConfig.from_dict(store.config)
    cands = candidates(store, config)
    if fitness is not None and simulate is None:
        simulate = simulator_simulate(config, start, fitness=fitness)
    if len(cands) > finalists and n > screen:
        simulate = simulate or simulator_simulate(config, start)
        trial = evaluate_candidates(cands, config, screen, start=start, simulate=simulate, first=n)
        if record and trial:
            store.record_fresh(r.to_row() for r in trial)
        keep = {r.id for r in ranked(trial)[:finalists]}
        cands = [c for c in cands if c.id in keep]
    results = evaluate_candidates(cands, config, n, start=start, simulate=simulate)
    if record and results:
        store.record_fresh(r.to_row() for r in results)
    return ranked(results)


def ranked(results: list[FreshResult]) -> list[FreshResult]:
    """Best fresh mean first (NaN last; ties keep the candidate order)."""
    return sorted(results, key=lambda r: -r.mean if math.isfinite(r.mean) else math.inf)


def stored(store: RunStore) -> list[FreshResult]:
    """The store's newest fresh evaluation, best first ([] if none)."""
    return [FreshResult.from_row(r) for r in store.fresh()]
