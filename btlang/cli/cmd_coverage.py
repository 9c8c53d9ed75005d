"""``btc coverage FILE [--sims K]``: nodes never ticked over K simulations.

The counting and the report are ``btlang.analysis.coverage``'s (``btlang.coverage`` calls it
too). A node that was never ticked is *empirical* dead code: it did not run in these scenarios
but may in others, so it is reported apart from what the sound reducer removes (``btc reduce``).
``--model FILE`` simulates with a model file's numbers (``runtime.config.load_model``).
"""

from __future__ import annotations

import argparse

from btlang.analysis.coverage import DEFAULT_SIMS, report, tick_counts
from btlang.ast import with_prefix
from btlang.cli.arguments import duration, seed, swarm_size
from btlang.cli.cmd_reduce import read_tree
from btlang.errors import UsageError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="a .bt file")
    p.add_argument("--sims", type=int, default=DEFAULT_SIMS, metavar="K",
                   help=f"number of simulations (default {DEFAULT_SIMS})")
    p.add_argument("--robots", type=swarm_size, default=9, metavar="N", help="swarm size (default 9)")
    p.add_argument("--seconds", type=duration, default=60.0, metavar="T", help="seconds per run (default 60)")
    p.add_argument("--seed", type=seed, default=0, help="seed (default 0)")
    p.add_argument("--evolved", action="store_true", help="FILE holds only the evolved part")
    p.add_argument("--model", metavar="FILE",
                   help="a JSON model file overriding robot, arena, controller and physics numbers")


def run(args: argparse.Namespace) -> int:
    if args.sims < 1:
        raise UsageError("--sims must be at least 1")
    tree = read_tree(args.file)
    if args.evolved:
        tree = with_prefix(tree)
    from runtime.config import SimConfig, load_model

    model = load_model(args.model) if args.model else None
    world = SimConfig(robots=args.robots, seconds=args.seconds).with_model(model)
    counts = tick_counts(tree, world, args.sims, args.seed)
    print("\n".join(report(tree, counts, args.sims)))
    return 0
