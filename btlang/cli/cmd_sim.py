"""``btc sim FILE``: simulate a swarm running a tree and report its fitness (runtime stage).

The tree in FILE runs on every robot exactly as written: evolved trees are
stored with their ``(sel avoiding ...)`` prefix, and a hand-written tree that
should avoid collisions must include it. Prints the mean and standard deviation
of f_raw over K simulations (scenario ids 0..K-1); ``--json`` prints
``{"fitness_mean", "fitness_std", "fitness_median", "fitness_ci95", "fitness": [...], ...}``
(``fitness_std``: population std, ddof 0; ``fitness_ci95``: the 95% half-width of the mean,
t975(K-1)·s/sqrt(K) with the sample std s, ``btlang.stats``; null for one sim); ``--log PATH``
writes the trajectory log (.npz) of the first simulation. ``--model FILE`` overrides the
robot, arena, controller and physics numbers (``runtime.config.load_model``). Beyond one batch of
``runtime.api.MAX_BATCH`` simulations, standard error shows a progress bar on a terminal.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from btlang.analysis.progress import progress
from btlang.cli.arguments import duration, positive_int, seed
from btlang.errors import BtlangError, UsageError
from btlang.outputs import check_writable, guard_output
from btlang.parser import parse_file
from btlang.stats import mean_ci95
from runtime.config import MAX_ROBOTS, PROFILES, STARTS, SimConfig, load_model, randomised
from runtime.taichi_env import ARCHES


def _fmt_ci(ci95: float) -> str:
    return f"{ci95:.4f}" if math.isfinite(ci95) else "- (one sim)"


MODEL_WHAT = "robot, arena, controller and physics numbers (docs/runtime.md)"


def add_simulation_arguments(parser: argparse.ArgumentParser) -> None:
    d = SimConfig()
    parser.add_argument(
        "--robots", type=positive_int, default=d.robots, help=f"swarm size (default {d.robots})"
    )
    parser.add_argument(
        "--seconds",
        type=duration,
        default=d.seconds,
        help=f"simulated time per run (default {d.seconds:g})",
    )
    parser.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--profile",
        choices=sorted(PROFILES),
        default=d.profile,
        help=f"physics profile (default {d.profile})",
    )
    parser.add_argument(
        "--start", choices=STARTS, default=d.start,
        help="robot start poses (default random; left: x < -0.6 m; mixed: either, half the scenarios each)"
    )
    parser.add_argument(
        "--backend",
        choices=("bytecode", "specialised"),
        default="bytecode",
        help="tree backend (default bytecode)",
    )
    parser.add_argument(
        "--arch", choices=ARCHES, default="cpu", help="Taichi architecture (default cpu)"
    )
    parser.add_argument("--model", metavar="FILE", help=f"a JSON model file overriding {MODEL_WHAT}")
    parser.add_argument("--randomise", action="store_true",
                        help="domain randomisation: each scenario draws its friction, floor friction, "
                             "wheel noise and latency within documented ranges (docs/runtime.md)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="a .bt file (the tree is run as written)")
    add_simulation_arguments(parser)
    parser.add_argument("--sims", type=positive_int, default=1, help="number of simulations (default 1)")
    parser.add_argument("--log", metavar="PATH", help="write the first simulation's trajectory log (.npz)")
    parser.add_argument("--json", action="store_true", help="print JSON")


def run(args: argparse.Namespace) -> int:
    tree = parse_file(args.file).root
    if args.log:  # before the simulation: never over the tree or a run's files, into a folder that exists
        guard_output(args.log, [args.file, args.model])
        check_writable(args.log)
    if args.robots > MAX_ROBOTS:
        raise UsageError(f"--robots must be 1..{MAX_ROBOTS}")
    model = load_model(args.model) if args.model else None
    if args.randomise:
        model = randomised(model)
    from runtime import api

    world = SimConfig(robots=args.robots, seconds=args.seconds, profile=args.profile,
                      start=args.start).with_model(model)
    batches = args.sims > api.MAX_BATCH  # a bar (on a terminal) moves batch by batch: only for several
    with progress(args.sims, "simulations", enabled=None if batches else False) as advance:
        res = api.simulate(tree, world, sims=args.sims, seed=args.seed, backend=args.backend, arch=args.arch,
                           done=advance)
    fitness = [float(x) for x in res.f_raw]
    ci95 = mean_ci95(fitness)[2]
    out = {
        "file": args.file,
        "fitness_mean": float(np.mean(fitness)),
        "fitness_std": float(np.std(fitness)),
        "fitness_median": float(np.median(fitness)),
        "fitness_ci95": ci95 if math.isfinite(ci95) else None,
        "fitness": fitness,
        "sum_dx": [float(x) for x in res.sum_dx],
        "robots": args.robots,
        "seconds": args.seconds,
        "sims": args.sims,
        "seed": args.seed,
        "profile": args.profile,
        "backend": args.backend,
        "model": args.model,
        "randomise": bool(args.randomise),
        "start": args.start,
    }
    if args.log:
        log = api.log_trajectory(tree, world, seed=args.seed, scenario=0, backend=args.backend,
                                 arch=args.arch)
        try:
            log.save(args.log)
        except OSError as e:
            raise BtlangError(f"{args.log}: cannot write log: {e.strerror}") from None
        out["log"] = args.log
    if args.json:
        print(json.dumps(out))
    else:
        print(
            f"{args.file}: fitness {out['fitness_mean']:.4f} +- {out['fitness_std']:.4f} (std), "
            f"95% interval of the mean +- {_fmt_ci(ci95)}, median {out['fitness_median']:.4f}, "
            f"over {args.sims} sims ({args.robots} robots, {args.seconds:g} s, "
            f"{args.profile}, {args.backend}{', model ' + args.model if args.model else ''}"
            f"{', randomised' if args.randomise else ''})"
        )
        if args.log:
            print(f"trajectory log of sim 0: {args.log}")
    return 0
