"""``btc island``: one island of the island model in this process, migrating over ZeroMQ.

Pipeline stage: distributed evolution (spec section 5). Start one ``btc island`` per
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
import signal
import sys
import time
from collections.abc import Callable
from datetime import datetime
from pathlib import Path

from btlang.cli.evolution_options import (
    Stopper,
    add_keys_option,
    add_population_options,
    base_config,
    check_addresses,
    flag_values,
    open_transport,
    population_overrides,
    refuse_changes_on_resume,
)
from btlang.errors import BtlangError, UsageError
from btlang.evolution.config import EAConfig
from btlang.evolution.individual import Individual
from btlang.evolution.run import checked_network, damaged_checkpoint

CHECKPOINT = "checkpoint.json"
CHECKPOINT_FORMAT = 1
CHECKPOINT_KIND = "island"
DEFAULT_PACE_S = 0.0  # minimum wall seconds per generation (0: as fast as the simulator goes)
PACE_POLL_S = 0.05  # while pacing, how often a stop request is noticed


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


def _config(args: argparse.Namespace) -> EAConfig:
    overrides = population_overrides(args)  # reads --model: a bad file is bad input (exit 1)
    with flag_values():
        return base_config(args).with_overrides(islands=len(args.peers) + 1, real_swarm=False, **overrides)


class IslandRun:
    """One island evolving against ``evaluate``, migrating through ``transport``, recording
    every generation in ``store`` and checkpointing to ``directory/checkpoint.json``."""

    def __init__(self, island, evaluate, transport, store, directory: Path, network: dict):
        self.island = island
        self.evaluate = evaluate
        self.transport = transport
        self.store = store
        self.directory = directory
        self.network = network  # bind, peers and pace, kept in the checkpoint for --resume

    @property
    def config(self) -> EAConfig:
        return self.island.config

    @property
    def done(self) -> bool:
        return self.island.generation >= self.config.total_generations

    def step(self, pace: float = 0.0, should_stop: Callable[[], bool] | None = None):
        start = time.perf_counter()
        report = self.island.step(self.evaluate, self.transport)
        wall = time.perf_counter() - start
        n = len(report.population) * self.config.evaluations  # simulations run
        stats = dict(report.stats, best_fitness=report.best.mean, wall_time=wall,
                     sims_per_s=n / wall if wall > 0 else 0.0,
                     network_rejected=dict(sorted(getattr(self.transport, "rejected", {}).items())))
        self.store.record_generation(self.island.index, report.generation, report.population, report.best.id,
                                     report.migrants_in, stats)
        self.checkpoint()
        while time.perf_counter() - start < pace and not (should_stop and should_stop()):
            time.sleep(min(PACE_POLL_S, max(0.0, pace - (time.perf_counter() - start))))
        return report, wall

    def run(self, pace: float = 0.0, progress=None, should_stop: Callable[[], bool] | None = None) -> None:
        while not self.done and not (should_stop and should_stop()):
            report, wall = self.step(pace, should_stop)
            if progress is not None:
                progress(report, wall)

    def fittest(self) -> Individual:
        """The run's result as ``btc evolve`` picks it (``overall_fittest``)."""
        from btlang.evolution.selection import overall_fittest

        best = overall_fittest(self.island.population, self.config.fittest_min_evals)
        return best if best is not None else self.island.population[0]

    def checkpoint(self) -> None:
        from btlang.evolution.run import write_atomic

        state = {"format": CHECKPOINT_FORMAT, "kind": CHECKPOINT_KIND, "config": self.config.to_dict(),
                 "network": self.network, "island": self.island.state()}
        write_atomic(self.directory / CHECKPOINT, json.dumps(state))


def load_checkpoint(directory: Path) -> dict:
    path = directory / CHECKPOINT
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BtlangError(f"{directory}: no island checkpoint here (expected {path})") from None
    except (OSError, ValueError) as e:
        raise BtlangError(f"{path}: unreadable checkpoint: {e}") from None
    if not isinstance(state, dict) or type(state.get("format")) is not int \
            or state.get("format") != CHECKPOINT_FORMAT \
            or state.get("kind") != CHECKPOINT_KIND:
        raise BtlangError(f"{path}: not an island checkpoint of format {CHECKPOINT_FORMAT}")
    return state


def _progress_line(run: IslandRun, report, wall: float) -> str:
    total = run.config.total_generations
    heard = sum(len(q) for q in run.island.heard.values())
    rejected = sum(run.island.rejected.values()) + sum(getattr(run.transport, "rejected", {}).values())
    return (f"island {report.island} gen {report.generation + 1:>3}/{total}  "
            f"mean {report.mean_fitness:+.3f}  "
            f"best {report.best.mean:+.3f}  migrants in {len(report.migrants_in)}  heard {heard} "
            f"from {len(run.island.heard)} islands  "
            f"{len(report.population) * run.config.evaluations / max(wall, 1e-9):7.0f} sims/s  "
            f"{wall:5.1f}s" + (f"  rejected {rejected} migrants" if rejected else ""))


def _open(args: argparse.Namespace):
    """For a new or resumed island: (config, island, open_store, directory, network). The store
    is opened only once the simulator has compiled, so a failed start leaves nothing behind."""
    from btlang.evolution.island import Island
    from btlang.evolution.store import RunStore

    if args.resume:
        if args.out and Path(args.out) != Path(args.resume):
            raise UsageError("--resume DIR continues in DIR; do not give --out as well")
        refuse_changes_on_resume(args)
        index = 0 if args.island is None else args.island
        directory = island_dir(Path(args.resume), index)
        state = load_checkpoint(directory)
        with damaged_checkpoint(directory / CHECKPOINT):
            config = EAConfig.from_dict(state["config"])
        config = config.with_overrides(generations=args.generations, minutes=args.minutes)
        saved = checked_network(state.get("network"))
        if saved is None:
            raise BtlangError(f"{directory / CHECKPOINT}: damaged checkpoint: its network settings")
        network = {"bind": args.bind or saved["bind"], "peers": args.peers or saved["peers"],
                   "pace": saved["pace"] if args.pace is None else args.pace,
                   "keys": args.keys or saved["keys"]}
        check_addresses(network["bind"], network["peers"])
        with damaged_checkpoint(directory / CHECKPOINT):
            island = Island.from_state(state["island"], config)
        if island.index != index:
            raise BtlangError(f"{directory}: checkpoint of island {island.index}, not {index}")

        def reopen() -> RunStore:
            store = RunStore.open(directory)
            store.set_status("running")
            return store

        return config, island, reopen, directory, network
    if not args.bind:
        raise UsageError("--bind ADDR is required (the address this island publishes on)")
    index = 0 if args.island is None else args.island
    if index < 0:
        raise UsageError("--island must be 0 or more")
    if args.pace is not None and args.pace < 0:
        raise UsageError("--pace must be 0 or more seconds")
    config = _config(args)
    out = Path(args.out) if args.out else Path("runs") / datetime.now().strftime("island-%Y%m%d-%H%M%S")
    directory = island_dir(out, index)
    if (directory / CHECKPOINT).exists() or (directory / "run.sqlite").exists():
        raise BtlangError(f"{directory}: already holds island {index} of a run "
                          f"(use --resume {out} --island {index}, or another --out)")
    check_addresses(args.bind, list(args.peers))
    network = {"bind": args.bind, "peers": list(args.peers),
               "pace": DEFAULT_PACE_S if args.pace is None else args.pace, "keys": args.keys}
    island = Island(index, config)
    island.initialise()

    def create() -> RunStore:
        return RunStore.create(directory, dict(config.to_dict(), island=index, network=network))

    return config, island, create, directory, network


def run(args: argparse.Namespace) -> int:
    from btlang.cli.cmd_evolve import write_results

    config, island, open_store, directory, network = _open(args)
    # The transport comes up before the simulator compiles, so migrants published by
    # faster peers queue up meanwhile.
    transport = open_transport(network, island.index, "island")
    try:
        if not args.quiet:
            print(f"btc island: island {island.index} ({config.pop} individuals, "
                  f"{config.total_generations} generations) on {transport.bound_endpoint}, "
                  f"peers {' '.join(network['peers']) or '(none)'} -> {directory}")
            print("btc island: compiling the simulator (once per process) ...", flush=True)
        evaluate = _evaluator(config)
        store = open_store()
    except BaseException:
        transport.close()
        raise
    status = "failed"  # unless the loop below ends normally or is interrupted
    try:
        store.add_island(island.index, f"{_hostname()} {transport.bound_endpoint}")
        one = IslandRun(island, evaluate, transport, store, directory, network)
        one.checkpoint()
        stopper = Stopper("btc island: stopping after this generation")
        previous = {s: signal.signal(s, stopper) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            def progress(report, wall) -> None:
                if not args.quiet:
                    print(_progress_line(one, report, wall), flush=True)

            one.run(float(network["pace"]), progress, should_stop=lambda: stopper.requested)
        finally:
            for s, h in previous.items():
                signal.signal(s, h)
        status = "finished" if one.done else "interrupted"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        transport.close()
        store.close(status)
    best, best_path, reduced_path, how = write_results(one, directory)
    if not args.quiet:
        print(f"btc island: island {island.index} done at generation {island.generation}; fittest "
              f"{best.id} mean {best.mean:+.3f} over {best.n_evals} evaluations")
        print(f"best tree:    {best_path}\nreduced tree: {reduced_path} ({how})")
        print(f"run store:    {directory / 'run.sqlite'}  (btc runs show {directory.parent})")
    if status == "interrupted":
        print(f"btc island: stopped; continue with btc island --resume {directory.parent} "
              f"--island {island.index}", file=sys.stderr)
        return 130
    return 0


def _evaluator(config: EAConfig):
    try:
        from btlang.evolution.evaluator import SimulatorEvaluator

        return SimulatorEvaluator(config, max_sims=config.pop * config.evaluations)
    except ModuleNotFoundError as e:
        if e.name and e.name.startswith("runtime"):
            raise BtlangError(f"the swarm simulator is not available ({e.name} is missing)") from None
        raise


def _hostname() -> str:
    import socket

    return socket.gethostname()
