"""Every default of the island-model EA and the in-swarm experiment (docs/evolution.md).

One frozen dataclass, ``EAConfig``: the paper's numbers (population 256, elite 64,
p_replace 0.25, p_crossover 0.5, three mutations at 0.05, tournament size 3, nine
islands exchanging their fittest, 8 migrants kept per source, a "real" swarm that loads
each island's fittest tree every 2 minutes of a 16-minute experiment). ``btc evolve``
overrides fields from its flags; checkpoints and the run store keep ``to_dict()``.
``island_offset`` numbers this process's islands when several machines evolve together.
``model`` holds a model file's overrides (``runtime.config.load_model``; ``--model FILE``)
for every simulation of the run, evaluations and real swarm alike; it is saved with the
rest, so ``--resume`` simulates the same robots.

The fields are the run's settings as saved (flat, so checkpoints and stores of every version
read back); the worlds the run simulates are built from them once, as typed values:
``simulation()`` (the islands' evaluations), ``reality()`` (the in-swarm experiment) and
``derating_budget`` (the fitness derating's node budget). Every stage reads those, never the
loose fields.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from functools import cached_property
from typing import Any

from btlang.config import DEFAULT_CONTROLLER
from btlang.errors import BtlangError
from runtime.config import MAX_ROBOTS, SimConfig

# Island numbers are 0..MAX_ISLAND: an id is island * 10**9 + serial and must fit in SQLite's
# 64-bit integers, and a migrant from a higher island is refused on the wire.
MAX_ISLAND = 10**6
STARTS = ("random", "left", "mixed")
RANKINGS = ("mean", "lcb")  # btlang.evolution.selection.ranked

# The EAs a run can start from (btc evolve --ea NAME): the field values that differ from
# the dataclass's, which are the paper's. "default" is btlang's EA, each change kept because
# benchmarks/evolution.py showed it raises the fresh fitness of the champion
# (docs/evolution.md, docs/benchmarks.md).
EA_PRESETS: dict[str, dict] = {
    "paper": {},
    # Every non-elite slot is refilled each generation (the paper keeps 75% of them unchanged),
    # and 40% of the new individuals are mutants of a tournament winner (the paper: half
    # crossovers, half random trees; here 50% crossovers, 40% mutants, 10% random trees).
    # Evaluations start from random or left starts, half each, and the population is ranked by
    # the 95% lower bound (one lucky evaluation no longer tops an island): together they raised
    # the README job's fresh champions on five seeds from 0.190 to 0.247 (random starts) and
    # from 0.063 to 0.187 (left starts).
    # The last tenth of the generations race the elite (final_race): no new individuals, each
    # elite member evaluated about pop/elite times a generation, so that the run's recorded
    # fitness predicts the fresh one (paper scale, three seeds: r over the final elite from 0.24
    # to 0.62, the real swarm's last segment from 0.22 to 0.34; fresh champions 0.385, 0.247
    # and 0.333 against 0.385, 0.247 and 0.360 without it).
    "default": {"p_replace": 1.0, "p_mutant": 0.4, "start": "mixed", "rank": "lcb", "final_race": 0.1},
}


MAX_GENERATIONS = 1_000_000  # bounds that keep a typo (or a hostile file) from exhausting memory
MAX_MINUTES = 1e6


@dataclass(frozen=True)
class EAConfig:
    """Every setting of an evolution run (docs/evolution.md), frozen. Start from a preset:
    ``EAConfig.preset("default", pop=..., ...)`` (btlang's EA) or ``"paper"`` (the paper's)."""

    # --- the islands -----------------------------------------------------------------
    islands: int = 9
    # This process's islands are island_offset .. island_offset + islands - 1: give each
    # machine of a networked run (btc evolve --bind/--peer) its own range, so island
    # numbers, ids (island * 10**9 + serial), generators and scenarios stay distinct.
    island_offset: int = 0
    pop: int = 256
    init_depth: int = 6  # Koza's ramped half-and-half, depths 2..init_depth
    elite: int = 64  # the fittest n_elite go to the next generation unchanged
    p_replace: float = 0.25  # a non-elite slot is replaced (else copied unchanged)
    p_crossover: float = 0.5  # a replacement is a crossover of two elite parents (else a random tree)
    p_mutparam: float = 0.05  # passed to btlang.gp.mutate_params as its p
    p_mutpoint: float = 0.05  # passed to btlang.gp.mutate_point as its p
    p_mutsubtree: float = 0.05  # probability that a replacement gets btlang.gp.mutate_subtree
    # A replacement is a crossover with p_crossover, else a mutant (a copy of one tournament
    # winner with a subtree mutation) with p_mutant, else a random tree (paper: no mutants).
    p_mutant: float = 0.0
    subtree_depth: int = 4  # max depth of a subtree grown by subtree mutation
    tournament: int = 3  # modified tournament size (compares the 95% lower-confidence fitness)
    lcb_z: float = 1.96  # z of the lower-confidence bound mean - z*sqrt(var/n)
    size_limit: int = DEFAULT_CONTROLLER.memory_budget_nodes  # hard node limit of an evolved tree
    budget: int = DEFAULT_CONTROLLER.memory_budget_nodes  # memory budget of the fitness derating
    # --- migration ---------------------------------------------------------------------
    migrants: int = 8  # the 8 least fit are replaced by the 8 fittest heard
    migrant_memory: int = 8  # most recent individuals kept per source island
    # --- evaluations -------------------------------------------------------------------
    # Which preset the other fields started from ("paper" or "default", EA_PRESETS); the
    # fields themselves decide what runs.
    ea: str = "paper"
    evaluations: int = 1  # simulations of every individual per generation
    # Common random numbers: every individual of an island meets the same scenarios in a
    # generation (paper: each slot its own scenario).
    crn: bool = False
    start: str = "random"  # robots' start in evaluations: random | left | mixed (runtime.scenario)
    # "The fittest" (broadcast, real swarm, champion, best.bt without a fresh step): with 1,
    # the first by mean (paper); with m > 1, the highest 95% lower bound among individuals
    # with at least m evaluations (the first by mean when none has m yet).
    fittest_min_evals: int = 1
    # How an island ranks its population (the elite, "the fittest", who migration replaces):
    # "mean" (paper) or "lcb", the tournament's 95% lower bound (one evaluation counts half).
    rank: str = "mean"
    # The final race: the last final_race of the run's generations (a share, rounded down:
    # 0.1 of 84 is 8) breed nothing; in each, an island's elite (its `elite` best by its
    # ranking) shares the generation's pop * evaluations simulations, about pop / elite each,
    # and the rest of the population waits, unevaluated, for a place in the elite. The run ends
    # with each elite member measured on many scenarios, so its recorded fitness, the fittest
    # and the fresh step's candidates rest on more than luck. 0: off (the paper's: it breeds to
    # the last generation).
    final_race: float = 0.0
    # Island restarts: every restart_every generations one of this process's islands, in turn
    # (island_offset first), throws its population away for a new random one and takes no
    # migrants for restart_quarantine generations, so that what it finds grows apart from what
    # the others have converged on. Only restarts that end their quarantine before the final
    # race happen; they need two islands or more. 0: off (the paper's).
    restart_every: int = 0
    restart_quarantine: int = 10
    robots: int = 9
    seconds: float = 60.0  # simulated time per evaluation
    profile: str = "fast"
    backend: str = "bytecode"
    arch: str = "cpu"
    seed: int = 0
    # --- run length and experiment time -------------------------------------------------
    generations: int | None = None  # when set, overrides minutes
    minutes: float = 16.0  # experiment time of a run
    # Experiment time advances by this much per generation: the paper's measured mean
    # generation time (84 generations in ~16 min). Deterministic, so resume is exact.
    seconds_per_generation: float = 12.2
    # --- the in-swarm ("real") experiment -------------------------------------------------
    real_swarm: bool = True
    swap_every: float = 120.0  # seconds of experiment time between controller loads
    real_profile: str = "reality"
    real_start: str = "left"
    # --- the simulated model ---------------------------------------------------------------
    # Overrides of the robot, arena, controller and physics numbers (a validated model file,
    # runtime.config.load_model); empty: the built-in model. Not part of the hash.
    model: dict = field(default_factory=dict, hash=False)

    def __post_init__(self) -> None:
        self._check_types()
        checks = [
            (1 <= self.islands <= 10_000, "islands must be in 1..10000"),
            (self.island_offset >= 0, "island_offset must be 0 or more"),
            (self.island_offset + self.islands - 1 <= MAX_ISLAND,
             f"island numbers (island_offset + islands - 1) must be at most {MAX_ISLAND}"),
            (2 <= self.pop <= 100_000, "pop must be in 2..100000"),
            (0 <= self.elite <= self.pop, "elite must be between 0 and pop"),
            (self.elite >= 1, "elite must be at least 1 (the fittest is kept)"),
            (0 <= self.migrants <= self.pop, "migrants must be between 0 and pop"),
            (self.migrant_memory >= 1, "migrant_memory must be at least 1"),
            (1 <= self.tournament <= 1000, "tournament size must be in 1..1000"),
            (2 <= self.init_depth <= 12, "init_depth must be in 2..12"),
            (1 <= self.subtree_depth <= 12, "subtree_depth must be in 1..12"),
            (1 <= self.size_limit <= 318, "size_limit must be in 1..318 (the simulator holds 320 nodes "
                                          "with the two of the prefix)"),
            (self.budget >= 1, "budget must be at least 1"),
            (0.0 <= self.lcb_z <= 10.0, "lcb_z must be in [0, 10]"),
            (1 <= self.robots <= MAX_ROBOTS, f"robots must be in 1..{MAX_ROBOTS}"),
            (0 <= self.seed < 2**32, "seed must be in 0..2**32-1"),
            (math.isfinite(self.seconds) and self.seconds >= 0.1,
             "seconds must be a finite number, at least one control step (0.1 s)"),
            (self.generations is None or 0 <= self.generations <= MAX_GENERATIONS,
             f"generations must be 0..{MAX_GENERATIONS}"),
            (math.isfinite(self.minutes) and 0 < self.minutes <= MAX_MINUTES,
             f"minutes must be a positive number, at most {MAX_MINUTES:g}"),
            (math.isfinite(self.seconds_per_generation) and self.seconds_per_generation > 0,
             "seconds_per_generation must be a positive, finite number"),
            (math.isfinite(self.swap_every) and self.swap_every > 0,
             "swap_every must be a positive, finite number"),
            (self.p_crossover + self.p_mutant <= 1.0 + 1e-12,
             f"p_crossover + p_mutant must be at most 1 (the rest are random trees), got "
             f"{self.p_crossover:g} + {self.p_mutant:g}"),
            (self.ea in EA_PRESETS, f"ea must be one of {', '.join(EA_PRESETS)}"),
            (1 <= self.evaluations <= 64, "evaluations must be in 1..64"),
            (self.start in STARTS, f"start must be one of {', '.join(STARTS)}"),
            (self.fittest_min_evals >= 1, "fittest_min_evals must be at least 1"),
            (self.rank in RANKINGS, f"rank must be one of {', '.join(RANKINGS)}"),
            (0.0 <= self.final_race < 1.0, "final_race must be a share of the generations in [0, 1)"),
            (0 <= self.restart_every <= MAX_GENERATIONS, f"restart_every must be 0..{MAX_GENERATIONS}"),
            (0 <= self.restart_quarantine <= MAX_GENERATIONS,
             f"restart_quarantine must be 0..{MAX_GENERATIONS}"),
            (self.restart_every == 0 or self.islands >= 2,
             "restart_every needs two islands or more (one restarts while the others keep what they found)"),
        ]
        for p in ("p_replace", "p_crossover", "p_mutparam", "p_mutpoint", "p_mutsubtree", "p_mutant"):
            checks.append((0.0 <= getattr(self, p) <= 1.0, f"{p} must be in [0, 1]"))
        for ok, message in checks:
            if not ok:
                raise BtlangError(f"bad evolution setting: {message}")
        if self.model:
            from runtime.config import validate_model

            object.__setattr__(self, "model", validate_model(self.model, origin="model"))

    @property
    def race_generations(self) -> int:
        """How many of the run's last generations race (``final_race`` of them, rounded down; never
        the first generation, which has nothing evaluated to race)."""
        total = self.total_generations
        return min(math.floor(self.final_race * total + 1e-9), max(total - 1, 0))

    @property
    def race_start(self) -> int:
        """The first generation of the final race (``total_generations`` when there is none)."""
        return self.total_generations - self.race_generations

    def racing(self, generation: int) -> bool:
        """Whether ``generation`` is one of the final race's (the last ``race_generations``)."""
        return self.race_generations > 0 and generation >= self.race_start

    def restarts(self, island: int, generation: int) -> bool:
        """Whether ``island`` starts ``generation`` with a new random population (``restart_every``:
        at generations P, 2P, ... the islands in turn, while the quarantine ends before the race)."""
        p, local = self.restart_every, island - self.island_offset
        if p <= 0 or generation <= 0 or generation % p or not 0 <= local < self.islands:
            return False
        return ((generation // p - 1) % self.islands == local and generation < self.race_start
                and generation + self.restart_quarantine <= self.race_start)

    @property
    def total_generations(self) -> int:
        """Generations in a run: ``generations`` if set, else as many as fit in ``minutes``."""
        if self.generations is not None:
            return self.generations
        return math.ceil(self.minutes * 60.0 / self.seconds_per_generation - 1e-9)

    def simulation(self, start: str | None = None) -> SimConfig:
        """The world every evaluation simulates: the run's robots, seconds, profile and model,
        robots starting as ``start`` (default: the run's ``start``)."""
        world = self._simulation
        return world if start is None or start == world.start else replace(world, start=start)

    def reality(self) -> SimConfig:
        """The world of the in-swarm experiment: the run's robots and model under ``real_profile``,
        ``real_start`` poses, one segment (``swap_every`` seconds) per simulation."""
        return self._reality

    @cached_property
    def _simulation(self) -> SimConfig:
        return SimConfig(robots=self.robots, seconds=self.seconds, profile=self.profile,
                         start=self.start).with_model(self.model)

    @cached_property
    def _reality(self) -> SimConfig:
        return SimConfig(robots=self.robots, seconds=self.swap_every, profile=self.real_profile,
                         start=self.real_start).with_model(self.model)

    @property
    def derating_budget(self) -> int:
        """The node budget of the fitness derating (``runtime.fitness.evo_fitness``): ``budget``,
        unless the model sets the controller's ``memory_budget_nodes`` (evolved trees stay
        within ``size_limit`` either way)."""
        controller = self.model.get("controller", {})
        return int(controller.get("memory_budget_nodes", self.budget))

    @property
    def batch(self) -> int:
        """Simulations of one generation of this process's islands (one simulator launch)."""
        return self.islands * self.pop * self.evaluations

    def to_dict(self) -> dict:
        return asdict(self)

    def _check_types(self) -> None:
        """Every field of its declared type (a config may come from a checkpoint, a file):
        integers are ints (not bools, not 1e6), numbers finite ints or floats, and so on."""
        for f in fields(self):
            value, want = getattr(self, f.name), str(f.type)
            if want == "int | None" and value is None:
                continue
            if want.startswith("int"):
                ok = type(value) is int
            elif want == "float":
                ok = type(value) in (int, float) and math.isfinite(value)
            elif want in ("bool", "str", "dict"):
                ok = type(value).__name__ == want
            else:
                continue
            if not ok:
                kind = {"float": "a finite number", "int": "an integer",
                        "int | None": "an integer"}.get(want, want)
                raise BtlangError(f"bad evolution setting: {f.name} must be {kind}, found {value!r:.40}")

    @classmethod
    def from_dict(cls, data: dict) -> EAConfig:
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in known})

    @classmethod
    def preset(cls, name: str, **changes: Any) -> EAConfig:
        """The named preset (``EA_PRESETS``) with ``changes`` on top (``None`` values ignored).
        A ``pop`` given without ``elite`` or ``migrants`` scales them as the paper's 64 and 8 of
        256 (``scaled_to_pop``), as ``btc evolve --pop`` does."""
        if name not in EA_PRESETS:
            raise BtlangError(f"unknown EA {name!r}; choose one of {', '.join(EA_PRESETS)}")
        given = {k: v for k, v in changes.items() if v is not None}
        if "pop" in given:
            given = {**scaled_to_pop(given["pop"], given.get("elite"), given.get("migrants")), **given}
        return cls(ea=name, **EA_PRESETS[name]).with_overrides(**given)

    def with_overrides(self, **changes: Any) -> EAConfig:
        """A copy with the given fields changed; ``None`` values are ignored."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})


def scaled_to_pop(pop: Any, elite: int | None = None, migrants: int | None = None) -> dict[str, Any]:
    """The elite and migration count for a population of ``pop``, each as given or else scaled as
    the paper's (64 of 256, at least 1; 8 migrants, at most what the elite leaves, at least 1)."""
    if type(pop) is not int or pop < 1:
        return {}  # the config's own validation names the bad pop
    base = EAConfig()
    if elite is None:
        elite = max(1, round(pop * base.elite / base.pop))
    if migrants is None:
        migrants = min(base.migrants, max(1, pop - elite))
    return {"elite": elite, "migrants": migrants}
