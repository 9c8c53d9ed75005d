"""Networked evolution from Python (``btlang.Network``, ``btlang.evolve(..., network=)``,
``btlang.island``, ``btlang.resume``; docs/api.md): ``btlang.evolve`` in this process and a
``btlang.island`` in another exchange migrants over ZeroMQ on loopback, each recording the other's
trees, the island in ``DIR/island-INDEX`` with one island numbered INDEX; ``resume`` reconnects
with the saved settings; bad settings are usage errors before anything is written.

Fitness is a cheap deterministic function of the trees (``netutil.cheap_evaluator``): what is
under test is the networking through the API, not the simulator. The peer runs until told to
stop, and the run here starts only once the peer has recorded a generation, so nothing depends
on a deadline."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from netutil import cheap_evaluator, free_port, stop_processes

import btlang
from btlang.evolution import run as evolution_run
from btlang.evolution.individual import ID_STRIDE
from btlang.evolution.store import RunStore

CONFIG = btlang.EAConfig.preset("default", islands=2, pop=8, generations=6, seconds=1, seed=5,
                                real_swarm=False)
WAIT_S = 60.0  # a hang guard only

PEER = """
import sys
from pathlib import Path
sys.path.insert(0, {tests!r})
from netutil import cheap_evaluator
import btlang
from btlang.evolution import run
run.default_evaluator = lambda config, fitness=None: cheap_evaluator(config)
config = btlang.EAConfig.preset("default", islands=1, pop=8, generations=100000, seconds=1, seed=5)
network = btlang.Network({bind!r}, peers=({peer!r},), pace=0.2)
try:
    btlang.island(config, Path({out!r}), network, index=3)
except KeyboardInterrupt:
    sys.exit(130)
"""


def recorded_generations(store_dir: Path) -> int:
    if not (store_dir / "run.sqlite").exists():
        return 0
    try:
        store = RunStore.open(store_dir)
    except btlang.BtlangError:
        return 0  # still being created
    try:
        return len(store.generations(3))
    finally:
        store.close(None)


def cheap(config, fitness=None):
    return cheap_evaluator(config)


def test_evolve_and_an_island_in_another_process_exchange_migrants_and_resume_reconnects(tmp_path,
                                                                                       monkeypatch):
    monkeypatch.setattr(evolution_run, "default_evaluator", cheap)
    here, there = free_port(), free_port()
    net = tmp_path / "net"
    script = PEER.format(tests=str(Path(__file__).parent), bind=f"tcp://127.0.0.1:{there}",
                         peer=f"127.0.0.1:{here}", out=str(net))
    peer = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        end = time.monotonic() + WAIT_S
        while recorded_generations(net / "island-3") < 1:  # the peer is up and publishing
            assert peer.poll() is None, peer.stderr.read().decode() if peer.stderr else ""
            assert time.monotonic() < end, "the peer recorded no generation"
            time.sleep(0.1)
        network = btlang.Network(f"tcp://127.0.0.1:{here}", peers=(f"127.0.0.1:{there}",), pace=0.2)
        with pytest.warns(UserWarning, match=r"the link on tcp://127\.0\.0\.1:\d+ is open") as warned:
            run = btlang.evolve(CONFIG, tmp_path / "ev", fresh=0, network=network)
        assert [w.filename for w in warned] == [__file__]  # the warning points at the caller
        assert run.status == "finished" and run.generations == 6
        state = json.loads((tmp_path / "ev" / "checkpoint.json").read_text())
        assert state["network"] == network.settings() == {
            "bind": f"tcp://127.0.0.1:{here}", "peers": [f"127.0.0.1:{there}"], "pace": 0.2, "keys": None}
        with pytest.warns(UserWarning, match="is open"):  # no network given: the saved one
            resumed = btlang.resume(tmp_path / "ev", generations=10, fresh=0)
        assert resumed.status == "finished" and resumed.generations == 10
        assert peer.poll() is None, "the peer ended before the resumed run: nothing to hear"
        peer.send_signal(signal.SIGINT)
        assert peer.wait(timeout=WAIT_S) == 130
    finally:
        stop_processes([peer])
    state = json.loads((tmp_path / "ev" / "checkpoint.json").read_text())
    assert sum(h["remote_in"] for h in state["history"] if h["generation"] >= 6) > 0, \
        "the resumed run heard nothing from the island"
    ev, isl = RunStore.open(tmp_path / "ev"), RunStore.open(net / "island-3")
    try:
        assert ev.island_ids() == [0, 1] and isl.island_ids() == [3]
        assert isl.config["island"] == 3 and isl.config["islands"] == 1 and not isl.config["real_swarm"]
        arrived = [m for k in (0, 1) for m in ev.migrations(k) if m["from_island"] == 3]
        assert arrived, "no island here took in a migrant from island 3"
        for m in arrived:  # each one the island's own individual, with the tree it recorded
            assert m["individual_id"] // ID_STRIDE == 3
            assert isl.individual(m["individual_id"])["tree"] == ev.individual(m["individual_id"])["tree"]
        heard = {m["from_island"] for m in isl.migrations(3)}
        assert heard and heard <= {0, 1}
    finally:
        ev.close(None)
        isl.close(None)
    assert btlang.open_run(net / "island-3").config.island_offset == 3


def test_network_settings_are_checked_and_bad_combinations_are_refused_before_anything_is_written(tmp_path):
    usage = btlang.UsageError
    with pytest.raises(usage, match=r"^bad address 'nonsense': expected HOST:PORT or tcp://HOST:PORT"):
        btlang.Network("nonsense")
    with pytest.raises(usage, match=r"^bad address 'hostb:99999'"):
        btlang.Network("tcp://*:5701", peers=("hostb:99999",))
    with pytest.raises(usage, match=r"^pace must be 0 or more seconds, got -1$"):
        btlang.Network("tcp://*:5701", pace=-1)
    with pytest.raises(usage, match=r"^pace must be 0 or more seconds, got nan$"):
        btlang.Network("tcp://*:5701", pace=float("nan"))
    with pytest.raises(usage, match=r"^bind must be an address such as tcp://\*:5701, got 5701$"):
        btlang.Network(5701)  # type: ignore[arg-type]
    one = btlang.Network("tcp://*:5701", peers="hostb:5701", keys=tmp_path)  # type: ignore[arg-type]
    assert one.peers == ("hostb:5701",) and one.keys == str(tmp_path) and one.pace == 0.0
    assert hash(one) == hash(btlang.Network("tcp://*:5701", ("hostb:5701",), 0, str(tmp_path)))
    network = btlang.Network("tcp://127.0.0.1:*")
    out = tmp_path / "x"
    for call, message in [
            (lambda: btlang.evolve(CONFIG, out, engine="ray", network=network), "links runs over ZeroMQ"),
            (lambda: btlang.evolve(CONFIG, out, actors=2), "actors needs engine='ray'"),
            (lambda: btlang.evolve(CONFIG, out, engine="ray", actors=3), "actors must be"),
            (lambda: btlang.evolve(CONFIG, out, network="tcp://*:5701"), "network must be"),
            (lambda: btlang.island(CONFIG, out, "tcp://*:5701"), "network must be"),
            (lambda: btlang.island(CONFIG, out, network, index=-1), "index must be")]:
        with pytest.raises(usage, match=message):
            call()
    with pytest.raises(btlang.BtlangError, match="cannot reach the Ray cluster at 127.0.0.1:1"):
        btlang.evolve(CONFIG, out, engine="ray", address="127.0.0.1:1")
    assert not out.exists()
    with pytest.raises(btlang.BtlangError, match="no run store here"):
        btlang.resume(out, network=network)


def test_a_start_that_never_began_starts_again_in_place_and_a_begun_run_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(evolution_run, "default_evaluator", cheap)
    out = tmp_path / "run"
    RunStore.create(out, CONFIG.to_dict()).close("failed")  # as a start killed while compiling leaves it
    run = btlang.evolve(CONFIG.with_overrides(generations=2), out, fresh=0)
    assert run.status == "finished" and run.generations == 2
    with pytest.raises(btlang.BtlangError, match="already holds a run"):
        btlang.evolve(CONFIG, out, fresh=0)
    assert btlang.open_run(out).generations == 2
