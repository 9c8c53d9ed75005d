"""``btc scale TREE``: fitness against swarm size, with the linear reference n·f(1) and the range
where scaling is superlinear (the paper's Figure 4b; docs/analysis.md)."""

from __future__ import annotations

import argparse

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

COLUMNS = ["robots", "mean", "std", "ci95", "linear", "superlinear"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from btlang.cli.cmd_sim import MODEL_WHAT
    from runtime.config import PROFILES

    parser.add_argument("file", metavar="TREE", help="a .bt file (run as written, prefix included)")
    parser.add_argument("--robots", default="1-16", metavar="SIZES",
                        help="swarm sizes: a range and/or list, e.g. 1-16 or 1,2,4,8 (default 1-16)")
    parser.add_argument("--runs", type=int, default=1000, help="simulations per size (default 1000)")
    parser.add_argument("--seconds", type=duration, default=60.0, help="simulated time per run (default 60)")
    parser.add_argument("--seed", type=seed, default=0, help="random seed (default 0; scenarios 0..runs-1)")
    parser.add_argument("--profile", choices=sorted(PROFILES), default="fast", help="physics profile")
    parser.add_argument("--model", metavar="FILE", help=f"a JSON model file overriding {MODEL_WHAT}")
    add_engine_arguments(parser)
    add_output_arguments(parser, figure="scale.png")


def run(args: argparse.Namespace) -> int:
    from btlang.analysis.progress import progress, stoppable
    from btlang.analysis.scaling import draw_scaling, parse_sizes, scale, summary, superlinear_range
    from runtime.config import SimConfig, load_model

    try:
        sizes = parse_sizes(args.robots)
    except ValueError as e:
        raise UsageError(f"--robots {args.robots}: {e}") from None
    if args.runs < 2:
        raise UsageError("--runs must be at least 2 (an interval needs two runs)")
    check_outputs(args, [args.file, args.model])
    check_engine(args)
    tree = parse_file(args.file).root
    world = SimConfig(seconds=args.seconds, profile=args.profile).with_model(
        load_model(args.model) if args.model else None)
    with stoppable(), progress(len(sizes), "swarm sizes") as advance:
        rows = scale(tree, sizes, args.runs, args.seed, world, advance, args.engine, args.address)
    span = superlinear_range(rows)
    title = f"{args.file}: {args.runs} runs per size, {args.seconds:g} s, seed {args.seed}"
    write_outputs(args, rows, COLUMNS, draw=lambda path: draw_scaling(rows, title, path),
                  title=f"{title}\n{summary(rows)}", superlinear_range=list(span) if span else None,
                  file=args.file, runs=args.runs, seconds=args.seconds, seed=args.seed, profile=args.profile)
    return 0
