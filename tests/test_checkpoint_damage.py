"""A damaged checkpoint is a clear error naming the file, never an internal error and never
a run that goes on with poisoned statistics (the hardening issue's resume attacks)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from btlang.evolution.run import CHECKPOINT, Evolution


def toy_fitness(trees, scenarios):
    return np.array([0.001 * (int(s) % 97) for s in scenarios])


def checkpointed(tmp_path):
    cfg = EAConfig(islands=2, pop=8, elite=2, migrants=1, generations=3, real_swarm=False, seed=4)
    evo = Evolution.new(cfg, toy_fitness, out_dir=tmp_path)
    evo.run(should_stop=lambda: evo.generation >= 2)
    return json.loads((tmp_path / CHECKPOINT).read_text())


def big_tree() -> str:
    return "(seq " + " ".join(["bfront"] * 300) + ")"


DAMAGE = {
    "a list": (None, "checkpoint format list, expected 1"),
    "no islands": (lambda s: s.pop("islands"), "damaged checkpoint: no 'islands' entry"),
    "bad generator state": (lambda s: s["islands"][0].update(rng={"bit_generator": "PCG64", "state": "x"}),
                            "damaged checkpoint: TypeError"),
    "generation as text": (lambda s: s.update(generation="two"), "damaged checkpoint: ValueError"),
    "generation as a float": (lambda s: s.update(generation=2.0), "damaged checkpoint: ValueError"),
    "pop 1e6": (lambda s: s["config"].update(pop=1e6), "pop must be an integer, found 1000000.0"),
    "seconds as text": (lambda s: s["config"].update(seconds="60"), "seconds must be a finite number"),
    "an unparsable tree": (lambda s: s["islands"][0]["population"][0].update(tree="((("),
                           "expected a node name after '('"),
    "a tree over the size limit": (lambda s: s["islands"][0]["population"][0].update(tree=big_tree()),
                                   "301 nodes, above the limit of 256"),
    "negative evaluations": (lambda s: s["islands"][0]["population"][0].update(n_evals=-2), "n_evals -2"),
    "an infinite mean": (lambda s: s["islands"][1]["population"][3].update(mean=float("inf")), "mean inf"),
    "a negative variance": (lambda s: s["islands"][1]["population"][3].update(var=-1.0), "var -1.0"),
    "a population too small": (lambda s: s["islands"][1]["population"].pop(), "7 individuals, for pop 8"),
    "an island missing": (lambda s: s["islands"].pop(), "1 islands for 2"),
    "format true": (lambda s: s.update(format=True), "checkpoint format True, expected 1"),
    "born as text": (lambda s: s["islands"][0]["population"][0].update(born="x"), "born 'x'"),
    "an id beyond 64 bits": (lambda s: s["islands"][0]["population"][0].update(id=10**30),
                             "individual id 1"),
    "an island index beyond the range": (lambda s: s["islands"][0].update(index=10**13), "island index"),
    "a negative serial": (lambda s: s["islands"][0].update(serial=-5), "island serial -5"),
    "a fractional serial": (lambda s: s["islands"][0].update(serial=2.7), "island serial 2.7"),
    "an id the island never gave": (lambda s: s["islands"][0]["population"][0].update(id=10**9 + 1),
                                    "is not one this island has given"),
    "an id twice": (lambda s: s["islands"][0]["population"][1].update(
        id=s["islands"][0]["population"][0]["id"]),
                    "an id twice"),
    "two islands with one number": (lambda s: s["islands"][1].update(s["islands"][0]),
                                    "islands numbered [0, 0]"),
    "negative rejected counts": (lambda s: s["islands"][0].update(rejected={"bad tree": -3}),
                                 "rejected counts"),
    "an unknown rejection reason": (lambda s: s["islands"][0].update(rejected={"\x1b[1m": 1}),
                                    "rejected counts"),
    "a size limit of 0": (lambda s: s["config"].update(size_limit=0), "size_limit must be in 1..318"),
    "a million robots": (lambda s: s["config"].update(robots=10**6), "robots must be in 1..16"),
}


@pytest.mark.parametrize("name", sorted(DAMAGE))
def test_a_damaged_checkpoint_is_a_clear_error(tmp_path, name):
    damage, words = DAMAGE[name]
    state = checkpointed(tmp_path)
    if name == "a list":
        state = []
    else:
        damage(state)  # in place
    (tmp_path / CHECKPOINT).write_text(json.dumps(state))
    with pytest.raises(BtlangError) as err:
        Evolution.resume(tmp_path, toy_fitness)
    message = str(err.value)
    assert str(tmp_path / CHECKPOINT) in message and words in message
    assert "\n" not in message


def test_an_undamaged_checkpoint_resumes_and_finishes(tmp_path):
    checkpointed(tmp_path)
    evo = Evolution.resume(tmp_path, toy_fitness)
    evo.run()
    assert evo.done and evo.generation == 3


@pytest.mark.parametrize("network", [{"pace": "fast", "bind": "tcp://127.0.0.1:0", "peers": []},
                                     {"bind": 5, "peers": []}, {"bind": "tcp://127.0.0.1:0", "peers": "abc"}])
def test_damaged_network_settings_are_a_clear_error(tmp_path, capsys, network):
    from btlang.cli.main import main

    state = checkpointed(tmp_path)
    state["network"] = network
    (tmp_path / CHECKPOINT).write_text(json.dumps(state))
    assert main(["evolve", "--resume", str(tmp_path)]) == 1
    assert "damaged checkpoint: its network settings" in capsys.readouterr().err


def test_a_checkpoint_of_the_former_btc_island_resumes_as_one_island(tmp_path):
    """``btc island`` checkpoints written before it ran as an Evolution of one island
    ({"kind": "island", "config", "network", "island"}) resume, and go on as that island would."""
    cfg = EAConfig(islands=1, island_offset=3, pop=8, elite=2, migrants=1, generations=4, real_swarm=False,
                   seed=4)
    evo = Evolution.new(cfg, toy_fitness, out_dir=tmp_path / "now")
    evo.run(should_stop=lambda: evo.generation >= 2)
    state = json.loads((tmp_path / "now" / CHECKPOINT).read_text())
    network = {"bind": "tcp://*:5701", "peers": ["hostb:5701"], "pace": 0.0, "keys": None}
    old = {"format": 1, "kind": "island", "network": network, "island": state["islands"][0],
           "config": dict(state["config"], islands=2, island_offset=0)}  # then: islands = peers + 1
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / CHECKPOINT).write_text(json.dumps(old))
    resumed = Evolution.resume(tmp_path / "old", toy_fitness)
    assert resumed.generation == 2 and [i.index for i in resumed.islands] == [3]
    resumed.run()
    evo.run()
    assert [ind.to_json() for ind in resumed.islands[0].population] == \
        [ind.to_json() for ind in evo.islands[0].population]
    damaged = dict(old, island="nothing")
    (tmp_path / "old" / CHECKPOINT).write_text(json.dumps(damaged))
    with pytest.raises(BtlangError, match="damaged checkpoint"):
        Evolution.resume(tmp_path / "old", toy_fitness)


GOOD_ENTRY = {"id": 5, "parents": [3], "operator": "crossover", "tree": "(seq bfront avoiding)",
              "n_evals": 2, "mean": 0.25, "var": 0.01, "born": 4}


@pytest.mark.parametrize(("change", "message"), [
    ({"id": -1}, "individual id -1"),
    ({"id": 2**63}, f"individual id {2**63}"),
    ({"id": 7.0}, "individual id 7.0"),
    ({"id": True}, "individual id True"),
    ({"parents": "3"}, "individual 5: parents '3'"),
    ({"parents": [1.0]}, "individual 5: parents [1.0]"),
    ({"parents": [-1]}, "individual 5: parents [-1]"),
    ({"parents": [2**63]}, f"individual 5: parents [{2**63}]"),
    ({"born": -1}, "individual 5: born -1"),
    ({"born": 1.0}, "individual 5: born 1.0"),
    ({"n_evals": -1}, "individual 5: n_evals -1"),
    ({"n_evals": 2.0}, "individual 5: n_evals 2.0"),
    ({"mean": float("nan")}, "individual 5: mean nan, var 0.01"),
    ({"var": float("inf")}, "individual 5: mean 0.25, var inf"),
    ({"var": -0.5}, "individual 5: mean 0.25, var -0.5"),
])
def test_each_bad_field_of_a_checkpointed_individual_is_named(change, message):
    from btlang.evolution.individual import Individual

    with pytest.raises(ValueError) as e:
        Individual.from_json(dict(GOOD_ENTRY, **change))
    assert str(e.value) == message


def test_the_largest_ids_and_zero_counts_are_valid():
    from btlang.evolution.individual import Individual

    top = 2**63 - 1
    ind = Individual.from_json(dict(GOOD_ENTRY, id=top, parents=[top, 0], born=0, n_evals=0, var=0.0))
    assert (ind.id, ind.parents, ind.born, ind.n_evals, ind.var) == (top, (top, 0), 0, 0, 0.0)
    assert Individual.from_json(ind.to_json()) == ind
