"""``btc island``: one island of the island model in this process, migrating over ZeroMQ.

Pipeline stage: distributed evolution (docs/evolution.md). Start one ``btc island`` per
machine or core, each with its own ``--island`` number, binding its own address and
naming the others as peers; every island evolves on its own, publishes its fittest after
every generation and takes in what it heard (asynchronous, decentralised, no broker; a
peer may join late, stop or restart). Each island writes its own run store and
checkpoint, ``DIR/island-I/run.sqlite`` and ``DIR/island-I/checkpoint.json``, and at the
end ``DIR/island-I/best.bt`` and ``best.reduced.bt``. ``btc runs show DIR`` reads all
islands' stores together; ``btc island --resume DIR --island I`` continues one island.

    btc island --island 0 --bind tcp://*:5701 --peer hostb:5701 hostc:5701 --out runs/net
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from btlang.ast import Node
from btlang.cli.evolution_options import (
    RACE_NOTE,
    add_keys_option,
    add_population_options,
    base_config,
    flag_values,
    hostname,
    network_settings,
    open_transport,
    population_overrides,
    refuse_changes_on_resume,
    run_until_stopped,
)
from btlang.errors import BtlangError, UsageError
from btlang.evolution import run as evolution_run
from btlang.evolution.config import EAConfig
from btlang.evolution.run import CHECKPOINT, Evolution, GenerationSummary, saved_network, upgraded_checkpoint

if TYPE_CHECKING:
    from btlang.evolution.store import RunStore



def island_dir(out: Path, island: int) -> Path:
    return out / f"island-{island}"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bind", metavar="ADDR", help="address this island publishes on, e.g. tcp://*:5701")
    p.add_argument("--peer", dest="peers", action="extend", nargs="+", default=[], metavar="ADDR",
                   help="the other islands' addresses, e.g. hostb:5701 (repeatable)")
    p.add_argument("--island", type=int, help="this island's number (default 0; unique among the peers)")
    add_population_options(p)
    p.add_argument("--pace", type=float, metavar="SECONDS",
                   help="spend at least this many wall seconds per generation, listening for migrants "
                        "(the paper's robots took 12.2 s; default: no pacing; kept for --resume)")
    add_keys_option(p)
    p.add_argument("--out", help="run directory shared by the islands (default runs/island-YYYYmmdd-HHMMSS); "
                                 "this island writes DIR/island-I/")
    p.add_argument("--resume", metavar="DIR",
                   help="continue this island from its checkpoint in DIR/island-I/")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def _config(args: argparse.Namespace, index: int) -> EAConfig:
    """One island numbered ``index`` of a networked model: the evolution of ``btc evolve
    --islands 1 --island-offset INDEX --no-real-swarm``."""
    overrides = population_overrides(args)  # reads --model: a bad file is bad input (exit 1)
    with flag_values():
        return base_config(args).with_overrides(islands=1, island_offset=index, real_swarm=False, **overrides)


def _progress_line(evo: Evolution, summary: GenerationSummary) -> str:
    island = evo.islands[0]
    heard = sum(len(q) for q in island.heard.values())
    return (f"island {island.index} gen {summary.generation + 1:>3}/{evo.config.total_generations}  "
            f"EA population mean {summary.population_mean:+.3f}  EA best {summary.best[0]:+.3f}  "
            f"migrants in {sum(summary.migrants_in)}  net in {summary.remote_in}  "
            f"heard {heard} from {len(island.heard)} islands  "
            f"{summary.sims_per_second:7.0f} sims/s  {summary.wall_seconds:5.1f}s"
            + (f"  rejected {summary.rejected} migrants" if summary.rejected else "")
            + (RACE_NOTE if summary.raced else ""))


def _checkpointed_island(state: object) -> int | None:
    """The island number of a one-island checkpoint (today's, or the earlier ``"kind": "island"``
    format), or None if ``state`` is not one."""
    state = upgraded_checkpoint(state)
    if not isinstance(state, dict):
        return None
    found = state.get("islands")
    islands: list = found if isinstance(found, list) else []
    if len(islands) != 1 or not isinstance(islands[0], dict) or type(islands[0].get("index")) is not int:
        return None
    return islands[0]["index"]


def _refuse_to_evaluate(trees: list[Node], scenarios: np.ndarray) -> np.ndarray:
    raise AssertionError("the checkpoint check evaluates nothing")


def _resume(args: argparse.Namespace, index: int) -> tuple[Evolution, RunStore, Path]:
    """A checkpointed island, checked whole before its port is bound and the simulator compiles."""
    from btlang.evolution.store import RunStore

    if args.out and Path(args.out) != Path(args.resume):
        raise UsageError("--resume DIR continues in DIR; do not give --out as well")
    refuse_changes_on_resume(args)
    if args.pace is not None and args.pace < 0:
        raise UsageError("--pace must be 0 or more seconds")
    directory = island_dir(Path(args.resume), index)
    path = directory / CHECKPOINT
    if not path.is_file():
        raise BtlangError(f"{directory}: no island checkpoint here (expected {path})")
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise BtlangError(f"{path}: unreadable checkpoint: {e}") from None
    found = _checkpointed_island(state)
    if found is None:
        raise BtlangError(f"{path}: not the checkpoint of one island (btc island)")
    if found != index:
        raise BtlangError(f"{directory}: checkpoint of island {found}, not {index}")
    saved = saved_network(directory)
    if saved is None:
        raise BtlangError(f"{path}: damaged checkpoint: no network settings")
    network = network_settings(args, saved)
    assert network is not None  # the saved settings have a bind address
    lengths = {"generations": args.generations, "minutes": args.minutes}
    checked = Evolution.resume(directory, _refuse_to_evaluate, **lengths)  # every value; nothing runs
    link = open_transport(network, -1, "island")  # before the simulator compiles: migrants queue
    store = None
    try:
        if not args.quiet:
            print(f"btc island: resuming island {index} of {directory.parent} at generation "
                  f"{checked.generation}/{checked.config.total_generations} on {link.bound_endpoint}, "
                  f"peers {' '.join(network['peers']) or '(none)'}")
            print("btc island: compiling the simulator (once per process) ...", flush=True)
        store = RunStore.open(directory)
        evo = Evolution.resume(directory, store=store, link=link, network=network, **lengths)
        store.set_status("running")
        store.add_island(index, f"{hostname()} {link.bound_endpoint}")  # where it runs now
    except BaseException:
        link.close()
        if store is not None:
            store.close(None)
        raise
    return evo, store, directory


def _start(args: argparse.Namespace, index: int) -> tuple[Evolution, RunStore, Path]:
    """A new island: the store is created only once the simulator has compiled, so a failed
    start leaves nothing behind."""
    from btlang.evolution.store import RunStore

    if not args.bind:
        raise UsageError("--bind ADDR is required (the address this island publishes on)")
    if index < 0:
        raise UsageError("--island must be 0 or more")
    if args.pace is not None and args.pace < 0:
        raise UsageError("--pace must be 0 or more seconds")
    if args.restart_every is not None and args.restart_every > 0:  # restarts take turns in a process
        raise UsageError("--restart-every takes turns among one process's islands; btc island runs one "
                         "(use btc evolve --islands N)")
    config = _config(args, index)
    out = Path(args.out) if args.out else Path("runs") / datetime.now().strftime("island-%Y%m%d-%H%M%S")
    directory = island_dir(out, index)
    if (directory / CHECKPOINT).exists() or (directory / "run.sqlite").exists():
        raise BtlangError(f"{directory}: already holds island {index} of a run "
                          f"(use --resume {out} --island {index}, or another --out)")
    network = network_settings(args, None)
    assert network is not None  # --bind was given
    link = open_transport(network, -1, "island")  # before the simulator compiles: migrants queue
    try:
        if not args.quiet:
            print(f"btc island: island {index} ({config.pop} individuals, {config.total_generations} "
                  f"generations) on {link.bound_endpoint}, peers {' '.join(network['peers']) or '(none)'} "
                  f"-> {directory}")
            print("btc island: compiling the simulator (once per process) ...", flush=True)
        evaluate = evolution_run.default_evaluator(config)
        store = RunStore.create(directory, dict(config.to_dict(), island=index, network=network))
    except BaseException:
        link.close()
        raise
    try:
        evo = Evolution.new(config, evaluate, out_dir=directory, store=store, link=link, network=network,
                            host=f"{hostname()} {link.bound_endpoint}")
    except BaseException:
        link.close()
        store.close("failed")
        raise
    return evo, store, directory


def run(args: argparse.Namespace) -> int:
    from btlang.evolution.results import write_results

    index = 0 if args.island is None else args.island
    evo, store, directory = _resume(args, index) if args.resume else _start(args, index)

    def progress(summary: GenerationSummary) -> None:
        if not args.quiet:
            print(_progress_line(evo, summary), flush=True)

    status = run_until_stopped(evo, store, progress, "island")
    best, best_path, reduced_path, how = write_results(evo, directory)
    if not args.quiet:
        print(f"btc island: island {index} done at generation {evo.generation}; fittest "
              f"{best.id} EA fitness {best.mean:+.3f} over {best.n_evals} EA evaluations")
        print(f"best tree:    {best_path}\nreduced tree: {reduced_path} ({how})")
        print(f"run store:    {directory / 'run.sqlite'}  (btc runs show {directory.parent})")
    if status == "interrupted":
        print(f"btc island: stopped; continue with btc island --resume {directory.parent} "
              f"--island {index}", file=sys.stderr)
        return 130
    return 0
