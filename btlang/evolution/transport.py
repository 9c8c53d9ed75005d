"""Migration transports: how islands broadcast their fittest individual (docs/evolution.md).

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
import os
import uuid
from collections import Counter, deque
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from btlang.errors import BtlangError
from btlang.evolution.config import MAX_ISLAND

if TYPE_CHECKING:
    from btlang.ast import Node

MESSAGE_KIND = "btlang.migrant"
MESSAGE_VERSION = 1
ZMQ_HIGH_WATER_MARK = 1000  # messages queued per socket before ZeroMQ drops (PUB) or blocks
ZMQ_RECONNECT_IVL_MS = 100  # first retry after a peer vanishes
ZMQ_RECONNECT_IVL_MAX_MS = 2000  # back-off ceiling for a peer that stays away


# What a migrant message may hold (checked on arrival, before anything touches a population).
MAX_MESSAGE_BYTES = 32 * 1024  # a 256-node tree prints in about 4 KB
MAX_ABS_FITNESS = 5.0  # |f_evo| stays below 3: f_raw about 1.5 at most, penalty 1, |derating| <= 1
MAX_VARIANCE = 100.0
MAX_EVALUATIONS = 10**6  # an elite member is evaluated once or a few times a generation
MAX_SOURCES = 256  # distinct source islands an island keeps migrants from (8 each: memory bounded)
MAX_RECEIVE = 4 * 1000  # messages read per receive(): a flooding peer cannot keep an island reading
REJECT_REASONS = ("too large", "malformed", "out of range", "bad tree", "not canonical", "too many sources")


class TransportError(BtlangError):
    """A bad address, a port in use, or a malformed migrant message."""


class MigrantRejected(TransportError):
    """A migrant message refused on arrival; ``reason`` is one of ``REJECT_REASONS`` (what
    the progress line and the run store count)."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


def _malformed(detail: str) -> MigrantRejected:
    return MigrantRejected("malformed", f"malformed migrant message: {detail}")


def _short(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 40 else text[:37] + "..."


def _integer(body: dict, name: str, lo: int, hi: int) -> int:
    x = body[name]
    if type(x) is not int:  # not bool, not 1.0
        raise _malformed(f"{name} must be an integer, found {_short(x)}")
    if not lo <= x <= hi:
        raise MigrantRejected("out of range", f"malformed migrant message: {name} = {_short(x)} "
                                              f"outside [{lo}, {hi}]")
    return x


def _real(body: dict, name: str, lo: float, hi: float) -> float:
    x = body[name]
    if type(x) not in (int, float):
        raise _malformed(f"{name} must be a number, found {_short(x)}")
    try:
        value = float(x)
    except OverflowError:
        value = math.inf
    if not (math.isfinite(value) and lo <= value <= hi):
        raise MigrantRejected("out of range", f"malformed migrant message: {name} = {_short(x)} "
                                              f"outside [{lo:g}, {hi:g}]")
    return value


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
        """The migrant of one message, every field checked for type and range; anything else
        is a ``MigrantRejected`` (its tree is checked on arrival at an island: ``checked_tree``)."""
        if len(text) > MAX_MESSAGE_BYTES:
            raise MigrantRejected("too large", f"malformed migrant message: {len(text)} bytes, "
                                               f"at most {MAX_MESSAGE_BYTES}")
        try:
            body = json.loads(text)
        except (ValueError, UnicodeDecodeError, RecursionError) as e:
            raise _malformed(str(e).splitlines()[0] if str(e) else type(e).__name__) from None
        if not isinstance(body, dict) or body.get("kind") != MESSAGE_KIND:
            raise _malformed("not a btlang migrant")
        if type(body.get("v")) is not int or body["v"] != MESSAGE_VERSION:  # true == 1 in Python
            raise _malformed(f"message version {_short(body.get('v'))}, expected {MESSAGE_VERSION}")
        try:
            tree = body["tree_text"]
            if type(tree) is not str:
                raise _malformed(f"tree_text must be a string, found {_short(tree)}")
            source = _integer(body, "source_island", 0, MAX_ISLAND)
            ident = _integer(body, "id", 0, 2**63 - 1)
            if ident // 10**9 != source:  # btlang.evolution.individual.make_id: island * 10**9 + serial
                raise MigrantRejected("out of range", f"malformed migrant message: id {ident} is not an id "
                                                      f"of island {source}")
            return cls(
                source_island=source,
                id=ident,
                tree_text=tree,
                n_evals=_integer(body, "n_evals", 1, MAX_EVALUATIONS),
                mean=_real(body, "mean", -MAX_ABS_FITNESS, MAX_ABS_FITNESS),
                var=_real(body, "var", 0.0, MAX_VARIANCE),
                generation=_integer(body, "generation", 0, 2**31 - 1),
            )
        except KeyError as e:
            raise _malformed(f"no field {e}") from None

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


def checked_tree(migrant: Migrant, size_limit: int) -> Node:
    """The evolved tree a migrant carries, or a ``MigrantRejected``: it must parse, be written
    in the canonical one-line form that islands broadcast (so no defines, and the duplicate
    check sees every tree once), and be a valid evolved tree within ``size_limit`` nodes."""
    from btlang.evolution.individual import parse_tree_text, tree_text
    from btlang.gp.validate import check_tree

    try:
        tree = parse_tree_text(migrant.tree_text, "<migrant>")
    except BtlangError as e:
        raise MigrantRejected("bad tree", f"rejected migrant tree: {str(e).splitlines()[0]}") from None
    if tree_text(tree) != migrant.tree_text:
        raise MigrantRejected("not canonical", "rejected migrant tree: not in the canonical one-line form")
    problems = check_tree(tree, size_limit)
    if problems:
        raise MigrantRejected("bad tree", f"rejected migrant tree: {problems[0]}")
    return tree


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


KEY_NAME = "swarm"  # btc keys DIR writes DIR/swarm.key (public) and DIR/swarm.key_secret


@dataclass(frozen=True)
class SwarmKeys:
    """The swarm's CURVE key pair (Z85 text, as ZeroMQ takes it). Every island publishes as
    a CURVE server with it and listens only to servers that hold it, so a process without the
    secret key can neither send a migrant nor pass itself off as a peer."""

    public: bytes
    secret: bytes


def make_keys(directory: str | os.PathLike[str]) -> Path:
    """A new swarm key pair in ``directory`` (created if needed); the secret file is private to
    its owner. Refuses to replace an existing pair. Returns the secret file's path."""
    import zmq.auth

    folder = Path(directory)
    secret = folder / f"{KEY_NAME}.key_secret"
    if secret.exists() or (folder / f"{KEY_NAME}.key").exists():
        raise TransportError(f"{folder}: already holds swarm keys; refusing to replace them")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        zmq.auth.create_certificates(str(folder), KEY_NAME)
        os.chmod(secret, 0o600)
    except OSError as e:
        raise TransportError(f"{folder}: cannot write swarm keys: {e.strerror or e}") from None
    return secret


def load_keys(directory: str | os.PathLike[str]) -> SwarmKeys:
    """The key pair ``make_keys`` wrote in ``directory``, or a TransportError saying what is wrong."""
    import zmq.auth

    secret = Path(directory) / f"{KEY_NAME}.key_secret"
    if not secret.is_file():
        raise TransportError(f"{directory}: no swarm keys here (expected {secret}; make them with "
                             f"btc keys {directory})")
    if os.name == "posix" and secret.stat().st_mode & 0o077:
        raise TransportError(f"{secret}: the secret key is readable by others; chmod 600 {secret}")
    try:
        public, private = zmq.auth.load_certificate(str(secret))
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise TransportError(f"{secret}: unreadable swarm keys: {e}") from None
    if not public or not private or len(public) != 40 or len(private) != 40:
        raise TransportError(f"{secret}: not a CURVE key pair (expected 40-character Z85 keys)")
    try:
        matches = zmq.curve_public(private) == public
    except (ValueError, zmq.ZMQError):
        matches = False
    if not matches:
        raise TransportError(f"{secret}: its public key is not the secret key's (a pair mixed from two)")
    return SwarmKeys(public, private)


def endpoint(address: str) -> str:
    """A ZeroMQ endpoint from ``tcp://HOST:PORT``, ``HOST:PORT`` or ``ipc://PATH``."""
    address = address.strip()
    scheme, sep, rest = address.partition("://")
    if sep and scheme != "tcp":
        return address  # ipc://PATH and the like: ZeroMQ checks them
    host, colon, port = (rest if sep else address).rpartition(":")
    if not colon or not host or not (port == "*" or (port.isdigit() and int(port) <= 65535)):
        raise TransportError(f"bad address {address!r}: expected HOST:PORT or tcp://HOST:PORT "
                             "with a port of 0..65535 (or *)")
    return f"tcp://{host}:{port}"


class ZmqTransport:
    """One island's ZeroMQ end: a bound PUB socket and a SUB socket connected to peers.

    ``bind``: e.g. ``tcp://*:5701`` or ``127.0.0.1:5701`` (``tcp://127.0.0.1:*`` picks a free
    port; see ``bound_endpoint``). ``peers``: the other islands' bind addresses (a host, not
    ``*``). Messages from this island itself, and this transport's own broadcasts (tagged
    with its random ``sender`` token), are dropped, so a shared peer list may include it.
    """

    def __init__(self, bind: str, peers: list[str], island: int, keys: SwarmKeys | None = None):
        import zmq

        self._zmq = zmq
        self.island = int(island)
        self.sender = uuid.uuid4().hex  # tags this transport's messages (echo detection)
        self.context: zmq.Context = zmq.Context.instance()
        self.rejected: Counter[str] = Counter()  # messages refused, by MigrantRejected.reason
        self.pub = self.context.socket(zmq.PUB)
        self.sub = self.context.socket(zmq.SUB)
        for sock in (self.pub, self.sub):
            sock.setsockopt(zmq.LINGER, 0)
            sock.setsockopt(zmq.RECONNECT_IVL, ZMQ_RECONNECT_IVL_MS)
            sock.setsockopt(zmq.RECONNECT_IVL_MAX, ZMQ_RECONNECT_IVL_MAX_MS)
        self.pub.setsockopt(zmq.SNDHWM, ZMQ_HIGH_WATER_MARK)
        self.sub.setsockopt(zmq.RCVHWM, ZMQ_HIGH_WATER_MARK)
        self.sub.setsockopt(zmq.SUBSCRIBE, b"")
        self.keys = keys
        if keys is not None:  # set before bind and connect: CURVE is negotiated per connection
            self.pub.curve_secretkey = keys.secret
            self.pub.curve_publickey = keys.public
            self.pub.curve_server = True
            self.sub.curve_serverkey = keys.public  # hear only servers that hold the swarm's secret
            self.sub.curve_secretkey = keys.secret
            self.sub.curve_publickey = keys.public
        try:
            self.pub.bind(endpoint(bind))
        except zmq.ZMQError as e:
            self.close()
            raise TransportError(f"cannot bind {bind}: {e}") from None
        self.bound_endpoint: str = self.pub.getsockopt(zmq.LAST_ENDPOINT).decode()
        self.peers: list[str] = []
        for peer in peers:
            self.connect(peer)

    @property
    def bad_messages(self) -> int:
        """Messages refused so far (``rejected`` says why)."""
        return sum(self.rejected.values())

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
        for _ in range(MAX_RECEIVE):  # the rest waits for the next call (ZeroMQ queues it)
            try:
                data = self.sub.recv(flags=self._zmq.NOBLOCK)
            except self._zmq.Again:
                return out
            try:
                migrant = Migrant.from_json(data)
                echo = json.loads(data).get("sender") == self.sender
            except MigrantRejected as e:
                self.rejected[e.reason] += 1
                continue
            if migrant.source_island != self.island and not echo:
                out.append(migrant)
        return out

    def close(self) -> None:
        for sock in (getattr(self, "pub", None), getattr(self, "sub", None)):
            if sock is not None and not sock.closed:
                sock.close(linger=0)
