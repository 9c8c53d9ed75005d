"""Fresh fitness (docs/evolution.md): held-out seed, candidates, best.bt by fresh mean, the
store's fresh_evaluations table and its migration, ``btc runs best --json``, ``btc sim
--json`` median and 95% interval, and Ctrl-C then resume with the fresh evaluation."""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from btlang.ast import node_count, strip_prefix
from btlang.cli import evolution_options
from btlang.cli.main import main
from btlang.evolution import fresh as fr
from btlang.evolution.config import EAConfig
from btlang.evolution.individual import lower_confidence
from btlang.evolution.results import write_results
from btlang.evolution.run import Evolution
from btlang.evolution.store import SCHEMA_VERSION, RunStore, StoreError
from btlang.parser import parse, parse_file
from btlang.stats import mean_ci95, t975
from tests.netutil import cheap_evaluator

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

CONFIG = EAConfig(islands=2, pop=8, elite=2, robots=2, seconds=2.0, seed=7, real_swarm=False,
                  generations=3)


def small_fresh(trees, scenarios, seed):
    """A cheap stand-in for the simulator that prefers SMALL trees (the EA's cheap evaluator
    prefers big ones), with scenario noise."""
    size = np.array([node_count(t) for t in trees], dtype=np.float64)
    return -size / 100.0 + (np.asarray(scenarios, np.float64) % 7) * 1e-3


def tiny_run(tmp_path, name="run"):
    out = tmp_path / name
    store = RunStore.create(out, CONFIG.to_dict())
    evo = Evolution.new(CONFIG, cheap_evaluator(CONFIG), out_dir=out, store=store)
    evo.run()
    return evo, store, out


def test_fresh_seed_is_never_the_ea_seed():
    for s in (0, 1, 5, 7, 806768, 2**32 - 1):
        assert fr.fresh_seed(s) != s and 0 <= fr.fresh_seed(s) < 2**32
        assert fr.fresh_seed(s) == fr.fresh_seed(s)  # a fixed transformation


def test_fresh_seed_collision_is_avoided(monkeypatch):
    monkeypatch.setattr(fr, "hash_key", lambda seed, *_: seed)
    assert fr.fresh_seed(9) == 8


def test_the_fresh_evaluation_uses_another_seed_than_every_ea_evaluation(tmp_path):
    seen_ea: set[int] = set()

    class Recorder:
        """The EA's evaluator receives scenarios, the run seed is config.seed: record both."""

        def __init__(self):
            self.inner = cheap_evaluator(CONFIG)
            self.scenarios: list[int] = []

        def __call__(self, trees, scenarios):
            self.scenarios += [int(x) for x in scenarios]
            seen_ea.add(CONFIG.seed)
            return self.inner(trees, scenarios)

    rec = Recorder()
    store = RunStore.create(tmp_path / "r", CONFIG.to_dict())
    Evolution.new(CONFIG, rec, store=store).run()
    seeds: list[int] = []

    def simulate(trees, scenarios, seed):
        seeds.append(seed)
        return small_fresh(trees, scenarios, seed)

    results = fr.fresh_evaluate(store, n=8, simulate=simulate)
    assert seeds and set(seeds).isdisjoint(seen_ea)  # (seed, scenario) pairs never repeat the EA's
    assert {r.seed for r in results} == {fr.fresh_seed(CONFIG.seed)}
    assert {r["seed"] for r in store.fresh()} == {fr.fresh_seed(CONFIG.seed)}
    store.close(None)


def test_candidates_are_champions_and_final_elites_deduplicated(tmp_path):
    evo, store, _ = tiny_run(tmp_path)
    cands = fr.candidates(store, CONFIG)
    trees = [c.tree for c in cands]
    assert len(trees) == len(set(trees))  # deduplicated by tree
    champion_trees = {g["tree"] for g in store.champions()}
    assert len(store.champions()) == CONFIG.islands * CONFIG.generations
    assert champion_trees <= set(trees)
    for island in store.island_ids():
        pop = [r for r in store.population(island) if r["n_evals"]]
        pop.sort(key=lambda r: lower_confidence(r["n_evals"], r["mean"], r["var"]), reverse=True)
        assert {r["tree"] for r in pop[: CONFIG.elite]} <= set(trees)
    assert len(trees) <= CONFIG.islands * CONFIG.elite + len(store.champions())
    assert cands[0].source.startswith("elite")  # the EA's ranking comes first
    store.close(None)


def test_best_bt_is_the_fresh_best_not_the_ea_best(tmp_path):
    evo, store, out = tiny_run(tmp_path)
    results = fr.fresh_evaluate(store, n=8, simulate=small_fresh)
    stored = store.fresh()
    assert len(stored) == len(results) == len(fr.candidates(store, CONFIG))
    argmax = max(stored, key=lambda r: r["mean"])
    write_results(evo, out, results[0])
    text = (out / "best.bt").read_text()
    best_tree = strip_prefix(parse_file(str(out / "best.bt")).root)
    assert best_tree == parse(argmax["tree"])
    assert best_tree != evo.fittest().tree  # the EA prefers big trees, the fresh fitness small ones
    assert f"over 8 held-out runs, seed {fr.fresh_seed(CONFIG.seed)}, start random" in text
    assert "; EA fitness" in text
    store.close(None)


def test_the_store_keeps_evaluations_and_migrates_old_stores(tmp_path):
    evo, store, out = tiny_run(tmp_path)
    first = fr.fresh_evaluate(store, n=4, simulate=small_fresh)
    second = fr.fresh_evaluate(store, n=6, simulate=small_fresh)
    assert [r["n"] for r in store.fresh(1)] == [4] * len(first)
    assert [r["n"] for r in store.fresh()] == [6] * len(second)  # the newest
    row = store.fresh()[0]
    assert set(row) >= {"individual_id", "tree", "n", "mean", "std", "ci95", "seed", "start", "recorded"}
    store.close(None)
    # an old (version 1) store: no fresh_evaluations table
    conn = sqlite3.connect(str(out / "run.sqlite"))
    conn.execute("DROP TABLE fresh_evaluations")
    conn.execute("UPDATE schema_version SET version = 1")
    conn.commit()
    conn.close()
    old = RunStore.open(out)
    assert old.info()["schema_version"] == SCHEMA_VERSION == 2
    assert old.fresh() == [] and len(old.generations()) == CONFIG.islands * CONFIG.generations
    fr.fresh_evaluate(old, n=3, simulate=small_fresh)
    assert old.fresh()[0]["n"] == 3
    old.close(None)
    conn = sqlite3.connect(str(out / "run.sqlite"))
    conn.execute("UPDATE schema_version SET version = 99")
    conn.commit()
    conn.close()
    with pytest.raises(StoreError, match="schema version 99"):
        RunStore.open(out)


def test_runs_best_json(tmp_path, capsys):
    evo, store, out = tiny_run(tmp_path)
    store.close(None)
    assert main(["runs", "best", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) == {"id", "tree", "ea_fitness", "fresh"} and d["fresh"] is None
    store = RunStore.open(out)
    results = fr.fresh_evaluate(store, n=5, simulate=small_fresh)
    store.close(None)
    assert main(["runs", "best", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d["fresh"]) == {"mean", "std", "ci95", "n", "seed", "start"}
    assert d["id"] == results[0].id and d["fresh"]["n"] == 5 and d["fresh"]["start"] == "random"
    assert d["fresh"]["mean"] == pytest.approx(results[0].mean)
    assert parse(d["tree"]) == parse(results[0].tree)
    assert main(["runs", "best", str(out)]) == 0
    text = capsys.readouterr().out
    assert "by fresh fitness" in text and "fresh fitness over 5 held-out runs" in text
    assert "EA fitness" in text


def test_mean_ci95_against_numpy():
    x = np.array([0.1, 0.3, -0.2, 0.25, 0.05])
    mean, std, ci = mean_ci95(x)
    assert mean == pytest.approx(x.mean()) and std == pytest.approx(x.std(ddof=1))
    assert ci == pytest.approx(2.7764 * x.std(ddof=1) / math.sqrt(5))
    assert t975(1000) == pytest.approx(1.9623, abs=2e-4) and t975(40) == pytest.approx(2.0211, abs=2e-4)
    assert math.isnan(mean_ci95([1.0])[2])


def test_btc_sim_json_median_and_ci95(capsys):
    assert main(["sim", str(EXAMPLES / "pusher.bt"), "--sims", "4", "--robots", "2", "--seconds", "3",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    f = np.array(d["fitness"])
    assert d["fitness_median"] == pytest.approx(np.median(f))
    assert d["fitness_ci95"] == pytest.approx(3.1824 * np.std(f, ddof=1) / 2.0, abs=1e-9)
    assert main(["sim", str(EXAMPLES / "pusher.bt"), "--sims", "4", "--robots", "2", "--seconds", "3"]) == 0
    assert "95% interval of the mean +-" in capsys.readouterr().out


def test_ctrl_c_then_resume_with_fresh_evaluation(tmp_path, monkeypatch, capsys):
    calls = {"n": 0}

    class StopAfterOne:
        def __init__(self, message):
            self.message = message

        def __call__(self, signum, frame):
            pass

        @property
        def requested(self):  # as if Ctrl-C came during the first generation
            calls["n"] += 1
            return calls["n"] > 1

    out = tmp_path / "run"
    argv = ["evolve", "--islands", "1", "--pop", "8", "--seconds", "2", "--robots", "2",
            "--no-real-swarm", "--generations", "3", "--fresh", "4", "--quiet", "--out", str(out)]
    monkeypatch.setattr(evolution_options, "Stopper", StopAfterOne)
    assert main(argv) == 130
    assert "continue with btc evolve --resume" in capsys.readouterr().err
    assert (out / "best.bt").is_file()
    store = RunStore.open(out)
    assert store.info()["status"] == "interrupted" and store.fresh()[0]["n"] == 4
    store.close(None)
    monkeypatch.undo()
    assert main(["evolve", "--resume", str(out), "--fresh", "4", "--quiet"]) == 0
    store = RunStore.open(out)
    try:
        assert store.last_generation(0) == 2 and store.info()["status"] == "finished"
        assert store.fresh(2) and len(store.fresh()) >= len(store.fresh(1))
        assert strip_prefix(parse_file(str(out / "best.bt")).root) == parse(store.fresh()[0]["tree"])
    finally:
        store.close(None)


def test_many_candidates_race_then_the_finalists_get_the_full_evaluation(tmp_path):
    evo, store, _ = tiny_run(tmp_path)
    cands = fr.candidates(store, CONFIG)
    assert len(cands) > 3
    calls: list[tuple[int, set[int]]] = []

    def simulate(trees, scenarios, seed):
        calls.append((len(set(map(str, trees))), {int(x) for x in scenarios}))
        return small_fresh(trees, scenarios, seed)

    results = fr.fresh_evaluate(store, n=8, simulate=simulate, finalists=3, screen=4)
    (screened, screen_ids), (final, final_ids) = calls
    assert screened == len(cands) and final == 3 == len(results)
    assert final_ids == set(range(8)) and screen_ids == set(range(8, 12))  # disjoint scenarios
    # the finalists are the screening's best three, and the newest stored evaluation is the full one
    best_size = min(node_count(parse(c.tree)) for c in cands)  # small_fresh prefers small trees
    want = -best_size / 100.0 + np.mean(np.arange(8) % 7) * 1e-3
    assert results[0].mean == pytest.approx(want)
    assert [r["n"] for r in store.fresh()] == [8, 8, 8]
    assert len(store.fresh(1)) == len(cands) and {r["n"] for r in store.fresh(1)} == {4}
    store.close(None)
