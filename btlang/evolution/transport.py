"""Migration transports: how islands broadcast their fittest individual (spec section 5).

Pipeline stage: after every generation an island ``publish``es a ``Migrant`` and
``receive``s (without blocking) everything heard from the other islands since its
last call. Two implementations of the ``Transport`` protocol:

- ``InProcessHub`` + ``InProcessTransport``: islands in one process; delivery in
  publish order, so a seeded run is reproducible.
- ``HubBridge``: joins a hub's islands to islands elsewhere through a ``ZmqTransport``.
- ``ZmqTransport``: islands in separate processes or hosts over ZeroMQ PUB/SUB.
  Each island binds one PUB socket and connects a SUB socket to every peer. It is
  asynchronous and decentralised: no handshake, no broker; ZeroMQ reconnects by
  itself, so a peer may join late, stop or restart (messages sent while a link is
  down are lost, as broadcasts over radio would be). Messages are JSON ``Migrant``s.
"""

from __future__ import annotations

import json
import math
import uuid
from collections import deque
from dataclasses import asdict, dataclass
from typing import Any, Protocol

from btlang.errors import BtlangError

MESSAGE_KIND = "btlang.migrant"
MESSAGE_VERSION = 1
ZMQ_HIGH_WATER_MARK = 1000  # messages queued per socket before ZeroMQ drops (PUB) or blocks
ZMQ_RECONNECT_IVL_MS = 100  # first retry after a peer vanishes
ZMQ_RECONNECT_IVL_MAX_MS = 2000  # back-off ceiling for a peer that stays away


class TransportError(BtlangError):
    """A bad address, a port in use, or a malformed migrant message."""


@dataclass(frozen=True)
class Migrant:
    """One island's broadcast fittest individual, as it travels between islands."""

    source_island: int
    id: int
    tree_text: str
    n_evals: int
    mean: float
    var: float
    generation: int

    def to_json(self, sender: str | None = None) -> str:
        """The message; ``sender`` (optional, ignored by ``from_json``) tags the transport
        that sent it, so that it can drop its own broadcasts when they come back."""
        body: dict[str, Any] = {"kind": MESSAGE_KIND, "v": MESSAGE_VERSION, **asdict(self)}
        if sender is not None:
            body["sender"] = sender
        for name in ("mean", "var"):  # JSON has no NaN/inf
            if not math.isfinite(body[name]):
                body[name] = None
        return json.dumps(body, sort_keys=True)

    @classmethod
    def from_json(cls, text: str | bytes) -> Migrant:
        try:
            body = json.loads(text)
            if not isinstance(body, dict) or body.get("kind") != MESSAGE_KIND:
                raise ValueError("not a btlang migrant")
            if type(body.get("v")) is not int or body["v"] != MESSAGE_VERSION:  # true == 1 in Python
                raise ValueError(f"message version {body.get('v')}, expected {MESSAGE_VERSION}")

            def real(x: Any) -> float:
                return math.nan if x is None else float(x)

            return cls(
                source_island=int(body["source_island"]),
                id=int(body["id"]),
                tree_text=str(body["tree_text"]),
                n_evals=int(body["n_evals"]),
                mean=real(body["mean"]),
                var=real(body["var"]),
                generation=int(body["generation"]),
            )
        except (ValueError, KeyError, TypeError, UnicodeDecodeError) as e:
            raise TransportError(f"malformed migrant message: {e}") from None

    @classmethod
    def of(cls, individual: Any, island: int, generation: int) -> Migrant:
        """The migrant for an Individual (id, tree, n_evals, mean, var) of ``island``."""
        from btlang.evolution.individual import tree_text

        tree = individual.tree
        return cls(
            source_island=int(island),
            id=int(individual.id),
            tree_text=tree if isinstance(tree, str) else tree_text(tree),
            n_evals=int(individual.n_evals),
            mean=float(individual.mean),
            var=float(individual.var),
            generation=int(generation),
        )


class Transport(Protocol):
    island: int

    def publish(self, migrant: Migrant) -> None: ...

    def receive(self) -> list[Migrant]: ...

    def close(self) -> None: ...


# ---- in-process ----------------------------------------------------------------------------


class InProcessHub:
    """The shared medium of islands in one process: every published migrant goes to every
    other registered island's inbox, in publish order."""

    def __init__(self) -> None:
        self._inboxes: dict[int, deque[Migrant]] = {}

    def register(self, island: int) -> deque[Migrant]:
        if island in self._inboxes:
            raise TransportError(f"island {island} is already on this hub")
        box: deque[Migrant] = deque()
        self._inboxes[island] = box
        return box

    def unregister(self, island: int) -> None:
        self._inboxes.pop(island, None)

    def broadcast(self, migrant: Migrant) -> None:
        for island in sorted(self._inboxes):
            if island != migrant.source_island:
                self._inboxes[island].append(migrant)

    @property
    def islands(self) -> list[int]:
        return sorted(self._inboxes)


class InProcessTransport:
    """One island's end of an ``InProcessHub``."""

    def __init__(self, hub: InProcessHub, island: int):
        self.hub = hub
        self.island = int(island)
        self._inbox = hub.register(self.island)
        self._closed = False

    def publish(self, migrant: Migrant) -> None:
        if self._closed:
            raise TransportError(f"island {self.island}: transport is closed")
        self.hub.broadcast(migrant)

    def receive(self) -> list[Migrant]:
        out = list(self._inbox)
        self._inbox.clear()
        return out

    def close(self) -> None:
        if not self._closed:
            self.hub.unregister(self.island)
            self._closed = True


class HubBridge:
    """Joins the islands of an ``InProcessHub`` to islands elsewhere through another
    transport (a ``ZmqTransport``): what the local islands broadcast goes out, what remote
    islands broadcast is delivered to every local island. Call ``pump()`` once per
    generation, after the local islands publish and before they receive."""

    def __init__(self, hub: InProcessHub, transport: Transport, bridge_id: int = -1):
        self.hub = hub
        self.transport = transport
        self.bridge_id = bridge_id  # the bridge's own slot on the hub: never a real island
        self._inbox = hub.register(bridge_id)
        self.clashes: set[int] = set()  # local island numbers that another process also uses

    def pump(self) -> tuple[int, int]:
        """(sent, delivered): local broadcasts published, remote migrants handed to the hub.
        A remote migrant from a local island number is dropped and the number recorded in
        ``clashes``: another process uses the same island numbers (a ``ZmqTransport`` never
        returns this process's own broadcasts, even when its peer list names itself)."""
        local = set(self.hub.islands) - {self.bridge_id}
        outgoing = [m for m in self._inbox if m.source_island in local]  # never echo remote ones
        self._inbox.clear()
        for m in outgoing:
            self.transport.publish(m)
        delivered = 0
        for m in self.transport.receive():
            if m.source_island not in local:
                self.hub.broadcast(m)
                delivered += 1
            else:
                self.clashes.add(m.source_island)
        self._inbox.clear()  # what was just delivered came from the network
        return len(outgoing), delivered

    def close(self) -> None:
        self.hub.unregister(self.bridge_id)
        self.transport.close()


# ---- ZeroMQ --------------------------------------------------------------------------------


def endpoint(address: str) -> str:
    """A ZeroMQ endpoint from ``tcp://HOST:PORT``, ``HOST:PORT`` or ``ipc://PATH``."""
    address = address.strip()
    if "://" in address:
        return address
    host, sep, port = address.rpartition(":")
    if not sep or not host or not (port.isdigit() or port == "*"):
        raise TransportError(f"bad address {address!r}: expected HOST:PORT or tcp://HOST:PORT")
    return f"tcp://{host}:{port}"


class ZmqTransport:
    """One island's ZeroMQ end: a bound PUB socket and a SUB socket connected to peers.

    ``bind``: e.g. ``tcp://*:5701`` or ``127.0.0.1:5701`` (``tcp://127.0.0.1:*`` picks a free
    port; see ``bound_endpoint``). ``peers``: the other islands' bind addresses (a host, not
    ``*``). Messages from this island itself, and this transport's own broadcasts (tagged
    with its random ``sender`` token), are dropped, so a shared peer list may include it.
    """

    def __init__(self, bind: str, peers: list[str], island: int):
        import zmq

        self._zmq = zmq
        self.island = int(island)
        self.sender = uuid.uuid4().hex  # tags this transport's messages (echo detection)
        self.context: zmq.Context = zmq.Context.instance()
        self.bad_messages = 0
        self.pub = self.context.socket(zmq.PUB)
        self.sub = self.context.socket(zmq.SUB)
        for sock in (self.pub, self.sub):
            sock.setsockopt(zmq.LINGER, 0)
            sock.setsockopt(zmq.RECONNECT_IVL, ZMQ_RECONNECT_IVL_MS)
            sock.setsockopt(zmq.RECONNECT_IVL_MAX, ZMQ_RECONNECT_IVL_MAX_MS)
        self.pub.setsockopt(zmq.SNDHWM, ZMQ_HIGH_WATER_MARK)
        self.sub.setsockopt(zmq.RCVHWM, ZMQ_HIGH_WATER_MARK)
        self.sub.setsockopt(zmq.SUBSCRIBE, b"")
        try:
            self.pub.bind(endpoint(bind))
        except zmq.ZMQError as e:
            self.close()
            raise TransportError(f"cannot bind {bind}: {e}") from None
        self.bound_endpoint: str = self.pub.getsockopt(zmq.LAST_ENDPOINT).decode()
        self.peers: list[str] = []
        for peer in peers:
            self.connect(peer)

    def connect(self, peer: str) -> None:
        """Listen to one more peer (ZeroMQ keeps retrying until it is up)."""
        ep = endpoint(peer)
        try:
            self.sub.connect(ep)
        except self._zmq.ZMQError as e:
            raise TransportError(f"cannot connect to peer {peer}: {e}") from None
        self.peers.append(ep)

    def publish(self, migrant: Migrant) -> None:
        try:
            self.pub.send_string(migrant.to_json(self.sender), flags=self._zmq.NOBLOCK)
        except self._zmq.Again:
            pass  # high-water mark reached: drop, as a lossy broadcast does

    def receive(self) -> list[Migrant]:
        out: list[Migrant] = []
        while True:
            try:
                data = self.sub.recv(flags=self._zmq.NOBLOCK)
            except self._zmq.Again:
                return out
            try:
                migrant = Migrant.from_json(data)
                echo = json.loads(data).get("sender") == self.sender
            except TransportError:
                self.bad_messages += 1
                continue
            if migrant.source_island != self.island and not echo:
                out.append(migrant)

    def close(self) -> None:
        for sock in (getattr(self, "pub", None), getattr(self, "sub", None)):
            if sock is not None and not sock.closed:
                sock.close(linger=0)
