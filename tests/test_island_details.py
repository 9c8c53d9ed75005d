"""What one island records about its individuals and how it picks migrants, checked value by
value with an injected evaluator (no simulator): ids, birth generations and operator labels;
which heard migrants enter (ranking, the lower bound's z, ties, duplicates); the generation
report's figures; and that a bad message among good ones costs only itself."""

from __future__ import annotations

import numpy as np
import pytest

from btlang.evolution.config import EAConfig
from btlang.evolution.individual import make_id, tree_text
from btlang.evolution.island import Island
from btlang.evolution.transport import Migrant
from btlang.parser import parse

TREES = ["(seq bfront (movcv vgoal 1 0))", "(sel bleft (movcv vgoal 1 90))",
         "(seq bright (movcv vgoal 1 -90))", "(movcv vgoal 0.5 45)"]


def config(**kw) -> EAConfig:
    base: dict = dict(islands=1, pop=10, elite=2, migrants=1, generations=3, real_swarm=False, seed=5)
    base.update(kw)
    return EAConfig(**base)


def island(**kw) -> Island:
    isl = Island(0, config(**kw))
    isl.initialise()
    return isl


def evaluate_all(isl: Island, value: float = 0.1) -> None:
    isl.record_fitness(np.full(len(isl.population) * isl.config.evaluations, value))


def migrant(source: int, tree: str, mean: float, n_evals: int = 1, var: float = 0.0,
            serial: int = 0) -> Migrant:
    return Migrant(source, make_id(source, serial), tree_text(parse(tree)), n_evals, mean, var, 0)


def test_ids_births_and_labels_of_a_first_and_a_bred_generation():
    isl = island(p_replace=1.0, p_crossover=0.0, p_mutant=0.0, p_mutparam=0.0, p_mutpoint=0.0,
                 p_mutsubtree=0.0)
    pop = isl.population
    assert [ind.id for ind in pop] == [make_id(0, i) for i in range(10)]
    assert {ind.operator for ind in pop} == {"init"} and {ind.born for ind in pop} == {0}
    evaluate_all(isl)
    isl.breed()
    new = isl.population[2:]  # every non-elite slot replaced, bred in generation 0
    assert sorted(ind.id for ind in new) == [make_id(0, i) for i in range(10, 18)]
    assert {ind.operator for ind in new} == {"random"} and {ind.born for ind in new} == {0}
    assert all(ind.parents == () for ind in new)
    evaluate_all(isl)
    isl.breed()
    newer = [ind for ind in isl.population if ind.id >= make_id(0, 18)]
    assert len(newer) == 8 and {ind.born for ind in newer} == {1}


def test_a_mutation_is_named_only_when_it_changed_the_tree():
    quiet = island(p_replace=1.0, p_crossover=1.0, p_mutparam=0.0, p_mutpoint=0.0, p_mutsubtree=0.0)
    evaluate_all(quiet)
    quiet.breed()
    assert {ind.operator for ind in quiet.population[2:]} == {"crossover"}
    elite_ids = {ind.id for ind in quiet.population[:2]}
    assert all(len(ind.parents) == 2 and set(ind.parents) <= elite_ids for ind in quiet.population[2:])
    busy = island(pop=40, p_replace=1.0, p_crossover=0.0, p_mutant=1.0, p_mutparam=1.0, p_mutpoint=1.0,
                  p_mutsubtree=1.0)
    evaluate_all(busy)
    busy.breed()
    tags = [ind.operator.split("+") for ind in busy.population[2:]]
    assert all(t[0] == "mutant" and set(t[1:]) <= {"mutparam", "mutpoint", "mutsubtree"} for t in tags)
    for name in ("mutparam", "mutpoint", "mutsubtree"):
        assert any(name in t for t in tags), name


def test_migrants_enter_by_the_islands_ranking_and_its_z():
    steady = migrant(1, TREES[0], mean=0.45, n_evals=20, var=0.0)
    lucky = migrant(2, TREES[1], mean=0.50, n_evals=4, var=1.0)  # lower bound 0.5 - z * 0.5
    for rank, z, wanted in [("mean", 1.96, lucky), ("lcb", 1.96, steady), ("lcb", 0.0, lucky)]:
        isl = island(rank=rank, lcb_z=z)
        evaluate_all(isl)
        isl.hear([steady, lucky])
        (chosen,) = isl.migrate()
        assert chosen == wanted, (rank, z)


def test_equal_migrants_prefer_more_evaluations_and_one_tree_enters_once():
    isl = island(migrants=2)
    evaluate_all(isl)
    many = migrant(1, TREES[0], mean=0.3, n_evals=6)
    few = migrant(2, TREES[1], mean=0.3, n_evals=2)
    twin = migrant(3, TREES[0], mean=0.3, n_evals=6)  # the same tree from another island
    isl.hear([few, twin, many])
    chosen = isl.migrate()
    assert [tree_text(parse(m.tree_text)) for m in chosen] == [tree_text(parse(TREES[0])),
                                                               tree_text(parse(TREES[1]))]
    arrivals = [ind for ind in isl.population if ind.operator == "migrant"]
    assert len(arrivals) == 2
    for ind in arrivals:
        source = next(m for m in chosen if m.id == ind.parents[0])
        assert (ind.n_evals, ind.mean, ind.var, ind.born) == (source.n_evals, source.mean, source.var, 0)


def test_a_migrant_already_in_the_population_does_not_enter_again():
    isl = island()
    evaluate_all(isl)
    own = tree_text(isl.population[-1].tree)
    isl.hear([Migrant(1, make_id(1, 0), own, 3, 0.9, 0.0, 0)])
    assert isl.migrate() == []


def test_the_report_counts_what_was_kept_and_what_was_evaluated():
    isl = island(p_replace=0.0)
    assert (isl.report([]).mean_fitness, isl.report([]).max_fitness) == (0.0, 0.0)
    isl.record_fitness(np.linspace(-0.2, 0.4, 10))
    rep = isl.report([])
    assert rep.mean_fitness == pytest.approx(0.1) and rep.max_fitness == pytest.approx(0.4)
    assert rep.unchanged == 0
    isl.breed()  # nothing replaced: the next generation is the same ten
    evaluate_all(isl)
    assert isl.report([]).unchanged == 10
    replaced = island(p_replace=1.0)
    evaluate_all(replaced)
    replaced.breed()
    evaluate_all(replaced)
    assert replaced.report([]).unchanged == 2  # only the elite carried over


def test_a_bad_message_costs_only_itself():
    isl = island()
    bad = Migrant(1, make_id(1, 0), "(seq", 1, 0.2, 0.0, 0)
    good = [migrant(2, TREES[2], 0.3), migrant(3, TREES[3], 0.2)]
    isl.hear([bad, *good])
    assert sum(isl.rejected.values()) == 1 and sorted(isl.heard) == [2, 3]


def test_heard_migrants_survive_a_checkpoint_by_source():
    isl = island()
    isl.hear([migrant(2, TREES[2], 0.3), migrant(7, TREES[3], 0.2), migrant(7, TREES[1], 0.1, serial=1)])
    back = Island.from_state(isl.state(), isl.config)
    assert {s: [m.id for m in q] for s, q in back.heard.items()} == \
        {2: [make_id(2, 0)], 7: [make_id(7, 0), make_id(7, 1)]}
    assert back.seed == isl.seed and back.serial == isl.serial


def test_an_islands_own_seed_and_operators_are_the_ones_it_uses():
    from dataclasses import replace

    from btlang.evolution.operators import gp_operators

    cfg = config()
    isl = Island(0, cfg, seed=99)
    assert isl.seed == 99 and isl.rng.integers(2**32) == np.random.default_rng([99, 0]).integers(2**32)
    isl.initialise()
    back = Island.from_state(isl.state(), cfg)  # the config's seed is 5: the island keeps 99
    assert back.seed == 99
    leaf = parse("(movcv vgoal 1 0)")
    ops = replace(gp_operators(cfg), init=lambda rng, n: [leaf] * n)
    own = Island(0, cfg, operators=ops)
    own.initialise()
    assert [ind.tree for ind in own.population] == [leaf] * 10


def test_the_fittest_uses_the_configured_z():
    """With fittest_min_evals 2, the fittest is the best lower bound at the config's z: at z = 0
    that is the best mean, at 1.96 the steadier individual."""
    for z, wanted in ((0.0, 0), (1.96, 1)):
        isl = island(fittest_min_evals=2, lcb_z=z)
        a, b = isl.population[:2]
        a.n_evals, a.mean, a.var = 4, 0.5, 1.0  # lower bound at 1.96: 0.5 - 1.96 * 0.5
        b.n_evals, b.mean, b.var = 4, 0.3, 0.0
        assert isl.fittest() is (a, b)[wanted], z


def _bound(ind, z: float) -> float:
    """The lower bound written out here (the oracle): mean - z*sqrt(var/n), half after one run."""
    import math

    if ind.n_evals == 1:
        return ind.mean - 0.5 * abs(ind.mean)
    return ind.mean - z * math.sqrt(ind.var / ind.n_evals)


@pytest.mark.parametrize("z", [1.96, 0.5])
def test_an_lcb_island_stays_ranked_by_its_own_bound_through_evaluation_and_migration(z):
    isl = island(rank="lcb", lcb_z=z, evaluations=2, migrants=2)
    rng = np.random.default_rng(3)
    centre = rng.uniform(-0.2, 0.4, 10)
    spread = rng.uniform(0.0, 0.3, 10)
    isl.record_fitness(np.column_stack([centre - spread, centre + spread]).ravel())
    bounds = [_bound(ind, z) for ind in isl.population]
    assert bounds == sorted(bounds, reverse=True)
    isl.hear([migrant(1, TREES[0], mean=0.35, n_evals=9, var=0.2), migrant(2, TREES[1], mean=0.2, n_evals=3)])
    assert len(isl.migrate()) == 2
    bounds = [_bound(ind, z) for ind in isl.population]
    assert bounds == sorted(bounds, reverse=True)
