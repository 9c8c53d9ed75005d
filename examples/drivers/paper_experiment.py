"""Run the paper's experiment (N independent runs of the island-model EA) and print its Table 2
beside the paper's.

    python examples/drivers/paper_experiment.py [--size small|paper] [--runs N] [--seed 0]
                                                [--fresh N] [--out runs/paper-experiment]
                                                [--figure PNG] [--engine local|ray]
                                                [--address HOST:PORT] [--tiny]

``btlang.experiment`` with btlang's default EA (``btlang.EAConfig.preset("default")``: 16
minutes of experiment time, 79 generations, the in-swarm "real" experiment loading each
island's fittest every 2 minutes: seven segments, as the paper's Table 2), run k with seed
SEED + k - 1 in ``OUT/run-KK``: what ``btc experiment --runs N --out OUT`` runs, and ``btc
experiment --resume OUT`` (or this script again with the same settings) continues it. Then
Table 2: per run f_EA (the EA's own fitness at the last generation), f_real k (the real swarm's
fitness in segment k) and the champion's fresh fitness on ``--fresh`` held-out scenarios; their
mean and σ; and the paper's mean and σ under them. Figure 2 goes to ``--figure`` (default
``OUT/figure2.png``).

Sizes: ``--size small`` (default) is 3 runs of 2 islands of 32, every other setting the paper's
(nine robots, 60-s evaluations, 79 generations, seven real-swarm segments), 64 fresh scenarios:
about 3 minutes on two cores (53 s a run on the 2-core VM). ``--size paper`` is the paper's: 20
runs of btlang's default islands (nine of 256), 256 fresh scenarios: hours on a workstation
(``--engine ray`` runs them as Ray tasks on this machine's cores, or with ``--address`` on a
cluster). ``--runs`` and ``--fresh`` override the size's. ``--tiny`` (what the tests run): 2
runs of 2 islands of 16, 3 generations of 4 robots for 5 s, a real-swarm load every 12 s, 8
fresh scenarios: seconds. Uses only ``btlang.__all__`` (docs/api.md).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import btlang

# The paper's Table 2: mean and σ over its 20 runs of f_EA and f_real by 2-minute segment.
PAPER = {
    "mean": {"f_EA": 0.205, "f_real": [0.004, 0.003, 0.046, 0.060, 0.061, 0.033, 0.085]},
    "σ": {"f_EA": 0.037, "f_real": [0.053, 0.062, 0.084, 0.066, 0.054, 0.076, 0.113]},
}
# Each size: (runs, fresh scenarios, EAConfig settings over the default preset)
SIZES = {"small": (3, 64, dict(islands=2, pop=32)), "paper": (20, 256, {})}
TINY = dict(islands=2, pop=16, generations=3, robots=4, seconds=5.0, swap_every=12.0)


def arguments(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--size", choices=list(SIZES), default="small",
                   help="small: 3 runs of 2 islands of 32, minutes (default); paper: 20 runs of 9 x 256, "
                        "hours")
    p.add_argument("--runs", type=int, help="independent runs (default: the size's, 3 or 20)")
    p.add_argument("--seed", type=int, default=0, help="run 1's seed; run k has SEED + k - 1 (default 0)")
    p.add_argument("--fresh", type=int,
                   help="held-out scenarios per candidate in each run's fresh evaluation (default: the "
                        "size's, 64 or 256)")
    p.add_argument("--out", default="runs/paper-experiment", help="the experiment folder")
    p.add_argument("--figure", help="Figure 2, .png or .svg (default OUT/figure2.png)")
    p.add_argument("--engine", choices=["local", "ray"], default="local",
                   help="local: one run after another in this process (default); ray: as Ray tasks")
    p.add_argument("--address", help="with --engine ray: the Ray cluster to join (HOST:PORT)")
    p.add_argument("--tiny", action="store_true", help="a tiny experiment (for tests)")
    args = p.parse_args(argv)
    runs, fresh, _ = (2, 8, None) if args.tiny else SIZES[args.size]
    args.runs = runs if args.runs is None else args.runs
    args.fresh = fresh if args.fresh is None else args.fresh
    return args


def config(args: argparse.Namespace) -> btlang.EAConfig:
    settings = TINY if args.tiny else SIZES[args.size][2]
    return btlang.EAConfig.preset("default", seed=args.seed, **settings)


def progress(total: int, runs: int):
    """A line every 10 generations of each run and at its last."""
    def show(run: int, generation: btlang.Generation) -> None:
        g = generation.generation + 1
        if g % 10 == 0 or g == total:
            print(f"run {run}/{runs}: generation {g}/{total}, EA fitness {generation.ea_fitness:+.3f}",
                  flush=True)

    return show


def cell(value: object) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def paper_rows(columns: list[str]) -> list[dict]:
    rows = []
    for label, figures in PAPER.items():
        row: dict = {"run": f"paper {label}", "f_EA": figures["f_EA"]}
        row.update({f"f_real{k + 1}": v for k, v in enumerate(figures["f_real"])})
        rows.append({c: row.get(c) for c in columns})
    return rows


def print_table(columns: list[str], rows: list[dict], paper: list[dict]) -> None:
    """Our Table 2, then the paper's mean and σ in the same columns."""
    text = [[cell(r.get(c)) for c in columns] for r in rows + paper]
    widths = [max(len(c), *(len(t[i]) for t in text)) for i, c in enumerate(columns)]

    def line(cells: list[str]) -> str:
        return "  ".join(v.rjust(w) for v, w in zip(cells, widths, strict=True))

    print(line(columns))
    for k, cells in enumerate(text):
        if k == len(rows):
            print("-" * len(line(columns)))
        print(line(cells))


def run(args: argparse.Namespace) -> btlang.Experiment:
    """The experiment in ``--out``, begun or continued, to its end."""
    ea = config(args)
    print(f"{args.runs} runs of the {ea.ea} EA ({ea.islands} islands x {ea.pop}, {ea.total_generations} "
          f"generations, seeds {args.seed}..{args.seed + args.runs - 1}) in {args.out}, engine {args.engine}",
          flush=True)
    return btlang.experiment(ea, args.runs, args.out, fresh=args.fresh, engine=args.engine,
                             address=args.address, progress=progress(ea.total_generations, args.runs))


def report(experiment: btlang.Experiment, figure: str) -> None:
    """Table 2 beside the paper's (f_real up to its seven segments at least), and Figure 2."""
    columns, rows = experiment.table2()
    reals = sum(c.startswith("f_real") for c in columns)
    wide = [c for c in columns if c != "fresh"] + [f"f_real{k}" for k in range(reals + 1, 8)] + ["fresh"]
    print(f"\nTable 2 ({'finished' if experiment.finished else 'unfinished'}): f_EA, the EA's fitness at the "
          "last generation; f_real k, the real swarm in segment k; fresh, the champion on held-out scenarios")
    print_table(wide, rows, paper_rows(wide))
    experiment.figure2(figure)
    print(f"wrote {figure}")


def main(argv: list[str] | None = None) -> int:
    args = arguments(argv)
    try:
        report(run(args), args.figure or str(Path(args.out) / "figure2.png"))
    except btlang.BtlangError as err:
        print(f"paper_experiment: error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
