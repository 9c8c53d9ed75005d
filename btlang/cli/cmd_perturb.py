"""``btc perturb TREE...``: fitness of short runs from perturbed starts against the robots' mean
starting distance from the frisbee, trees side by side (the paper's Figure 4a; docs/analysis.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from btlang.cli.analysis_options import (
    add_engine_arguments,
    add_output_arguments,
    check_engine,
    check_outputs,
    write_outputs,
)
from btlang.cli.arguments import duration, seed
from btlang.errors import UsageError
from btlang.parser import parse_file

COLUMNS = ["tree", "bin", "from_m", "to_m", "runs", "min", "median", "mean", "max"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from btlang.cli.cmd_sim import MODEL_WHAT
    from runtime.config import PROFILES

    parser.add_argument("files", metavar="TREE", nargs="+", help=".bt files (run as written)")
    parser.add_argument("--robots", type=int, default=2, help="robots per run (default 2)")
    parser.add_argument("--seconds", type=duration, default=8.0, help="simulated time per run (default 8)")
    parser.add_argument("--sims", type=int, default=100_000, help="runs per tree (default 100000)")
    parser.add_argument("--bins", type=int, default=10, help="distance bins (default 10)")
    parser.add_argument("--sigma", type=float, nargs=3, default=(0.2, 0.2, 1.5), metavar=("X", "Y", "THETA"),
                        help="spread of the starting poses: m, m, rad (default 0.2 0.2 1.5)")
    parser.add_argument("--seed", type=seed, default=0, help="random seed of starts and noise (default 0)")
    parser.add_argument("--profile", choices=sorted(PROFILES), default="fast", help="physics profile")
    parser.add_argument("--model", metavar="FILE", help=f"a JSON model file overriding {MODEL_WHAT}")
    add_engine_arguments(parser)
    add_output_arguments(parser, figure="perturb.png")


def run(args: argparse.Namespace) -> int:
    from btlang.analysis.perturb import draw_study, study
    from btlang.analysis.progress import progress, stoppable
    from runtime.config import MAX_ROBOTS, SimConfig, load_model

    if not 1 <= args.robots <= MAX_ROBOTS:
        raise UsageError(f"--robots must be 1..{MAX_ROBOTS}")
    if args.sims < 1 or not 1 <= args.bins <= 1000:
        raise UsageError("--sims must be at least 1 and --bins in 1..1000")
    if not all(np.isfinite(args.sigma)) or min(args.sigma) < 0:
        raise UsageError("--sigma values must be finite and at least 0")
    check_outputs(args, [*args.files, args.model])
    check_engine(args)
    trees = [(Path(f).stem, parse_file(f).root) for f in args.files]
    world = SimConfig(robots=args.robots, seconds=args.seconds, profile=args.profile).with_model(
        load_model(args.model) if args.model else None)
    with stoppable(), progress(args.sims * len(trees), "simulations") as advance:
        result = study(trees, world, args.sims, args.bins, tuple(args.sigma), args.seed, advance, args.engine,
                       args.address)
    totals = {name: float(f.mean()) for name, f in zip(result.names, result.fitness, strict=True)}
    write_outputs(args, result.rows(), COLUMNS, draw=lambda path: draw_study(result, path),
                  title=result.title, mean_fitness=totals, robots=args.robots, seconds=args.seconds,
                  sims=args.sims, seed=args.seed, sigma=list(args.sigma), rejected=result.rejected)
    return 0
