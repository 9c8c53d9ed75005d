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


def draw(results: list[tuple[str, np.ndarray, np.ndarray]], edges: np.ndarray, title: str,
         path: str) -> None:
    from btlang.analysis.figures import COLOURS, new_figure, save_figure

    width = (edges[1] - edges[0]) * 0.8 / len(results)
    centres = (edges[:-1] + edges[1:]) / 2
    with new_figure(width=8.0) as (fig, ax):
        for k, (name, distance, fitness) in enumerate(results):
            index = np.clip(np.searchsorted(edges, distance, side="right") - 1, 0, len(edges) - 2)
            data = [fitness[index == b] for b in range(len(centres))]
            where = [c + (k - (len(results) - 1) / 2) * width for c in centres]
            keep = [i for i, d in enumerate(data) if len(d) > 1]
            if not keep:
                continue
            parts = ax.violinplot([data[i] for i in keep], positions=[where[i] for i in keep], widths=width,
                                  showextrema=True, showmedians=True)
            colour = COLOURS[k % len(COLOURS)]
            for body in parts["bodies"]:  # type: ignore[attr-defined]
                body.set_facecolor(colour)
                body.set_alpha(0.4)
            for line in ("cmins", "cmaxes", "cbars", "cmedians"):
                parts[line].set_color(colour)
            ax.plot([], [], color=colour, lw=6, alpha=0.5, label=name)
        ax.set_xlabel("mean starting distance of the robots from the frisbee (m)")
        ax.set_ylabel("fitness f (dimensionless)")
        ax.set_title(title)
        ax.legend(loc="upper right")
        save_figure(fig, path)


def run(args: argparse.Namespace) -> int:
    from btlang.analysis.perturb import bin_edges, binned, draw_starts, simulate_starts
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
    starts = draw_starts(world, args.sims, np.random.default_rng(args.seed), tuple(args.sigma))
    edges = bin_edges(starts.distance, args.bins)
    results = []
    with stoppable(), progress(args.sims * len(trees), "simulations") as advance:
        for name, tree in trees:
            f = simulate_starts(tree, world, starts, args.seed, advance, args.engine, args.address)
            results.append((name, starts.distance, f))
    rows = [{"tree": name, **r} for name, d, f in results for r in binned(d, f, edges)]
    title = (f"{args.robots} robots, {args.seconds:g} s, {args.sims} starts "
             f"({starts.drawn - args.sims} rejected), seed {args.seed}")
    totals = {name: float(f.mean()) for name, _, f in results}
    write_outputs(args, rows, COLUMNS, draw=lambda path: draw(results, edges, title, path), title=title,
                  mean_fitness=totals, robots=args.robots, seconds=args.seconds, sims=args.sims,
                  seed=args.seed, sigma=list(args.sigma), rejected=starts.drawn - args.sims)
    return 0
