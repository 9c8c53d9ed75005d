"""Evolution runs as Python objects (``btlang.evolve``, ``open_run``; docs/api.md).

``evolve`` is ``btc evolve`` without the terminal: the same engine (``btlang.evolution``:
islands, run store, checkpoints, the fresh evaluation of the candidates, ``best.bt`` and
``best.reduced.bt``) writing a run directory that every ``btc runs``/``report``/``metrics``
command reads, and ``btc evolve --resume DIR`` continues. ``open_run`` reads such a directory
back as a ``Run``: settings, per-generation history, champion, fresh fitness, and (with pandas)
its tables as DataFrames. ``evolve(..., fitness=f)`` evolves for a fitness of the caller's own,
``f(episode)`` of every simulation (``Episode``, ``btlang.evolution.episode``), in the EA and in
the fresh evaluation that picks the champion.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from btlang.api import arguments as check
from btlang.ast import Node
from btlang.errors import UsageError
from btlang.evolution.config import EAConfig
from btlang.evolution.episode import Episode
from btlang.evolution.network import Network

if TYPE_CHECKING:
    import pandas

    from btlang.analysis.segments import SegmentRecord
    from btlang.evolution.fresh import FreshResult
    from btlang.evolution.run import Evolution, GenerationSummary
    from btlang.evolution.store import RunStore

__all__ = ["EAConfig", "Episode", "Generation", "Network", "Run", "evaluate_fresh", "evolve", "island",
           "make_keys", "open_run", "resume"]

TABLES = ("population", "generations", "individuals", "migrations", "fresh")
PAPER_FITNESS = "paper"  # Run.fitness of a run evolved for the paper's f_evo (no "fitness" in its store)


@dataclass(frozen=True)
class Generation:
    """One generation of a run, over all its islands (island order).

    ``generation`` counts from 0. ``best``: per island, the EA fitness (mean f_evo over its
    evaluations) of the island's fittest; ``mean``: per island, the mean of the generation's
    evaluations. ``ea_fitness`` (the paper's Table 2 figure: the mean of ``best``) and
    ``population_mean`` (the mean of ``mean``) are the EA's own, noisy figures, not a
    controller's fitness (measure that fresh with ``simulate``). ``experiment_time``: experiment
    seconds at its end; ``eval_seconds``: wall seconds its evaluations took."""

    generation: int
    best: tuple[float, ...]
    mean: tuple[float, ...]
    experiment_time: float
    eval_seconds: float
    sims_per_second: float

    @property
    def ea_fitness(self) -> float:
        return float(np.mean(self.best)) if self.best else math.nan

    @property
    def population_mean(self) -> float:
        return float(np.mean(self.mean)) if self.mean else math.nan


def _from_summary(s: GenerationSummary) -> Generation:
    return Generation(s.generation, tuple(s.best), tuple(s.mean), s.experiment_time, s.eval_seconds,
                      s.sims_per_second)


def _nan(x: float | None) -> float:
    return math.nan if x is None else float(x)


@dataclass(frozen=True, eq=False)
class Run:
    """A run directory read back (``open_run``, ``evolve``): a snapshot taken when it was opened.

    ``config``: the run's ``EAConfig``; ``status``: ``running``, ``finished``, ``interrupted`` or
    ``failed``; ``history``: one ``Generation`` per completed generation; ``champion``: the run's
    result as the robot runs it, prefix included (``best.bt``: the best candidate by fresh
    fitness, or the EA's fittest when the run was not evaluated afresh; None before the first
    generation); ``fresh``: the newest fresh evaluation of the candidates, best first
    (``btlang.evolution.fresh.FreshResult``: id, tree, source, n, mean, std, ci95, seed, ...).
    ``fitness``: ``paper`` (f_evo in the EA, f_raw fresh) or, for a run evolved with a fitness
    function of its own, ``custom: module.qualname``: then every EA and fresh figure is that
    function's."""

    directory: Path
    config: EAConfig
    status: str
    history: tuple[Generation, ...]
    champion: Node | None
    fresh: tuple[FreshResult, ...]
    fitness: str = PAPER_FITNESS

    @property
    def generations(self) -> int:
        return len(self.history)

    def __repr__(self) -> str:
        return (f"Run({str(self.directory)!r}, {self.status}, {self.generations}/"
                f"{self.config.total_generations} generations, {self.config.islands} islands x "
                f"{self.config.pop})")

    def segments(self) -> list[SegmentRecord]:
        """The in-swarm experiment's real-swarm segments (``btc metrics RUN``): each with its
        f_real, the tree of every robot and, where its log was kept, its behaviour metrics."""
        from btlang.analysis.segments import run_segments

        return run_segments(self.directory)

    def history_frame(self) -> pandas.DataFrame:
        """The history as a pandas DataFrame, one row per generation: ``generation``,
        ``experiment_time``, ``ea_fitness``, ``population_mean``, ``best`` (the best island's
        EA fitness), ``eval_seconds``, ``sims_per_second``. Needs pandas (ImportError without)."""
        pd = _pandas("Run.history_frame")
        return pd.DataFrame([{"generation": g.generation, "experiment_time": g.experiment_time,
                              "ea_fitness": g.ea_fitness, "population_mean": g.population_mean,
                              "best": max(g.best) if g.best else math.nan, "eval_seconds": g.eval_seconds,
                              "sims_per_second": g.sims_per_second} for g in self.history],
                            columns=["generation", "experiment_time", "ea_fitness", "population_mean", "best",
                                     "eval_seconds", "sims_per_second"])

    def to_dataframe(self, table: str = "population") -> pandas.DataFrame:
        """One of the run store's tables as a pandas DataFrame (docs/store.md), read now:
        ``population`` (every island's population at every generation: island, generation, slot,
        individual_id, n_evals, mean, var, origin_island, born_generation, operator, parents,
        tree; what ``btc runs export`` writes), ``generations``, ``individuals``, ``migrations`` or
        ``fresh`` (the newest fresh evaluation, best first). Needs pandas (ImportError without)."""
        from btlang.evolution.store import RunStore

        if table not in TABLES:
            raise UsageError(f"table must be one of {', '.join(TABLES)}, got {table!r:.40}")
        pd = _pandas("Run.to_dataframe")
        store = RunStore.open(self.directory)
        try:
            source: dict[str, Callable[[], Any]] = {
                "population": store.history, "individuals": store.all_individuals,
                "generations": store.generations, "migrations": store.migrations, "fresh": store.fresh}
            return pd.DataFrame([dict(r) for r in source[table]()])
        finally:
            store.close(None)  # a reader leaves the run's status as it is


def _pandas(what: str) -> Any:
    try:
        import pandas
    except ImportError:
        raise ImportError(f"{what} needs pandas, which is not installed: pip install pandas "
                          "(btlang's 'notebook' extra pins it: pip install -e '.[notebook]')") from None
    return pandas


def open_run(directory: str | os.PathLike[str]) -> Run:
    """The run in ``directory`` (written by ``evolve`` or ``btc evolve``; its ``run.sqlite`` may
    be given instead), read as Python objects. Raises ``BtlangError`` for a directory that holds
    no run store or a damaged one. A run still going on may be read: it is a snapshot."""
    from btlang.ast import with_prefix
    from btlang.evolution.fresh import stored
    from btlang.evolution.store import RunStore
    from btlang.parser import parse, parse_file

    store = RunStore.open(check.path("directory", directory))
    try:
        config = EAConfig.from_dict(store.config)
        status = str(store.info()["status"])
        by_generation: dict[int, list[dict[str, Any]]] = {}
        for row in store.generations():
            by_generation.setdefault(int(row["generation"]), []).append(row)
        history = tuple(
            Generation(g, tuple(_nan(r["best_fitness"]) for r in rows),
                       tuple(_nan(r["mean_fitness"]) for r in rows), (g + 1) * config.seconds_per_generation,
                       _nan(rows[0]["wall_time"]), _nan(rows[0]["sims_per_s"]))
            for g, rows in sorted(by_generation.items()))
        fresh = tuple(stored(store))
        best = store.best()
        where = store.directory
        fitness = str(store.config.get("fitness") or PAPER_FITNESS)
    finally:
        store.close(None)  # a reader leaves the run's status as it is
    champion: Node | None = None
    if (where / "best.bt").is_file():
        champion = parse_file(str(where / "best.bt")).root
    elif fresh:
        champion = with_prefix(parse(fresh[0].tree, f"<individual {fresh[0].id}>"))
    elif best is not None:
        champion = with_prefix(parse(best["tree"], f"<individual {best['id']}>"))
    return Run(where, config, status, history, champion, fresh, fitness)


def evolve(config: EAConfig, directory: str | os.PathLike[str], *,
           progress: Callable[[Generation], object] | None = None, fresh: int = 256,
           fitness: Callable[[Episode], float] | None = None, engine: str = "local",
           address: str | None = None, actors: int | None = None, network: Network | None = None) -> Run:
    """Run the island-model EA that ``btc evolve`` runs, with ``config``'s settings, recording
    everything in a new run directory ``directory`` (``btc runs show DIR`` reads it; an interrupted
    run continues with ``resume(DIR)`` or ``btc evolve --resume DIR``), and return it as a ``Run``.

    ``progress(generation)`` is called after every generation with its ``Generation``; returning
    ``False`` stops the run after that generation (status ``interrupted``). At the end the
    candidates are evaluated afresh on ``fresh`` held-out scenarios each (0: skip), and the best
    by that fresh fitness is written as ``DIR/best.bt`` and reduced as ``DIR/best.reduced.bt``:
    ``Run.champion``. Build ``config`` with ``EAConfig.preset("default", islands=..., pop=...,
    ...)`` (docs/evolution.md gives every setting).

    ``fitness(episode)``: a fitness of your own, a finite real number for each simulation's
    ``Episode`` (higher is fitter), used by the EA instead of the paper's f_evo and by the fresh
    evaluation instead of f_raw, so it also picks the champion; the real swarm's segments keep the
    paper's f_real. An exception it raises propagates as it is; ``btc evolve --resume`` cannot
    continue such a run (the store names the function but cannot hold it): ``resume(directory,
    fitness=f)`` does.

    ``engine="ray"`` (``btc evolve --engine ray``): the simulations on ``actors`` Ray actors
    (default: one per island, up to the CPUs), on a local Ray or the cluster at ``address``; the
    same run as in this process. ``network`` (``btc evolve --bind/--peer``): this process's
    islands exchange migrants with islands in other processes or machines (``Network``; not
    reproducible, and not with Ray). Raises ``UsageError`` for a bad argument, ``BtlangError``
    for bad settings, a directory that already holds a run, or a fitness result that is not a
    finite real number."""
    from btlang.evolution import launch
    from btlang.evolution.episode import fitness_name

    check.instance("config", config, EAConfig, "btlang.EAConfig.preset('default', ...)")
    check.whole("fresh", fresh, low=0)
    _check_callbacks(progress, fitness)
    settings = _engine(engine, address, actors, network, config.islands)
    out = Path(check.path("directory", directory))
    config.simulation()  # a bad model or world is refused before anything is written
    config.reality()
    named = None if fitness is None else fitness_name(fitness)
    evo, store = launch.start(config, out, fitness=fitness, named=named, engine=settings,
                              network=None if network is None else network.settings(), warn=_warn)
    return _run_to_end(evo, store, out, progress, fresh, fitness, named)


def island(config: EAConfig, directory: str | os.PathLike[str], network: Network, *, index: int = 0,
           progress: Callable[[Generation], object] | None = None, fresh: int = 0,
           fitness: Callable[[Episode], float] | None = None) -> Run:
    """One island of a networked island model in this process (``btc island``): island number
    ``index`` (unique among its peers) of ``config``'s settings, without a real swarm, exchanging
    migrants over ``network``, recording in ``directory/island-INDEX`` (``btc runs show
    directory`` reads every island's store together). The island's fittest is written as its
    ``best.bt``; ``fresh`` held-out scenarios (default 0, as ``btc island``) evaluate its
    candidates first. An interrupted island continues with ``resume(directory/island-INDEX)``.
    ``progress`` and ``fitness`` as for ``evolve``; the same exceptions."""
    from btlang.evolution import launch
    from btlang.evolution.episode import fitness_name

    check.instance("config", config, EAConfig, "btlang.EAConfig.preset('default', ...)")
    check.instance("network", network, Network, "btlang.Network('tcp://*:5701', peers=(...))")
    check.whole("index", index, low=0)
    check.whole("fresh", fresh, low=0)
    _check_callbacks(progress, fitness)
    one = config.with_overrides(islands=1, island_offset=index, real_swarm=False)
    out = Path(check.path("directory", directory)) / f"island-{index}"
    one.simulation()
    named = None if fitness is None else fitness_name(fitness)
    evo, store = launch.start(one, out, fitness=fitness, named=named, network=network.settings(),
                              extra={"island": index}, warn=_warn)
    return _run_to_end(evo, store, out, progress, fresh, fitness, named)


def _engine(engine: object, address: object, actors: object, network: object, islands: int) -> dict | None:
    """The engine settings of an ``evolve`` call (None: this process), every argument checked."""
    from btlang.evolution.launch import ray_settings

    check.engine(engine, address)
    if network is not None:
        check.instance("network", network, Network, "btlang.Network('tcp://*:5701', peers=(...))")
    if engine != "ray":
        if actors is not None:
            raise UsageError("actors needs engine='ray'")
        return None
    if network is not None:
        raise UsageError("engine='ray' runs a run's islands together; network links runs over ZeroMQ")
    if actors is not None:
        check.whole("actors", actors, low=1, high=islands)
    check.reachable_engine(engine, address)  # an unreachable cluster, before anything is written
    return ray_settings(address if isinstance(address, str) else None,
                        actors if isinstance(actors, int) else None, islands)


def _warn(message: str) -> None:
    """A warning the API gives (an open network link), as Python warnings are given."""
    import warnings

    warnings.warn(message, stacklevel=6)  # the caller of evolve, island or resume


def _run_to_end(evo: Evolution, store: RunStore, out: Path, progress: Callable[[Generation], object] | None,
                fresh: int, fitness: Callable[[Episode], float] | None, named: str | None) -> Run:
    """``evolve``'s and ``resume``'s end: the generations (``progress`` may stop them), then the
    fresh evaluation and best.bt, even when stopped; the run as a ``Run``."""
    from btlang.evolution.results import finish_run

    stop = False

    def step(summary: GenerationSummary) -> None:
        nonlocal stop
        if progress is not None and progress(_from_summary(summary)) is False:
            stop = True

    finish_run(evo, store, out, fresh=fresh, progress=step, should_stop=lambda: stop, fitness=fitness,
               named=named, results_when_stopped=True)
    return open_run(out)


def resume(directory: str | os.PathLike[str], *, progress: Callable[[Generation], object] | None = None,
           fresh: int = 256, fitness: Callable[[Episode], float] | None = None,
           generations: int | None = None, minutes: float | None = None, network: Network | None = None,
           address: str | None = None, actors: int | None = None) -> Run:
    """Continue the run in ``directory`` from its checkpoint (``btc evolve --resume DIR``), to its
    end or to ``generations`` in all (or ``minutes`` of experiment time), with ``progress`` and
    ``fresh`` as for ``evolve``; the same run as one that never stopped, and the run as a ``Run``.

    A run evolved for a fitness of your own (``evolve(..., fitness=f)``; ``Run.fitness`` names it)
    continues only with that function again as ``fitness`` (its module and name must be the ones
    the store recorded), and a run of the paper's fitness only without one. A run on Ray resumes
    on Ray (``address``/``actors`` move it to another cluster or actor count); a networked run or
    island (``btlang.island``: give ``directory/island-INDEX``) resumes on its saved network, or on
    ``network`` instead. Raises ``BtlangError`` for a directory without a checkpoint, a damaged one
    or such a mismatch."""
    from btlang.evolution import launch

    out = Path(check.path("directory", directory))
    check.whole("fresh", fresh, low=0)
    if generations is not None:
        check.whole("generations", generations)
    if minutes is not None:
        check.number("minutes", minutes, 0.0, 1e7)
    _check_callbacks(progress, fitness)
    if network is not None:
        check.instance("network", network, Network, "btlang.Network('tcp://*:5701', peers=(...))")
    if address is not None and not isinstance(address, str):
        raise UsageError(f"address must be a str (HOST:PORT), got {type(address).__name__}")
    if actors is not None:
        check.whole("actors", actors, low=1)
    settings = None if network is None else network.settings()
    evo, store, named = launch.resume(out, fitness=fitness, network=settings, address=address, actors=actors,
                                      generations=generations, minutes=minutes, warn=_warn)
    return _run_to_end(evo, store, out, progress, fresh, fitness, named)


def _check_callbacks(progress: object, fitness: object) -> None:
    """``progress`` and ``fitness`` each None or a function (a UsageError naming it otherwise)."""
    if progress is not None and not callable(progress):
        raise UsageError(f"progress must be a function of one Generation, got {type(progress).__name__}")
    if fitness is not None and not callable(fitness):
        raise UsageError("fitness must be a function of one btlang.Episode returning a number, "
                         f"got {type(fitness).__name__}")


def evaluate_fresh(run: Run | str | os.PathLike[str], *, n: int = 256, start: str = "random",
                   fitness: Callable[[Episode], float] | None = None) -> tuple[FreshResult, ...]:
    """Evaluate a run's candidates afresh now (``btc runs best DIR --fresh N --start S``): every
    island's final elite and every generation's champion, on ``n`` held-out scenarios each from
    ``start`` poses (random, left or mixed), recorded in the run store as its newest fresh
    evaluation (``open_run(...).fresh`` then reads it); returns the results, best fresh mean
    first. A run evolved for a fitness of its own is scored by that function, given again as
    ``fitness`` (as for ``resume``). Raises ``BtlangError`` for a directory without a run store or
    such a mismatch, ``UsageError`` for bad arguments."""
    from btlang.evolution.config import STARTS
    from btlang.evolution.episode import same_fitness
    from btlang.evolution.fresh import fresh_evaluate, ranked
    from btlang.evolution.store import RunStore

    where = run.directory if isinstance(run, Run) else run
    out = Path(check.path("run", where))
    check.whole("n", n)
    if start not in STARTS:
        raise UsageError(f"start must be one of {', '.join(STARTS)}, got {start!r:.40}")
    _check_callbacks(None, fitness)
    store = RunStore.open(out)
    try:
        same_fitness(store.config.get("fitness"), fitness, out, "be evaluated afresh")
        return tuple(ranked(fresh_evaluate(store, n=n, start=start, fitness=fitness)))
    finally:
        store.close(None)  # the run's status stays as it is


def make_keys(directory: str | os.PathLike[str]) -> Path:
    """A new CURVE key pair for authenticated migration (``btc keys DIR``) in ``directory``
    (created if needed): ``swarm.key`` (public) and ``swarm.key_secret`` (readable by its owner
    only); copy the folder to every machine of a networked run and give ``--keys DIR`` to each
    ``btc evolve --bind`` and ``btc island``. Never replaces an existing pair. Returns the secret
    file's path; raises ``BtlangError`` when the folder already holds keys or cannot be written."""
    from btlang.evolution.transport import make_keys as make

    return make(check.path("directory", directory))
