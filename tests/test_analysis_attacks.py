"""Bad input and bad usage found by attacking the analysis commands: each is a one-line message
and the documented exit code, never an internal error, and nothing is written."""

from __future__ import annotations

import shutil
import sqlite3
import time
from pathlib import Path

import pytest

from btlang.analysis.scaling import parse_sizes
from btlang.cli.main import main


def test_seeds_out_of_range_are_bad_usage(tmp_path, capsys):
    for argv in (["perturb", "examples/forward.bt", "--seed", "-1"],
                 ["scale", "examples/forward.bt", "--seed", str(2**32)],
                 ["som", str(tmp_path), "--seed", "-1"]):
        with pytest.raises(SystemExit) as usage:
            main(argv)
        assert usage.value.code == 2 and "a seed must be in 0..4294967295" in capsys.readouterr().err


def test_simulating_commands_refuse_seeds_and_swarm_sizes_out_of_range_as_bad_usage(capsys):
    tree = str(Path(__file__).resolve().parents[1] / "examples" / "806768.bt")
    seed = "a seed must be in 0..4294967295, got"
    robots = "argument --robots: expected at most 16 robots, got"
    for argv, message in [
            (["sim", tree, "--seed", "-5"], f"argument --seed: {seed} -5"),
            (["sim", tree, "--seed", str(2**32)], f"argument --seed: {seed} {2**32}"),
            (["coverage", tree, "--seed", "-1"], f"argument --seed: {seed} -1"),
            (["coverage", tree, "--robots", "17"], f"{robots} 17"),
            (["coverage", tree, "--robots", "0"], "argument --robots: expected at least 1, got 0"),
            (["equiv", tree, tree, "--robots", "17"], f"{robots} 17"),
            (["equiv", tree, tree, "--seeds", "0"], "argument --seeds: expected at least 1, got 0"),
            (["equiv", tree, tree, "--first-seed", "-1"], f"argument --first-seed: {seed} -1")]:
        with pytest.raises(SystemExit) as usage:
            main(argv)
        err = capsys.readouterr().err
        assert usage.value.code == 2 and message in err, (argv, err)
    assert main(["equiv", tree, tree, "--first-seed", str(2**32 - 1), "--seeds", "2"]) == 2
    assert capsys.readouterr().err == "btc equiv: error: seeds 4294967295..4294967296 pass 2**32-1\n"


def test_a_huge_som_grid_is_bad_usage(tmp_path, capsys):
    with pytest.raises(SystemExit) as usage:
        main(["som", str(tmp_path), "--grid", "99999999999x99999999999"])
    assert usage.value.code == 2 and "a map of at most 10000 cells" in capsys.readouterr().err


def test_huge_size_ranges_are_refused_before_they_are_expanded():
    start = time.perf_counter()
    for bad in ("1-99999999999999999", "1-30000000", "a", "1,,2", "-1"):
        with pytest.raises(ValueError):
            parse_sizes(bad)
    assert time.perf_counter() - start < 1.0  # no list of a billion sizes was built
    with pytest.raises(ValueError, match="'a' is not a size or a range such as 1-16"):
        parse_sizes("a")


def test_outputs_must_differ_and_their_folders_exist(tmp_path, capsys):
    tree = "examples/forward.bt"
    same = str(tmp_path / "same.json")
    assert main(["perturb", tree, "--sims", "4", "--json", same, "--csv", same, "--no-figure"]) == 2
    assert "the outputs must name different files" in capsys.readouterr().err
    missing = tmp_path / "nodir" / "x.png"
    ok = str(tmp_path / "ok.json")
    assert main(["perturb", tree, "--sims", "4", "-o", str(missing), "--json", ok]) == 2
    assert "its folder" in capsys.readouterr().err
    assert not (tmp_path / "ok.json").exists() and not missing.parent.exists()


def test_a_damaged_segment_row_is_bad_input(real_swarm_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(real_swarm_run, run)
    with sqlite3.connect(run / "run.sqlite") as db:
        db.execute("UPDATE segments SET trees = 'not json' WHERE segment = 1")
    for argv in (["metrics", str(run)], ["som", str(run), "--no-figure"], ["runs", "group", str(run)],
                 ["report", str(run), "--no-sim", "-o", str(tmp_path / "r.html")]):
        assert main(argv) == 1, argv
        err = capsys.readouterr().err.strip().splitlines()[-1]
        assert "damaged run store: a row of table segments holds values of the wrong kind (row 1)" in err, \
            argv
    assert not (tmp_path / "r.html").exists()


def test_the_report_never_writes_into_what_it_reads(real_swarm_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(real_swarm_run, run)
    (run / "analysis").mkdir()
    study = run / "analysis" / "scale.json"
    study.write_text('{"columns": [], "rows": []}')
    assert main(["report", str(run), "--no-sim", "-o", str(study)]) == 2
    assert "which the report reads" in capsys.readouterr().err
    assert study.read_text() == '{"columns": [], "rows": []}'
    assert main(["report", str(run), "--no-sim", "-o", str(run / "logs" / "segment_99.npz")]) == 2
    assert not (run / "logs" / "segment_99.npz").exists()
