"""``btc evolve --engine ray``: a run's simulations on Ray actors give the same run as in one
process (store rows and best.bt), also when an actor is killed mid-run; the engine is kept for
--resume and another one is refused; bad engine settings are refused before anything starts."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from runwatch import generations, processes, ray_processes, recorded, wait_for, wait_until_ray_is_gone

from btlang.cli.main import main

# one local Ray at a time, these tests in one process (tests/conftest.py)
pytestmark = [pytest.mark.usefixtures("ray_alone"), pytest.mark.xdist_group("ray")]

SETTINGS = ["--islands", "2", "--pop", "16", "--generations", "8", "--seconds", "5", "--robots", "4",
            "--swap-every", "12", "--fresh", "8", "--seed", "11", "--quiet"]


def test_a_run_on_ray_actors_is_the_run_in_one_process_even_when_an_actor_dies(tmp_path, capsys):
    local = tmp_path / "local"
    assert main(["evolve", *SETTINGS, "--out", str(local)]) == 0
    before = ray_processes()
    out = tmp_path / "ray"
    proc = subprocess.Popen([sys.executable, "-m", "btlang.cli.main", "evolve", *SETTINGS, "--out", str(out),
                             "--engine", "ray"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: recorded(out) >= 2, 240, "the first generation on Ray")
        actors = processes(("ray::IslandEvaluator",))
        assert len(actors) == 2  # one actor per island here
        os.kill(actors[0], signal.SIGKILL)
        killed_at = recorded(out)
        _, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert killed_at < 2 * 8
    assert generations(out) == generations(local)
    assert (out / "best.bt").read_text() == (local / "best.bt").read_text()
    wait_until_ray_is_gone(before)
    # the engine is part of the run: another one is refused on --resume
    assert main(["evolve", "--resume", str(out), "--engine", "local", "--generations", "9"]) == 1
    assert "this run was made with --engine ray; resume it with --engine ray" in capsys.readouterr().err


def test_bad_engine_settings_are_refused_before_anything_starts(tmp_path, capsys):
    before = ray_processes()
    out = tmp_path / "x"
    assert main(["evolve", *SETTINGS, "--out", str(out), "--address", "127.0.0.1:6379"]) == 2
    assert "--address and --actors need --engine ray" in capsys.readouterr().err
    assert main(["evolve", *SETTINGS, "--out", str(out), "--engine", "ray", "--address", "127.0.0.1:1"]) == 1
    assert "cannot reach the Ray cluster at 127.0.0.1:1" in capsys.readouterr().err
    assert main(["evolve", *SETTINGS, "--out", str(out), "--engine", "ray", "--bind", "tcp://*:5999"]) == 2
    assert "--bind/--peer link runs over ZeroMQ" in capsys.readouterr().err
    assert not out.exists()
    assert main(["evolve", *SETTINGS, "--out", str(out), "--engine", "ray", "--actors", "3"]) == 2
    assert "--actors must be 1..2 (the islands), got 3" in capsys.readouterr().err
    assert not out.exists()  # refused before Ray starts or a folder is made
    wait_until_ray_is_gone(before)
    assert not (Path(out) / "checkpoint.json").exists()

