"""One island of the island-model EA (docs/evolution.md, paper section 3.6).

A generation of an island:

1. every individual of the population gets ``evaluations`` fresh evaluations (one in the
   paper; ``record_fitness``, scenarios from ``scenario_ids``; in the final race the elite shares
   them, ``evaluation_counts``), and the population is ranked
   by mean fitness (or by the lower bound, ``EAConfig.rank``);
2. the fittest is broadcast (``broadcast``) and what other islands broadcast is heard
   (``hear``: the ``migrant_memory`` most recent per source island);
3. ``migrate``: the ``migrants`` least fit are replaced by the fittest heard individuals
   not already present (same tree text), which arrive with their statistics;
4. ``breed``: (in the final race, ``EAConfig.final_race``, nothing is bred: the ranked
   population stays, and the next generation's simulations go to its elite, ``pop / elite``
   each); the ``elite`` fittest pass unchanged; every other slot keeps its individual
   unchanged or, with ``p_replace``, gets a new one: with ``p_crossover`` the crossover of
   two elite parents from the modified tournament, else with ``p_mutant`` a subtree mutant
   of one, else a random tree; then parameter, point and subtree mutation. With the paper's
   numbers 64 + 0.75*192 = 208 of 256 (81%) are unchanged and are re-evaluated next generation
   (the default EA: only the 64 elite). With ``EAConfig.restart_every`` an island whose turn it is
   (``EAConfig.restarts``) breeds nothing and starts the next generation from random trees instead,
   and takes no migrants until ``quarantine_end``.

``step(evaluate, transport)`` runs all four for a stand-alone island; the in-process driver
(``btlang.evolution.run``) calls the parts itself so that every island's evaluations go into
one simulator launch. All randomness comes from the island's own generator, whose state
is part of ``state()`` so a checkpointed island continues exactly.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from btlang.ast import Node
from btlang.evolution.config import MAX_ISLAND, EAConfig
from btlang.evolution.individual import (
    Individual,
    island_of,
    lower_confidence,
    make_id,
    parse_tree_text,
    tree_text,
)
from btlang.evolution.operators import Operators, gp_operators
from btlang.evolution.scenarios import scenario_ids
from btlang.evolution.selection import fittest, ranked, tournament
from btlang.gp.validate import check_tree

if TYPE_CHECKING:
    from btlang.evolution.transport import Migrant, Transport

Evaluate = Callable[[list[Node], np.ndarray], np.ndarray]


@dataclass
class GenerationReport:
    """What one island did in one generation (what the run store records)."""

    island: int
    generation: int
    population: list[Individual]  # ranked, after migration, with this generation's statistics
    best: Individual  # the fittest of the island's own evaluated population (before migrants arrive)
    mean_fitness: float  # mean of this generation's fresh evaluations
    max_fitness: float  # largest fresh evaluation
    migrants_in: list = field(default_factory=list)  # the Migrant objects that were inserted
    unchanged: int = 0  # individuals that were also in the previous generation
    rejected: dict = field(default_factory=dict)  # migrants refused on arrival so far, by reason

    @property
    def stats(self) -> dict:
        return {"mean_fitness": self.mean_fitness, "max_fitness": self.max_fitness,
                "best_mean": self.best.mean, "best_lcb95": self.best.lcb95, "best_n_evals": self.best.n_evals,
                "unchanged": self.unchanged, "migrants_in": len(self.migrants_in),
                "migrants_rejected": dict(self.rejected)}


class Island:
    def __init__(self, index: int, config: EAConfig, operators: Operators | None = None,
                 seed: int | None = None):
        self.index = index
        self.config = config
        self.seed = config.seed if seed is None else seed
        self.rng = np.random.default_rng([self.seed, index])  # the island's own generator (checkpointed)
        self.ops = operators if operators is not None else gp_operators(config)
        self.generation = 0  # the generation the current population is (to be) evaluated in
        self.serial = 0
        self.heard: dict[int, deque] = {}
        self.rejected: Counter[str] = Counter()  # migrants refused on arrival, by reason
        self._previous_ids: set[int] = set()
        self.population: list[Individual] = []
        self._last_fresh: np.ndarray = np.zeros(0)
        self._evaluated_best: Individual | None = None
        self.quarantine_end = 0  # after a restart: the first generation that takes migrants again

    # --- population -----------------------------------------------------------------
    def initialise(self) -> None:
        trees = self.ops.init(self.rng, self.config.pop)
        self.population = [self._new(self.ops.fresh_keys(t), (), "init") for t in trees]

    def _new(self, tree: Node, parents: tuple[int, ...], operator: str) -> Individual:
        ind = Individual(make_id(self.index, self.serial), parents, operator, tree, born=self.generation)
        self.serial += 1
        return ind

    @property
    def best(self) -> Individual:
        return self.population[0]

    @property
    def evaluated_best(self) -> Individual:
        """The fittest of the last evaluation, before migrants arrived (what reports show)."""
        return self._evaluated_best or self.best

    def evaluation_counts(self) -> list[int]:
        """How often each individual is simulated this generation: ``evaluations`` each, or in a
        generation of the final race (``EAConfig.final_race``) the generation's ``pop *
        evaluations`` simulations shared by the first ``elite`` (the first ones one more when they
        do not divide evenly) and none for the rest."""
        k, n = self.config.evaluations, len(self.population)
        if not self.racing():
            return [k] * n
        elite = min(self.config.elite, n)
        share, extra = divmod(n * k, elite)
        return [share + (i < extra) for i in range(elite)] + [0] * (n - elite)

    def racing(self) -> bool:
        """Whether this generation races: one of the final race's (``EAConfig.racing``) and every
        individual evaluated at least once (a run resumed with a shorter length may hold newly bred
        ones: they are evaluated first, in a generation as usual)."""
        return (self.config.racing(self.generation) and bool(self.population)
                and all(ind.n_evals > 0 for ind in self.population))

    def trees(self) -> list[Node]:
        """The trees to simulate this generation: each individual's ``evaluation_counts()`` in a row."""
        return [ind.tree for ind, c in zip(self.population, self.evaluation_counts(), strict=True)
                for _ in range(c)]

    def scenario_ids(self) -> np.ndarray:
        """One scenario id per entry of ``trees()``: the generation's slots in order, or with common
        random numbers (``crn``) slots 0, 1, ... for every individual."""
        counts = self.evaluation_counts()
        if self.config.crn:
            ids = scenario_ids(self.seed, self.index, self.generation, max(counts, default=0))
            return np.concatenate([ids[:c] for c in counts]) if counts else ids
        return scenario_ids(self.seed, self.index, self.generation, sum(counts))

    def fittest(self) -> Individual:
        """The island's fittest (``EAConfig.fittest_min_evals``): the first by mean, or the best
        95% lower bound among individuals evaluated at least that often. An island that has just
        restarted (nothing in it evaluated yet) offers the fittest of its last evaluation."""
        if self._evaluated_best is not None and not any(ind.n_evals for ind in self.population):
            return self._evaluated_best
        return fittest(self.population, self.config.fittest_min_evals, self.config.lcb_z)

    # --- 1. evaluation ------------------------------------------------------------------
    def record_fitness(self, fitness: Sequence[float] | np.ndarray) -> None:
        values = np.asarray(fitness, dtype=np.float64)
        counts = self.evaluation_counts()
        if values.shape != (sum(counts),):
            raise ValueError(f"island {self.index}: {values.shape} fitness values for "
                             f"{len(self.population)} individuals x {self.config.evaluations} evaluations"
                             + (" (the final race's share)" if self.racing() else ""))
        lo = 0
        for ind, c in zip(self.population, counts, strict=True):
            for f in values[lo: lo + c]:
                ind.add_evaluation(float(f))
            lo += c
        self._last_fresh = values
        self.population = ranked(self.population, self.config.rank, self.config.lcb_z)
        self._evaluated_best = self.fittest()

    # --- 2. broadcast and hear ------------------------------------------------------------
    def broadcast(self) -> Migrant:
        """The fittest individual as a ``Migrant`` (what this island publishes)."""
        from btlang.evolution.transport import Migrant

        b = self.fittest()
        return Migrant(source_island=self.index, id=b.id, tree_text=tree_text(b.tree), n_evals=b.n_evals,
                       mean=b.mean, var=b.var, generation=self.generation)

    def hear(self, migrants: Sequence) -> None:
        """Keep the migrants heard from other islands, the ``migrant_memory`` latest per source.
        Each is checked first (``checked_tree``: a valid evolved tree in canonical form, within
        the size limit; at most ``MAX_SOURCES`` source islands): a bad one is counted in
        ``rejected`` and dropped, never fatal, and never reaches the population or a checkpoint."""
        from btlang.evolution.transport import MAX_SOURCES, MigrantRejected, checked_tree

        for m in migrants:
            if m.source_island == self.index:
                continue
            source = int(m.source_island)
            try:
                checked_tree(m, self.config.size_limit)
                if source not in self.heard and len(self.heard) >= MAX_SOURCES:
                    raise MigrantRejected("too many sources", f"more than {MAX_SOURCES} source islands")
            except MigrantRejected as e:
                self.rejected[e.reason] += 1
                continue
            self.heard.setdefault(source, deque(maxlen=self.config.migrant_memory)).append(m)

    # --- 3. migration ---------------------------------------------------------------------
    def migrate(self) -> list:
        """Replace the least fit with the fittest heard individuals; returns the Migrants used."""
        if self.generation < self.quarantine_end:  # a restart's quarantine
            return []
        latest: dict[int, Any] = {}
        for source in sorted(self.heard):
            for m in self.heard[source]:
                latest[int(m.id)] = m  # a later copy carries more evaluations
        present = {tree_text(ind.tree) for ind in self.population}
        chosen: list = []
        def fitness(m: Migrant) -> float:  # the island's ranking: mean, or the 95% lower bound
            if self.config.rank == "lcb":
                return lower_confidence(int(m.n_evals), float(m.mean), float(m.var), self.config.lcb_z)
            return float(m.mean)

        for m in sorted(latest.values(), key=lambda m: (-fitness(m), -m.n_evals, m.id)):  # fittest first
            if len(chosen) == self.config.migrants:
                break
            if m.tree_text not in present:
                present.add(m.tree_text)
                chosen.append(m)
        if not chosen:
            return []
        keep = self.population[: len(self.population) - len(chosen)]
        arrivals = []
        for m in chosen:
            ind = self._new(parse_tree_text(m.tree_text, "<migrant>"), (int(m.id),), "migrant")
            ind.n_evals, ind.mean, ind.var = int(m.n_evals), float(m.mean), float(m.var)
            arrivals.append(ind)
        self.population = ranked(keep + arrivals, self.config.rank, self.config.lcb_z)
        return chosen

    def report(self, migrants_in: list) -> GenerationReport:
        fresh = self._last_fresh
        unchanged = sum(1 for ind in self.population if ind.id in self._previous_ids)
        return GenerationReport(self.index, self.generation, list(self.population), self.evaluated_best,
                                float(fresh.mean()) if fresh.size else 0.0,
                                float(fresh.max()) if fresh.size else 0.0, list(migrants_in), unchanged,
                                dict(sorted(self.rejected.items())))

    # --- 4. the next generation -----------------------------------------------------------
    def breed(self) -> None:
        cfg, rng = self.config, self.rng
        old = self.population
        self._previous_ids = {ind.id for ind in old}
        if cfg.restarts(self.index, self.generation + 1):  # a restart: a new random population
            self.generation += 1
            self.initialise()
            self.quarantine_end = self.generation + cfg.restart_quarantine
            return
        if not cfg.racing(self.generation + 1):  # in the final race nothing new is bred
            elite = old[: cfg.elite]
            new = list(elite)
            for slot in range(len(elite), cfg.pop):
                if slot < len(old) and rng.random() >= cfg.p_replace:
                    new.append(old[slot])
                else:
                    new.append(self._replacement(elite))
            self.population = new
        self.generation += 1

    def _replacement(self, elite: list[Individual]) -> Individual:
        cfg, rng, ops = self.config, self.rng, self.ops
        draw = rng.random()
        parents: tuple[int, ...]
        if draw < cfg.p_crossover:
            a = tournament(rng, elite, cfg.tournament, cfg.lcb_z)
            b = tournament(rng, elite, cfg.tournament, cfg.lcb_z)
            tree, tags = ops.crossover(rng, a.tree, b.tree), ["crossover"]
            parents = (a.id, b.id)
        elif draw < cfg.p_crossover + cfg.p_mutant:
            a = tournament(rng, elite, cfg.tournament, cfg.lcb_z)
            tree, tags, parents = ops.mutsubtree(rng, a.tree), ["mutant"], (a.id,)
        else:
            tree, parents, tags = ops.random(rng), (), ["random"]
        for name, mutate in (("mutparam", ops.mutparam), ("mutpoint", ops.mutpoint)):
            changed = mutate(rng, tree)
            if changed != tree:
                tree = changed
                tags.append(name)
        if rng.random() < cfg.p_mutsubtree:
            changed = ops.mutsubtree(rng, tree)
            if changed != tree:
                tree = changed
                tags.append("mutsubtree")
        return self._new(ops.fresh_keys(tree), parents, "+".join(tags))

    # --- stand-alone generation -------------------------------------------------------------
    def step(self, evaluate: Evaluate, transport: Transport | None = None) -> GenerationReport:
        """One whole generation: evaluate, rank, broadcast/hear, migrate, report, breed."""
        if not self.population:
            self.initialise()
        self.record_fitness(evaluate(self.trees(), self.scenario_ids()))
        if transport is not None:
            transport.publish(self.broadcast())
            self.hear(transport.receive())
        report = self.report(self.migrate())
        self.breed()
        return report

    # --- checkpoint ---------------------------------------------------------------------------
    def state(self) -> dict:
        return {
            "index": self.index, "seed": self.seed, "generation": self.generation, "serial": self.serial,
            "rng": self.rng.bit_generator.state,
            "population": [ind.to_json() for ind in self.population],
            "previous_ids": sorted(self._previous_ids),
            "heard": {str(s): [m.to_json() for m in q] for s, q in sorted(self.heard.items())},
            "rejected": dict(sorted(self.rejected.items())),
            "quarantine_end": self.quarantine_end,
        }

    @classmethod
    def from_state(cls, state: dict, config: EAConfig, operators: Operators | None = None) -> Island:
        """The island a checkpoint describes, every value checked (a ValueError, KeyError or
        TypeError says what is wrong; ``run.damaged_checkpoint`` names the file)."""
        from btlang.evolution.transport import REJECT_REASONS, Migrant, MigrantRejected

        for name in ("index", "seed", "generation", "serial"):
            value = state[name]
            if type(value) is not int or value < 0:
                raise ValueError(f"island {name} {value!r:.30}")
        if state["index"] > MAX_ISLAND:
            raise ValueError(f"island index {state['index']} above {MAX_ISLAND}")
        island = cls(state["index"], config, operators=operators, seed=state["seed"])
        island.rng.bit_generator.state = state["rng"]
        island.generation = state["generation"]
        island.serial = state["serial"]
        island.population = [Individual.from_json(d) for d in state["population"]]
        for ind in island.population:  # a checkpoint is a file: its trees are checked as migrants are
            problems = check_tree(ind.tree, config.size_limit)
            if problems:
                raise ValueError(f"individual {ind.id}: {problems[0]}")
        ids = [ind.id for ind in island.population]
        if len(set(ids)) != len(ids):
            raise ValueError(f"island {island.index}: an id twice in the population")
        first = make_id(island.index, 0)
        foreign = [i for i in ids if island_of(i) != island.index or i - first >= island.serial]
        if foreign:
            raise ValueError(f"island {island.index}: id {foreign[0]} is not one this island has given "
                             f"(serial {island.serial})")
        if island.population and len(island.population) != config.pop:
            raise ValueError(f"island {island.index}: {len(island.population)} individuals, "
                             f"for pop {config.pop}")
        island._previous_ids = {int(i) for i in state["previous_ids"]}
        quarantine_end = state.get("quarantine_end", 0)  # checkpoints before restarts have none
        if type(quarantine_end) is not int or quarantine_end < 0:
            raise ValueError(f"island {island.index}: quarantine_end {quarantine_end!r:.30}")
        island.quarantine_end = quarantine_end
        rejected = state.get("rejected", {})
        if not isinstance(rejected, dict) or any(k not in REJECT_REASONS or type(v) is not int or v < 0
                                                 for k, v in rejected.items()):
            raise ValueError(f"island {island.index}: rejected counts {rejected!r:.60}")
        island.rejected.update(rejected)
        heard: list[Migrant] = []  # checked again, as on arrival: a checkpoint is a file
        for items in state["heard"].values():
            for x in items:
                try:
                    heard.append(Migrant.from_json(x))
                except MigrantRejected as e:
                    island.rejected[e.reason] += 1
        island.hear(heard)
        return island
