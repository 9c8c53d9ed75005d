"""A study's simulations in chunks on Ray (``btc perturb``, ``scale`` and ``tune --engine ray``)
give the numbers of the local study: the chunks are scenario-id ranges (and, tuning, groups of
candidates) and a simulation's randomness is keyed by its id, not by the chunk or the process it
runs in; the local Ray is stopped afterwards, also when the study is stopped by SIGTERM."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from runwatch import ray_processes, wait_for, wait_until_ray_is_gone

import btlang.analysis.perturb as perturb
import btlang.analysis.scaling as scaling
import btlang.analysis.tune as tune
from btlang.cli.main import main
from btlang.parser import parse_file
from runtime.config import SimConfig

# one local Ray at a time, these tests in one process (tests/conftest.py)
pytestmark = [pytest.mark.usefixtures("ray_alone"), pytest.mark.xdist_group("ray")]

TREE = Path(__file__).resolve().parent.parent / "examples" / "806768.bt"


def test_perturbation_chunks_on_ray_and_here_give_the_same_fitness(monkeypatch, tmp_path):
    from runwatch import cached_kernels

    tree = parse_file(str(TREE)).root
    world = SimConfig(robots=2, seconds=2.0)
    starts = perturb.draw_starts(world, 150, np.random.default_rng(4), (0.2, 0.2, 1.5))
    whole = perturb.simulate_starts(tree, world, starts, seed=9)  # one chunk
    monkeypatch.setattr(perturb, "BATCH", 64)  # three chunks: 0..63, 64..127, 128..149
    seen: list[int] = []
    chunked = perturb.simulate_starts(tree, world, starts, seed=9, advance=seen.append)
    assert seen == [64, 64, 22]
    assert np.array_equal(chunked, whole)
    before = ray_processes()
    monkeypatch.setenv("BTLANG_CACHE", str(tmp_path))  # the Taichi cache of this Ray's workers
    on_ray = perturb.simulate_starts(tree, world, starts, seed=9, engine="ray")
    assert np.array_equal(on_ray, whole)
    assert len(set(whole.tolist())) > 50  # the starts differ, and so do many fitnesses
    wait_until_ray_is_gone(before)
    # Ray stops its workers, and a stopped Taichi process writes nothing to its offline cache: the
    # workers saved their simulator as the session closed, so the next study's workers load it
    assert cached_kernels(tmp_path), "the workers saved nothing to the offline cache"


def test_btc_scale_on_ray_prints_and_writes_what_the_local_study_does(tmp_path, capsys, monkeypatch):
    flags = ["scale", str(TREE), "--robots", "1-3", "--runs", "30", "--seconds", "2", "--seed", "6"]
    assert main([*flags, "--json", str(tmp_path / "here.json"), "-o", str(tmp_path / "here.png")]) == 0
    here = capsys.readouterr().out
    monkeypatch.setattr(scaling, "RAY_CHUNK", 12)  # three chunks a size: ids 0..11, 12..23, 24..29
    before = ray_processes()
    assert main([*flags, "--engine", "ray", "--json", str(tmp_path / "ray.json"), "-o",
                 str(tmp_path / "ray.png")]) == 0
    assert capsys.readouterr().out == here.replace("here.", "ray.")
    for kind in ("json", "png"):
        assert (tmp_path / f"ray.{kind}").read_bytes() == (tmp_path / f"here.{kind}").read_bytes()
    rows = json.loads((tmp_path / "here.json").read_text())["rows"]
    assert [r["robots"] for r in rows] == [1, 2, 3] and len({r["mean"] for r in rows}) == 3
    wait_until_ray_is_gone(before)


TUNE = ["--nodes", "5,9", "--robots", "2", "--seconds", "4", "--sims", "4", "--popsize", "3", "--evals", "6",
        "--single-weight", "0.5", "--compare-runs", "8", "--seed", "3"]


def tuning(tmp_path: Path, name: str, *engine: str) -> dict:
    """``btc tune TREE`` with the TUNE settings, its files named ``name``: what it wrote."""
    out = {k: tmp_path / f"{name}.{k}" for k in ("bt", "json", "png")}
    assert main(["tune", str(TREE), "-o", str(out["bt"]), *TUNE, "--json", str(out["json"]), "--figure",
                 str(out["png"]), *engine]) == 0
    report = json.loads(out["json"].read_text())
    del report["wall_seconds"], report["output"]
    tree = out["bt"].read_text().replace(str(out["bt"]), "TUNED")
    return {"tree": tree, "report": report, "figure": out["png"].read_bytes()}


def test_btc_tune_on_ray_tunes_compares_and_draws_what_the_local_tuning_does(tmp_path, capsys, monkeypatch):
    here = tuning(tmp_path, "local")
    # on two CPUs, six tasks a batch: a generation's 3 candidates each on ids 0..1 and 2..3; the
    # comparison's 2 trees each on ids 0..2, 3..5 and 6..7
    monkeypatch.setattr(tune, "RAY_TASKS_PER_CPU", 3)
    before = ray_processes()
    on_ray = tuning(tmp_path, "atray", "--engine", "ray")  # as long as "local": the same wrapping
    wait_until_ray_is_gone(before)
    assert on_ray == here
    assert len(here["report"]["history"]) == 2 and here["report"]["comparison_1_robot"] is not None
    report = here["report"]
    assert [c["tuned"] != c["original"] for c in report["constants"]] == [True, True]  # it moved
    assert max(report["fitness_before"]) > 0.1 and len({g["best"] for g in report["history"]}) == 2


def test_sigterm_stops_a_tuning_on_ray_and_ray_with_it(tmp_path, capsys, monkeypatch):
    started = tmp_path / "started"

    def stop_when_a_chunk_runs() -> None:
        wait_for(started.exists, 60, "a chunk to start on Ray")
        os.kill(os.getpid(), signal.SIGTERM)

    # every chunk waits a minute: only the cancelled tasks and Ray's shutdown let it end sooner
    monkeypatch.setattr(tune, "fitness_chunk", lambda *chunk: (Path(started).touch(), time.sleep(60)))
    before, handler = ray_processes(), signal.getsignal(signal.SIGTERM)
    threading.Thread(target=stop_when_a_chunk_runs, daemon=True).start()
    t0 = time.monotonic()
    assert main(["tune", str(TREE), "-o", str(tmp_path / "out.bt"), *TUNE, "--engine", "ray",
                 "--json", str(tmp_path / "t.json"), "--figure", str(tmp_path / "t.png")]) == 130
    assert capsys.readouterr().err == "btc tune: interrupted\n"
    wait_until_ray_is_gone(before)
    assert time.monotonic() - t0 < 45
    assert sorted(p.name for p in tmp_path.iterdir()) == ["started"]
    assert signal.getsignal(signal.SIGTERM) is handler  # as it was before

