"""Island behaviour pinned where a mutation run of ``btlang/evolution/island.py`` found the
other tests blind (docs/testing.md, the island item): the z of the tournaments and of a
migrant's bound, the exact probability boundaries of breeding (a draw equal to a probability
is not below it), slots with no old individual, an island checkpointed before its first
generation, fitness given as float32, own migrants among others, and ``Island.from_state``'s
limits, counts and refusal texts. Injected values and plain arrays only (no simulator)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from btlang.evolution.config import MAX_ISLAND, EAConfig
from btlang.evolution.individual import make_id, tree_text
from btlang.evolution.island import Island
from btlang.evolution.operators import gp_operators
from btlang.evolution.transport import Migrant
from btlang.parser import parse

TREES = ["(seq bfront (movcv vgoal 1 0))", "(sel bleft (movcv vgoal 1 90))"]
NO_MUTATION = dict(p_mutparam=0.0, p_mutpoint=0.0, p_mutsubtree=0.0)


def config(**kw) -> EAConfig:
    base: dict = dict(islands=1, pop=10, elite=2, migrants=1, generations=3, real_swarm=False, seed=5)
    base.update(kw)
    return EAConfig(**base)


def island(index: int = 0, **kw) -> Island:
    isl = Island(index, config(**kw))
    isl.initialise()
    return isl


def evaluate_all(isl: Island, value: float = 0.1) -> None:
    isl.record_fitness(np.full(len(isl.population) * isl.config.evaluations, value))


def migrant(source: int, tree: str, mean: float, n_evals: int = 1, var: float = 0.0) -> Migrant:
    return Migrant(source, make_id(source, 0), tree_text(parse(tree)), n_evals, mean, var, 0)


def next_draws(isl: Island, n: int) -> list[float]:
    """The next ``n`` ``random()`` draws of the island's generator, from a copy of its state."""
    copy = np.random.Generator(np.random.PCG64())
    copy.bit_generator.state = isl.rng.bit_generator.state
    return [float(copy.random()) for _ in range(n)]


def above(p: float) -> float:
    return float(np.nextafter(p, 1.0))


# --- fitness and ranking -----------------------------------------------------------------

def test_float32_fitness_is_averaged_in_double_precision():
    """A simulator may hand back float32: the report's mean is the mean of those values
    computed in float64 (a float32 mean is off by about 6e-9 here)."""
    isl = island()
    values = np.linspace(-0.2, 0.4, 10).astype(np.float32)
    isl.record_fitness(values)
    exact = math.fsum(float(v) for v in values) / 10
    rep = isl.report([])
    assert rep.mean_fitness == pytest.approx(exact, rel=1e-13)
    assert rep.max_fitness == float(values[-1])
    assert sorted(ind.mean for ind in isl.population) == [float(v) for v in values]


@pytest.mark.parametrize("shape", [(19,), (21,), (10, 2)])
def test_fitness_of_the_wrong_length_or_shape_is_refused(shape):
    isl = island(evaluations=2)
    with pytest.raises(ValueError) as e:
        isl.record_fitness(np.zeros(shape))
    assert str(e.value) == f"island 0: {shape} fitness values for 10 individuals x 2 evaluations"
    assert all(ind.n_evals == 0 for ind in isl.population)


def test_a_migrants_bound_uses_its_variance():
    """lcb ranking at z 1.96: a steady migrant (4 runs, mean 0.5, variance 0: bound 0.5) beats
    a noisier one (100 runs, mean 0.3, variance 1: bound 0.3 - 1.96 * 0.1 = 0.104)."""
    steady = migrant(1, TREES[0], mean=0.5, n_evals=4, var=0.0)
    noisy = migrant(2, TREES[1], mean=0.3, n_evals=100, var=1.0)
    isl = island(rank="lcb")
    evaluate_all(isl)
    isl.hear([noisy, steady])
    assert isl.migrate() == [steady]


@pytest.mark.parametrize("crossover", [True, False])
@pytest.mark.parametrize("z, winner", [(0.0, "bold"), (1.96, "steady")])
def test_the_tournaments_compare_bounds_at_the_configured_z(crossover, z, winner):
    """Two elite: bold (4 runs, mean 0.5, variance 1: bound 0.5 at z 0, 0.5 - 1.96 * 0.5 = -0.48
    at 1.96) and steady (4 runs, mean 0.3, variance 0: 0.3 at any z). A tournament of 1000 draws
    sees both (all but surely), so every parent of the next generation is the z's winner."""
    isl = island(pop=40, tournament=1000, lcb_z=z, p_replace=1.0, p_crossover=1.0 if crossover else 0.0,
                 p_mutant=0.0 if crossover else 1.0, **NO_MUTATION)
    evaluate_all(isl)
    bold, steady = isl.population[:2]
    bold.n_evals, bold.mean, bold.var = 4, 0.5, 1.0
    steady.n_evals, steady.mean, steady.var = 4, 0.3, 0.0
    isl.breed()
    best = (bold if winner == "bold" else steady).id
    assert {ind.parents for ind in isl.population[2:]} == {(best, best) if crossover else (best,)}


# --- breeding's boundaries -------------------------------------------------------------------

def test_a_slot_is_replaced_only_by_a_draw_below_p_replace():
    """A slot's draw u keeps its individual when u >= p_replace: replacement has probability
    exactly p_replace (p_replace 0 never replaces). Set p_replace to the very draw, then just above."""
    isl = island(p_replace=0.5)
    evaluate_all(isl)
    u = next_draws(isl, 1)[0]  # the draw of slot 2, the first after the two elite
    kept = Island.from_state(isl.state(), config(p_replace=u))
    kept.breed()
    assert kept.population[2].id == isl.population[2].id
    changed = Island.from_state(isl.state(), config(p_replace=above(u)))
    changed.breed()
    assert changed.population[2].id == make_id(0, 10)


@pytest.mark.parametrize("branch", ["crossover", "mutant"])
def test_a_replacement_takes_a_branch_only_by_a_draw_below_its_probability(branch):
    """After slot 2's draw (p_replace 1: always replaced) comes the branch draw u: crossover
    when u < p_crossover, else a mutant when u < p_crossover + p_mutant, else a random tree."""
    isl = island(p_replace=1.0)
    evaluate_all(isl)
    u = next_draws(isl, 2)[1]
    for p, wanted in ((u, "random"), (above(u), branch)):
        probs = {"p_crossover": p, "p_mutant": 0.0} if branch == "crossover" else \
            {"p_crossover": 0.0, "p_mutant": p}
        back = Island.from_state(isl.state(), config(p_replace=1.0, **probs, **NO_MUTATION))
        back.breed()
        assert back.population[2].operator == wanted, p


def test_subtree_mutation_happens_only_by_a_draw_below_p_mutsubtree():
    """With operators that draw nothing, slot 2's third draw decides the subtree mutation."""
    leaf, other = parse("(movcv vgoal 1 0)"), parse("(movcv vgoal 0.5 45)")
    isl = island(p_replace=1.0)
    evaluate_all(isl)
    u = next_draws(isl, 3)[2]
    for p, wanted in ((u, "random"), (above(u), "random+mutsubtree")):
        cfg = config(p_replace=1.0, p_crossover=0.0, p_mutant=0.0, p_mutparam=0.0, p_mutpoint=0.0,
                     p_mutsubtree=p)
        ops = replace(gp_operators(cfg), random=lambda rng: leaf, mutparam=lambda rng, t: t,
                      mutpoint=lambda rng, t: t, mutsubtree=lambda rng, t: other)
        back = Island.from_state(isl.state(), cfg, operators=ops)
        back.breed()
        assert back.population[2].operator == wanted, p


def test_slots_with_no_old_individual_are_always_new():
    """A population shorter than pop is filled up with new individuals, even at p_replace 0."""
    isl = island(p_replace=0.0, p_crossover=0.0, p_mutant=0.0, **NO_MUTATION)
    evaluate_all(isl)
    old = isl.population[:6]
    isl.population = list(old)
    isl.breed()
    assert [ind.id for ind in isl.population[:6]] == [ind.id for ind in old]
    assert [ind.id for ind in isl.population[6:]] == [make_id(0, i) for i in range(10, 14)]
    assert {ind.operator for ind in isl.population[6:]} == {"random"}


# --- hearing ----------------------------------------------------------------------------------

def test_an_islands_own_migrant_is_skipped_and_the_rest_heard():
    isl = island()
    isl.hear([migrant(0, TREES[0], 0.3), migrant(1, TREES[1], 0.2)])
    assert {s: [m.id for m in q] for s, q in isl.heard.items()} == {1: [make_id(1, 0)]}
    assert sum(isl.rejected.values()) == 0


# --- checkpoints --------------------------------------------------------------------------------

def test_an_island_checkpointed_before_its_first_generation_resumes():
    cfg = config()
    fresh = Island(0, cfg)
    state = fresh.state()
    assert state["population"] == [] and state["serial"] == 0
    back = Island.from_state(state, cfg)
    assert back.population == []
    rep = back.step(lambda trees, scenarios: np.full(len(trees), 0.1))
    assert len(rep.population) == 10 and rep.mean_fitness == pytest.approx(0.1)


def test_a_checkpoint_keeps_its_injected_operators():
    leaf = parse("(movcv vgoal 1 0)")
    cfg = config(p_replace=1.0, p_crossover=0.0, p_mutant=0.0, **NO_MUTATION)
    isl = island(p_replace=1.0, p_crossover=0.0, p_mutant=0.0, **NO_MUTATION)
    evaluate_all(isl)
    back = Island.from_state(isl.state(), cfg, operators=replace(gp_operators(cfg), random=lambda rng: leaf))
    back.breed()
    assert [tree_text(ind.tree) for ind in back.population[2:]] == [tree_text(leaf)] * 8


def test_the_highest_island_number_resumes_and_one_above_is_refused():
    isl = island(MAX_ISLAND)
    state = isl.state()
    assert Island.from_state(state, isl.config).index == MAX_ISLAND
    with pytest.raises(ValueError) as e:
        Island.from_state(dict(state, index=MAX_ISLAND + 1), isl.config)
    assert str(e.value) == f"island index {MAX_ISLAND + 1} above {MAX_ISLAND}"


def test_an_id_the_serial_has_not_reached_is_refused():
    """Ids 0..9 were given, so serial 9 cannot be: id 9 is one the island has not given yet."""
    isl = island()
    state = isl.state()
    assert Island.from_state(state, isl.config).serial == 10
    with pytest.raises(ValueError) as e:
        Island.from_state(dict(state, serial=9), isl.config)
    assert str(e.value) == "island 0: id 9 is not one this island has given (serial 9)"


def test_an_id_of_a_lower_numbered_island_is_refused():
    isl = island(1)
    state = isl.state()
    state["population"][0]["id"] = make_id(0, 5)
    with pytest.raises(ValueError) as e:
        Island.from_state(state, isl.config)
    assert str(e.value) == "island 1: id 5 is not one this island has given (serial 10)"


def test_a_checkpoint_without_or_with_zero_rejected_counts_resumes():
    isl = island()
    state = isl.state()
    del state["rejected"]
    assert dict(Island.from_state(state, isl.config).rejected) == {}
    zero = Island.from_state(dict(state, rejected={"malformed": 0, "bad tree": 2}), isl.config)
    assert dict(zero.rejected) == {"malformed": 0, "bad tree": 2}


def test_bad_heard_messages_in_a_checkpoint_add_to_its_rejected_counts():
    isl = island()
    good = migrant(1, TREES[0], 0.3)
    state = dict(isl.state(), rejected={"malformed": 3}, heard={"1": [good.to_json(), "not json", "{}"]})
    back = Island.from_state(state, isl.config)
    assert dict(back.rejected) == {"malformed": 5}
    assert {s: list(q) for s, q in back.heard.items()} == {1: [good]}


@pytest.mark.parametrize("change, message", [
    (dict(seed="5"), "island seed '5'"),
    (dict(generation=-1), "island generation -1"),
    (dict(serial=True), "island serial True"),
    (dict(index="x" * 50), "island index '" + "x" * 29),
    (dict(rejected={"bad tree": -3}), "island 0: rejected counts {'bad tree': -3}"),
    (dict(rejected=["bad tree"]), "island 0: rejected counts ['bad tree']"),
    (dict(rejected={"bad tree": 1.0}), "island 0: rejected counts {'bad tree': 1.0}"),
])
def test_a_damaged_island_checkpoint_says_exactly_what_is_wrong(change, message):
    isl = island()
    with pytest.raises(ValueError) as e:
        Island.from_state(dict(isl.state(), **change), isl.config)
    assert str(e.value) == message


def test_damaged_populations_in_a_checkpoint_say_exactly_what_is_wrong():
    isl = island()
    state = isl.state()
    twice = dict(state, population=[*state["population"][:9], state["population"][0]])
    short = dict(state, population=state["population"][:9])
    big = dict(state, population=[dict(state["population"][0], tree=TREES[0]), *state["population"][1:]])
    for damaged, cfg, message in [
        (twice, isl.config, "island 0: an id twice in the population"),
        (short, isl.config, "island 0: 9 individuals, for pop 10"),
        (big, config(size_limit=2), "individual 0: /: 3 nodes, above the limit of 2"),
    ]:
        with pytest.raises(ValueError) as e:
            Island.from_state(damaged, cfg)
        assert str(e.value) == message
