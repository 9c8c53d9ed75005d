"""ZeroMQ migration between processes on loopback, with a peer killed and restarted.

The peers are this file run as a script: each binds a PUB socket on a free port,
connects to the others, publishes a migrant every few milliseconds and logs what it
hears. One peer joins late; one is killed with SIGKILL and restarted on the same port
(a new "incarnation", carried in the migrant's generation field); the others must hear
the new incarnation and it must hear them, with no handshake. Bounded by TIMEOUT_S.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from netutil import free_port, stop_processes

from btlang.evolution.individual import make_id
from btlang.evolution.transport import (
    HubBridge,
    InProcessHub,
    InProcessTransport,
    Migrant,
    TransportError,
    ZmqTransport,
    endpoint,
    load_keys,
    make_keys,
)

TIMEOUT_S = 15.0
PUBLISH_EVERY_S = 0.02



def peer(island: int, incarnation: int, ports: list[int], log: str, stop: str) -> None:
    """One island process: publish and listen until the stop file appears (or TIMEOUT_S)."""
    others = [f"127.0.0.1:{p}" for i, p in enumerate(ports) if i != island]
    transport = ZmqTransport(f"tcp://127.0.0.1:{ports[island]}", others, island)
    serial = 0
    end = time.monotonic() + TIMEOUT_S
    with open(log, "a") as out:
        while not os.path.exists(stop) and time.monotonic() < end:
            transport.publish(Migrant(island, make_id(island, serial), "(success)", 1, 0.0, 0.0, incarnation))
            serial += 1
            for m in transport.receive():
                out.write(f"{incarnation} {m.source_island} {m.generation} {m.id}\n")
            out.flush()
            time.sleep(PUBLISH_EVERY_S)
    transport.close()


def heard(log: Path) -> set[tuple[int, int, int]]:
    """(listener incarnation, source island, source incarnation) triples in a peer's log."""
    if not log.exists():
        return set()
    out = set()
    for line in log.read_text().splitlines():
        parts = line.split()
        if len(parts) == 4:
            out.add((int(parts[0]), int(parts[1]), int(parts[2])))
    return out


def test_islands_exchange_across_processes_through_kill_and_restart(tmp_path):
    ports = [free_port() for _ in range(3)]
    stop = tmp_path / "stop"
    logs = [tmp_path / f"island{i}.log" for i in range(3)]
    procs: dict[int, subprocess.Popen] = {}

    def start(island: int, incarnation: int) -> None:
        procs[island] = subprocess.Popen(
            [sys.executable, __file__, str(island), str(incarnation), ",".join(map(str, ports)),
             str(logs[island]), str(stop)], stderr=subprocess.PIPE)

    def wait_until(condition, what: str) -> None:
        deadline = time.monotonic() + TIMEOUT_S
        while not condition():
            for i, p in procs.items():
                if p.poll() is not None and p.returncode != -signal.SIGKILL:
                    raise AssertionError(f"island {i} exited: {p.stderr.read().decode() if p.stderr else ''}")
            assert time.monotonic() < deadline, f"timed out waiting until {what}"
            time.sleep(0.05)

    try:
        start(0, 0)
        start(2, 0)
        time.sleep(0.3)
        start(1, 0)  # joins late
        wait_until(lambda: all({(0, j, 0) for j in range(3) if j != i} <= heard(logs[i]) for i in range(3)),
                   "every island heard every other")
        os.kill(procs[2].pid, signal.SIGKILL)
        procs[2].wait(timeout=TIMEOUT_S)
        time.sleep(0.2)
        start(2, 1)  # restarted on the same port
        wait_until(lambda: (0, 2, 1) in heard(logs[0]) and (0, 2, 1) in heard(logs[1]),
                   "islands 0 and 1 heard the restarted island 2")
        wait_until(lambda: {(1, 0, 0), (1, 1, 0)} <= heard(logs[2]), "the restarted island 2 heard 0 and 1")
        stop.write_text("")
        for p in procs.values():
            assert p.wait(timeout=TIMEOUT_S) == 0
    finally:
        stop_processes(procs.values())


def test_zmq_transport_in_one_process():
    a = ZmqTransport("tcp://127.0.0.1:*", [], island=0)
    b = ZmqTransport("tcp://127.0.0.1:*", [a.bound_endpoint], island=1)
    a.connect(b.bound_endpoint)
    a.connect(a.bound_endpoint)  # hearing itself is harmless: own messages are dropped
    try:
        got: list[Migrant] = []
        deadline = time.monotonic() + TIMEOUT_S
        serial = 0
        while not got and time.monotonic() < deadline:  # PUB/SUB: the first sends may be lost
            a.publish(Migrant(0, serial, "(success)", 1, 0.5, 0.0, 3))
            serial += 1
            time.sleep(0.02)
            got = b.receive()
        assert got and got[0].source_island == 0 and got[0].generation == 3
        assert a.receive() == []  # its own broadcasts never come back
        a.pub.send_string("not json")  # a malformed message is counted and skipped
        deadline = time.monotonic() + TIMEOUT_S
        while b.bad_messages == 0 and time.monotonic() < deadline:
            time.sleep(0.02)
            b.receive()
        assert b.bad_messages == 1
        with pytest.raises(TransportError, match="cannot bind"):
            ZmqTransport(a.bound_endpoint, [], island=2)
    finally:
        a.close()
        b.close()


def test_hub_bridge_joins_local_islands_to_a_remote_one():
    hub = InProcessHub()
    local = [InProcessTransport(hub, i) for i in (0, 1)]
    remote = ZmqTransport("tcp://127.0.0.1:*", [], island=2)
    bridge = HubBridge(hub, ZmqTransport("tcp://127.0.0.1:*", [remote.bound_endpoint], island=-1))
    remote.connect(bridge.transport.bound_endpoint)  # type: ignore[attr-defined]
    try:
        heard_remote: list[Migrant] = []
        heard_local: list[list[Migrant]] = [[], []]
        deadline = time.monotonic() + TIMEOUT_S
        generation = 0
        while time.monotonic() < deadline and not (
                {m.source_island for m in heard_remote} == {0, 1}
                and all(any(m.source_island == 2 for m in h) for h in heard_local)):
            for i, t in enumerate(local):
                t.publish(Migrant(i, make_id(i, i), "(success)", 1, 0.0, 0.0, generation))
            remote.publish(Migrant(2, make_id(2, 2), "(failure)", 1, 0.0, 0.0, generation))
            bridge.pump()
            for i, t in enumerate(local):
                heard_local[i].extend(t.receive())
            heard_remote.extend(remote.receive())
            generation += 1
            time.sleep(0.02)
        assert {m.source_island for m in heard_remote} == {0, 1}  # no echo of its own
        for i in (0, 1):
            assert {m.source_island for m in heard_local[i]} == {1 - i, 2}
    finally:
        bridge.close()
        remote.close()


@pytest.mark.parametrize("text, expected", [("127.0.0.1:5701", "tcp://127.0.0.1:5701"),
                                            ("tcp://*:5701", "tcp://*:5701"),
                                            ("host.example:9", "tcp://host.example:9")])
def test_endpoint(text, expected):
    assert endpoint(text) == expected


@pytest.mark.parametrize("bad", ["5701", "host:", ":5701", "host:port", "127.0.0.1:99999", "tcp://127.0.0.1:99999",
                                 "tcp://host", "tcp://:5701"])
def test_bad_endpoint(bad):
    with pytest.raises(TransportError, match="bad address"):
        endpoint(bad)


@pytest.mark.parametrize("forger_keys", ["other", "none"])
def test_with_swarm_keys_only_key_holders_are_heard(tmp_path, forger_keys):
    """A listener with the swarm's keys hears a peer that holds them and never a forger at
    another listed address, with other keys or none; the legitimate peer's messages are the
    clock that says the forger had every chance."""
    make_keys(tmp_path / "swarm")
    keys = load_keys(tmp_path / "swarm")
    other = None
    if forger_keys == "other":
        make_keys(tmp_path / "other")
        other = load_keys(tmp_path / "other")
    peer = ZmqTransport("tcp://127.0.0.1:*", [], island=1, keys=keys)
    forger = ZmqTransport("tcp://127.0.0.1:*", [], island=2, keys=other)
    listener = ZmqTransport("tcp://127.0.0.1:*", [peer.bound_endpoint, forger.bound_endpoint], island=0,
                            keys=keys)
    try:
        heard: list[Migrant] = []
        deadline = time.monotonic() + TIMEOUT_S
        serial = 0
        while sum(m.source_island == 1 for m in heard) < 20:
            assert time.monotonic() < deadline, "the key holder was never heard"
            peer.publish(Migrant(1, make_id(1, serial), "success", 1, 0.1, 0.0, 0))
            forger.publish(Migrant(2, make_id(2, serial), "(invert success)", 1, 0.9, 0.0, 0))
            serial += 1
            time.sleep(0.01)
            heard += listener.receive()
        assert {m.source_island for m in heard} == {1}
    finally:
        for t in (peer, forger, listener):
            t.close()


def test_swarm_keys_are_made_once_and_bad_ones_are_clear_errors(tmp_path):
    secret = make_keys(tmp_path / "k")
    assert secret.stat().st_mode & 0o077 == 0  # private to its owner
    keys = load_keys(tmp_path / "k")
    assert len(keys.public) == len(keys.secret) == 40
    with pytest.raises(TransportError, match="already holds swarm keys"):
        make_keys(tmp_path / "k")
    assert load_keys(tmp_path / "k") == keys  # not replaced
    with pytest.raises(TransportError, match="no swarm keys here"):
        load_keys(tmp_path / "missing")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "swarm.key_secret").write_text("not a certificate\n")
    (tmp_path / "bad" / "swarm.key_secret").chmod(0o600)
    with pytest.raises(TransportError, match="swarm.key_secret"):
        load_keys(tmp_path / "bad")
    make_keys(tmp_path / "k2")  # a secret file holding one pair's public key and another's secret
    mine = (tmp_path / "k" / "swarm.key_secret").read_text().splitlines()
    theirs = (tmp_path / "k2" / "swarm.key_secret").read_text().splitlines()
    their_secret = next(x for x in theirs if "secret-key" in x)
    mixed = [their_secret if "secret-key" in line else line for line in mine]
    (tmp_path / "mixed").mkdir()
    (tmp_path / "mixed" / "swarm.key_secret").write_text("\n".join(mixed) + "\n")
    (tmp_path / "mixed" / "swarm.key_secret").chmod(0o600)
    with pytest.raises(TransportError, match="a pair mixed from two"):
        load_keys(tmp_path / "mixed")
    (tmp_path / "k" / "swarm.key_secret").chmod(0o644)  # copied without its permissions
    with pytest.raises(TransportError, match="readable by others; chmod 600"):
        load_keys(tmp_path / "k")
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("x")
    with pytest.raises(TransportError, match="cannot write swarm keys"):
        make_keys(not_a_folder)


def test_an_open_link_is_announced_and_keys_need_a_network(tmp_path, capsys):
    from btlang.cli.evolution_options import open_transport
    from btlang.cli.main import main

    transport = open_transport({"bind": "tcp://127.0.0.1:*", "peers": []}, 0, "island")
    transport.close()
    assert "is open: anyone who can reach it" in capsys.readouterr().err
    make_keys(tmp_path / "k")
    network = {"bind": "tcp://127.0.0.1:*", "peers": [], "keys": str(tmp_path / "k")}
    transport = open_transport(network, 0, "island")
    transport.close()
    assert capsys.readouterr().err == ""
    assert main(["evolve", "--keys", str(tmp_path / "k"), "--out", str(tmp_path / "run")]) == 2
    assert "--keys is for networked runs" in capsys.readouterr().err
    assert main(["keys", str(tmp_path / "k")]) == 1
    assert "already holds swarm keys" in capsys.readouterr().err


if __name__ == "__main__":
    island_arg, incarnation_arg, ports_arg, log_arg, stop_arg = sys.argv[1:6]
    peer(int(island_arg), int(incarnation_arg), [int(p) for p in ports_arg.split(",")], log_arg, stop_arg)
