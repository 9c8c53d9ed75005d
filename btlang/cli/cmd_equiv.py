"""``btc equiv A B`` / ``btc equiv --group FILE...``: do trees behave identically?

Simulates the trees with identical seeds (``runtime.api.log_trajectory``) and
compares the full trajectory logs tick by tick: poses of all objects, every
sensor input and wheel output (``btlang.reducer.equiv``). Prints
``equivalent over K seeds`` (exit 0) or the first divergence (exit 1). With
``--group`` it sorts many trees into functionally identical groups. ``--model FILE``
simulates both trees with a model file's robot, arena, controller and physics numbers.
"""

from __future__ import annotations

import argparse

from btlang.ast import with_prefix
from btlang.cli.arguments import duration, positive_int, seed, swarm_size
from btlang.cli.cmd_reduce import read_tree
from btlang.errors import UsageError
from btlang.reducer import equiv


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", metavar="FILE", nargs="+", help="two .bt files (or more with --group)")
    p.add_argument("--group", action="store_true", help="sort the files into functionally identical groups")
    p.add_argument("--robots", type=swarm_size, default=equiv.DEFAULT_ROBOTS, metavar="N",
                   help=f"swarm size (default {equiv.DEFAULT_ROBOTS})")
    p.add_argument("--seconds", type=duration, default=equiv.DEFAULT_SECONDS, metavar="T",
                   help=f"simulated seconds per run (default {equiv.DEFAULT_SECONDS:g})")
    p.add_argument("--seeds", type=positive_int, default=equiv.DEFAULT_SEEDS, metavar="K",
                   help=f"number of seeds (default {equiv.DEFAULT_SEEDS})")
    p.add_argument("--first-seed", type=seed, default=0, metavar="S", help="seeds are S..S+K-1 (default 0)")
    p.add_argument("--profile", default="fast", help="physics profile (default fast)")
    p.add_argument("--backend", default="bytecode", help="simulator backend (default bytecode)")
    p.add_argument("--status", action="store_true", help="also compare the root status of every robot")
    p.add_argument("--model", metavar="FILE",
                   help="a JSON model file overriding robot, arena, controller and physics numbers")
    p.add_argument("--evolved", action="store_true",
                   help="the files hold only evolved parts: run each under (sel avoiding ...)")


def _logger(args: argparse.Namespace) -> equiv.Logger:
    from runtime.api import trajectory_logger
    from runtime.config import SimConfig, load_model

    model = load_model(args.model) if args.model else None
    world = SimConfig(robots=args.robots, seconds=args.seconds, profile=args.profile).with_model(model)
    return trajectory_logger(world, args.backend)


def run(args: argparse.Namespace) -> int:
    if args.first_seed + args.seeds > 2**32:
        raise UsageError(f"seeds {args.first_seed}..{args.first_seed + args.seeds - 1} pass 2**32-1")
    if not args.group and len(args.files) != 2:
        raise UsageError(f"expected two files A B (or --group FILE...), found {len(args.files)}")
    trees = [read_tree(f) for f in args.files]
    if args.evolved:
        trees = [with_prefix(t) for t in trees]
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    quantities = equiv.QUANTITIES + (equiv.OPTIONAL_QUANTITIES if args.status else ())
    log = _logger(args)
    if args.group:
        groups = equiv.group_equivalent(trees, seeds, log, quantities)
        print(f"{len(groups)} group(s) over {len(seeds)} seeds "
              f"({args.robots} robots, {args.seconds:g} s):")
        for k, g in enumerate(groups, 1):
            print(f"group {k}: " + " ".join(args.files[i] for i in g))
        return 0
    d = equiv.compare_trees(trees[0], trees[1], seeds, log, quantities)
    if d is None:
        print(f"equivalent over {len(seeds)} seeds")
        return 0
    print(d.describe())
    return 1
