"""`btc island` processes on loopback exchange migrants over ZeroMQ, through a kill -9 and
a ``--resume``; their run stores record the migrations.

The islands run the real CLI (``btlang.cli.main``), real genetic operators, real
transports and stores. Only the fitness function is replaced by a cheap deterministic
one (a function of tree size and scenario id) so that the test does not depend on the
swarm simulator's compile time; the thing under test is the distribution, not fitness.
The last test runs the real simulator.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from netutil import cheap_evaluator, free_port, stop_processes

from btlang.evolution.store import RunStore

TIMEOUT_S = 40.0
COMPILING_TIMEOUT_S = 120.0  # a hang guard for btc island processes that compile the simulator
GENERATIONS = 40




def island_cmd(*args: str) -> list[str]:
    return [sys.executable, __file__, *args]


def generations_recorded(island_dir: Path) -> int:
    if not (island_dir / "run.sqlite").exists():
        return 0
    try:
        store = RunStore.open(island_dir)
    except Exception:
        return 0
    try:
        return len(store.generations())
    finally:
        store.close(status=None)


def wait(proc: subprocess.Popen, what: str, timeout_s: float = TIMEOUT_S) -> None:
    try:
        rc = proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError(f"{what} did not finish in {timeout_s} s") from None
    err = proc.stderr.read().decode() if proc.stderr else ""
    assert rc == 0, f"{what} exited {rc}: {err}"


def test_two_islands_exchange_through_kill_and_resume(tmp_path):
    ports = [free_port(), free_port()]
    out = tmp_path / "net"
    common = ["--generations", str(GENERATIONS), "--pop", "8", "--seconds", "1", "--seed", "5",
              "--pace", "0.25", "--quiet"]

    def start(island: int) -> subprocess.Popen:
        other = 1 - island
        return subprocess.Popen(
            island_cmd("island", "--island", str(island), "--bind", f"tcp://127.0.0.1:{ports[island]}",
                       "--peer", f"127.0.0.1:{ports[other]}", "--out", str(out), *common),
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    procs = [start(0), start(1)]
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while generations_recorded(out / "island-1") < 8:
            assert procs[1].poll() is None, procs[1].stderr.read().decode() if procs[1].stderr else ""
            assert time.monotonic() < deadline, "island 1 never got going"
            time.sleep(0.05)
        os.kill(procs[1].pid, signal.SIGKILL)
        procs[1].wait(timeout=TIMEOUT_S)
        if procs[1].stderr:
            procs[1].stderr.close()
        killed_at = generations_recorded(out / "island-1")
        island0_at_kill = generations_recorded(out / "island-0")
        # Resume: same port and peers, from the checkpoint.
        procs[1] = subprocess.Popen(island_cmd("island", "--resume", str(out), "--island", "1", "--quiet"),
                                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wait(procs[1], "resumed island 1")
        wait(procs[0], "island 0")
    finally:
        stop_processes(procs)

    stores = [RunStore.open(out / f"island-{i}") for i in range(2)]
    try:
        for i, store in enumerate(stores):
            assert store.integrity_problems() == []
            assert [g["generation"] for g in store.generations(i)] == list(range(GENERATIONS))
            assert store.info()["status"] == "finished"
            assert (out / f"island-{i}" / "best.bt").exists()
        for i, store in enumerate(stores):
            source = stores[1 - i]
            migrations = store.migrations(i)
            assert migrations, f"island {i} took in no migrants"
            for m in migrations:
                assert m["from_island"] == 1 - i
                sent = source.individual(m["individual_id"])
                assert sent is not None and sent["tree"] == store.individual(m["individual_id"])["tree"]
            arrivals = [r for r in store.population(i, GENERATIONS - 1) if r["operator"] == "migrant"]
            assert all(r["parents"][0] // 10**9 == 1 - i for r in arrivals)
        # Still exchanging after the restart, both ways: each island's final checkpoint keeps
        # the most recent broadcasts it heard from the other; they include ones made after
        # the kill.
        def heard(island: int) -> list[int]:
            state = json.loads((out / f"island-{island}" / "checkpoint.json").read_text())
            return [json.loads(m)["generation"] for m in state["islands"][0]["heard"][str(1 - island)]]

        assert max(heard(0)) > killed_at, heard(0)
        assert max(heard(1)) > island0_at_kill, heard(1)
    finally:
        for s in stores:
            s.close(status=None)


def test_sigterm_stops_after_the_generation_and_resume_finishes(tmp_path):
    out = tmp_path / "solo"
    total = 40  # 8 s at the pace: far more than the signal needs to arrive after generation 3
    args = ["--generations", str(total), "--pop", "6", "--seconds", "1", "--pace", "0.2", "--quiet"]
    proc = subprocess.Popen(island_cmd("island", "--bind", "tcp://127.0.0.1:0", "--out", str(out), *args),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + TIMEOUT_S
    while generations_recorded(out / "island-0") < 3:
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=TIMEOUT_S) == 130
    err = proc.stderr.read().decode() if proc.stderr else ""
    assert "--resume" in err and "Traceback" not in err
    store = RunStore.open(out / "island-0")
    stopped_at = len(store.generations())
    assert store.info()["status"] == "interrupted" and store.integrity_problems() == []
    store.close(status=None)
    assert 3 <= stopped_at < total
    done = subprocess.run(island_cmd("island", "--resume", str(out), "--quiet"), capture_output=True,
                          timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr.decode()
    store = RunStore.open(out / "island-0")
    assert [g["generation"] for g in store.generations()] == list(range(total))
    assert store.info()["status"] == "finished"
    store.close(status=None)


def test_island_cli_errors(tmp_path, capsys):
    from btlang.cli.main import main

    def btc(*args: str) -> tuple[int, str]:
        rc = main(list(args))
        return rc, capsys.readouterr().err

    rc, err = btc("island", "--out", str(tmp_path))
    assert rc == 2 and "--bind ADDR is required" in err
    rc, err = btc("island", "--bind", "nonsense", "--out", str(tmp_path))
    assert rc == 2 and "bad address" in err and "Traceback" not in err
    rc, err = btc("island", "--resume", str(tmp_path / "nothing"), "--island", "3")
    assert rc == 1 and "no island checkpoint" in err
    rc, err = btc("island", "--resume", str(tmp_path), "--pop", "9")
    assert rc == 2 and "cannot change --pop" in err
    assert not (tmp_path / "island-0").exists()  # a failed start leaves nothing behind


def test_btc_island_with_the_simulator(tmp_path):
    ports = [free_port(), free_port()]
    out = tmp_path / "net"
    procs = [subprocess.Popen(
        [sys.executable, "-m", "btlang.cli.main", "island", "--island", str(i),
         "--bind", f"tcp://127.0.0.1:{ports[i]}", "--peer", f"127.0.0.1:{ports[1 - i]}", "--out", str(out),
         "--generations", "5", "--pop", "4", "--seconds", "2", "--robots", "3", "--pace", "2", "--quiet"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for i in range(2)]
    try:
        for i, p in enumerate(procs):
            # each process compiles its simulator, cold in a new checkout, beside the test workers
            wait(p, f"island {i}", COMPILING_TIMEOUT_S)
    finally:
        stop_processes(procs)
    for i in range(2):
        store = RunStore.open(out / f"island-{i}")
        try:
            assert store.integrity_problems() == []
            assert len(store.generations(i)) == 5
            assert any(m["from_island"] == 1 - i for m in store.migrations(i))
        finally:
            store.close(status=None)


if __name__ == "__main__":
    from btlang.cli.main import main
    from btlang.evolution import run

    run.default_evaluator = cheap_evaluator  # type: ignore[assignment]
    sys.exit(main(sys.argv[1:]))


def test_island_resume_checks_the_checkpoint_before_binding_or_compiling(tmp_path, capsys):
    """Each refusal comes before a port is bound or the simulator compiles (a bound port would
    print its open-link warning; a compile would take seconds), with the file named."""
    from btlang.cli.main import main
    from btlang.evolution.config import EAConfig
    from btlang.evolution.run import Evolution

    def toy(trees, scenarios):
        return np.array([0.001 * (int(s) % 97) for s in scenarios])

    network = {"bind": "tcp://127.0.0.1:0", "peers": [], "pace": 0.0, "keys": None}
    for islands, offset, folder in ((1, 3, "island-0"), (2, 0, "island-1")):
        cfg = EAConfig(islands=islands, island_offset=offset, pop=6, elite=2, migrants=1, generations=3,
                       real_swarm=False)
        evo = Evolution.new(cfg, toy, out_dir=tmp_path / folder, network=network)
        evo.run(should_stop=lambda evo=evo: evo.generation >= 1)
    (tmp_path / "island-2").mkdir()
    (tmp_path / "island-2" / "checkpoint.json").write_text('{"format": 1, "config": {')

    def refusal(island: int) -> str:
        assert main(["island", "--resume", str(tmp_path), "--island", str(island), "--quiet"]) == 1
        err = capsys.readouterr().err
        assert "warning" not in err and "Traceback" not in err
        return err

    assert f"{tmp_path / 'island-0'}: checkpoint of island 3, not 0" in refusal(0)
    assert "checkpoint.json: not the checkpoint of one island (btc island)" in refusal(1)
    assert "checkpoint.json: unreadable checkpoint:" in refusal(2)


def test_without_the_simulator_an_island_says_so(monkeypatch):
    from btlang.errors import BtlangError
    from btlang.evolution.config import EAConfig
    from btlang.evolution.run import default_evaluator

    monkeypatch.setitem(sys.modules, "runtime.simulator", None)  # as if runtime were not installed
    with pytest.raises(BtlangError, match="the swarm simulator is not available"):
        default_evaluator(EAConfig(islands=1, pop=4, elite=1, migrants=1, generations=1, real_swarm=False))
