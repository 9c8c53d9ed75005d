"""`btc runs list|show|best|export`: querying run stores from the command line."""

from __future__ import annotations

import csv
import io

import pytest

from btlang.cli.main import main
from btlang.evolution.individual import Individual, make_id, tree_text
from btlang.evolution.store import RunStore
from btlang.evolution.transport import Migrant
from btlang.parser import parse

TREES = [parse("(seq bfront (movcv vgoal 1 0))"),
         parse("(sel (seq bleft (movcv vgoal 1 30)) (movv vgoal vblue))"),
         parse("(seqm (prob 0.5 :key 1) (mulas vgoal vattr 2.5))")]


def make_run(directory, islands=(0, 1), generations=3, pop=4) -> None:
    """A run where island k's best at generation g has fitness 0.1*k + 0.01*g, tree TREES[k]."""
    store = RunStore.create(directory, {"seed": 11, "pop": pop})
    for k in islands:
        store.add_island(k, f"host{k}")
        for g in range(generations):
            members = [Individual(make_id(k, g * pop + i), (), "init", TREES[(k + i) % 3], g + 1,
                                  0.1 * k + 0.01 * g - 0.05 * i, 0.0, born=g) for i in range(pop)]
            heard = Migrant(1 - k, make_id(1 - k, 0), tree_text(TREES[1 - k]), 1, 0.0, 0.0, 0)
            migrants = [heard] if g else []
            store.record_generation(k, g, members, members[0].id, migrants,
                                    {"best_fitness": members[0].mean, "wall_time": 2.0, "sims_per_s": 50.0})
    store.record_segment(0, 0.0, 120.0, 0.125, [tree_text(TREES[0])], None)
    store.close()


def btc(capsys, *args: str) -> tuple[int, str, str]:
    rc = main(["runs", *args])
    out, err = capsys.readouterr()
    return rc, out, err


def test_list_and_show(tmp_path, capsys):
    make_run(tmp_path / "runs" / "r1")
    make_run(tmp_path / "runs" / "r2" / "island-0", islands=(0,))
    rc, out, _ = btc(capsys, "list", str(tmp_path / "runs"))
    assert rc == 0
    lines = out.splitlines()
    assert len(lines) == 3 and "r1" in lines[1] and "island-0" in lines[2]
    assert "finished" in lines[1] and "0.1200" in lines[1]  # island 1, generation 2
    rc, out, _ = btc(capsys, "show", str(tmp_path / "runs" / "r1"))
    assert rc == 0
    assert "seed 11" in out and "pop = 4" in out and "island 1 (host1): 3 generations" in out
    assert "real-swarm segments" in out and "0.1250" in out
    rows = [line.split() for line in out.splitlines() if line.strip().startswith("2 ")]
    assert len(rows) == 2  # generation 2 of island 0, then of island 1
    for k, row in enumerate(rows):  # the fixture's fitnesses, 0.1*k + 0.01*g - 0.05*i, at g = 2
        fitnesses = [0.1 * k + 0.01 * 2 - 0.05 * i for i in range(4)]
        mean, best = sum(fitnesses) / len(fitnesses), max(fitnesses)
        assert row[:3] == ["2", f"{mean:.4f}", f"{best:.4f}"], row
    assert rows[0][1] == "-0.0550" and rows[1][1] == "0.0450"
    rc, out, _ = btc(capsys, "show", str(tmp_path / "runs" / "r1"), "--island", "0", "--last", "1")
    assert "island 1" not in out and out.count("\n    2 ") == 1
    run = tmp_path / "runs" / "r1"
    assert btc(capsys, "show", str(run), "--island", "99") == (
        1, "", f"btc runs: error: {run}: no island 99 in this run (islands: 0, 1)\n")


def test_best_prints_a_parseable_tree(tmp_path, capsys):
    make_run(tmp_path / "r")
    rc, out, _ = btc(capsys, "best", str(tmp_path / "r"))
    assert rc == 0 and out.startswith("; best of") and "island 1 generation 2" in out
    assert parse(out) == TREES[1]
    rc, out, _ = btc(capsys, "best", str(tmp_path / "r"), "--island", "0", "--generation", "1", "--full")
    assert parse(out) == parse(f"(sel avoiding {tree_text(TREES[0])})")


def test_best_over_a_folder_of_island_stores(tmp_path, capsys):
    make_run(tmp_path / "net" / "island-0", islands=(0,))
    make_run(tmp_path / "net" / "island-1", islands=(1,))
    rc, out, _ = btc(capsys, "best", str(tmp_path / "net"))
    assert rc == 0 and parse(out) == TREES[1]
    rc, out, _ = btc(capsys, "show", str(tmp_path / "net"))
    assert out.count("run ") == 2


@pytest.mark.parametrize("table, rows", [("population", 2 * 3 * 4), ("generations", 6), ("migrations", 4),
                                         ("segments", 1), ("individuals", 2 * 3 * 4)])
def test_export_csv(tmp_path, capsys, table, rows):
    make_run(tmp_path / "r")
    out_file = tmp_path / "out.csv"
    rc, _, err = btc(capsys, "export", str(tmp_path / "r"), "--csv", "--table", table, "-o", str(out_file))
    assert rc == 0 and "wrote" in err
    records = list(csv.DictReader(io.StringIO(out_file.read_text())))
    assert len(records) == rows
    if table == "population":
        first = records[0]
        assert (first["island"], first["generation"], first["slot"]) == ("0", "0", "0")
        assert parse(first["tree"]) == TREES[0] and first["operator"] == "init"
    rc, out, _ = btc(capsys, "export", str(tmp_path / "r"), "--csv", "--table", table)
    assert out == out_file.read_text()


def test_bad_paths_exit_1_without_traceback(tmp_path, capsys):
    for args in (["show", str(tmp_path / "missing")], ["best", str(tmp_path)],
                 ["list", str(tmp_path / "nope")], ["export", str(tmp_path / "missing"), "--csv"]):
        rc, out, err = btc(capsys, *args)
        assert rc == 1 and "error:" in err and "Traceback" not in err, args
    make_run(tmp_path / "r")
    rc, _, err = btc(capsys, "best", str(tmp_path / "r"), "--island", "7")
    assert rc == 1 and "no recorded generation on island 7" in err
    rc, _, err = btc(capsys, "export", str(tmp_path / "r"), "--csv", "-o", str(tmp_path / "no" / "x.csv"))
    assert rc == 1 and "cannot write" in err
    assert btc(capsys)[0] == 2
    rc, out, err = btc(capsys, "list", str(tmp_path / "r" / "logs"))
    assert rc == 0 and "no runs under" in err


def test_a_damaged_store_is_a_clear_error_and_does_not_hide_the_others(tmp_path, capsys):
    import sqlite3

    make_run(tmp_path / "runs" / "good")
    kinds = "holds values of the wrong kind"
    damages = {"dropped": ("DROP TABLE migrations", "no table migrations"),
               "badconfig": ("UPDATE runs SET config = '{bad'", "Expecting property name"),
               "listconfig": ("UPDATE runs SET config = '[1]'", "the run's config is not a JSON object"),
               "norun": ("DELETE FROM runs", "no run row (table runs)"),
               "stats": ("UPDATE generations SET stats = '{bad' WHERE generation = 1",
                         f"a row of table generations {kinds}"),
               "parents": ("UPDATE individuals SET parents = '{\"a\": 1}'",
                           f"a row of table individuals {kinds}"),
               "tree": ("UPDATE individuals SET tree = x'00'", f"a row of table individuals {kinds}"),
               "evals": ("UPDATE population SET n_evals = 'x' WHERE slot = 2",
                         f"a row of table population {kinds}"),
               "segment": ("UPDATE segments SET f_real = 'high'", f"a row of table segments {kinds}")}
    for name, (damage, _) in damages.items():
        make_run(tmp_path / "runs" / name)
        with sqlite3.connect(tmp_path / "runs" / name / "run.sqlite") as db:
            db.execute(damage)
    for name, (_, words) in damages.items():
        for command in ("show", "best"):
            rc, out, err = btc(capsys, command, str(tmp_path / "runs" / name))
            assert (rc, out) == (1, "") and f"damaged run store: {words}" in err, (name, err)
            assert "internal error" not in err and err.count("\n") == 1
    rc, out, err = btc(capsys, "list", str(tmp_path / "runs"))
    assert rc == 0 and err.count("warning") == len(damages)
    rows = {line.split()[0].rsplit("/", 1)[-1]: line.split()[1] for line in out.splitlines()[1:]}
    assert rows == {"good": "finished", **{name: "damaged" for name in damages}}


@pytest.mark.parametrize("flag", ["--island", "--generation"])
@pytest.mark.parametrize("value", ["-1", "99999999999999999999", "x"])
def test_runs_best_refuses_a_number_no_store_holds_as_bad_usage(tmp_path, capsys, flag, value):
    with pytest.raises(SystemExit) as e:
        main(["runs", "best", str(tmp_path), flag, value])
    assert e.value.code == 2
    assert f"argument {flag}: expected" in capsys.readouterr().err
