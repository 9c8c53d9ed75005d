"""The EA's settings beyond the paper's algorithm, with an injected evaluator (no simulator):
several evaluations per generation, common random numbers, mutants, the definition of
"the fittest", the presets, and the mixed start distribution of the simulator's scenarios."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.errors import BtlangError
from btlang.evolution.config import EA_PRESETS, EAConfig
from btlang.evolution.individual import Individual, lower_confidence
from btlang.evolution.island import Island
from btlang.evolution.run import Evolution
from btlang.evolution.scenarios import scenario_ids
from btlang.evolution.selection import fittest, ranked
from btlang.parser import parse

LEAF = parse("success")


def scenario_fitness(trees, scenarios):
    """The fitness is a function of the scenario alone: who met which scenario is visible."""
    return np.array([(int(s) % 1009) / 1009.0 for s in scenarios], dtype=np.float64)


def small(**kw) -> EAConfig:
    base: dict = dict(islands=2, pop=12, elite=3, migrants=2, generations=4, real_swarm=False, seed=11)
    base.update(kw)
    return EAConfig(**base)


@pytest.mark.parametrize("k", [1, 3])
def test_every_individual_gets_k_evaluations_per_generation(k):
    island = Island(0, small(evaluations=k))
    island.initialise()
    for _ in range(3):
        born = {ind.id: ind.n_evals for ind in island.population}
        trees, scen = island.trees(), island.scenario_ids()
        assert len(trees) == len(scen) == k * len(island.population)
        # each individual's tree occupies its k consecutive entries
        for i, ind in enumerate(island.population):
            assert all(t is ind.tree for t in trees[i * k:(i + 1) * k])
        island.record_fitness(scenario_fitness(trees, scen))
        for ind in island.population:
            assert ind.n_evals == born[ind.id] + k
        island.breed()


def test_without_crn_every_evaluation_meets_its_own_scenario():
    island = Island(1, small(evaluations=2))
    island.initialise()
    scen = island.scenario_ids()
    assert len(set(scen.tolist())) == len(scen)
    # the paper's layout is slot i * k + j of the generation's scenario ids
    np.testing.assert_array_equal(scen, scenario_ids(11, 1, 0, len(scen)))


def test_with_crn_an_island_shares_the_generations_scenarios():
    cfg = small(evaluations=3, crn=True)
    island = Island(0, cfg)
    island.initialise()
    first = island.scenario_ids().reshape(cfg.pop, 3)
    assert (first == first[0]).all() and len(set(first[0].tolist())) == 3
    island.record_fitness(scenario_fitness(island.trees(), island.scenario_ids()))
    island.breed()
    second = island.scenario_ids().reshape(cfg.pop, 3)
    assert not set(second[0].tolist()) & set(first[0].tolist())  # a new generation, new scenarios
    other = Island(1, cfg)
    other.initialise()
    assert not set(other.scenario_ids().tolist()) & set(first[0].tolist())  # islands differ


def test_with_crn_individuals_of_equal_age_have_equal_statistics():
    """Same scenarios and a scenario-only fitness: the same record for every individual."""
    island = Island(0, small(evaluations=2, crn=True))
    island.initialise()
    island.record_fitness(scenario_fitness(island.trees(), island.scenario_ids()))
    means = {(ind.n_evals, round(ind.mean, 12), round(ind.var, 12)) for ind in island.population}
    assert len(means) == 1


def test_record_fitness_refuses_the_wrong_count():
    island = Island(0, small(evaluations=2))
    island.initialise()
    with pytest.raises(ValueError, match="x 2 evaluations"):
        island.record_fitness(np.zeros(len(island.population)))


def oracle_fittest(pop, m, z=1.96):
    """Written from the definition, independently of btlang.evolution.selection."""
    order = sorted(range(len(pop)), key=lambda i: (-pop[i].mean, -pop[i].n_evals, pop[i].id))
    if m <= 1:
        return pop[order[0]]
    best, best_value = None, None
    for i in order:  # ranked order, so the first of equal bounds wins
        ind = pop[i]
        if ind.n_evals < m:
            continue
        if ind.n_evals == 1:
            value = ind.mean - abs(ind.mean) / 2
        else:
            value = ind.mean - z * (ind.var / ind.n_evals) ** 0.5
        if best_value is None or value > best_value:
            best, best_value = ind, value
    return best if best is not None else pop[order[0]]


stats = st.tuples(st.integers(1, 8), st.floats(-1, 1, allow_nan=False), st.floats(0, 0.5, allow_nan=False))


@settings(max_examples=200, deadline=None)
@given(st.lists(stats, min_size=1, max_size=12), st.integers(1, 6))
def test_fittest_matches_its_definition(rows, m):
    pop = [Individual(i, (), "init", LEAF, n_evals=n, mean=mean, var=var)
           for i, (n, mean, var) in enumerate(rows)]
    assert fittest(ranked(pop), m) is oracle_fittest(pop, m)


def test_fittest_prefers_a_seasoned_steady_individual_to_a_lucky_newcomer():
    lucky = Individual(1, (), "init", LEAF, n_evals=1, mean=0.45)
    steady = Individual(2, (), "init", LEAF, n_evals=6, mean=0.30, var=0.004)
    pop = ranked([lucky, steady])
    assert fittest(pop, 1) is lucky  # the paper's: by mean
    assert fittest(pop, 3) is steady
    assert lower_confidence(6, 0.30, 0.004) == pytest.approx(0.30 - 1.96 * (0.004 / 6) ** 0.5)


def test_broadcast_and_champion_use_the_fittest_definition():
    cfg = small(islands=1, fittest_min_evals=3, evaluations=1)
    island = Island(0, cfg)
    island.initialise()
    for _ in range(4):
        island.record_fitness(scenario_fitness(island.trees(), island.scenario_ids()))
        b = island.broadcast()
        want = island.fittest()
        assert b.id == want.id and island.evaluated_best is want
        seasoned = [ind for ind in island.population if ind.n_evals >= 3]
        if seasoned:
            assert want.n_evals >= 3
        island.breed()


def test_mutants_descend_from_one_elite_parent():
    cfg = small(islands=1, pop=40, elite=8, p_replace=1.0, p_crossover=0.0, p_mutant=1.0)
    island = Island(0, cfg)
    island.initialise()
    island.record_fitness(scenario_fitness(island.trees(), island.scenario_ids()))
    elite_ids = {ind.id for ind in island.population[: cfg.elite]}
    island.breed()
    new = island.population[cfg.elite:]
    assert new and all(ind.operator.startswith("mutant") for ind in new)
    assert all(len(ind.parents) == 1 and ind.parents[0] in elite_ids for ind in new)


def test_no_random_trees_when_crossover_and_mutants_fill_the_replacements():
    cfg = small(islands=1, pop=40, elite=8, p_replace=1.0, p_crossover=0.6, p_mutant=0.4)
    island = Island(0, cfg)
    island.initialise()
    island.record_fitness(scenario_fitness(island.trees(), island.scenario_ids()))
    island.breed()
    ops = {ind.operator.split("+")[0] for ind in island.population[cfg.elite:]}
    assert ops <= {"crossover", "mutant"} and "random" not in ops


def test_the_paper_preset_is_the_dataclass_default():
    assert EAConfig.preset("paper") == EAConfig()
    assert EAConfig.preset("paper").ea == "paper"
    assert set(EA_PRESETS) == {"paper", "default"}
    default = EAConfig.preset("default", pop=32, elite=8)
    assert default.ea == "default" and default.pop == 32
    for name, value in EA_PRESETS["default"].items():
        assert getattr(default, name) == value


@pytest.mark.parametrize("bad", [dict(p_crossover=0.7, p_mutant=0.4), dict(evaluations=0),
                                 dict(start="right"), dict(fittest_min_evals=0), dict(ea="mine"),
                                 dict(rank="median")])
def test_bad_settings_are_refused(bad):
    with pytest.raises(BtlangError, match="bad evolution setting"):
        EAConfig(**bad)


def test_a_run_with_every_knob_resumes_exactly(tmp_path):
    cfg = small(evaluations=2, crn=True, p_mutant=0.3, p_replace=0.6, fittest_min_evals=3, generations=5)
    whole = Evolution.new(cfg, scenario_fitness)
    whole.run()
    part = Evolution.new(cfg.with_overrides(generations=2), scenario_fitness, out_dir=tmp_path)
    part.run()
    rest = Evolution.resume(tmp_path, scenario_fitness, generations=5)
    rest.run()
    assert [h.best for h in rest.history] == [h.best for h in whole.history]
    assert rest.fittest().id == whole.fittest().id


def test_mixed_start_puts_about_half_the_scenarios_at_the_left():
    from runtime.config import SimConfig
    from runtime.scenario import initial_poses

    scen = np.arange(400, dtype=np.uint32)
    mixed = initial_poses(SimConfig(start="mixed"), scen, 5)
    left = initial_poses(SimConfig(start="left"), scen, 5)
    anywhere = initial_poses(SimConfig(start="random"), scen, 5)
    limit = SimConfig().arena.start_left_x
    at_left = (mixed[:, :, 0] < limit).all(axis=1)
    assert 0.4 < at_left.mean() < 0.6
    # a mixed scenario is exactly the left or the random scenario of the same id
    np.testing.assert_array_equal(mixed[at_left], left[at_left])
    assert (mixed[~at_left] == anywhere[~at_left]).all()
    np.testing.assert_array_equal(mixed, initial_poses(SimConfig(start="mixed"), scen, 5))


def test_lcb_ranking_puts_a_lucky_newcomer_below_a_steady_elite():
    lucky = Individual(1, (), "init", LEAF, n_evals=1, mean=0.45)
    steady = Individual(2, (), "init", LEAF, n_evals=8, mean=0.30, var=0.002)
    noisy = Individual(3, (), "init", LEAF, n_evals=8, mean=0.32, var=0.2)
    assert [i.id for i in ranked([steady, lucky, noisy])] == [1, 3, 2]  # by mean
    # lower bounds: lucky 0.225, steady 0.30 - 1.96*sqrt(0.002/8) = 0.269, noisy 0.01
    assert [i.id for i in ranked([steady, lucky, noisy], by="lcb")] == [2, 1, 3]


def test_an_island_ranked_by_lcb_keeps_its_population_in_that_order():
    island = Island(0, small(rank="lcb", evaluations=2))
    island.initialise()
    for _ in range(3):
        island.record_fitness(scenario_fitness(island.trees(), island.scenario_ids()))
        bounds = [ind.lcb95 for ind in island.population]
        assert bounds == sorted(bounds, reverse=True)
        assert island.fittest() is island.population[0]
        island.breed()


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(0, 6), max_size=40), st.integers(1, 9), st.integers(1, 5))
def test_batches_respect_both_capacities_and_stay_in_order(labels, max_sims, max_trees):
    from btlang.evolution.evaluator import batches

    trees = [parse(f"(repeat {k + 1} success)") for k in labels]  # equal labels: equal trees
    spans = list(batches(trees, max_sims, max_trees))
    assert [i for lo, hi in spans for i in range(lo, hi)] == list(range(len(trees)))
    for lo, hi in spans:
        assert 1 <= hi - lo <= max_sims and len(set(trees[lo:hi])) <= max_trees
        if hi < len(trees):  # greedy: the next tree would break a capacity
            full = len(set(trees[lo:hi])) == max_trees and trees[hi] not in trees[lo:hi]
            assert hi - lo == max_sims or full


def test_the_tournament_takes_the_best_lower_bound_wherever_it_is_drawn():
    from btlang.evolution.selection import tournament

    best = Individual(7, (), "init", LEAF, n_evals=9, mean=0.4, var=0.001)
    others = [Individual(i, (), "init", LEAF, n_evals=9, mean=0.2, var=0.001) for i in range(1, 6)]
    rng = np.random.default_rng(3)
    for candidates in ([best, *others], [*others, best], [others[0], best, *others[1:]]):
        wins = [tournament(rng, candidates, size=len(candidates) * 8) for _ in range(30)]
        assert all(w is best for w in wins)  # 48 draws of 6: best is drawn, and it must win


def test_overall_fittest_honours_the_minimum_and_needs_an_evaluation():
    from btlang.evolution.selection import overall_fittest

    lucky = Individual(1, (), "init", LEAF, n_evals=2, mean=0.5, var=0.0001)
    steady = Individual(2, (), "init", LEAF, n_evals=6, mean=0.3, var=0.001)
    never = Individual(3, (), "init", LEAF)
    assert overall_fittest([lucky, steady, never], 1) is lucky
    assert overall_fittest([lucky, steady, never], 3) is steady
    assert overall_fittest([lucky, never], 3) is lucky  # none has 3: every evaluated one counts
    assert overall_fittest([never], 1) is None


# --- edges that mutation testing found unchecked (docs/testing.md) --------------------------
def test_lcb_ranking_breaks_ties_by_mean_then_evaluations_then_id():
    a = Individual(5, (), "init", LEAF, n_evals=4, mean=0.3, var=0.0)  # bound 0.3
    b = Individual(6, (), "init", LEAF, n_evals=1, mean=0.6)  # bound 0.3 (half), higher mean
    c = Individual(7, (), "init", LEAF, n_evals=9, mean=0.3, var=0.0)  # bound 0.3, more evaluations
    d = Individual(4, (), "init", LEAF, n_evals=9, mean=0.3, var=0.0)  # as c, smaller id
    assert [i.id for i in ranked([a, b, c, d], by="lcb")] == [6, 4, 7, 5]
    assert [i.id for i in ranked([a, b, c, d], by="lcb", z=3.0)] == [6, 4, 7, 5]  # var 0: z is moot
    noisy = Individual(8, (), "init", LEAF, n_evals=4, mean=0.5, var=0.04)  # bound 0.5 - z*0.1
    assert ranked([noisy, a], by="lcb")[0] is noisy  # z = 1.96: 0.304 > 0.3
    assert ranked([noisy, a], by="lcb", z=2.5)[0] is a  # z = 2.5: 0.25 < 0.3


def test_tournament_ties_go_to_the_better_ranked_candidate():
    from btlang.evolution.selection import tournament

    twins = [Individual(i, (), "init", LEAF, n_evals=4, mean=0.3, var=0.01) for i in range(4)]
    rng = np.random.default_rng(0)
    for _ in range(20):
        assert tournament(rng, twins, size=40) is twins[0]


def test_overall_fittest_counts_single_evaluations_and_exact_minimums_and_breaks_ties_by_id():
    from btlang.evolution.selection import overall_fittest

    one = Individual(3, (), "init", LEAF, n_evals=1, mean=0.4)
    assert overall_fittest([one], 1) is one
    exactly = Individual(4, (), "init", LEAF, n_evals=3, mean=0.2, var=0.0)
    assert overall_fittest([one, exactly], 3) is exactly
    x, y = (Individual(i, (), "init", LEAF, n_evals=3, mean=0.2, var=0.0) for i in (9, 2))
    assert overall_fittest([x, y], 1) is y


def test_lower_confidence_edges():
    assert lower_confidence(0, 0.0, 0.0) == -math.inf
    assert lower_confidence(0, None, None) == -math.inf
    assert lower_confidence(4, 0.3, 0.0) == 0.3  # no spread: the mean
    assert lower_confidence(4, 0.3, None) == 0.3
    ind = Individual(1, (), "init", LEAF, n_evals=4, mean=0.3, var=0.04)
    assert ind.lower_confidence() == pytest.approx(0.3 - 1.96 * 0.1)
    assert ind.lower_confidence(3.0) == pytest.approx(0.3 - 3.0 * 0.1)


def test_one_evaluation_has_no_variance_and_a_checkpoint_round_trip_keeps_everything():
    ind = Individual(12, (3, 4), "crossover+mutparam", parse("(seq bfront (movcv vgoal 1 20))"), born=7)
    ind.add_evaluation(0.25)
    assert ind.var == 0.0 and ind.n_evals == 1 and ind.mean == 0.25
    ind.add_evaluation(0.35)
    back = Individual.from_json(ind.to_json())
    assert back == ind and back.born == 7


def test_a_corrupt_checkpoint_tree_is_named_as_such():
    data = Individual(1, (), "init", LEAF).to_json()
    data["tree"] = "(seq bfront"
    with pytest.raises(BtlangError, match=r"^<checkpoint>:1:"):
        Individual.from_json(data)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 5000), st.sampled_from(sorted(EA_PRESETS)), st.data())
def test_a_population_given_alone_scales_the_elite_and_the_migrants_as_btc_evolve_does(pop, ea, data):
    import argparse

    from btlang.cli import cmd_evolve

    elite = data.draw(st.none() | st.integers(1, pop))
    config = EAConfig.preset(ea, pop=pop, elite=elite)
    want_elite = elite if elite is not None else max(1, round(pop / 4))  # the paper's 64 of 256
    assert (config.pop, config.elite, config.migrants) == (pop, want_elite, min(8, max(1, pop - want_elite)))
    parser = argparse.ArgumentParser()
    cmd_evolve.add_arguments(parser)
    flags = ["--ea", ea, "--pop", str(pop)] + ([] if elite is None else ["--elite", str(elite)])
    assert cmd_evolve._config(parser.parse_args(flags)) == config  # btc evolve builds the same settings
    assert EAConfig.preset(ea) == EAConfig(ea=ea, **EA_PRESETS[ea])  # no pop: the preset's own 64 and 8


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 600), st.data())
def test_btc_evolve_migrants_sets_the_migration_count_with_or_without_a_population(pop, data):
    import argparse

    from btlang.cli import cmd_evolve

    migrants = data.draw(st.integers(0, pop))
    parser = argparse.ArgumentParser()
    cmd_evolve.add_arguments(parser)
    with_pop = cmd_evolve._config(parser.parse_args(["--pop", str(pop), "--migrants", str(migrants)]))
    assert (with_pop.pop, with_pop.migrants) == (pop, migrants)
    assert with_pop.elite == max(1, round(pop / 4))  # the elite still scales with --pop
    alone = cmd_evolve._config(parser.parse_args(["--migrants", str(min(migrants, 256))]))
    assert (alone.pop, alone.migrants) == (256, min(migrants, 256))


def test_btc_evolve_refuses_more_migrants_than_the_population(tmp_path, capsys):
    from btlang.cli.main import main

    rc = main(["evolve", "--pop", "8", "--migrants", "9", "--generations", "1", "--out", str(tmp_path / "r")])
    assert rc == 2
    assert "bad evolution setting: migrants must be between 0 and pop" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_resume_refuses_to_change_the_migration_count():
    import argparse

    from btlang.cli import cmd_evolve
    from btlang.cli.evolution_options import refuse_changes_on_resume
    from btlang.errors import UsageError

    parser = argparse.ArgumentParser()
    cmd_evolve.add_arguments(parser)
    with pytest.raises(UsageError, match=r"^--resume keeps the run's settings; cannot change --migrants$"):
        refuse_changes_on_resume(parser.parse_args(["--resume", "somewhere", "--migrants", "2"]))
