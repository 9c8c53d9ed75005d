"""Starting and continuing a run with its evaluator and its link (``btlang.evolve``, ``resume``
and ``island``; docs/api.md).

A run's simulations go to the in-process simulator or to Ray actors (``engine``: ``{"name":
"ray", "address", "actors"}``, as ``btc evolve --engine ray`` keeps it in the store), and a
networked run's islands exchange migrants over ZeroMQ (``network``: ``Network.settings()``, kept
in the checkpoint). ``start`` makes a new run directory, ``resume`` opens a checkpointed one with
its saved engine and network (or new ones); either way the link is opened before the simulator
compiles, so migrants queue meanwhile, and everything opened is closed again if the start fails.
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from btlang.evolution.episode import Fitness, same_fitness
from btlang.evolution.network import open_link

if TYPE_CHECKING:
    from btlang.evolution.run import Evaluate, Evolution
    from btlang.evolution.store import RunStore
    from btlang.evolution.transport import ZmqTransport


def ray_settings(address: str | None, actors: int | None, islands: int) -> dict:
    """The engine settings of a run on Ray (``actors``: 1..``islands``, default one per island
    up to the cluster's CPUs)."""
    if actors is not None and (type(actors) is not int or not 1 <= actors <= islands):
        raise BtlangError(f"actors must be 1..{islands} (the islands), got {actors!r}")
    return {"name": "ray", "address": address, "actors": actors}


def evaluator(config: EAConfig, engine: dict | None, fitness: Fitness | None) -> Evaluate:
    """The run's simulations: Ray actors for ``engine`` (``ray_settings``), else this process's
    simulator; ``fitness`` replaces f_evo in either (None: the paper's)."""
    if engine is None:
        from btlang.evolution.run import default_evaluator

        return default_evaluator(config, fitness)
    from btlang.evolution.ray_engine import RayEvaluator

    # RayEvaluator's connect() checks that a cluster answers at the address
    return RayEvaluator(config, engine.get("address"), engine.get("actors"), fitness)


def _link(network: dict | None, warn: Callable[[str], None]) -> ZmqTransport | None:
    return None if network is None else open_link(network, -1, warn)


def _host(link: ZmqTransport | None) -> str | None:
    return None if link is None else f"{socket.gethostname()} {link.bound_endpoint}"


def start(config: EAConfig, out: Path, *, fitness: Fitness | None = None, named: str | None = None,
          engine: dict | None = None, network: dict | None = None, extra: dict | None = None,
          warn: Callable[[str], None] = lambda message: None) -> tuple[Evolution, RunStore]:
    """A new run of ``config`` in ``out`` (a BtlangError if it holds one), its store recording the
    settings with ``extra``, the ``engine``, the ``network`` and the fitness's name ``named``."""
    from btlang.evolution.experiment import clear_unbegun, never_began
    from btlang.evolution.run import CHECKPOINT, Evolution
    from btlang.evolution.store import DB_NAME, RunStore

    if (out / DB_NAME).exists() and never_began(out):
        clear_unbegun(out)  # a start that failed or was killed before its first checkpoint: again in place
    if (out / CHECKPOINT).exists() or (out / DB_NAME).exists():
        raise BtlangError(f"{out}: already holds a run (open it with btlang.open_run, continue it with "
                          f"btlang.resume, or evolve into another directory)")
    settings = dict(config.to_dict(), **(extra or {}))
    for key, value in (("network", network), ("engine", engine), ("fitness", named)):
        if value is not None:
            settings[key] = value
    link = _link(network, warn)
    evaluate = None
    store = None
    try:
        store = RunStore.create(out, settings)
        evaluate = evaluator(config, engine, fitness)
        evo = Evolution.new(config, evaluate, out_dir=out, store=store, link=link, network=network,
                            host=_host(link))
    except BaseException:
        _close(link, evaluate, store, "failed")
        raise
    return evo, store


def resume(out: Path, *, fitness: Fitness | None = None, network: dict | None = None,
           address: str | None = None, actors: int | None = None, generations: int | None = None,
           minutes: float | None = None, warn: Callable[[str], None] = lambda message: None
           ) -> tuple[Evolution, RunStore, str | None]:
    """The run checkpointed in ``out``, continued with its own fitness (``fitness`` must be that
    function again), engine (``address``/``actors`` may move a Ray run) and network (``network``
    replaces the saved settings); also the store's name of its fitness."""
    from btlang.evolution.run import Evolution, saved_network
    from btlang.evolution.store import RunStore

    network = network or saved_network(out)
    store = RunStore.open(out)
    link = None
    evaluate = None
    try:
        named = same_fitness(store.config.get("fitness"), fitness, out, "continue")
        config = EAConfig.from_dict(store.config)
        engine = store.config.get("engine")
        if engine is not None:
            if not isinstance(engine, dict) or engine.get("name") != "ray":
                raise BtlangError(f"{out}: damaged run store: engine {str(engine)[:60]}")
            engine = ray_settings(address or engine.get("address"),
                                  actors if actors is not None else engine.get("actors"), config.islands)
        elif address is not None or actors is not None:
            raise BtlangError(f"{out}: runs in this process (made without engine='ray'); it resumes so")
        link = _link(network, warn)
        evaluate = evaluator(config, engine, fitness)
        evo = Evolution.resume(out, evaluate, store=store, generations=generations, minutes=minutes,
                               link=link, network=network)
    except BaseException:
        _close(link, evaluate, store, None)
        raise
    return evo, store, named


def _close(link: ZmqTransport | None, evaluate: object, store: RunStore | None, status: str | None) -> None:
    if link is not None:
        link.close()
    close = getattr(evaluate, "close", None)
    if close is not None:
        close()
    if store is not None:
        store.close(status)
