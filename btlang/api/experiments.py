"""The paper's N-run experiment as Python objects (``btlang.experiment``, ``open_experiment``;
docs/api.md).

``experiment`` is ``btc experiment`` without the terminal: the same plan file, run folders and
engines (``btlang.evolution.experiment``: ``continue_plan``, ``pending_runs``, ``run_pending``;
Ray through ``btlang.evolution.ray_engine``) and the same Table 2 and Figure 2
(``btlang.analysis.experiment``), so ``btc experiment --resume DIR`` continues what it began and
the other way round. Calling it again on the same folder with the same plan continues the
experiment; ``open_experiment`` reads one back as an ``Experiment``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from btlang.api import arguments as check
from btlang.api.runs import PAPER_FITNESS, Generation, Run, _from_summary, _pandas, open_run
from btlang.errors import BtlangError, UsageError
from btlang.evolution.config import EAConfig
from btlang.evolution.experiment import ENGINES, FRESH, MAX_RUNS, Plan, run_directory

if TYPE_CHECKING:
    import pandas

    from btlang.evolution.episode import Episode, Fitness
    from btlang.evolution.run import GenerationSummary

__all__ = ["Experiment", "experiment", "open_experiment"]

Progress = Callable[[int, Generation], object]
POLL_S = 2.0  # how often the Ray engine's runs are read for progress


@dataclass(frozen=True, eq=False)
class Experiment:
    """An experiment folder read back (``experiment``, ``open_experiment``): a snapshot taken when
    it was opened.

    ``config``: the plan's ``EAConfig`` (run k has seed ``config.seed + k - 1``, every other
    setting shared); ``fresh``: held-out scenarios per candidate in each run's fresh evaluation;
    ``runs``: run k's ``Run`` at index k - 1 (``open_run`` of ``DIR/run-KK``), None for a run not
    begun yet; ``fitness``: ``paper``, or the name of the Python fitness its runs evolve for
    (``experiment(..., fitness=f)``)."""

    directory: Path
    config: EAConfig
    fresh: int
    runs: tuple[Run | None, ...]
    fitness: str = PAPER_FITNESS

    @property
    def seeds(self) -> tuple[int, ...]:
        return tuple(self.config.seed + k for k in range(len(self.runs)))

    @property
    def finished(self) -> bool:
        """Whether every run has finished (else ``experiment(...)`` again continues it)."""
        return all(r is not None and r.status == "finished" for r in self.runs)

    def __repr__(self) -> str:
        done = sum(r is not None and r.status == "finished" for r in self.runs)
        return (f"Experiment({str(self.directory)!r}, {done}/{len(self.runs)} runs finished, "
                f"{self.config.islands} islands x {self.config.pop}, {self.config.total_generations} "
                "generations)")

    def _plan(self) -> Plan:
        return Plan(len(self.runs), self.config, self.fresh,
                    None if self.fitness == PAPER_FITNESS else self.fitness)

    def _rows(self) -> list[dict[str, Any]]:
        from btlang.analysis.experiment import run_results

        return run_results(self.directory, self._plan())

    def table2(self) -> tuple[list[str], list[dict[str, Any]]]:
        """Table 2 as ``btc experiment`` prints it and writes it to ``table2.json``, read now:
        ``(columns, rows)``, one row per run (``run``, ``seed``, ``generations``, ``f_EA``,
        ``f_real1``.., ``fresh``; None where a run has no such figure) and then the ``mean`` and
        ``σ`` rows (NaN where no run has the figure)."""
        from btlang.analysis.experiment import table2

        return table2(self._rows())

    def table2_frame(self) -> pandas.DataFrame:
        """``table2()`` as a pandas DataFrame, one row per table row, its columns in order
        (``seed`` and ``generations`` as nullable integers: none in the mean and σ rows). Needs
        pandas (ImportError without)."""
        pd = _pandas("Experiment.table2_frame")
        columns, rows = self.table2()
        return pd.DataFrame(rows, columns=columns).astype({"seed": "Int64", "generations": "Int64"})

    def figure2(self, path: str | os.PathLike[str]) -> None:
        """Write Figure 2 (``btc experiment -o``) to ``path`` (.png or .svg): (a) every run's EA
        fitness by generation, (b) its real fitness by segment, each with the mean over runs."""
        from btlang.analysis.experiment import figure2

        where = check.figure_path(path)
        figure2(self._rows(), where)


def _open(out: Path, plan: Plan) -> Experiment:
    from btlang.evolution.store import DB_NAME

    runs = tuple(open_run(d) if (d / DB_NAME).exists() else None
                 for d in (run_directory(out, k) for k in range(1, plan.runs + 1)))
    return Experiment(out, plan.config, plan.fresh, runs, plan.fitness or PAPER_FITNESS)


def open_experiment(directory: str | os.PathLike[str]) -> Experiment:
    """The experiment in ``directory`` (written by ``experiment`` or ``btc experiment``), read as
    Python objects. Raises ``BtlangError`` for a folder without an experiment plan or with a
    damaged one. An experiment still going on may be read: it is a snapshot."""
    from btlang.evolution.experiment import read_plan

    out = Path(check.path("directory", directory))
    return _open(out, read_plan(out))


class _Stopped(Exception):
    """``progress`` returned False while the runs were Ray tasks."""


class _Watch:
    """``progress`` for the Ray engine: each run's new generations as its run store records them,
    read every ``POLL_S`` seconds (and once more at the end)."""

    def __init__(self, out: Path, plan: Plan, progress: Progress) -> None:
        self.out, self.plan, self.progress = out, plan, progress
        self.seen = {k: len(self._history(k)) for k in range(1, plan.runs + 1)}
        self.last = time.monotonic()

    def _history(self, k: int) -> tuple[Generation, ...]:
        from btlang.evolution.store import DB_NAME

        directory = run_directory(self.out, k)
        if not (directory / DB_NAME).exists():
            return ()
        try:
            return open_run(directory).history
        except BtlangError:  # a store its worker is still creating
            return ()

    def __call__(self, final: bool = False) -> None:
        if not final and time.monotonic() - self.last < POLL_S:
            return
        self.last = time.monotonic()
        for k in self.seen:
            history = self._history(k)
            for g in history[self.seen[k]:]:
                self.seen[k] += 1
                if self.progress(k, g) is False and not final:
                    raise _Stopped


def _run(out: Path, plan: Plan, engine: str, address: str | None, progress: Progress | None,
         fitness: Fitness | None) -> None:
    """The runs of ``plan`` that have not finished, to their end or until ``progress`` says stop."""
    from btlang.evolution.experiment import pending_runs, run_pending

    pending = pending_runs(out, plan)
    if engine == "ray":
        watch = None if progress is None else _Watch(out, plan, progress)
        try:
            run_pending(out, plan, pending, engine="ray", address=address, tick=watch, fitness=fitness)
        except _Stopped:
            return
        if watch is not None:
            watch(final=True)
        return
    stop = False

    def step(k: int, summary: GenerationSummary) -> None:
        nonlocal stop
        if progress is not None and progress(k, _from_summary(summary)) is False:
            stop = True

    run_pending(out, plan, pending, should_stop=lambda: stop, progress=None if progress is None else step,
                fitness=fitness)


def _checked(config: Any, runs: Any, fresh: Any, engine: Any, address: Any, progress: Any,
             fitness: Any = None) -> Plan:
    """The plan of an ``experiment`` call, every argument checked (UsageError, BtlangError)."""
    from btlang.api.runs import _check_callbacks
    from btlang.evolution.episode import fitness_name

    check.instance("config", config, EAConfig, "btlang.EAConfig.preset('default', ...)")
    check.whole("runs", runs, high=MAX_RUNS)
    check.whole("fresh", fresh, low=0)
    check.engine(engine, address, ENGINES)
    if progress is not None and not callable(progress):
        raise UsageError(f"progress must be a function of (run, Generation), got {type(progress).__name__}")
    _check_callbacks(None, fitness)
    plan = Plan(runs, config, fresh, None if fitness is None else fitness_name(fitness))
    config.simulation()  # a bad model or world is refused before anything is written
    config.reality()
    return plan


def experiment(config: EAConfig, runs: int, directory: str | os.PathLike[str], *, fresh: int = FRESH,
               engine: str = "local", address: str | None = None,
               progress: Callable[[int, Generation], object] | None = None,
               fitness: Callable[[Episode], float] | None = None) -> Experiment:
    """Run the paper's experiment that ``btc experiment`` runs: ``runs`` independent runs of the
    island-model EA with ``config``'s settings, run k in ``directory/run-KK`` with seed
    ``config.seed + k - 1``, each ending with the fresh evaluation of its candidates on ``fresh``
    held-out scenarios (0: skip) and its ``best.bt``; return the experiment as an ``Experiment``
    (``table2()``, ``figure2(path)``).

    ``directory`` is a new or empty folder; one that holds the same plan (an experiment begun
    with these arguments, here or by ``btc experiment``) is continued: finished runs are kept,
    interrupted ones resume from their checkpoints (a different plan is a ``BtlangError``).
    ``engine``: ``local`` (the runs one after another in this process) or ``ray`` (as Ray tasks,
    on a local Ray or the cluster at ``address``). ``progress(run, generation)`` is called after
    every generation of every run (with Ray: as the run stores record them, every few seconds);
    returning ``False`` stops the experiment after that generation, to be continued later.
    ``fitness(episode)``: a fitness of your own for every run, as ``evolve``'s (the plan records
    its name: continuing the experiment needs the same function again, and ``btc experiment
    --resume`` cannot continue it); on Ray it travels to the workers as Ray pickles functions (by
    value when defined in a script or notebook, by reference when imported from a module, which
    every worker must then be able to import). Raises ``UsageError`` for a bad argument and
    ``BtlangError`` for bad settings."""
    from btlang.evolution.experiment import continue_plan

    plan = _checked(config, runs, fresh, engine, address, progress, fitness)
    out = Path(check.path("directory", directory))
    if address:
        from btlang.evolution.ray_engine import check_address

        check_address(address)  # before the experiment folder is made
    continue_plan(out, plan)
    _run(out, plan, engine, address, progress, fitness)
    return _open(out, plan)
