"""Migrants are checked on arrival: one bad message is counted and dropped, never fatal, and
never reaches a population or a checkpoint (the hardening issue's attacks, each as a case).

Envelopes are checked by ``Migrant.from_json`` (size, JSON, every field's type and range);
trees by ``checked_tree`` when an island hears them (parse, canonical form, a valid evolved
tree within the size limit); ``Island.hear`` counts refusals by reason.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.evolution.config import EAConfig
from btlang.evolution.individual import make_id, tree_text
from btlang.evolution.island import Island
from btlang.evolution.run import CHECKPOINT, Evolution
from btlang.evolution.transport import (
    MAX_MESSAGE_BYTES,
    MAX_SOURCES,
    REJECT_REASONS,
    Migrant,
    MigrantRejected,
    checked_tree,
)
from btlang.parser import parse
from btlang.testing import trees

GOOD_TREE = "(seq bfront (movcv vgoal 1 0))"
BIG_TREE = "(seq " + " ".join(["bfront"] * 300) + ")"  # canonical, but over the 256-node limit


def message(**changes) -> str:
    """A valid message with ``changes`` to its fields (raw JSON values)."""
    body = json.loads(Migrant(1, make_id(1, 4), GOOD_TREE, 2, 0.25, 0.01, 3).to_json())
    body.update(changes)
    return json.dumps(body)


def small(**kw) -> EAConfig:
    base: dict = dict(islands=2, pop=16, elite=4, migrants=2, generations=3, real_swarm=False, seed=3)
    base.update(kw)
    return EAConfig(**base)


def toy_fitness(trees_, scenarios):
    return np.array([0.001 * (int(s) % 97) for s in scenarios])


def test_a_good_message_passes_both_checks():
    m = Migrant.from_json(message())
    assert checked_tree(m, 256) == parse(GOOD_TREE)


@pytest.mark.parametrize("changes, reason, words", [
    ({"id": 1e999}, "malformed", "id must be an integer"),  # JSON 1e999 is a float (inf)
    ({"id": 2.0}, "malformed", "id must be an integer"),
    ({"source_island": True}, "malformed", "source_island must be an integer"),
    ({"n_evals": "3"}, "malformed", "n_evals must be an integer"),
    ({"mean": None}, "malformed", "mean must be a number"),  # what to_json writes for NaN
    ({"mean": "0.3"}, "malformed", "mean must be a number"),
    ({"tree_text": ["seq"]}, "malformed", "tree_text must be a string"),
    ({"n_evals": -2}, "out of range", "n_evals = -2 outside [1, "),
    ({"n_evals": 0}, "out of range", "n_evals = 0 outside [1, "),
    ({"id": -1}, "out of range", "id = -1 outside"),
    ({"id": 10**30}, "out of range", "id = 1000000000000000000000000000000 outside"),
    ({"source_island": 10**7}, "out of range", "source_island = 10000000 outside"),
    ({"generation": -1}, "out of range", "generation = -1 outside"),
    ({"mean": 1e300}, "out of range", "mean = 1e+300 outside [-5, 5]"),
    ({"mean": 5.5}, "out of range", "mean = 5.5 outside [-5, 5]"),
    ({"id": 7}, "out of range", "id 7 is not an id of island 1"),  # a forger posing as another island
    ({"n_evals": 10**9}, "out of range", "n_evals = 1000000000 outside [1, 1000000]"),
    ({"mean": 10**400}, "out of range", "mean = "),  # an integer beyond float range
    ({"var": -0.5}, "out of range", "var = -0.5 outside [0, 100]"),
])
def test_each_bad_field_is_refused_with_its_reason(changes, reason, words):
    with pytest.raises(MigrantRejected, match="malformed migrant message") as err:
        Migrant.from_json(message(**changes))
    assert err.value.reason == reason
    assert words in str(err.value)
    assert "\n" not in str(err.value) and len(str(err.value)) < 200


def test_missing_fields_deep_json_and_oversized_messages_are_refused():
    body = json.loads(message())
    body.pop("var")
    with pytest.raises(MigrantRejected, match="no field 'var'"):
        Migrant.from_json(json.dumps(body))
    deep = '{"kind": "btlang.migrant", "v": 1, "x": ' + "[" * 20_000 + "]" * 20_000 + "}"
    with pytest.raises(MigrantRejected) as err:
        Migrant.from_json(deep)
    assert err.value.reason in ("malformed", "too large")
    with pytest.raises(MigrantRejected) as err:
        Migrant.from_json(message(tree_text="(seq " + "bfront " * MAX_MESSAGE_BYTES + ")"))
    assert err.value.reason == "too large"
    with pytest.raises(MigrantRejected) as err:
        Migrant.from_json("[" * 100_000 + "]" * 100_000)
    assert err.value.reason == "too large"


def chain_of_defines(n: int) -> str:
    lines = ["(define d0 (seq bfront bfront))"]
    lines += [f"(define d{i} (seq d{i - 1} d{i - 1}))" for i in range(1, n)]
    return " ".join(lines) + f" d{n - 1}"


@pytest.mark.parametrize("text, reason", [
    ("((((", "bad tree"),
    ("(seq bfront", "bad tree"),
    ("(" + "invert " * 3000 + "success" + ")" * 3000, "bad tree"),  # nested past the parser's limit
    (chain_of_defines(40), "bad tree"),  # would expand to 2^41 nodes
    ("(define a (seq bfront success)) a", "not canonical"),  # defines hide a duplicate
    ("(seq  bfront (movcv vgoal 1 0))", "not canonical"),
    ("(seq bfront (movcv vgoal 1.0 0))", "not canonical"),
    (BIG_TREE, "bad tree"),
    ("(seq (prob 0.5 :key 1) (prob 0.5 :key 1))", "bad tree"),  # one random stream twice
])
def test_bad_trees_are_refused_with_their_reason(text, reason):
    m = Migrant.from_json(message(tree_text=text))
    with pytest.raises(MigrantRejected) as err:
        checked_tree(m, 256)
    assert err.value.reason == reason
    assert "\n" not in str(err.value)


def test_an_island_counts_and_drops_bad_migrants_and_keeps_the_good():
    island = Island(0, small())
    island.initialise()
    island.record_fitness(np.zeros(16))
    good = Migrant(1, make_id(1, 1), GOOD_TREE, 3, 0.9, 0.0, 0)
    bad = [Migrant(1, make_id(1, 2), "((((", 3, 0.95, 0.0, 0),
           Migrant(1, make_id(1, 3), "(define a success) a", 3, 0.95, 0.0, 0),
           Migrant(1, make_id(1, 4), BIG_TREE, 3, 0.95, 0.0, 0)]
    island.hear([bad[0], good, *bad[1:]])
    assert [m.id for m in island.heard[1]] == [good.id]
    assert island.rejected == {"bad tree": 2, "not canonical": 1}
    used = island.migrate()
    assert used == [good]
    arrived = [ind for ind in island.population if ind.operator == "migrant"]
    assert [tree_text(ind.tree) for ind in arrived] == [GOOD_TREE]
    report = island.report(used)
    assert report.stats["migrants_rejected"] == {"bad tree": 2, "not canonical": 1}


def test_an_island_keeps_at_most_max_sources_source_islands():
    island = Island(0, small())
    island.hear([Migrant(s, make_id(s, 0), "success", 1, 0.0, 0.0, 0) for s in range(1, MAX_SOURCES + 3)])
    assert len(island.heard) == MAX_SOURCES
    assert island.rejected == {"too many sources": 2}


def test_a_run_survives_bad_migrants_and_resume_checks_the_checkpoint_again(tmp_path):
    evo = Evolution.new(small(generations=4), toy_fitness, out_dir=tmp_path)
    evo.run(should_stop=lambda: evo.generation >= 1)
    evo.islands[1].hear([Migrant(0, make_id(0, 99), "((((", 1, 0.5, 0.0, 0)])
    evo.run(should_stop=lambda: evo.generation >= 2)
    assert evo.history[-1].rejected == 1
    # A checkpoint edited (or written by a faulty peer's code) with bad heard migrants:
    state = json.loads((tmp_path / CHECKPOINT).read_text())
    heard = state["islands"][1]["heard"]
    source = next(iter(heard))
    heard[source].append(message(source_island=0, id=make_id(0, 4), tree_text="(" * 50))
    heard[source].append(message(source_island=0, id=make_id(0, 5), n_evals=-2))
    (tmp_path / CHECKPOINT).write_text(json.dumps(state))
    again = Evolution.resume(tmp_path, toy_fitness)
    assert again.islands[1].rejected == {"bad tree": 2, "out of range": 1}
    assert all(checked_tree(m, 256) for q in again.islands[1].heard.values() for m in q)
    again.run()
    assert again.done


ENVELOPE = st.fixed_dictionaries(
    {"kind": st.sampled_from(["btlang.migrant", "other"]), "v": st.sampled_from([1, 1, 1.0, True, 2])},
    optional={
        "source_island": st.one_of(st.integers(-5, 2 * 10**6), st.floats(), st.booleans(), st.text()),
        "id": st.one_of(st.integers(-5, 2**64), st.floats(), st.none()),
        "tree_text": st.one_of(st.sampled_from(["success", GOOD_TREE, "((((", "(define a success) a"]),
                               trees(max_leaves=8).map(tree_text), st.text(max_size=30)),
        "n_evals": st.one_of(st.integers(-3, 10**10), st.floats()),
        "mean": st.one_of(st.floats(), st.integers(-10**400, 10**400), st.none()),
        "var": st.one_of(st.floats(), st.none()),
        "generation": st.one_of(st.integers(-3, 2**32), st.text(max_size=3)),
    },
)


@settings(max_examples=300, deadline=None)
@given(body=ENVELOPE)
def test_any_envelope_is_a_checked_migrant_or_a_counted_refusal(body):
    text = json.dumps(body)
    island = Island(0, small())
    try:
        m = Migrant.from_json(text)
    except MigrantRejected as e:
        assert e.reason in REJECT_REASONS
        return
    assert 0 <= m.source_island and 1 <= m.n_evals and -5 <= m.mean <= 5 and 0 <= m.var <= 100
    assert m.id // 10**9 == m.source_island
    island.hear([m])  # never raises
    kept = sum(len(q) for q in island.heard.values())
    assert kept + sum(island.rejected.values()) == (m.source_island != 0)
    assert set(island.rejected) <= set(REJECT_REASONS)


@pytest.mark.parametrize("changes, text", [
    ({"tree_text": 7}, "malformed migrant message: tree_text must be a string, found 7"),
    ({"id": "x" * 60}, "malformed migrant message: id must be an integer, found '" + "x" * 36 + "..."),
    ({"mean": "y" * 38}, "malformed migrant message: mean must be a number, found '" + "y" * 38 + "'"),
    ({"mean": "y" * 39}, "malformed migrant message: mean must be a number, found '" + "y" * 36 + "..."),
    ({"id": 2**63}, f"malformed migrant message: id = {2**63} outside [0, {2**63 - 1}]"),
    ({"generation": 2**31}, f"malformed migrant message: generation = {2**31} outside [0, {2**31 - 1}]"),
    ({"var": 100.5}, "malformed migrant message: var = 100.5 outside [0, 100]"),
])
def test_refusals_say_exactly_what_was_found(changes, text):
    with pytest.raises(MigrantRejected) as err:
        Migrant.from_json(message(**changes))
    assert str(err.value) == text


def test_the_bounds_themselves_are_accepted():
    top_id = 10**6 * 10**9 + 10**9 - 1  # the last id of the last island (below the 2**63 - 1 bound)
    m = Migrant.from_json(message(source_island=10**6, id=top_id, generation=2**31 - 1,
                                  n_evals=10**6, mean=-5.0, var=100.0))
    assert (m.id, m.generation, m.n_evals, m.mean, m.var) == (top_id, 2**31 - 1, 10**6, -5.0, 100.0)
    m = Migrant.from_json(message(source_island=0, id=0, generation=0, mean=5))
    assert (m.id, m.generation, m.mean) == (0, 0, 5.0)
    body = json.loads(message())
    pad = MAX_MESSAGE_BYTES - len(json.dumps(body)) - len(', "pad": ""')
    exact = json.dumps(dict(body, pad="p" * pad))
    assert len(exact) == MAX_MESSAGE_BYTES
    assert Migrant.from_json(exact).id == body["id"]
    with pytest.raises(MigrantRejected) as err:
        Migrant.from_json(exact[:-2] + 'p"}')
    assert str(err.value) == (f"malformed migrant message: {MAX_MESSAGE_BYTES + 1} bytes, "
                              f"at most {MAX_MESSAGE_BYTES}")


def test_unreadable_json_is_named_by_the_decoders_first_line():
    with pytest.raises(MigrantRejected) as err:
        Migrant.from_json("{not json")
    assert str(err.value).startswith("malformed migrant message: Expecting property name")
    with pytest.raises(MigrantRejected) as err:
        Migrant.from_json(b"\xff\xfe{")
    assert err.value.reason == "malformed" and len(str(err.value)) > len("malformed migrant message: ")


def test_tree_refusals_name_the_migrant_and_the_problem():
    def refusal(tree_text: str, limit: int = 256) -> str:
        with pytest.raises(MigrantRejected) as err:
            checked_tree(Migrant(1, make_id(1, 0), tree_text, 1, 0.1, 0.0, 0), limit)
        return str(err.value)

    assert refusal("(seq bfront").startswith("rejected migrant tree: <migrant>:1:")
    assert refusal("(seq   bfront success)") == "rejected migrant tree: not in the canonical one-line form"
    assert refusal(BIG_TREE) == "rejected migrant tree: /: 301 nodes, above the limit of 256"


def test_messages_are_written_with_sorted_keys():
    text = Migrant(1, make_id(1, 4), GOOD_TREE, 2, 0.25, 0.01, 3).to_json()
    keys = list(json.loads(text))
    assert keys == sorted(keys)
