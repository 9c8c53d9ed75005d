"""The final race (``EAConfig.final_race``): the last generations breed nothing and each island's
elite shares their simulations. With an injected evaluator (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from btlang.evolution.island import Island
from btlang.evolution.run import Evolution


def noisy_fitness(trees, scenarios):
    """Pure scenario noise in [0, 1): every tree is equally fit (mean 0.5), only luck differs."""
    return np.array([(int(s) * 2654435761 % 4093) / 4093.0 for s in scenarios], dtype=np.float64)


def config(**kw) -> EAConfig:
    base: dict = dict(islands=1, pop=40, elite=8, migrants=2, generations=6, real_swarm=False, seed=5,
                      p_replace=1.0, rank="lcb", final_race=0.34)
    base.update(kw)
    return EAConfig(**base)


def generation_of(island: Island, evaluate=noisy_fitness) -> tuple[list[int], list[int]]:
    """Run one generation of ``island``; the ids it simulated, with repeats, and its ids after breeding."""
    trees = island.trees()
    simulated = [ind.id for ind, c in zip(island.population, island.evaluation_counts(), strict=True)
                 for _ in range(c)]
    assert len(trees) == len(simulated) == len(island.scenario_ids())
    island.record_fitness(evaluate(trees, island.scenario_ids()))
    island.migrate()
    island.breed()
    return simulated, [ind.id for ind in island.population]


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 60), st.data(), st.integers(1, 3), st.booleans())
def test_a_race_generation_shares_the_usual_simulations_among_the_elite(pop, data, k, crn):
    elite = data.draw(st.integers(1, pop))
    cfg = EAConfig(islands=1, pop=pop, elite=elite, migrants=0, generations=3, final_race=0.34, evaluations=k,
                   crn=crn, real_swarm=False)
    island = Island(0, cfg)
    island.initialise()
    assert island.evaluation_counts() == [k] * pop  # generations 0 and 1 breed as usual
    island.record_fitness(noisy_fitness(island.trees(), island.scenario_ids()))
    island.generation = 2  # the population as it stands, evaluated, in the race
    counts = island.evaluation_counts()
    assert sum(counts) == pop * k  # the same simulations per generation (and per island, as Ray splits them)
    assert all(c == 0 for c in counts[elite:])
    shares = counts[:elite]
    assert max(shares) - min(shares) <= 1 and shares == sorted(shares, reverse=True)
    scen = island.scenario_ids().tolist()
    if crn:  # every elite member meets the same scenarios, slots 0, 1, ...
        first = scen[: counts[0]]
        at = 0
        for c in counts:
            assert scen[at: at + c] == first[:c]
            at += c
    else:
        assert len(set(scen)) == len(scen)


def test_nothing_is_bred_in_the_race_and_only_the_elite_is_simulated():
    cfg = config(generations=5, final_race=0.4)
    island = Island(0, cfg)
    island.initialise()
    for generation in range(cfg.generations):
        before = [ind.id for ind in island.population]
        state = island.rng.bit_generator.state
        simulated, after = generation_of(island)
        if generation >= 3:  # a race generation: its simulations went to the first `elite` only
            assert set(simulated) <= set(before[: cfg.elite]) and len(set(simulated)) == cfg.elite
            assert len(simulated) == cfg.pop
        else:
            assert set(simulated) == set(before)
        if generation >= 2:  # the next generation races: nothing new, no random draw
            assert sorted(after) == sorted(before) and island.rng.bit_generator.state == state
        else:
            assert len(set(after) - set(before)) == cfg.pop - cfg.elite
    assert island.generation == cfg.generations


def test_an_individual_that_falls_out_of_the_elite_makes_room_for_one_waiting():
    """Under pure noise the elite's members regress to the mean while some waiting individuals keep
    one lucky evaluation: the race moves on to them, each generation racing the elite of its time."""
    cfg = config(pop=40, elite=8, migrants=0, generations=8, final_race=0.75)
    island = Island(0, cfg)
    island.initialise()
    generation_of(island)
    generation_of(island)  # generations 0 and 1 evaluate everyone; 2..7 race
    raced: set[int] = set()
    for _ in range(6):
        ranked_ids = [ind.id for ind in island.population]
        simulated, _ = generation_of(island)
        assert set(simulated) == set(ranked_ids[: cfg.elite])  # the elite of that generation
        raced |= set(simulated)
    assert len(raced) > cfg.elite  # someone who waited was raced


def test_uneven_shares_and_several_evaluations_are_recorded_per_individual():
    cfg = config(pop=30, elite=7, migrants=0, generations=3, evaluations=2, final_race=0.34)
    island = Island(0, cfg)
    island.initialise()
    generation_of(island)
    generation_of(island)
    before = {ind.id: ind.n_evals for ind in island.population}
    counts = island.evaluation_counts()
    assert counts == [9, 9, 9, 9, 8, 8, 8] + [0] * 23  # 60 simulations: 8 each, the first four one more
    expected = {ind.id: before[ind.id] + c for ind, c in zip(island.population, counts, strict=True)}
    generation_of(island)
    assert {ind.id: ind.n_evals for ind in island.population} == expected


def test_a_run_resumed_shorter_evaluates_its_newest_individuals_before_racing(tmp_path):
    cfg = config(islands=2, generations=10, final_race=0.34)  # races 7, 8, 9
    part = Evolution.new(cfg, noisy_fitness, out_dir=tmp_path)
    for _ in range(6):  # generation 6's population was bred at 5, nothing evaluated yet
        part.step()
    part.checkpoint()
    assert any(ind.n_evals == 0 for ind in part.islands[0].population)
    rest = Evolution.resume(tmp_path, noisy_fitness, generations=7)  # now generation 6 is in the race
    assert not rest.islands[0].racing()
    rest.run()
    assert all(ind.n_evals >= 1 for isl in rest.islands for ind in isl.population)
    # what progress lines and the summary say: generation 6 evaluated its newborns, it did not race
    assert [h.raced for h in rest.history] == [False] * 7
    assert rest.fittest().n_evals >= 1 and all(isl.fittest().n_evals >= 1 for isl in rest.islands)


def test_under_pure_noise_the_race_leaves_an_elite_with_honest_means():
    """Every tree is equally fit (0.5): the elite's recorded means are a winner's curse, which the
    final race shrinks, each elite mean then resting on many evaluations."""
    inflation, evaluations = {}, {}
    for race in (0, 4):
        evo = Evolution.new(config(final_race=race / 10, generations=10, islands=2), noisy_fitness)
        evo.run()
        elite = [ind for isl in evo.islands for ind in isl.population[: isl.config.elite]]
        inflation[race] = float(np.mean([ind.mean for ind in elite])) - 0.5
        evaluations[race] = float(np.median([ind.n_evals for ind in elite]))
    assert inflation[4] < inflation[0] / 2
    assert evaluations[4] >= 4 * 40 / 8 / 2  # half of what four race generations give each of 8 elite


def test_a_run_stopped_during_the_race_resumes_exactly(tmp_path):
    cfg = config(islands=2, generations=7, final_race=0.43)
    whole = Evolution.new(cfg, noisy_fitness)
    whole.run()
    part = Evolution.new(cfg.with_overrides(generations=7), noisy_fitness, out_dir=tmp_path)
    for _ in range(5):  # into the race (generations 4, 5, 6)
        part.step()
    part.checkpoint()
    rest = Evolution.resume(tmp_path, noisy_fitness)
    rest.run()
    assert [h.best for h in rest.history] == [h.best for h in whole.history]
    assert [h.raced for h in rest.history] == [h.raced for h in whole.history] == [False] * 4 + [True] * 3
    assert [ind.id for ind in rest.islands[1].population] == [ind.id for ind in whole.islands[1].population]
    assert rest.fittest().id == whole.fittest().id


@pytest.mark.parametrize("share,generations,racing", [
    (0.1, 84, 8), (0.1, 79, 7), (0.1, 9, 0), (0.1, 10, 1), (0.5, 7, 3), (0.0, 84, 0), (0.3, 10, 3),
    (1 - 1e-12, 1000, 999), (0.9, 1, 0)])  # never the first generation
def test_the_race_is_the_last_share_of_the_generations_rounded_down(share, generations, racing):
    cfg = config(final_race=share, generations=generations)
    assert [g for g in range(generations) if cfg.racing(g)] == list(range(generations - racing, generations))
    minutes = config(final_race=share, generations=None, minutes=generations * 12.2 / 60)
    assert minutes.total_generations == generations and minutes.race_generations == racing


@pytest.mark.parametrize("bad", [-0.1, 1.0, 2])
def test_a_bad_final_race_is_refused(bad):
    with pytest.raises(BtlangError, match=r"^bad evolution setting: final_race must be a share of the "
                                          r"generations in \[0, 1\)$"):
        config(final_race=bad)


def test_the_final_race_from_the_command_line():
    import argparse

    from btlang.cli import cmd_evolve

    parser = argparse.ArgumentParser()
    cmd_evolve.add_arguments(parser)
    assert cmd_evolve._config(parser.parse_args(["--final-race", "0.25"])).final_race == 0.25
    assert cmd_evolve._config(parser.parse_args([])).final_race == EAConfig.preset("default").final_race
