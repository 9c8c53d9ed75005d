"""A networked run's settings and its ZeroMQ link (``btc evolve --bind``, ``btc island``,
``btlang.evolve(..., network=)``, ``btlang.island``; docs/evolution.md, "Islands on several machines").

``Network`` is the typed form of what the command line's ``--bind/--peer/--pace/--keys`` give and
a run's checkpoint keeps (``settings()``: the dict ``btlang.evolution.run.Evolution`` holds);
``open_link`` opens the transport those settings describe, authenticated with the swarm's keys
when they are named, and says through ``warn`` when the link is open to anyone.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from btlang.errors import UsageError, shown

if TYPE_CHECKING:
    from btlang.evolution.transport import ZmqTransport

OPEN_LINK = ("the link on {where} is open: anyone who can reach it or a peer's address can send "
             "migrants (make keys with btc keys DIR, then give --keys DIR on every machine)")


@dataclass(frozen=True)
class Network:
    """How a run's islands exchange migrants with islands in other processes or machines.

    ``bind``: the address this process publishes on (``tcp://*:5701``, ``127.0.0.1:5701``, or a
    free port with ``tcp://127.0.0.1:*``); ``peers``: the other processes' bind addresses;
    ``pace``: at least this many wall seconds per generation, listening for migrants (the paper's
    robots took 12.2 s; 0: no pacing); ``keys``: the folder of the swarm's CURVE keys
    (``btlang.make_keys``), so that only their holders can send migrants (None: an open link).
    A bad address or pace is a ``UsageError``."""

    bind: str
    peers: tuple[str, ...] = ()
    pace: float = 0.0
    keys: str | None = None

    def __post_init__(self) -> None:
        from btlang.evolution.transport import TransportError, endpoint

        if not isinstance(self.bind, str) or not self.bind.strip():
            raise UsageError(f"bind must be an address such as tcp://*:5701, got {self.bind!r}")
        peers = (self.peers,) if isinstance(self.peers, str) else self.peers
        if not isinstance(peers, (tuple, list)) or not all(isinstance(p, str) for p in peers):
            raise UsageError(f"peers must be addresses such as hostb:5701, got {self.peers!r}")
        object.__setattr__(self, "peers", tuple(peers))
        if type(self.pace) not in (int, float) or not math.isfinite(self.pace) or self.pace < 0:
            raise UsageError(f"pace must be 0 or more seconds, got {self.pace!r}")
        object.__setattr__(self, "pace", float(self.pace))
        if self.keys is not None and not isinstance(self.keys, str):
            object.__setattr__(self, "keys", _text_path(self.keys))
        try:
            for address in (self.bind, *self.peers):
                endpoint(address)
        except TransportError as e:
            raise UsageError(str(e)) from None

    def settings(self) -> dict:
        """The settings as a run's store and checkpoint keep them."""
        return {"bind": self.bind, "peers": list(self.peers), "pace": self.pace, "keys": self.keys}

    @staticmethod
    def of(settings: dict) -> Network:
        """The ``Network`` of kept ``settings`` (``settings()``'s form)."""
        peers = tuple(settings.get("peers") or ())
        return Network(settings["bind"], peers, float(settings.get("pace") or 0.0), settings.get("keys"))


def _text_path(value: object) -> str:
    import os

    if isinstance(value, os.PathLike):
        return os.fspath(value)  # type: ignore[return-value]
    raise UsageError(f"keys must be the folder of the swarm's keys, got {value!r}")


def open_link(settings: dict, island: int, warn: Callable[[str], None]) -> ZmqTransport:
    """The ZeroMQ transport of a networked run with these ``settings`` (island -1: a bridge for
    several islands): authenticated with the swarm's keys when ``settings["keys"]`` names them;
    else open, and ``warn`` is told so."""
    from btlang.evolution.transport import ZmqTransport, load_keys

    keys = load_keys(settings["keys"]) if settings.get("keys") else None
    transport = ZmqTransport(settings["bind"], settings["peers"], island, keys=keys)
    if keys is None:
        warn(OPEN_LINK.format(where=shown(transport.bound_endpoint)))
    return transport
