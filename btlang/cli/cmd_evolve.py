"""``btc evolve``: island-model evolution of frisbee-pushing controllers (docs/evolution.md).

Runs ``--islands`` islands in this process (all their evaluations in one simulator launch
per generation), prints one progress line per generation, records everything in a run
store (``DIR/run.sqlite``; trajectory logs of the real swarm in ``DIR/logs/``), writes a
checkpoint after every generation (``DIR/checkpoint.json``), and at the end evaluates the
candidates afresh (``--fresh N`` held-out scenarios each, default 256, 0 to skip;
``btlang.evolution.fresh``; recorded in the store) and writes ``DIR/best.bt`` (the best tree
by that fresh fitness, as the robot runs it; the EA fittest with ``--fresh 0``) and
``DIR/best.reduced.bt`` (its reduction). Every fitness printed is labelled "EA" (the EA's own
figure) or "fresh". Ctrl-C stops after the generation in progress (press twice to abandon it)
and still runs the fresh evaluation (Ctrl-C again skips it: best.bt is then the EA fittest);
``btc evolve --resume DIR`` continues exactly where the run stopped (not a run that
``btlang.evolve(..., fitness=f)`` evolved for a Python fitness: the store cannot hold the
function, and that is refused in one line). Defaults are the
paper's; see ``docs/evolution.md``. ``--model FILE`` changes the simulated robots, arena,
controller and physics for the whole run (saved in the checkpoint and reused by ``--resume``).

``--bind ADDR --peer ADDR...`` joins this process's islands to islands on other machines
over ZeroMQ (other ``btc evolve`` or ``btc island`` processes): every generation the local
islands' broadcasts go out and what the others broadcast comes in, between publish and
receive. Give each machine its own ``--island-offset`` so that island numbers (and so
individual ids) are unique across the run:

    machine A: btc evolve --islands 3 --bind tcp://*:5701 --peer hostb:5701 --out runs/a
    machine B: btc evolve --islands 3 --island-offset 3 --bind tcp://*:5701 --peer hosta:5701 --out runs/b

A networked run is not reproducible (what each side hears depends on timing); a run
without ``--bind``/``--peer`` is.
"""

from __future__ import annotations

import argparse
import sys
import time
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING

from btlang.cli.evolution_options import (
    DEFAULTS,
    RACE_NOTE,
    add_keys_option,
    add_population_options,
    add_real_swarm_options,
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
from btlang.evolution.config import EAConfig
from btlang.evolution.experiment import clear_unbegun, never_began
from btlang.evolution.individual import Individual
from btlang.evolution.results import write_results

if TYPE_CHECKING:
    from btlang.evolution.fresh import FreshResult
    from btlang.evolution.ray_engine import RayEvaluator
    from btlang.evolution.run import Evolution, GenerationSummary
    from btlang.evolution.transport import ZmqTransport


def add_arguments(p: argparse.ArgumentParser) -> None:
    d = DEFAULTS
    p.add_argument("--islands", type=int, help=f"number of islands (default {d.islands})")
    p.add_argument("--island-offset", type=int, metavar="N",
                   help="number this process's islands N..N+islands-1 (default 0); with --peer, give "
                        "each machine its own range so island numbers and ids stay unique")
    add_population_options(p, per=" per island")
    add_real_swarm_options(p, "the in-swarm experiment's")
    p.add_argument("--bind", metavar="ADDR",
                   help="join islands on other machines: publish this process's broadcasts on ADDR, "
                        "e.g. tcp://*:5701 (kept for --resume)")
    p.add_argument("--peer", dest="peers", action="extend", nargs="+", default=[], metavar="ADDR",
                   help="the other processes' --bind addresses, e.g. hostb:5701 (repeatable; needs --bind)")
    p.add_argument("--pace", type=float, metavar="SECONDS",
                   help="with --bind: spend at least this many wall seconds per generation, so that a "
                        "fast machine keeps hearing a slow one (default: no pacing; kept for --resume)")
    add_keys_option(p)
    p.add_argument("--engine", choices=("local", "ray"),
                   help="where the simulations run: local (this process, default) or ray (Ray actors, "
                        "each evaluating a group of islands; kept for --resume)")
    p.add_argument("--address", metavar="ADDR",
                   help="with --engine ray: join the Ray cluster at ADDR instead of starting a local Ray")
    p.add_argument("--actors", type=int, metavar="N",
                   help="with --engine ray: this many actors (default: one per island, at most one per "
                        "CPU of the cluster)")
    p.add_argument("--out", help="run directory (default runs/evolve-YYYYmmdd-HHMMSS)")
    p.add_argument("--resume", metavar="DIR", help="continue the run checkpointed in DIR")
    p.add_argument("--fresh", type=int, default=256, metavar="N",
                   help="at the end (also after Ctrl-C), evaluate the candidates (final elites and every "
                        "generation's champions) on N held-out scenarios each and write the best by that "
                        "fresh fitness as best.bt (default 256; 0: skip, best.bt is the EA fittest)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def _config(args: argparse.Namespace) -> EAConfig:
    overrides = population_overrides(args)  # reads --model: a bad file is bad input (exit 1)
    with flag_values():
        return base_config(args).with_overrides(
            islands=args.islands, island_offset=args.island_offset, swap_every=args.swap_every,
            real_swarm=args.real_swarm, **overrides)


def _check_simulation(config: EAConfig) -> None:
    """Reject bad simulator settings before anything is written: the flags' (UsageError),
    then the model's (BtlangError)."""
    from dataclasses import replace

    from runtime.config import profile

    with flag_values():
        for name in (config.profile, config.real_profile):
            profile(name)
        flags_only = replace(config, model={})
        flags_only.simulation()
        flags_only.reality()
    config.simulation()
    config.reality()


def _checked_engine(saved: object) -> dict | None:
    """A run store's saved engine entry, validated (a damaged one is bad input)."""
    if saved is None:
        return None
    if not (isinstance(saved, dict) and saved.get("name") == "ray"
            and (saved.get("address") is None or isinstance(saved.get("address"), str))
            and (saved.get("actors") is None or (type(saved.get("actors")) is int and saved["actors"] >= 1))):
        raise BtlangError(f"the run store's engine settings are damaged: {str(saved)[:80]}")
    return dict(saved)


def engine_settings(args: argparse.Namespace, saved: object, resuming: bool = False,
                    islands: int | None = None) -> dict | None:
    """The Ray settings of a run (``{"name": "ray", "address", "actors"}``), or None for the local
    engine: from the flags, or on --resume the saved ones (a different --engine is refused)."""
    saved = _checked_engine(saved)
    saved_name = "local" if saved is None else "ray"
    if args.engine is not None and resuming and args.engine != saved_name:
        raise BtlangError(f"this run was made with --engine {saved_name}; resume it with --engine "
                          f"{saved_name} (or without --engine)")
    name = args.engine or saved_name
    if name != "ray":
        if args.address is not None or args.actors is not None:
            raise UsageError("--address and --actors need --engine ray")
        return None
    if args.bind or args.peers:
        raise UsageError("--engine ray runs a run's islands together; --bind/--peer link runs over ZeroMQ")
    if args.actors is not None and not 1 <= args.actors <= (islands or args.actors):
        raise UsageError(f"--actors must be 1..{islands} (the islands), got {args.actors}" if islands
                         else "--actors must be at least 1")
    settings = dict(saved or {"name": "ray", "address": None, "actors": None})
    if args.address is not None:
        settings["address"] = args.address
    if args.actors is not None:
        settings["actors"] = args.actors
    if settings.get("address"):
        from btlang.evolution.ray_engine import check_address

        check_address(str(settings["address"]))
    return settings


def _evaluator(config: EAConfig, engine: dict | None) -> RayEvaluator | None:
    """The Ray evaluator of a run with ``--engine ray``, or None (the in-process simulator)."""
    if engine is None:
        return None
    from btlang.evolution.ray_engine import RayEvaluator

    return RayEvaluator(config, engine.get("address"), engine.get("actors"))


def _open_link(network: dict | None) -> ZmqTransport | None:
    """The ZeroMQ transport of a networked run (island -1: the bridge), or None."""
    if network is None:
        return None
    return open_transport(network, -1, "evolve")


def refuse_custom_fitness(config: dict, out: Path) -> None:
    """A run evolved for a Python fitness function (``btlang.evolve(..., fitness=f)``: its store's
    config names it, ``custom: module.qualname``) cannot be resumed here: the store cannot hold the
    function, and another fitness would make the rest of the run a different experiment."""
    named = config.get("fitness")
    if named is not None:
        raise BtlangError(f"{out}: evolved for a Python fitness function ({str(named)[:80]}), which the "
                          "run store names but cannot hold, so btc evolve cannot resume it")


def _progress_line(evo: Evolution, summary: GenerationSummary) -> str:
    total = evo.config.total_generations
    bests = summary.best
    text = (f"gen {summary.generation + 1:>3}/{total}  t={summary.experiment_time:6.1f}s  "
            f"EA fitness {summary.ea_fitness:+.3f}  EA best {max(bests):+.3f}  "
            f"EA population mean {summary.population_mean:+.3f}  ")
    if len(bests) <= 4:
        text += "EA by island " + " ".join(f"{b:+.3f}" for b in bests) + "  "
    text += f"{summary.sims_per_second:6.0f} sims/s  {summary.wall_seconds:5.1f}s"
    if summary.raced:
        text += RACE_NOTE
    if evo.bridge is not None:
        text += f"  net in {summary.remote_in}"
    if summary.rejected:
        text += f"  rejected {summary.rejected} migrants"
    for seg in summary.segments:
        text += f"  [real segment {seg.segment}: f={seg.f_real:+.3f}]"
    return text


def _summary(evo: Evolution, best: Individual, out: Path, paths: tuple[Path, Path], how: str,
             fresh: FreshResult | None = None) -> str:
    from btlang.ast import node_count

    lines = ["", "island  EA fittest id  evals    EA fitness  population mean"]
    last = evo.history[-1] if evo.history else None
    for k, isl in enumerate(evo.islands):
        b = isl.evaluated_best
        pop_mean = last.mean[k] if last else float("nan")
        lines.append(f"{isl.index:>6}  {b.id:<13d}  {b.n_evals:>5}  {b.mean:+12.3f}  {pop_mean:+15.3f}")
    if last:
        whose = " (the final race: the elite's evaluations)" if last.raced else ""
        lines.append(f"EA fitness (mean of the islands' fittest): {last.ea_fitness:+.3f}   "
                     f"population mean{whose}: {last.population_mean:+.3f}")
    if evo.segments:
        lines.append("real swarm (f_real per segment, as the paper's Table 2): "
                     + "  ".join(f"{s.segment}: {s.f_real:+.3f}" for s in evo.segments))
    lines.append(f"EA fittest: individual {best.id}, EA fitness {best.mean:+.3f} over {best.n_evals} "
                 f"EA evaluations, {node_count(best.tree)} evolved nodes")
    if fresh is not None:
        ea = "-" if fresh.ea_fitness is None else f"{fresh.ea_fitness:+.3f}"
        lines.append(f"best by fresh fitness: individual {fresh.id} ({fresh.source}): "
                     f"{fresh.describe()}; EA fitness {ea}")
    else:
        lines.append("fresh fitness: not evaluated (best.bt is the EA fittest; btc runs best "
                     f"{out} --fresh 256 evaluates it)")
    lines.append(f"best tree:    {paths[0]}")
    lines.append(f"reduced tree: {paths[1]} ({how})")
    lines.append(f"run store:    {out / 'run.sqlite'}  (btc runs show {out})")
    lines.append(f"resume with:  btc evolve --resume {out}")
    lines.append("(EA fitness: the EA's own figure, f_evo over the few noisy evaluations it selected on; "
                 "fresh fitness: mean f_raw over held-out scenarios, the controller's fitness)")
    return "\n".join(lines)


def _fresh(out: Path, n: int, quiet: bool) -> FreshResult | None:
    """The fresh evaluation of the run in ``out`` (recorded in its store), or None when
    ``n`` is 0 or it is abandoned with Ctrl-C (then best.bt is the EA fittest)."""
    from btlang.evolution.fresh import fresh_evaluate
    from btlang.evolution.store import RunStore

    if n <= 0:
        return None
    store = RunStore.open(out)
    try:
        if not quiet:
            print(f"btc evolve: fresh fitness of the candidates over {n} held-out runs each "
                  "(Ctrl-C skips) ...", flush=True)
        results = fresh_evaluate(store, n=n)
    except KeyboardInterrupt:
        print("btc evolve: fresh evaluation abandoned; best.bt is the EA fittest", file=sys.stderr)
        return None
    finally:
        store.close(None)
    return results[0] if results else None


def run(args: argparse.Namespace) -> int:
    from btlang.evolution.run import CHECKPOINT, Evolution, saved_network
    from btlang.evolution.store import RunStore

    if args.fresh < 0:
        raise UsageError("--fresh must be 0 (skip) or a number of held-out scenarios")

    if args.resume:
        if args.out and Path(args.out) != Path(args.resume):
            raise UsageError("--resume DIR continues in DIR; do not give --out as well")
        refuse_changes_on_resume(args, also=("islands", "island_offset", "swap_every", "real_swarm"))
        out = Path(args.resume)
        network = network_settings(args, saved_network(out))
        store = RunStore.open(out)
        link = None
        evaluate = None
        try:
            refuse_custom_fitness(store.config, out)
            engine = engine_settings(args, store.config.get("engine"), resuming=True,
                                     islands=EAConfig.from_dict(store.config).islands)
            link = _open_link(network)  # before the simulator compiles: broadcasts queue meanwhile
            if engine is not None:
                evaluate = _evaluator(EAConfig.from_dict(store.config), engine)
            evo = Evolution.resume(out, evaluate, store=store, generations=args.generations,
                                   minutes=args.minutes, link=link, network=network)
        except BaseException:
            if link is not None:
                link.close()
            if evaluate is not None:
                evaluate.close()
            store.close(None)
            raise
        if not args.quiet:
            print(f"btc evolve: resuming {out} at generation {evo.generation}/{evo.config.total_generations}")
    else:
        config = _config(args)
        network = network_settings(args, None)
        engine = engine_settings(args, None, islands=config.islands)
        _check_simulation(config)
        out = Path(args.out) if args.out else Path("runs") / datetime.now().strftime("evolve-%Y%m%d-%H%M%S")
        if (out / CHECKPOINT).exists() or ((out / "run.sqlite").exists() and not never_began(out)):
            raise BtlangError(f"{out}: already holds a run (use --resume {out}, or another --out)")
        if (out / "run.sqlite").exists():
            clear_unbegun(out)
            if not args.quiet:
                print(f"btc evolve: {out} holds a run that never began (its start failed or was killed "
                      "before the first checkpoint); starting it again in place")
        link = _open_link(network)  # before the simulator compiles: broadcasts queue meanwhile
        try:
            extra: dict[str, object] = {} if network is None else {"network": network}
            if engine is not None:
                extra["engine"] = engine
            store = RunStore.create(out, dict(config.to_dict(), **extra))
        except BaseException:
            if link is not None:
                link.close()
            raise
        host = None if link is None else f"{hostname()} {link.bound_endpoint}"
        if not args.quiet:
            c = config
            real = f", real swarm every {c.swap_every:g}s" if c.real_swarm else ""
            first = c.island_offset
            numbers = f" (islands {first}..{first + c.islands - 1})" if first else ""
            evals = f"{c.evaluations} x " if c.evaluations > 1 else ""
            print(f"btc evolve: {c.ea} EA, {c.islands} islands x {c.pop}{numbers}, {c.total_generations} "
                  f"generations, {evals}{c.robots} robots x {c.seconds:g}s per evaluation ({c.start} start)"
                  f"{real} -> {out}")
            if link is not None:
                print(f"btc evolve: islands join the network on {link.bound_endpoint}, "
                      f"peers {' '.join(network['peers']) if network else ''} (not reproducible)")
            print("btc evolve: compiling the simulator (once per process) ...", flush=True)
        evaluate = None
        try:
            if engine is not None:
                if not args.quiet:
                    where = f"the cluster at {engine['address']}" if engine.get("address") else "a local Ray"
                    print(f"btc evolve: simulations on Ray actors ({where})", flush=True)
                evaluate = _evaluator(config, engine)
            evo = Evolution.new(config, evaluate, out_dir=out, store=store, link=link,
                                network=network, host=host)
        except BaseException:
            if link is not None:
                link.close()
            if evaluate is not None:
                evaluate.close()
            store.close("failed")
            raise
    start = time.perf_counter()
    warned: set[int] = set()

    def progress(summary: GenerationSummary) -> None:
        if not args.quiet:
            print(_progress_line(evo, summary), flush=True)
        clashes = evo.clashes - warned
        if clashes:
            warned.update(clashes)
            print(f"btc evolve: another process also broadcasts as island(s) "
                  f"{', '.join(map(str, sorted(clashes)))}; their migrants are ignored. Give each "
                  f"machine its own --island-offset", file=sys.stderr, flush=True)

    status = run_until_stopped(evo, store, progress, "evolve")
    fresh = _fresh(out, args.fresh, args.quiet)
    best, best_path, reduced_path, how = write_results(evo, out, fresh)
    if not args.quiet:
        print(_summary(evo, best, out, (best_path, reduced_path), how, fresh))
        wall = time.perf_counter() - start
        print(f"btc evolve: at generation {evo.generation} after {wall:.1f}s wall time")
    if status == "interrupted":
        print(f"btc evolve: stopped at generation {evo.generation}; continue with btc evolve --resume {out}",
              file=sys.stderr)
        return 130
    return 0

