"""Run store: what goes in comes back out, queryable (btlang.evolution.store)."""

from __future__ import annotations

import json
import sqlite3

import pytest

from btlang.errors import BtlangError
from btlang.evolution.individual import Individual, make_id, tree_text
from btlang.evolution.store import RunStore, StoreError, find_runs
from btlang.evolution.transport import Migrant
from btlang.parser import parse

TREES = [
    parse("(seq bfront (movcv vgoal 1 0))"),
    parse("(sel (seq bleft (movcv vgoal 1 30)) (movv vgoal vblue))"),
    parse("(seqm (prob 0.5 :key 1) (mulas vgoal vattr 2.5))"),
]


def population(island: int, generation: int, size: int = 6) -> list[Individual]:
    """A deterministic population whose i-th member has fitness i/10 (+ generation/100)."""
    return [
        Individual(make_id(island, generation * 100 + i), (make_id(island, i),), "crossover",
                   TREES[i % len(TREES)], n_evals=generation + 1, mean=i / 10 + generation / 100,
                   var=0.01 * i)
        for i in range(size)
    ]


def test_create_record_reopen_and_query(tmp_path):
    run = tmp_path / "run1"
    store = RunStore.create(run, {"seed": 7, "pop": 6, "islands": 2})
    store.add_island(0, "hostA")
    store.add_island(1, "hostB")
    for g in range(3):
        for isl in (0, 1):
            pop = population(isl, g)
            store.record_generation(isl, g, pop, best_id=pop[-1].id, migrants_in=[],
                                    stats={"wall_time": 1.5, "sims_per_s": 100.0, "note": "x"})
    store.close()

    again = RunStore.open(run)
    info = again.info()
    assert info["seed"] == 7 and info["config"]["pop"] == 6
    assert info["status"] == "finished"
    assert info["islands"] == 2 and info["generations"] == 6
    assert info["individuals"] == 2 * 3 * 6
    gens = again.generations(island=1)
    assert [g["generation"] for g in gens] == [0, 1, 2]
    assert gens[2]["best_fitness"] == pytest.approx(0.5 + 0.02)
    assert gens[2]["mean_fitness"] == pytest.approx(sum(i / 10 + 0.02 for i in range(6)) / 6)
    assert gens[0]["stats"] == {"note": "x"} and gens[0]["sims_per_s"] == 100.0
    pop = again.population(0)  # last generation by default
    assert [p["id"] for p in pop] == [ind.id for ind in population(0, 2)]
    assert pop[1]["tree"] == tree_text(TREES[1]) and parse(pop[1]["tree"]) == TREES[1]
    assert pop[1]["parents"] == [make_id(0, 1)] and pop[1]["operator"] == "crossover"
    assert again.island_ids() == [0, 1]
    assert again.last_generation(1) == 2
    assert again.integrity_problems() == []
    again.close(status=None)


def test_best_by_island_and_generation(tmp_path):
    store = RunStore.create(tmp_path / "r", {"seed": 1})
    for isl in (0, 1):
        for g in range(2):
            pop = population(isl, g)
            best = pop[isl + 2]  # island 1's best is fitter than island 0's
            store.record_generation(isl, g, pop, best.id, [], {"best_fitness": best.mean})
    best = store.best()
    assert best["island"] == 1 and best["generation"] == 1 and best["id"] == population(1, 1)[3].id
    assert best["tree"] == tree_text(TREES[0])
    b0 = store.best(island=0, generation=0)
    assert b0["id"] == population(0, 0)[2].id and b0["mean"] == pytest.approx(0.2)
    assert store.best(island=5) is None
    store.close()


def test_individuals_are_inserted_once_and_rerecording_replaces(tmp_path):
    store = RunStore.create(tmp_path / "r", {})
    pop = population(0, 0)
    store.record_generation(0, 0, pop, pop[0].id)
    # The same individuals survive into generation 1 with more evaluations.
    for ind in pop:
        ind.add_evaluation(1.0)
    store.record_generation(0, 1, pop, pop[0].id)
    assert store.info()["individuals"] == len(pop)
    # A resumed run redoes generation 1 with a smaller population: it replaces, not appends.
    store.record_generation(0, 1, pop[:4], pop[0].id)
    assert len(store.population(0, 1)) == 4
    assert [r["n_evals"] for r in store.population(0, 0)] == [1] * len(pop)
    assert store.integrity_problems() == []
    store.close()


def test_migrations_and_segments(tmp_path):
    store = RunStore.create(tmp_path / "r", {})
    remote = Migrant(source_island=3, id=make_id(3, 42), tree_text=tree_text(TREES[2]), n_evals=4,
                     mean=0.3, var=0.02, generation=5)
    pop = population(0, 0)
    store.record_generation(0, 0, pop, pop[0].id, migrants_in=[remote])
    store.record_generation(0, 1, pop, pop[0].id)
    (mig,) = store.migrations(island=0)
    route = (mig["generation"], mig["to_island"], mig["from_island"], mig["individual_id"])
    assert route == (0, 0, 3, remote.id)
    assert mig["source_generation"] == 5 and mig["mean"] == pytest.approx(0.3)
    known = store.individual(remote.id)
    assert known["operator"] == "remote" and known["tree"] == remote.tree_text

    log = store.logs_dir / "segment-0.npz"
    log.write_bytes(b"")
    store.record_segment(0, 0.0, 120.0, 0.17, ["(success)"] * 9, log)
    store.record_segment(1, 120.0, 240.0, float("nan"), ["(failure)"], None)
    segs = store.segments()
    assert segs[0]["log_path"] == "logs/segment-0.npz" and segs[0]["trees"] == ["(success)"] * 9
    assert segs[1]["f_real"] is None
    store.close()


def test_nan_fitness_is_stored_as_null(tmp_path):
    store = RunStore.create(tmp_path / "r", {})
    pop = population(0, 0, size=2)
    pop[0].mean = float("nan")
    store.record_generation(0, 0, pop, pop[1].id)
    assert store.population(0, 0)[0]["mean"] is None
    assert store.generations()[0]["mean_fitness"] == pytest.approx(pop[1].mean)
    store.close()


def test_bad_paths_and_misuse_are_clear_errors(tmp_path):
    with pytest.raises(StoreError, match="no run store"):
        RunStore.open(tmp_path / "missing")
    RunStore.create(tmp_path / "r", {}).close()
    with pytest.raises(StoreError, match="already exists"):
        RunStore.create(tmp_path / "r", {})
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "run.sqlite").write_text("this is not sqlite " * 100)
    with pytest.raises(StoreError, match="not a readable run store"):
        RunStore.open(junk)
    with pytest.raises(StoreError, match="JSON"):
        RunStore.create(tmp_path / "r2", {"x": object()})
    store = RunStore.open(tmp_path / "r")
    store.close()
    with pytest.raises(BtlangError, match="closed"):
        store.add_island(0)


def test_schema_version_mismatch_is_refused(tmp_path):
    RunStore.create(tmp_path / "r", {}).close()
    conn = sqlite3.connect(tmp_path / "r" / "run.sqlite")
    conn.execute("UPDATE schema_version SET version = 99")
    conn.commit()
    conn.close()
    with pytest.raises(StoreError, match="schema version 99"):
        RunStore.open(tmp_path / "r")


def test_find_runs_finds_nested_island_stores(tmp_path):
    RunStore.create(tmp_path / "a", {}).close()
    RunStore.create(tmp_path / "b" / "island-0", {}).close()
    RunStore.create(tmp_path / "b" / "island-1", {}).close()
    (tmp_path / "empty").mkdir()
    assert find_runs(tmp_path) == [tmp_path / "a", tmp_path / "b" / "island-0", tmp_path / "b" / "island-1"]


def test_config_json_round_trips(tmp_path):
    config = {"seed": 3, "nested": {"a": [1, 2.5, None]}, "name": "ü"}
    RunStore.create(tmp_path / "r", config).close()
    store = RunStore.open(tmp_path / "r")
    assert store.config == config
    raw = sqlite3.connect(tmp_path / "r" / "run.sqlite").execute("SELECT config FROM runs").fetchone()[0]
    assert json.loads(raw) == config
    store.close()


def test_a_failed_generation_is_rolled_back_whole(tmp_path):
    store = RunStore.create(tmp_path / "r", {})
    pop = population(0, 0)
    broken = population(0, 0)
    broken[4].n_evals = "not a number"  # type: ignore[assignment]
    with pytest.raises(ValueError):
        store.record_generation(0, 0, broken, broken[0].id)
    assert store.generations() == [] and store.info()["individuals"] == 0
    store.record_generation(0, 0, pop, pop[0].id)  # the same individuals, now whole
    assert store.info()["individuals"] == len(pop) and store.integrity_problems() == []
    store.close()


def test_a_migrant_recorded_before_its_source_island_gets_its_real_heritage(tmp_path):
    # In one in-process store, island 0 may record a migrant from island 1 before island 1
    # records the generation in which that individual lives.
    store = RunStore.create(tmp_path / "r", {})
    source = Individual(make_id(1, 7), (make_id(1, 2), make_id(1, 3)), "crossover", TREES[1], 1, 0.4, 0.0,
                        born=0)
    heard = Migrant(1, source.id, tree_text(source.tree), 1, 0.4, 0.0, 0)
    pop0 = population(0, 0)
    store.record_generation(0, 0, pop0, pop0[0].id, migrants_in=[heard])
    assert store.individual(source.id)["operator"] == "remote"
    store.record_generation(1, 0, [source], source.id)
    row = store.individual(source.id)
    assert (row["operator"], row["parents"], row["island"], row["born_generation"]) == \
        ("crossover", [make_id(1, 2), make_id(1, 3)], 1, 0)
    store.record_generation(0, 1, pop0, pop0[0].id, migrants_in=[heard])  # heard again: unchanged
    assert store.individual(source.id)["operator"] == "crossover"
    store.close()


def test_opening_what_is_not_a_run_store_leaves_it_as_it_was(tmp_path):
    import sqlite3

    empty, other = tmp_path / "empty", tmp_path / "other"
    for d in (empty, other):
        d.mkdir()
    (empty / "run.sqlite").write_bytes(b"")
    with sqlite3.connect(other / "run.sqlite") as db:  # another program's database, rollback journal
        db.execute("CREATE TABLE notes (x)")
    db.close()
    before = {d: (d / "run.sqlite").read_bytes() for d in (empty, other)}
    for d, words in ((empty, "not an SQLite database"), (other, "no such table: schema_version")):
        with pytest.raises(StoreError, match=words):
            RunStore.open(d)
        assert (d / "run.sqlite").read_bytes() == before[d]  # not switched to WAL, not made a database
        assert sorted(p.name for p in d.iterdir()) == ["run.sqlite"]  # no -wal, no -shm
