"""``btc experiment``: N runs, each exactly a ``btc evolve`` run of its seed; Table 2 follows from the
run stores; an interrupted experiment resumes to the same results; on Ray (a local Ray started and
stopped by the command) the results are the same, a killed worker costs no recorded work, and no
Ray process is left behind; bad input is a one-line message with nothing made."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from runwatch import generations, processes, ray_processes, recorded, rows, wait_for, wait_until_ray_is_gone

from btlang.cli.main import main

SETTINGS = ["--islands", "2", "--pop", "16", "--generations", "10", "--seconds", "5", "--robots", "4",
            "--swap-every", "12", "--fresh", "8", "--seed", "5"]
RUNS = 2
BTC = [sys.executable, "-m", "btlang.cli.main"]


def table(out: Path) -> list[dict]:
    return json.loads((out / "table2.json").read_text())["rows"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The experiment run locally, uninterrupted."""
    out = tmp_path_factory.mktemp("experiment") / "local"
    assert main(["experiment", "--runs", str(RUNS), *SETTINGS, "--out", str(out), "--quiet"]) == 0
    return out


def test_table2_follows_from_the_run_stores(reference):
    got = table(reference)
    assert [r["run"] for r in got] == ["1", "2", "mean", "σ"] and [r["seed"] for r in got[:2]] == [5, 6]
    f_ea, fresh, reals = [], [], []
    for k in (1, 2):
        db = reference / f"run-0{k}" / "run.sqlite"
        # the EA's fitness at the last generation: the mean over the islands of their fittest
        (last, mean), = rows(db, "SELECT generation, AVG(best_fitness) FROM generations "
                                 "GROUP BY generation ORDER BY generation DESC LIMIT 1")
        assert last == 9 and got[k - 1]["generations"] == 10
        assert got[k - 1]["f_EA"] == pytest.approx(mean, abs=1e-12)
        f_ea.append(mean)
        real = [r[0] for r in rows(db, "SELECT f_real FROM segments ORDER BY segment")]
        assert len(real) >= 2
        assert [got[k - 1][f"f_real{i + 1}"] for i in range(len(real))] == pytest.approx(real)
        reals.append(real)
        (best,), = rows(db, "SELECT MAX(mean) FROM fresh_evaluations WHERE evaluation = "
                            "(SELECT MAX(evaluation) FROM fresh_evaluations)")
        assert got[k - 1]["fresh"] == pytest.approx(best)
        header = (reference / f"run-0{k}" / "best.bt").read_text()
        assert f"best by fresh fitness: mean f_raw {best:+.4f} " in header
        fresh.append(best)
    mean_row, sigma_row = got[2], got[3]
    assert mean_row["f_EA"] == pytest.approx(np.mean(f_ea))
    assert sigma_row["f_EA"] == pytest.approx(np.std(f_ea, ddof=1))
    assert mean_row["fresh"] == pytest.approx(np.mean(fresh))
    assert mean_row["f_real1"] == pytest.approx(np.mean([r[0] for r in reals]))
    assert (reference / "figure2.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_each_run_is_the_btc_evolve_run_of_its_seed(reference, tmp_path):
    solo = tmp_path / "solo"
    settings = [s if s != "5" or i != len(SETTINGS) - 1 else "6" for i, s in enumerate(SETTINGS)]
    assert main(["evolve", *settings, "--out", str(solo), "--quiet"]) == 0
    assert generations(solo) == generations(reference / "run-02")
    assert (solo / "best.bt").read_text() == (reference / "run-02" / "best.bt").read_text()


def test_an_interrupted_experiment_resumes_to_the_same_results(reference, tmp_path):
    out = tmp_path / "stopped"
    proc = subprocess.Popen([*BTC, "experiment", "--runs", str(RUNS), *SETTINGS, "--out", str(out),
                             "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: recorded(out / "run-01") >= 2, 120, "run 1 to record a generation")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130 and f"continue with btc experiment --resume {out}" in err
    assert not (out / "run-02").exists() and 2 <= recorded(out / "run-01") < 2 * 10
    assert main(["experiment", "--resume", str(out), "--quiet"]) == 0
    for k in (1, 2):
        assert generations(out / f"run-0{k}") == generations(reference / f"run-0{k}")
    assert table(out) == table(reference)


@pytest.mark.usefixtures("ray_alone")
@pytest.mark.xdist_group("ray")  # with the other Ray tests (tests/conftest.py)
def test_on_ray_the_results_are_the_same_and_a_killed_worker_costs_no_recorded_work(reference, tmp_path):
    before = ray_processes()
    out = tmp_path / "ray"
    proc = subprocess.Popen([*BTC, "experiment", "--runs", str(RUNS), *SETTINGS, "--out", str(out),
                             "--engine", "ray", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        run = out / "run-01"
        wait_for(lambda: recorded(run) >= 2, 240, "a Ray worker to record run 1's first generation")
        rows_before = rows(run / "run.sqlite", "SELECT island, generation, recorded FROM generations")
        workers = processes(("ray::run_task",))
        assert workers, "no Ray worker running a run"
        for pid in workers[:1]:
            os.kill(pid, signal.SIGKILL)
        killed_at = recorded(run)
        _, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert killed_at < 2 * 10  # the run was in progress when its worker died
    after = {(i, g): r for i, g, r in rows(run / "run.sqlite",
                                           "SELECT island, generation, recorded FROM generations")}
    kept = [(i, g) for i, g, r in rows_before if after.get((i, g)) == r]
    assert len(kept) >= len(rows_before) - 2  # at most the generation in progress was redone
    for k in (1, 2):
        assert generations(out / f"run-0{k}") == generations(reference / f"run-0{k}")
    assert table(out) == table(reference)
    wait_until_ray_is_gone(before)


def reference_like(tmp_path: Path) -> Path:
    """A folder holding only an experiment plan."""
    from btlang.evolution.config import EAConfig
    from btlang.evolution.experiment import Plan, create_plan

    out = tmp_path / "planned"
    create_plan(out, Plan(2, EAConfig.preset("default")))
    return out


def test_bad_input_is_one_line_and_makes_nothing(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["experiment", "--runs", "1", "--out", str(out), "--address", "127.0.0.1:6379"]) == 2
    assert "--address needs --engine ray" in capsys.readouterr().err
    assert main(["experiment", "--runs", "1", "--out", str(out), "--engine", "ray",
                 "--address", "127.0.0.1:1"]) == 1
    assert "cannot reach the Ray cluster at 127.0.0.1:1: Connection refused" in capsys.readouterr().err
    assert main(["experiment", "--runs", "0", "--out", str(out)]) == 2
    assert "an experiment has 1..1000 runs, got 0" in capsys.readouterr().err
    assert main(["experiment", "--resume", str(tmp_path)]) == 1
    assert f"{tmp_path}: not an experiment folder (no experiment.json)" in capsys.readouterr().err
    assert not out.exists()
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("mine")
    assert main(["experiment", "--runs", "1", "--out", str(busy)]) == 1
    assert "is not empty; an experiment starts in a new or empty folder" in capsys.readouterr().err
    assert sorted(p.name for p in busy.iterdir()) == ["notes.txt"]
    damaged = tmp_path / "damaged"
    damaged.mkdir()
    (damaged / "experiment.json").write_text('{"format": 1, "runs": 2}')
    assert main(["experiment", "--resume", str(damaged)]) == 1
    assert "damaged experiment plan: no 'config'" in capsys.readouterr().err
    assert main(["experiment", "--resume", str(reference_like(tmp_path)), "--pop", "8"]) == 2
    assert "--resume keeps the run's settings; cannot change --pop" in capsys.readouterr().err


def test_a_run_without_its_checkpoint_is_refused_not_redone(reference, tmp_path, capsys):
    out = tmp_path / "copy"
    import shutil

    shutil.copytree(reference, out)
    (out / "run-02" / "checkpoint.json").unlink()
    (out / "run-02" / "best.bt").unlink()
    kept = generations(out / "run-02")
    assert main(["experiment", "--resume", str(out), "--quiet"]) == 1
    assert "its store holds generations but there is no checkpoint to resume from" in capsys.readouterr().err
    assert generations(out / "run-02") == kept  # nothing deleted


def test_outputs_never_replace_the_plan_and_a_damaged_plan_is_one_line(reference, tmp_path, capsys):
    for flag in ("--csv", "--json"):
        assert main(["experiment", "--resume", str(reference), flag, str(reference / "experiment.json")]) == 2
        assert "is an input of this command; refusing to write over it" in capsys.readouterr().err
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "experiment.json").write_text('{"format": 1, "runs": 2, "fresh": 8, "config": [1, 2]}')
    assert main(["experiment", "--resume", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "damaged experiment plan" in err and "internal error" not in err
    huge = tmp_path / "huge"
    assert main(["experiment", "--runs", "1", "--generations", str(10**12), "--out", str(huge)]) == 2
    assert "generations must be 0..1000000" in capsys.readouterr().err
