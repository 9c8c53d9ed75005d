"""The fitness hook (``btlang.evolve(..., fitness=f)``, ``btlang.Episode``; docs/api.md): the
batched recorded run gives ``run()``'s results bit for bit and ``run_logged``'s arrays exactly;
an evaluator with a function scores each simulation by it (checked against figures read from the
default, one-launch path); results that are not finite real numbers are refused by name; a run
evolved for a function stores and selects by that function; ``btc evolve --resume`` refuses it.

Every simulation here is nine robots in a 32-slot batch, the module tests/test_api.py compiles
(two islands of 16), so this file compiles nothing of its own."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import btlang
from btlang.ast import strip_prefix, with_prefix
from btlang.cli.main import main
from btlang.evolution.episode import episodes
from btlang.evolution.evaluator import SimulatorEvaluator
from btlang.evolution.fresh import fresh_seed
from btlang.evolution.store import RunStore
from btlang.parser import parse
from runtime.simulator import Simulator

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = [ROOT / "examples" / f"{name}.bt" for name in ("pusher", "806768", "forward", "circle_and_push",
                                                         "wander", "evolved130")]
TINY_EA = dict(islands=2, pop=16, elite=4, migrants=8, generations=2, seconds=3, real_swarm=False)
CONFIG = btlang.EAConfig.preset("default", **TINY_EA)
BATCH = CONFIG.batch  # 32
LONGER = CONFIG.with_overrides(seconds=8.0)  # long enough for the frisbee to move; same compiled module
SEED = 11


def evolved_examples() -> list[btlang.Node]:
    """The example trees' evolved parts (the evaluator adds the prefix back), 32 of them in turn."""
    parts = [strip_prefix(t) or t for t in map(btlang.load, EXAMPLES)]
    return [parts[k % len(parts)] for k in range(BATCH)]


def loaded(world, trees: list[btlang.Node], scenarios: np.ndarray) -> Simulator:
    """A simulator of ``world`` reset to ``scenarios`` with full tree k on simulation k."""
    sim = Simulator(world, BATCH, max_trees=BATCH)
    sim.reset(scenarios, SEED)
    sim.load([with_prefix(t) for t in trees], np.arange(len(trees)))
    return sim


def against_the_wall(sim: Simulator, world) -> None:
    """Simulation 0: the frisbee just off the -x wall with robot 0 behind it facing -x, so that it
    pushes the frisbee into the wall (a relocation); every other simulation as its scenario has it."""
    poses = sim.mod.pose.to_numpy()[: sim.n_sims].copy()
    frisbee = sim.mod.disc.to_numpy()[: sim.n_sims].copy()
    x = -world.arena.half_x + world.arena.frisbee_radius + 0.01
    frisbee[0] = (x, 0.0)
    poses[0, :, :2] = [[0.6, -0.4 + 0.1 * i] for i in range(world.robots)]  # the others out of the way
    poses[0, 0] = (x + world.arena.frisbee_radius + world.robot.radius + 0.002, 0.0, math.pi)
    sim.set_world(poses, frisbee)


def test_the_recorded_run_gives_run_s_fitness_and_final_world_bit_for_bit():
    world = LONGER.simulation()
    trees, scenarios = evolved_examples(), np.arange(100, 100 + BATCH)
    sim = loaded(world, trees, scenarios)
    against_the_wall(sim, world)
    once = sim.run(world.ticks)
    final_poses, final_frisbee = sim.mod.pose.to_numpy()[:BATCH], sim.mod.disc.to_numpy()[:BATCH]
    sim = loaded(world, trees, scenarios)
    against_the_wall(sim, world)
    recording = sim.run_recorded(world.ticks)
    assert recording.result.f_raw.tobytes() == once.f_raw.tobytes()
    assert recording.result.sum_dx.tobytes() == once.sum_dx.tobytes()
    assert np.array_equal(recording.poses[:, -1], final_poses)
    assert np.array_equal(recording.frisbee[:, -1], final_frisbee)
    assert len(set(once.f_raw.tolist())) > 4  # the frisbee moved, differently from run to run
    assert recording.relocated[0].any() and not recording.poses.flags.writeable


def test_episodes_hold_exactly_what_run_logged_records_of_their_simulation():
    world = LONGER.simulation()
    trees, scenarios = evolved_examples(), np.arange(200, 200 + BATCH)
    sim = loaded(world, trees, scenarios)
    against_the_wall(sim, world)
    batch = list(episodes(sim.run_recorded(world.ticks), trees, world, LONGER.derating_budget))
    for k in (0, 7):
        sim = loaded(world, trees, scenarios)
        against_the_wall(sim, world)
        log = sim.run_logged(world.ticks, k)
        e = batch[k]
        assert np.array_equal(e.poses, log.poses) and e.poses.dtype == np.float32
        assert np.array_equal(e.frisbee, log.frisbee) and np.array_equal(e.wheels, log.wheels)
        assert np.array_equal(e.relocated, log.relocated)
        assert e.metrics() == btlang.metrics(log)
        assert (e.scenario, e.seed, e.tree, e.dt, e.seconds) == (200 + k, SEED, trees[k], 0.1, 8.0)
        assert e.f_raw == -log.meta["sum_dx"] / (e.seconds * world.controller.v_max) + 0.0
    assert batch[0].relocated.any() and batch[0].poses.shape == (81, 9, 3)
    with pytest.raises(ValueError):
        batch[0].frisbee[0, 0] = 1.0  # read-only


def minus_final_x(episode: btlang.Episode) -> float:
    return -float(episode.frisbee[-1, 0])


def test_the_evaluator_scores_each_simulation_by_the_function_and_keeps_the_papers_figures():
    trees = evolved_examples()
    scenarios = np.arange(300, 300 + BATCH, dtype=np.uint32)
    scored = SimulatorEvaluator(LONGER, BATCH, fitness=minus_final_x)(trees, scenarios)
    # the oracle: the default one-launch path's final frisbee positions, read from the simulator
    unique = list(dict.fromkeys(trees))
    sim = Simulator(LONGER.simulation(), BATCH, max_trees=BATCH)
    sim.evaluate([with_prefix(t) for t in unique], np.array([unique.index(t) for t in trees]), scenarios,
                 LONGER.seed)
    assert scored.tolist() == (-sim.mod.disc.to_numpy()[:BATCH, 0].astype(np.float64)).tolist()
    assert len(set(scored.tolist())) > 4
    seen: list[btlang.Episode] = []
    through_the_hook = SimulatorEvaluator(LONGER, BATCH, fitness=lambda e: seen.append(e) or e.f_evo)
    as_paper = through_the_hook(trees, scenarios)
    assert as_paper.tolist() == SimulatorEvaluator(LONGER, BATCH)(trees, scenarios).tolist()
    assert [e.tree for e in seen] == trees and [e.scenario for e in seen] == scenarios.tolist()


@pytest.mark.parametrize(("value", "shown"), [
    (math.nan, "nan"), (-math.inf, "-inf"), (np.float32("inf"), repr(np.float32("inf"))),
    ("0.5", "'0.5' (str)"), (None, "None (NoneType)"), (True, "True (bool)"),
    (np.array([0.5]), "array([0.5]) (ndarray)"), (1 + 0j, "(1+0j) (complex)"),
])
def test_a_result_not_a_finite_real_number_is_refused_by_name(value, shown):
    def bad(episode):
        return value

    evaluate = SimulatorEvaluator(CONFIG, BATCH, fitness=bad)
    with pytest.raises(btlang.BtlangError) as caught:
        evaluate(evolved_examples(), np.arange(5, 5 + BATCH))
    name = f"{__name__}.test_a_result_not_a_finite_real_number_is_refused_by_name.<locals>.bad"
    assert str(caught.value) == (f"the fitness function {name} returned {shown} for scenario 5 (seed 0); "
                                 "it must return a finite real number")


def test_numpy_numbers_count_and_the_functions_own_exception_propagates_as_it_is():
    evaluate = SimulatorEvaluator(CONFIG, BATCH, fitness=lambda e: np.float32(0.25) + np.int64(1))
    assert evaluate(evolved_examples(), np.arange(BATCH)).tolist() == [1.25] * BATCH

    def broken(episode):
        return episode.no_such_field

    with pytest.raises(AttributeError, match="no_such_field") as caught:
        SimulatorEvaluator(CONFIG, BATCH, fitness=broken)(evolved_examples(), np.arange(BATCH))
    assert caught.traceback[-1].name == "broken"  # the user's frame, not one deep in btlang


def mean_final_robot_x(episode: btlang.Episode) -> float:
    """Robots ending toward -x score high: a fitness with a spread even when no frisbee moves."""
    return -float(episode.poses[-1, :, 0].mean())


@pytest.fixture(scope="module")
def custom_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("custom")
    calls: list[tuple[btlang.Node, int, int, float]] = []

    def fitness(episode):
        value = mean_final_robot_x(episode)
        calls.append((episode.tree, episode.scenario, episode.seed, value))
        return value

    run = btlang.evolve(CONFIG, base / "run", fresh=4, fitness=fitness)
    return run, calls


def test_a_run_evolved_for_a_function_stores_its_values_and_names_it(custom_run):
    run, calls = custom_run
    assert run.status == "finished" and run.fitness == f"custom: {__name__}.custom_run.<locals>.fitness"
    ea_calls = [c for c in calls if c[2] == CONFIG.seed]
    assert len(ea_calls) == 2 * BATCH  # every EA simulation, two generations
    values = {}
    for tree, _, _, value in ea_calls[:BATCH]:
        values.setdefault(tree, set()).add(value)
    store = RunStore.open(run.directory)
    first = [r for r in store.history() if r["generation"] == 0 and r["operator"] == "init"]
    store.close(None)
    assert len(first) > BATCH // 2 and all(r["n_evals"] == 1 for r in first)
    for row in first:
        assert row["mean"] in values[parse(row["tree"])]  # the store holds the function's values, not f_evo
    world = CONFIG.simulation()
    sim = Simulator(world, BATCH, max_trees=BATCH)  # the oracle: final poses of the one-launch path
    trees = [t for t, *_ in ea_calls[:BATCH]]
    scenarios = np.array([c[1] for c in ea_calls[:BATCH]])
    sim.evaluate([with_prefix(t) for t in trees], np.arange(BATCH), scenarios, CONFIG.seed)
    oracle = -sim.mod.pose.to_numpy()[:BATCH, :, 0].mean(axis=1)
    assert [c[3] for c in ea_calls[:BATCH]] == oracle.astype(np.float64).tolist()


def test_the_champion_is_the_best_candidate_by_the_functions_fresh_mean(custom_run):
    run, _ = custom_run
    assert len(run.fresh) > 1 and all(r.n == 4 and r.seed == fresh_seed(CONFIG.seed) for r in run.fresh)
    sim = Simulator(CONFIG.simulation("random"), BATCH, max_trees=BATCH)
    oracle = []
    for r in run.fresh:  # each candidate's function value on the fresh scenarios, recomputed
        sim.evaluate([with_prefix(parse(r.tree))], np.zeros(4, np.int64), np.arange(4), r.seed)
        oracle.append(float(np.mean(-sim.mod.pose.to_numpy()[:4, :, 0].mean(axis=1).astype(np.float64))))
    assert [r.mean for r in run.fresh] == pytest.approx(oracle, abs=1e-12)
    assert oracle == sorted(oracle, reverse=True) and len(set(oracle)) > 1
    assert run.champion == with_prefix(parse(run.fresh[0].tree)) == btlang.load(run.directory / "best.bt")
    assert f"mean fitness ({run.fitness}) {run.fresh[0].mean:+.4f}" in (run.directory / "best.bt").read_text()


def test_btc_refuses_to_resume_it_or_rank_it_by_f_raw_and_runs_show_names_it(custom_run, capsys):
    run, _ = custom_run
    where = run.directory
    capsys.readouterr()
    assert main(["evolve", "--resume", str(where)]) == 1
    assert capsys.readouterr().err == (
        f"btc evolve: error: {where}: evolved for a Python fitness function ({run.fitness}), which the run "
        "store names but cannot hold, so btc evolve cannot resume it\n")
    assert main(["runs", "best", str(where), "--fresh", "4"]) == 1
    assert capsys.readouterr().err.startswith(f"btc runs: error: {where}: evolved for a Python fitness")
    assert main(["runs", "show", str(where)]) == 0
    shown = capsys.readouterr().out
    assert f'  fitness = "{run.fitness}"' in shown.splitlines()
    assert f"fitness: {run.fitness} (a Python function: the EA and fresh figures" in shown
    assert btlang.open_run(where).status == "finished"  # the refusals changed nothing


def test_the_papers_f_evo_as_a_function_evolves_the_default_run_and_bad_functions_are_usage_errors(tmp_path):
    default = btlang.evolve(CONFIG, tmp_path / "default", fresh=0)
    same = btlang.evolve(CONFIG, tmp_path / "same", fresh=0, fitness=lambda e: e.f_evo)
    assert [g.best for g in same.history] == [g.best for g in default.history]
    assert [g.mean for g in same.history] == [g.mean for g in default.history]
    assert same.champion == default.champion and default.fitness == "paper"
    with pytest.raises(btlang.UsageError, match="fitness must be a function of one btlang.Episode"):
        btlang.evolve(CONFIG, tmp_path / "x", fitness=0.5)  # type: ignore[arg-type]
    assert not (tmp_path / "x").exists()


def stop_after(n: int):
    """A progress callback that stops the run after its first ``n`` generations."""
    return lambda generation: generation.generation + 1 < n


def test_resume_continues_a_stopped_run_to_the_run_that_never_stopped_with_its_own_fitness(tmp_path):
    from runwatch import generations, rows

    config = CONFIG.with_overrides(generations=3)
    whole = btlang.evolve(config, tmp_path / "whole", fresh=4, fitness=mean_final_robot_x)
    stopped = btlang.evolve(config, tmp_path / "stopped", fresh=4, fitness=mean_final_robot_x,
                            progress=stop_after(1))
    assert stopped.status == "interrupted" and stopped.generations == 1
    where = tmp_path / "stopped"
    with pytest.raises(btlang.BtlangError) as without:
        btlang.resume(where, fresh=4)
    assert str(without.value) == (f"{where}: evolved for a fitness of its own ({stopped.fitness}); it cannot "
                                  "continue with no fitness function")
    with pytest.raises(btlang.BtlangError, match="it cannot continue with fitness=.*<lambda>"):
        btlang.resume(where, fresh=4, fitness=lambda e: 0.0)
    assert btlang.open_run(where).generations == 1  # the refusals changed nothing
    done = btlang.resume(where, fresh=4, fitness=mean_final_robot_x)
    assert done.status == "finished" and done.fitness == whole.fitness
    assert generations(where) == generations(tmp_path / "whole")
    query = "SELECT island, generation, slot, individual_id, n_evals, mean, var FROM population " \
            "ORDER BY island, generation, slot"
    assert rows(where / "run.sqlite", query) == rows(tmp_path / "whole" / "run.sqlite", query)
    assert [(r.id, r.mean) for r in done.fresh] == [(r.id, r.mean) for r in whole.fresh]
    assert (where / "best.bt").read_text() == (tmp_path / "whole" / "best.bt").read_text()


def test_a_run_of_the_papers_fitness_resumes_only_without_a_function(tmp_path):
    run = btlang.evolve(CONFIG, tmp_path / "paper", fresh=0, progress=stop_after(1))
    with pytest.raises(btlang.BtlangError, match="evolved for the paper's fitness; it cannot continue with "
                                                 "fitness=test_fitness_hook.mean_final_robot_x"):
        btlang.resume(run.directory, fitness=mean_final_robot_x)
    assert btlang.resume(run.directory, fresh=0).generations == CONFIG.total_generations
    with pytest.raises(btlang.BtlangError, match="no run store here"):
        btlang.resume(tmp_path)
    (run.directory / "checkpoint.json").unlink()
    with pytest.raises(btlang.BtlangError, match="no checkpoint here"):
        btlang.resume(run.directory)
    with pytest.raises(btlang.UsageError, match="fresh must be a whole number"):
        btlang.resume(run.directory, fresh=1.5)


def test_evaluate_fresh_records_a_new_evaluation_as_btc_runs_best_fresh_does(tmp_path, capsys):
    run = btlang.evolve(CONFIG, tmp_path / "own", fresh=4, fitness=mean_final_robot_x)
    with pytest.raises(btlang.BtlangError, match="it cannot be evaluated afresh with no fitness function"):
        btlang.evaluate_fresh(run, n=3)
    again = btlang.evaluate_fresh(run, n=3, start="left", fitness=mean_final_robot_x)
    assert [r.mean for r in again] == sorted((r.mean for r in again), reverse=True)
    assert {r.n for r in again} == {3} and {r.start for r in again} == {"left"}
    assert {r.id for r in again} == {r.id for r in run.fresh}  # the same candidates, scored afresh
    reread = btlang.open_run(run.directory)
    assert [(r.id, r.mean) for r in reread.fresh] == [(r.id, r.mean) for r in again]
    assert reread.status == "finished"
    paper = btlang.evolve(CONFIG, tmp_path / "paper", fresh=0)
    mine = btlang.evaluate_fresh(paper.directory, n=4)
    assert main(["runs", "best", str(paper.directory), "--fresh", "4", "--json"]) == 0
    import json
    assert json.loads(capsys.readouterr().out)["fresh"]["mean"] == mine[0].mean
    with pytest.raises(btlang.UsageError, match="start must be one of random, left, mixed"):
        btlang.evaluate_fresh(paper.directory, start="right")


def test_make_keys_writes_a_pair_that_a_networked_run_loads_and_never_replaces_it(tmp_path):
    from btlang.evolution.transport import load_keys

    secret = btlang.make_keys(tmp_path / "keys")
    assert secret == tmp_path / "keys" / "swarm.key_secret" and (secret.stat().st_mode & 0o777) == 0o600
    assert load_keys(tmp_path / "keys") is not None
    before = secret.read_bytes()
    with pytest.raises(btlang.BtlangError, match="already holds swarm keys; refusing to replace them"):
        btlang.make_keys(tmp_path / "keys")
    assert secret.read_bytes() == before


def test_an_experiment_evolves_every_run_for_the_function_and_continues_only_with_it(tmp_path, capsys):
    out = tmp_path / "exp"

    def fitness(episode: btlang.Episode) -> float:
        return mean_final_robot_x(episode)

    stopped = btlang.experiment(CONFIG, 2, out, fresh=4, fitness=fitness, progress=lambda k, g: k == 1)
    name = f"custom: {__name__}.{fitness.__qualname__}"
    assert stopped.fitness == name and stopped.runs[0].fitness == name and not stopped.finished
    first = stopped.runs[0]
    alone = btlang.evolve(CONFIG, tmp_path / "alone", fresh=4, fitness=fitness)  # run 1's seed
    assert [g.best for g in first.history] == [g.best for g in alone.history]
    assert first.champion == alone.champion
    with pytest.raises(btlang.BtlangError, match=rf"holds another experiment \(fitness '{name}' there, None"):
        btlang.experiment(CONFIG, 2, out, fresh=4)
    capsys.readouterr()
    assert main(["experiment", "--resume", str(out), "--quiet"]) == 1
    assert capsys.readouterr().err == (
        f"btc experiment: error: {out}: its runs evolve for a Python fitness function ({name[:80]}), which "
        "the plan names but cannot hold, so btc experiment cannot continue it "
        "(btlang.experiment(..., fitness=f) can)\n")
    done = btlang.experiment(CONFIG, 2, out, fresh=4, fitness=fitness)
    assert done.finished and done.runs[1].fitness == name and btlang.open_experiment(out).fitness == name
