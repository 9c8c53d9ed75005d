"""The EA's logic with an injected evaluator (no simulator): statistics, the modified
tournament, elitism, migration, the 81%-unchanged structure, determinism and resume."""

from __future__ import annotations

import json

import numpy as np
import pytest

from btlang.ast import iter_preorder, node_count
from btlang.evolution.config import EAConfig
from btlang.evolution.individual import Individual, tree_text
from btlang.evolution.island import Island
from btlang.evolution.run import CHECKPOINT, Evolution
from btlang.evolution.scenarios import scenario_ids
from btlang.evolution.selection import ranked, tournament
from btlang.evolution.transport import Migrant
from btlang.parser import parse

LEAF = parse("success")


def toy_fitness(trees, scenarios):
    """Deterministic, noisy, and rewarding motion nodes: fitness improves under evolution."""
    out = []
    for tree, s in zip(trees, scenarios, strict=True):
        movers = sum(1 for n in iter_preorder(tree) if n.op in ("movcv", "mulas", "movv"))
        out.append(movers / (1.0 + node_count(tree)) + (int(s) % 997) / 1e4)
    return np.array(out)


def small(**kw) -> EAConfig:
    base: dict = dict(islands=2, pop=16, elite=4, migrants=2, generations=6, real_swarm=False, seed=3)
    base.update(kw)
    return EAConfig(**base)


def individual(i: int, mean: float, var: float = 0.0, n: int = 5) -> Individual:
    return Individual(i, (), "init", LEAF, n_evals=n, mean=mean, var=var)


def test_welford_matches_numpy():
    values = [0.3, -0.1, 0.25, 0.8, 0.0, 0.41]
    ind = Individual(1, (), "init", LEAF)
    for v in values:
        ind.add_evaluation(v)
    assert ind.n_evals == len(values)
    assert ind.mean == pytest.approx(np.mean(values))
    assert ind.var == pytest.approx(np.var(values, ddof=1))


def test_lower_confidence_is_half_after_one_evaluation():
    ind = Individual(1, (), "init", LEAF)
    ind.add_evaluation(0.4)
    assert ind.lcb95 == pytest.approx(0.2)
    ind.add_evaluation(0.2)
    assert ind.lcb95 == pytest.approx(0.3 - 1.96 * np.sqrt(0.02 / 2))


def test_tournament_prefers_lower_variance_at_equal_mean():
    noisy, steady = individual(1, 0.5, var=0.2, n=10), individual(2, 0.5, var=0.01, n=10)
    candidates = ranked([noisy, steady])
    rng = np.random.default_rng(0)
    wins = sum(tournament(rng, candidates, size=3) is steady for _ in range(400))
    # steady wins whenever it is drawn at least once in 3 picks: 1 - 0.5**3 = 0.875
    assert 0.8 < wins / 400 < 0.95
    assert all(tournament(rng, candidates, size=40) is steady for _ in range(20))


def test_ranking_is_by_mean_with_deterministic_ties():
    a, b, c = individual(3, 0.2, n=2), individual(1, 0.2, n=2), individual(2, 0.2, n=7)
    assert [i.id for i in ranked([a, b, c])] == [2, 1, 3]


def test_elitism_never_loses_the_best():
    cfg = small(islands=1, generations=8)
    island = Island(0, cfg)
    island.initialise()
    for _ in range(cfg.generations):
        island.record_fitness(toy_fitness(island.trees(), island.scenario_ids()))
        elite = [(ind.id, ind.tree) for ind in island.population[: cfg.elite]]
        island.breed()
        after = {ind.id: ind.tree for ind in island.population}
        assert all(after.get(i) == t for i, t in elite)
        assert island.population[0].id == elite[0][0]


def test_migration_replaces_exactly_the_worst():
    cfg = small(islands=3, pop=16, elite=4, migrants=8)
    island = Island(0, cfg)
    island.initialise()
    island.record_fitness(np.linspace(0.0, 0.15, cfg.pop))
    before = [ind.id for ind in island.population]
    other = Island(1, cfg)
    other.initialise()
    heard = [Migrant(source_island=1 + k % 2, id=10**9 + k, tree_text=tree_text(t), n_evals=3,
                     mean=0.5 + 0.01 * k, var=0.01, generation=k)
             for k, t in enumerate(other.trees()[:12])]
    island.hear(heard)
    used = island.migrate()
    assert len(used) == 8
    after = {ind.id for ind in island.population}
    assert set(before[:-8]) <= after and not set(before[-8:]) & after
    migrants = [ind for ind in island.population if ind.operator == "migrant"]
    assert len(migrants) == 8
    # the fittest 8 heard (k = 4..11), carrying their statistics
    assert {m.parents[0] for m in migrants} == {10**9 + k for k in range(4, 12)}
    assert all(m.n_evals == 3 and m.var == 0.01 for m in migrants)
    assert len(island.heard[1]) == 6 and len(island.heard[2]) == 6


def test_migration_skips_trees_already_present():
    cfg = small(islands=2, migrants=2)
    island = Island(0, cfg)
    island.initialise()
    island.record_fitness(np.zeros(cfg.pop))
    own = island.population[5]
    island.hear([Migrant(source_island=1, id=10**9, tree_text=tree_text(own.tree), n_evals=2, mean=0.9,
                         var=0.0, generation=0)])
    assert island.migrate() == []


def test_replacement_structure_gives_81_percent_unchanged():
    cfg = EAConfig(islands=1, pop=256, real_swarm=False, seed=11)
    island = Island(0, cfg)
    island.initialise()
    fractions = []
    for _ in range(4):
        island.record_fitness(toy_fitness(island.trees(), island.scenario_ids()))
        before = {ind.id for ind in island.population}
        island.breed()
        fractions.append(sum(ind.id in before for ind in island.population) / cfg.pop)
        new = [ind for ind in island.population if ind.id not in before]
        ops = {ind.operator.split("+")[0] for ind in new}
        assert ops <= {"crossover", "random"}
        assert all(len(ind.parents) == 2 for ind in new if ind.operator.startswith("crossover"))
    assert np.mean(fractions) == pytest.approx(0.8125, abs=0.03)


def test_ids_are_unique_across_islands():
    evo = Evolution.new(small(islands=3, generations=3), toy_fitness)
    evo.run()
    ids = [ind.id for isl in evo.islands for ind in isl.population]
    assert len(ids) == len(set(ids))
    assert all(ind.id // 10**9 == isl.index for isl in evo.islands for ind in isl.population)


def test_scenario_ids_are_deterministic_and_fresh():
    a = scenario_ids(1, 0, 0, 8)
    assert np.array_equal(a, scenario_ids(1, 0, 0, 8)) and a.dtype == np.uint32
    assert len(set(a.tolist()) & set(scenario_ids(1, 0, 1, 8).tolist())) == 0
    assert len(set(a.tolist()) & set(scenario_ids(1, 1, 0, 8).tolist())) == 0
    assert not np.array_equal(a, scenario_ids(2, 0, 0, 8))


def test_fitness_rises_on_the_toy_problem():
    evo = Evolution.new(small(islands=2, pop=32, elite=8, generations=10), toy_fitness)
    evo.run()
    first, last = evo.history[0], evo.history[-1]
    assert np.mean(last.mean) > np.mean(first.mean)


def populations(evo: Evolution) -> list:
    return [[(i.id, i.parents, i.operator, tree_text(i.tree), i.n_evals, i.mean, i.var)
             for i in isl.population] for isl in evo.islands]


def test_resume_continues_exactly(tmp_path):
    cfg = small(generations=6)
    whole = Evolution.new(cfg, toy_fitness, out_dir=tmp_path / "whole")
    whole.run()
    half = Evolution.new(cfg.with_overrides(generations=3), toy_fitness, out_dir=tmp_path / "half")
    half.run()
    resumed = Evolution.resume(tmp_path / "half", toy_fitness, generations=6)
    assert resumed.generation == 3
    resumed.run()
    assert populations(resumed) == populations(whole)
    assert [h.mean for h in resumed.history] == [h.mean for h in whole.history]
    state = json.loads((tmp_path / "half" / CHECKPOINT).read_text())
    assert state["generation"] == 6


def test_resume_refuses_to_change_the_run(tmp_path):
    from btlang.errors import BtlangError

    Evolution.new(small(generations=1), toy_fitness, out_dir=tmp_path).run()
    with pytest.raises(BtlangError, match="pop"):
        Evolution.resume(tmp_path, toy_fitness, pop=32)
    with pytest.raises(BtlangError, match="no checkpoint"):
        Evolution.resume(tmp_path / "missing", toy_fitness)


def test_migrant_memory_keeps_the_most_recent_per_source():
    island = Island(0, small(islands=2))
    heard = [Migrant(source_island=1, id=10**9 + k, tree_text="success", n_evals=1, mean=0.0, var=0.0,
                     generation=k) for k in range(11)]
    island.hear(heard + [Migrant(source_island=0, id=7, tree_text="success", n_evals=1, mean=0.0, var=0.0,
                                 generation=0)])
    assert [m.generation for m in island.heard[1]] == list(range(3, 11))
    assert 0 not in island.heard  # an island does not hear itself


def test_stop_request_ends_after_a_complete_generation(tmp_path):
    evo = Evolution.new(small(generations=10), toy_fitness, out_dir=tmp_path)
    seen = []
    evo.run(progress=seen.append, should_stop=lambda: len(seen) >= 2)
    assert evo.generation == 2 and not evo.done
    assert json.loads((tmp_path / CHECKPOINT).read_text())["generation"] == 2


def test_every_generation_and_migration_lands_in_the_store(tmp_path):
    from btlang.evolution.store import RunStore

    cfg = small(islands=3, generations=3)
    store = RunStore.create(tmp_path, cfg.to_dict())
    evo = Evolution.new(cfg, toy_fitness, out_dir=tmp_path, store=store)
    evo.run()
    try:
        assert len(store.generations()) == 3 * 3 and store.integrity_problems() == []
        pop = store.population(1, 2)
        assert len(pop) == cfg.pop
        migrants = [ind for ind in evo.islands[1].population if ind.operator == "migrant"]
        assert migrants and all(store.individual(m.id)["operator"] == "migrant" for m in migrants)
        assert store.migrations(1)
    finally:
        store.close()


def test_standalone_islands_migrate_over_a_transport():
    from btlang.evolution.transport import InProcessHub, InProcessTransport

    cfg = small(islands=2, generations=3)
    hub = InProcessHub()
    islands = [Island(k, cfg) for k in range(2)]
    transports = [InProcessTransport(hub, k) for k in range(2)]
    for _ in range(3):
        reports = [isl.step(toy_fitness, tr) for isl, tr in zip(islands, transports, strict=True)]
    assert all(r.generation == 2 for r in reports)
    assert islands[0].heard[1] and islands[1].heard[0]
    assert any(ind.operator == "migrant" for isl in islands for ind in isl.population)
