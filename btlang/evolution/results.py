"""What a run hands back: ``best.bt`` and ``best.reduced.bt`` in its folder (evolution stage).

``best.bt`` is the run's best tree, prefix included: the best by fresh fitness when the run has a
fresh evaluation (``btlang.evolution.fresh``), else the EA's fittest (highest 95% lower bound).
Its header says which, with the figures; ``best.reduced.bt`` is its reduction
(``btlang.reducer``) under the same header.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from btlang.ast import with_prefix
from btlang.evolution.episode import Fitness
from btlang.evolution.fresh import FreshResult
from btlang.evolution.individual import Individual
from btlang.evolution.run import Evolution, GenerationSummary, write_atomic
from btlang.evolution.store import RunStore
from btlang.parser import parse, to_text
from btlang.reducer import reduce_tree


def _header(ind: Individual, what: str, fitness: str | None = None) -> str:
    figure = "" if fitness is None else f"{fitness}, "
    return (f"; {what}: individual {ind.id} ({ind.operator}), EA fitness ({figure}mean of {ind.n_evals} EA "
            f"evaluations) {ind.mean:.4f}, 95% lower bound {ind.lcb95:.4f}; no fresh evaluation\n")


def _fresh_header(r: FreshResult, what: str, fitness: str | None = None) -> str:
    ea = "-" if r.ea_fitness is None else f"{r.ea_fitness:.4f}"
    figure = "f_raw" if fitness is None else f"fitness ({fitness})"
    return (f"; {what}: individual {r.id} ({r.source}), best by fresh fitness: mean {figure} {r.mean:+.4f} "
            f"± {r.ci95:.4f} (95%) over {r.n} held-out runs, seed {r.seed}, start {r.start}, "
            f"{r.robots} robots x {r.seconds:g} s, {r.profile}\n"
            f"; EA fitness (the EA's own figure, not the controller's fitness): {ea} "
            f"over {r.ea_n_evals} EA evaluations\n")


def write_results(evo: Evolution, out: Path, fresh: FreshResult | None = None,
                  fitness: str | None = None) -> tuple[Individual, Path, Path, str]:
    """DIR/best.bt and DIR/best.reduced.bt; returns (EA fittest, paths, how it was reduced).
    ``fresh``: the best ``FreshResult`` (btlang.evolution.fresh); its tree is written then,
    else the EA's fittest (highest 95% lower bound). ``fitness``: the run store's name of a
    fitness function of the run's own (``custom: module.qualname``), which the header names."""
    best = evo.fittest()
    if fresh is not None:
        full = with_prefix(parse(fresh.tree, f"<individual {fresh.id}>"))

        def header(what: str) -> str:
            return _fresh_header(fresh, what, fitness)
    else:
        full = with_prefix(best.tree)

        def header(what: str) -> str:
            return _header(best, what, fitness)
    best_path, reduced_path = out / "best.bt", out / "best.reduced.bt"
    write_atomic(best_path, header("best") + to_text(full) + "\n")
    how = "reduced by btlang.reducer"
    reduced = reduce_tree(full).tree
    write_atomic(reduced_path, header(f"reduction ({how})") + to_text(reduced) + "\n")
    return best, best_path, reduced_path, how


def finish_run(evo: Evolution, store: RunStore, out: Path, *, fresh: int,
               progress: Callable[[GenerationSummary], None] | None = None,
               should_stop: Callable[[], bool] | None = None, fitness: Fitness | None = None,
               named: str | None = None, results_when_stopped: bool = False) -> str:
    """Run ``evo`` (started or resumed on ``store``) to its end, then evaluate its candidates afresh
    on ``fresh`` held-out scenarios each (0: skip) and write ``best.bt`` and ``best.reduced.bt``;
    the store says ``finished`` only once they are written, so a run stopped in between resumes
    to them. Returns ``finished``, or ``interrupted`` when ``should_stop()`` stopped it (then the
    results are written too with ``results_when_stopped``, from what the run has so far).
    ``fitness``/``named``: the run's own fitness function and the store's name of it."""
    from btlang.evolution.fresh import fresh_evaluate

    status = "failed"
    try:
        pace = float(evo.network["pace"]) if evo.network else 0.0
        evo.run(progress=progress, should_stop=should_stop, pace=pace)
        status = "finished" if evo.done else "interrupted"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        evo.close()
        store.close("running" if status == "finished" else status)
    if status != "finished" and not results_when_stopped:
        return status
    reader = RunStore.open(out)
    closing: str | None = None
    try:
        results = fresh_evaluate(reader, n=fresh, fitness=fitness) if fresh else []
        write_results(evo, out, results[0] if results else None, named)
        closing = "finished" if status == "finished" else None
    finally:
        reader.close(closing)
    return status
