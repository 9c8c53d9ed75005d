"""`btc evolve --bind/--peer`: a `btc evolve` process's islands exchange migrants over ZeroMQ
with islands of other processes (another `btc evolve`, a `btc island`), on loopback.

Every process runs the real CLI, real operators, real transports and run stores. The first
test also runs the real swarm simulator (tiny settings); the second replaces fitness with a
cheap deterministic function (this file run as a script), since the thing under test there
is the networking, including a ``--resume`` that reconnects with the saved settings.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from netutil import cheap_evaluator, free_port, stop_processes

from btlang.evolution.individual import ID_STRIDE
from btlang.evolution.store import RunStore

TIMEOUT_S = 60.0




def start(argv: list[str], cheap: bool) -> subprocess.Popen:
    prefix = [sys.executable, __file__] if cheap else [sys.executable, "-m", "btlang.cli.main"]
    return subprocess.Popen(prefix + argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def finish(procs: dict[str, subprocess.Popen]) -> dict[str, str]:
    """Wait for every process (bounded); kill all of them if one fails or hangs. Returns
    each one's stderr."""
    deadline = time.monotonic() + TIMEOUT_S
    errors: dict[str, str] = {}
    try:
        for name, p in procs.items():
            try:
                rc = p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                raise AssertionError(f"{name} did not finish in {TIMEOUT_S} s") from None
            errors[name] = err = p.stderr.read().decode() if p.stderr else ""
            assert rc == 0, f"{name} exited {rc}: {err}"
    finally:
        stop_processes(procs.values())
    return errors


def open_store(path: Path) -> RunStore:
    store = RunStore.open(path)
    assert store.integrity_problems() == []
    return store


def assert_arrivals_match(store: RunStore, source: RunStore, to_island: int, from_island: int) -> None:
    """``store``'s island ``to_island`` took in migrants from ``from_island``, whose own store
    ``source`` recorded them with the same tree."""
    arrived = [m for m in store.migrations(to_island) if m["from_island"] == from_island]
    assert arrived, f"island {to_island} took in no migrants from island {from_island}"
    for m in arrived:
        assert m["individual_id"] // ID_STRIDE == from_island
        sent = source.individual(m["individual_id"])
        assert sent is not None, f"island {from_island} never recorded {m['individual_id']}"
        assert sent["tree"] == store.individual(m["individual_id"])["tree"]


def test_two_btc_evolve_processes_exchange_migrants(tmp_path):
    ports = [free_port(), free_port()]
    gens = 8
    settings = ["evolve", "--islands", "1", "--pop", "16", "--robots", "2", "--seconds", "3",
                "--no-real-swarm", "--seed", "3", "--quiet", "--fresh", "0"]
    common = [*settings, "--generations", str(gens), "--pace", "0.5"]
    # Warm the compile caches first (one generation, no network), so that neither process spends
    # its peer's whole run compiling the simulator: a subscriber that connects late hears nothing.
    warm = start([*settings, "--generations", "1", "--out", str(tmp_path / "warm")], cheap=False)
    finish({"warm-up btc evolve": warm})
    procs = {f"btc evolve {k}": start(
        [*common, "--island-offset", str(k), "--bind", f"tcp://127.0.0.1:{ports[k]}",
         "--peer", f"127.0.0.1:{ports[1 - k]}", "--out", str(tmp_path / f"m{k}")], cheap=False)
        for k in range(2)}
    finish(procs)
    stores = [open_store(tmp_path / f"m{k}") for k in range(2)]
    try:
        for k, store in enumerate(stores):
            assert store.info()["status"] == "finished"
            assert store.island_ids() == [k]  # --island-offset numbers the islands
            assert [g["generation"] for g in store.generations(k)] == list(range(gens))
            assert store.config["island_offset"] == k
            assert store.config["network"]["peers"] == [f"127.0.0.1:{ports[1 - k]}"]
            population = store.population(k)
            assert len(population) == 16 and all(r["id"] // ID_STRIDE == k for r in population)
            arrivals = [r for r in population if r["operator"] == "migrant"]
            assert all(r["parents"][0] // ID_STRIDE == 1 - k for r in arrivals)
        assert_arrivals_match(stores[0], stores[1], 0, 1)
        assert_arrivals_match(stores[1], stores[0], 1, 0)
    finally:
        for s in stores:
            s.close(status=None)


def test_btc_evolve_with_btc_island_and_resume_reconnects(tmp_path):
    ev_port, is_port = free_port(), free_port()
    ev_dir, net_dir = tmp_path / "evolve", tmp_path / "net"
    first, total = 6, 16
    island = start(["island", "--island", "2", "--bind", f"tcp://127.0.0.1:{is_port}",
                    "--peer", f"127.0.0.1:{ev_port}", "--out", str(net_dir), "--pop", "8",
                    "--generations", "100000", "--seconds", "1", "--seed", "5", "--pace", "0.2", "--quiet"],
                   cheap=True)
    procs = {"btc island": island}
    try:
        evolve = start(["evolve", "--islands", "2", "--pop", "8", "--generations", str(first),
                        "--seconds", "1", "--seed", "5", "--no-real-swarm", "--bind", f"tcp://127.0.0.1:{ev_port}",
                        "--peer", f"127.0.0.1:{is_port}", "--pace", "0.2", "--out", str(ev_dir), "--quiet",
                        "--fresh", "0"],
                       cheap=True)
        finish({"btc evolve": evolve})
        state = json.loads((ev_dir / "checkpoint.json").read_text())
        assert state["network"] == {"bind": f"tcp://127.0.0.1:{ev_port}",
                                    "peers": [f"127.0.0.1:{is_port}"], "pace": 0.2, "keys": None}
        # --resume reconnects with the saved --bind/--peer/--pace (none given here).
        resumed = start(["evolve", "--resume", str(ev_dir), "--generations", str(total), "--quiet",
                         "--fresh", "0"],
                        cheap=True)
        finish({"resumed btc evolve": resumed})
        # btc island runs until told to stop (100000 generations): no race with the two runs above
        assert island.poll() is None, "btc island ended before the resumed run: nothing to hear"
        island.terminate()  # SIGTERM: stops after its generation in progress, exit 130
        assert island.wait(timeout=TIMEOUT_S) == 130
    finally:
        stop_processes(procs.values())

    state = json.loads((ev_dir / "checkpoint.json").read_text())
    heard_after_resume = sum(h["remote_in"] for h in state["history"] if h["generation"] >= first)
    assert heard_after_resume > 0, "the resumed run heard nothing from btc island"
    ev_store, is_store = open_store(ev_dir), open_store(net_dir / "island-2")
    try:
        assert ev_store.island_ids() == [0, 1]
        assert [g["generation"] for g in ev_store.generations(0)] == list(range(total))
        took = [k for k in (0, 1) if any(m["from_island"] == 2 for m in ev_store.migrations(k))]
        assert took, "no island of btc evolve took in a migrant from btc island"
        for k in took:
            assert_arrivals_match(ev_store, is_store, k, 2)
        from_evolve = {m["from_island"] for m in is_store.migrations(2)}
        assert from_evolve and from_evolve <= {0, 1}
        for k in from_evolve:
            assert_arrivals_match(is_store, ev_store, 2, k)
    finally:
        ev_store.close(status=None)
        is_store.close(status=None)


def test_clashing_island_numbers_are_warned_about_and_echoes_are_not(tmp_path):
    """Two processes that both use island 0 (no --island-offset) ignore each other's
    migrants and say why; a process whose peer list names itself hears nothing back."""
    ports = [free_port(), free_port(), free_port()]
    addresses = [f"127.0.0.1:{p}" for p in ports]
    common = ["evolve", "--islands", "1", "--pop", "8", "--generations", "12", "--seconds", "1",
              "--no-real-swarm", "--pace", "0.2", "--quiet", "--fresh", "0"]
    procs = {f"clash {k}": start([*common, "--seed", str(k), "--bind", f"tcp://{addresses[k]}",
                                  "--peer", *addresses[:2], "--out", str(tmp_path / f"c{k}")], cheap=True)
             for k in range(2)}
    procs["echo"] = start([*common, "--bind", f"tcp://{addresses[2]}", "--peer", addresses[2],
                           "--out", str(tmp_path / "echo")], cheap=True)
    errors = finish(procs)
    for name, folder in (("clash 0", "c0"), ("clash 1", "c1"), ("echo", "echo")):
        store = open_store(tmp_path / folder)
        try:
            assert store.migrations() == [], f"{name} took in migrants"
        finally:
            store.close(status=None)
    for k in range(2):
        assert "another process also broadcasts as island(s) 0" in errors[f"clash {k}"]
        assert "--island-offset" in errors[f"clash {k}"]
    assert "another process" not in errors["echo"] and "Traceback" not in errors["echo"]


def test_network_option_errors(tmp_path, capsys):
    from btlang.cli.main import main

    def btc(*args: str) -> tuple[int, str]:
        rc = main(list(args))
        return rc, capsys.readouterr().err

    out = str(tmp_path / "x")
    rc, err = btc("evolve", "--peer", "127.0.0.1:5999", "--out", out)
    assert rc == 2 and "--peer needs --bind" in err
    rc, err = btc("evolve", "--pace", "1", "--out", out)
    assert rc == 2 and "--pace is for networked runs" in err
    rc, err = btc("evolve", "--island-offset", "-1", "--out", out)
    assert rc == 2 and "island_offset" in err and "Traceback" not in err
    rc, err = btc("evolve", "--bind", "nonsense", "--out", out)
    assert rc == 2 and "bad address" in err
    assert not (tmp_path / "x").exists()  # a failed start leaves nothing behind


if __name__ == "__main__":
    from btlang.cli.main import main
    from btlang.evolution import run

    run.default_evaluator = cheap_evaluator  # type: ignore[assignment]
    sys.exit(main(sys.argv[1:]))
