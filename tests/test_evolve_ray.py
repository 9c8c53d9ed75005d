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


# A script, not this test process: Ray started from a test process stays in it (its signal
# handlers and threads) for every later test of that process.
FITNESS_ON_RAY = '''
import json, sys
import btlang

config = btlang.EAConfig.preset("default", islands=2, pop=16, elite=4, migrants=8, generations=2,
                                seconds=3, real_swarm=False)

def fitness(episode):  # defined in __main__: Ray pickles it by value
    return -float(episode.poses[-1, :, 0].mean())

local = btlang.evolve(config, sys.argv[1] + "/local", fresh=4, fitness=fitness)
on_ray = btlang.evolve(config, sys.argv[1] + "/ray", fresh=4, fitness=fitness, engine="ray", actors=2)
try:
    btlang.resume(sys.argv[1] + "/local", fitness=fitness, address="127.0.0.1:6379")
    refused = ""
except btlang.BtlangError as e:
    refused = str(e)
print(json.dumps({"local": local.fitness, "ray": on_ray.fitness, "refused": refused}))
'''


def test_btlang_evolve_on_ray_with_a_fitness_of_its_own_is_the_run_in_one_process(tmp_path):
    import json

    script = tmp_path / "fitness_on_ray.py"
    script.write_text(FITNESS_ON_RAY, encoding="utf-8")
    before = ray_processes()
    done = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True, text=True,
                          timeout=240)
    wait_until_ray_is_gone(before)
    assert done.returncode == 0, done.stderr[-2000:]
    said = json.loads(done.stdout.strip().splitlines()[-1])
    assert said["ray"] == said["local"] == "custom: __main__.fitness"
    assert "runs in this process" in said["refused"]
    assert generations(tmp_path / "ray") == generations(tmp_path / "local")
    assert (tmp_path / "ray" / "best.bt").read_text() == (tmp_path / "local" / "best.bt").read_text()
