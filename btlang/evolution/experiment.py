"""The paper's experiment: N independent runs of the island-model EA (``btc experiment``;
docs/evolution.md, "Experiments").

Run k (1..N) lives in ``DIR/run-KK`` (a run directory like any ``btc evolve --out``), with the
seed ``seed + k - 1`` and otherwise the same settings. ``DIR/experiment.json`` (the plan, written
atomically before any run starts) holds the settings, the number of runs and the fresh-evaluation
size. Continuing an experiment (``btc experiment --resume DIR``) keeps every finished run, resumes
interrupted ones from their checkpoints (exactly as ``btc evolve --resume``) and starts the rest,
so a crash or a killed worker costs at most the generation in progress. Runs go one after
another in this process (engine ``local``) or as Ray tasks (``btlang.evolution.ray_engine``);
each run is the same computation either way, so an experiment's results do not depend on the
engine. ``btc experiment`` and ``btlang.experiment`` both start or continue a plan here
(``create_plan``/``continue_plan``, ``read_plan``) and run what is left with ``run_pending``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from btlang.files import atomic_write

if TYPE_CHECKING:
    from btlang.evolution.episode import Fitness
    from btlang.evolution.run import GenerationSummary

PLAN = "experiment.json"
PLAN_FORMAT = 1
MAX_RUNS = 1000
RUNS = 20  # the paper's Table 2
FRESH = 256  # held-out scenarios per candidate in each run's fresh evaluation
ENGINES = ("local", "ray")


@dataclass(frozen=True)
class Plan:
    """What an experiment is: ``runs`` runs of ``config`` (run k with seed ``config.seed + k - 1``),
    each ending with a fresh evaluation of ``fresh`` held-out scenarios per candidate; ``fitness``:
    the run stores' name of the Python fitness the runs evolve for (``btlang.experiment(...,
    fitness=f)``), None for the paper's."""

    runs: int
    config: EAConfig
    fresh: int = FRESH
    fitness: str | None = None

    def __post_init__(self) -> None:
        if type(self.runs) is not int or not 1 <= self.runs <= MAX_RUNS:
            raise BtlangError(f"an experiment has 1..{MAX_RUNS} runs, got {self.runs!r}")
        if type(self.fresh) is not int or self.fresh < 0:
            raise BtlangError(f"fresh must be 0 or a number of held-out scenarios, got {self.fresh!r}")
        if self.fitness is not None and not isinstance(self.fitness, str):
            raise BtlangError(f"fitness must be the name of a fitness function, got {self.fitness!r}")
        if self.config.seed + self.runs - 1 >= 2**32:
            raise BtlangError(f"seeds {self.config.seed}..{self.config.seed + self.runs - 1} pass 2**32-1: "
                              "choose a smaller --seed")

    def run_config(self, k: int) -> EAConfig:
        """Run k's settings (k = 1..runs)."""
        return self.config.with_overrides(seed=self.config.seed + k - 1)

    def to_json(self) -> dict[str, Any]:
        named = {} if self.fitness is None else {"fitness": self.fitness}
        return {"format": PLAN_FORMAT, "runs": self.runs, "fresh": self.fresh, **named,
                "config": self.config.to_dict()}

    @staticmethod
    def from_json(data: object, where: str) -> Plan:
        """The plan in ``data`` (read from ``where``), validated."""
        if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise BtlangError(f"{where}: not an experiment plan of format {PLAN_FORMAT} (found {found!r})")
        try:
            return Plan(data["runs"], EAConfig.from_dict(data["config"]), data["fresh"], data.get("fitness"))
        except KeyError as e:
            raise BtlangError(f"{where}: damaged experiment plan: no {e.args[0]!r}") from None
        except (TypeError, ValueError, AttributeError) as e:
            raise BtlangError(f"{where}: damaged experiment plan: {e}") from None
        except BtlangError as e:
            raise BtlangError(f"{where}: damaged experiment plan: {e}") from None


def run_directory(out: Path, k: int) -> Path:
    return out / f"run-{k:02d}"


def create_plan(out: Path, plan: Plan) -> None:
    """Write ``plan`` into a new experiment folder ``out`` (a BtlangError if it holds one)."""
    if (out / PLAN).exists():
        raise BtlangError(f"{out}: already holds an experiment (continue it with btc experiment --resume "
                          f"{out}, or choose another --out)")
    if out.exists() and not out.is_dir():
        raise BtlangError(f"{out}: is a file, not a folder")
    if out.is_dir() and any(out.iterdir()):
        raise BtlangError(f"{out}: is not empty; an experiment starts in a new or empty folder")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / PLAN, json.dumps(plan.to_json(), indent=1) + "\n")


def continue_plan(out: Path, plan: Plan) -> None:
    """``out`` made an experiment folder of ``plan`` (``create_plan``), or, when it holds one
    already, checked to hold the same plan (a BtlangError naming the differences otherwise), so
    that running it again continues it."""
    if not (out / PLAN).exists():
        create_plan(out, plan)
        return
    found = read_plan(out)
    there, here = _settings(found), _settings(plan)
    changed = [k for k in here if here[k] != there.get(k)]
    if changed:
        shown = ", ".join(f"{k} {there.get(k)!r} there, {here[k]!r} asked" for k in changed[:3])
        raise BtlangError(f"{out}: holds another experiment ({shown}{', ...' if len(changed) > 3 else ''}); "
                          "continue it with its own settings, or choose another folder")


def _settings(plan: Plan) -> dict[str, Any]:
    """A plan's settings, flat and as its JSON reads back (tuples as lists), for comparing."""
    data = json.loads(json.dumps(plan.to_json()))
    return {"runs": data["runs"], "fresh": data["fresh"], "fitness": data.get("fitness"), **data["config"]}


def pending_runs(out: Path, plan: Plan) -> list[int]:
    """The numbers of the runs of ``plan`` in ``out`` that have not finished, in order."""
    return [k for k in range(1, plan.runs + 1) if run_state(run_directory(out, k)) != "finished"]


def run_pending(out: Path, plan: Plan, runs: list[int], *, engine: str = "local", address: str | None = None,
                should_stop: Callable[[], bool] | None = None, on_run: Callable[[int], None] | None = None,
                progress: Callable[[int, GenerationSummary], None] | None = None,
                tick: Callable[[], None] | None = None, fitness: Fitness | None = None) -> bool:
    """Bring ``runs`` (numbers 1..plan.runs) of the experiment in ``out`` to their end. Engine
    ``local``: one after another in this process, ``on_run(k)`` before run k starts,
    ``progress(k, summary)`` after each of its generations, until ``should_stop()`` (then
    False: the rest stay to continue). Engine ``ray``: as Ray tasks (``ray_engine.run_all``, on
    the cluster at ``address`` or a local Ray), ``tick()`` about every second. ``fitness``: the
    function the plan's runs evolve for (its name is ``plan.fitness``; None for the paper's)."""
    from btlang.evolution.episode import same_fitness

    if engine not in ENGINES:
        raise BtlangError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    same_fitness(plan.fitness, fitness, out, "continue")
    if engine == "ray":
        from btlang.evolution.ray_engine import run_all

        if runs:
            run_all(plan, out, runs, address, tick or (lambda: None), fitness)
        return True
    for k in runs:
        if on_run is not None:
            on_run(k)
        step = None if progress is None else (lambda summary, k=k: progress(k, summary))
        if run_one(plan.run_config(k), run_directory(out, k), plan.fresh, should_stop, step,
                   fitness) != "finished":
            return False
    return True


def read_plan(out: Path) -> Plan:
    path = out / PLAN
    if not path.is_file():
        raise BtlangError(f"{out}: not an experiment folder (no {PLAN})")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as e:
        raise BtlangError(f"{path}: unreadable experiment plan: {type(e).__name__}: {e}") from None
    return Plan.from_json(data, str(path))


def run_state(directory: Path) -> str:
    """"new" (nothing worth keeping), "begun" (a checkpoint to resume from) or "finished" (the EA
    ran to its end and best.bt was written)."""
    from btlang.evolution.run import CHECKPOINT
    from btlang.evolution.store import RunStore

    if not (directory / CHECKPOINT).exists():
        return "new"
    if (directory / "best.bt").exists():
        store = RunStore.open(directory)
        try:
            if store.info()["status"] == "finished":
                return "finished"
        finally:
            store.close(None)
    return "begun"


def never_began(directory: Path) -> bool:
    """True for a run folder whose start failed or was killed before the run's first checkpoint
    (the store is created before the simulator compiles): a store of this schema without a
    checkpoint and without a single recorded generation, so nothing of value would be lost
    (``btc evolve --out`` and ``run_one`` then start it again in place)."""
    from btlang.evolution.run import CHECKPOINT
    from btlang.evolution.store import RunStore

    if (directory / CHECKPOINT).exists():
        return False
    try:
        store = RunStore.open(directory)
    except BtlangError:
        return False  # not a run store of ours: never touched
    try:
        return not store.generations()
    finally:
        store.close(None)


def clear_unbegun(directory: Path) -> None:
    """Remove the store of a run that ``never_began``."""
    from btlang.evolution.store import DB_NAME

    for name in (DB_NAME, DB_NAME + "-wal", DB_NAME + "-shm"):
        (directory / name).unlink(missing_ok=True)


def run_one(config: EAConfig, directory: Path, fresh: int, should_stop: Callable[[], bool] | None = None,
            progress: Callable[[GenerationSummary], None] | None = None,
            fitness: Fitness | None = None) -> str:
    """Bring the run in ``directory`` to its end: start it (``config``), or resume it from its
    checkpoint, or leave it when finished; then the fresh evaluation and best.bt, as ``btc
    evolve`` ends. ``progress(summary)`` follows each generation; ``fitness``: a Python fitness
    for the EA and the fresh evaluation (as ``btlang.evolve``'s; None: the paper's). Returns
    "finished", or "interrupted" when ``should_stop()`` stopped it."""
    from btlang.evolution.episode import fitness_name, same_fitness
    from btlang.evolution.results import finish_run
    from btlang.evolution.run import Evolution, default_evaluator
    from btlang.evolution.store import DB_NAME, RunStore

    named = None if fitness is None else fitness_name(fitness)

    state = run_state(directory)
    if state == "finished":
        return "finished"
    if state == "new":
        if (directory / DB_NAME).exists():  # a start that never checkpointed, or a damaged run
            if not never_began(directory):
                raise BtlangError(f"{directory}: its store holds generations but there is no checkpoint to "
                                  "resume from; move the run away to redo it (nothing was changed)")
            clear_unbegun(directory)
        settings = config.to_dict() if named is None else dict(config.to_dict(), fitness=named)
        store = RunStore.create(directory, settings)
        try:
            evo = Evolution.new(config, default_evaluator(config, fitness), out_dir=directory, store=store)
        except BaseException:
            store.close("failed")
            raise
    else:
        store = RunStore.open(directory)
        try:
            same_fitness(store.config.get("fitness"), fitness, directory, "continue")
            evaluate = default_evaluator(EAConfig.from_dict(store.config), fitness)
            evo = Evolution.resume(directory, evaluate, store=store)
        except BaseException:
            store.close(None)
            raise
    return finish_run(evo, store, directory, fresh=fresh, progress=progress, should_stop=should_stop,
                      fitness=fitness, named=named)
