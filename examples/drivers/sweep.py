"""Sweep the EA's population size and evaluations per individual: one run per pair, a figure and
a JSON summary of each champion's fresh fitness.

    python examples/drivers/sweep.py [--pops 16 32 64] [--evaluations 1 2] [--islands 2]
                                     [--generations 15] [--seconds 20] [--fresh 32] [--seed 0]
                                     [--out runs/sweep] [--tiny]

For every population P and evaluation count E, one run of btlang's default EA (``btlang.evolve``:
the engine ``btc evolve`` runs, without the real swarm) with ``--islands`` islands of P
individuals, each simulated E times per generation, for ``--generations`` generations, in
``OUT/pop{P}-evals{E}`` (every ``btc runs`` command reads it). Its champion is the best candidate
by fresh fitness: mean f_raw over ``--fresh`` held-out scenarios, with the 95% half-width of that
mean. Writes ``OUT/sweep.json`` (per run: settings, simulations spent, final EA fitness, the
champion's tree and fresh fitness) and ``OUT/sweep.png`` (fresh fitness against population, one
line per evaluation count, 95% intervals as error bars). At the default size it takes a few
minutes on two cores; ``--tiny`` (what the tests run): population 16, evaluations 1 and 2,
2 generations of 3 s, 8 fresh scenarios. Uses only ``btlang.__all__`` (docs/api.md).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import btlang  # noqa: E402


def arguments(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pops", type=int, nargs="+", default=[16, 32, 64], metavar="P",
                   help="population sizes per island (default 16 32 64)")
    p.add_argument("--evaluations", type=int, nargs="+", default=[1, 2], metavar="E",
                   help="simulations of every individual per generation (default 1 2)")
    p.add_argument("--islands", type=int, default=2, help="islands per run (default 2)")
    p.add_argument("--generations", type=int, default=15, help="generations per run (default 15)")
    p.add_argument("--seconds", type=float, default=20.0,
                   help="simulated seconds per evaluation (default 20)")
    p.add_argument("--fresh", type=int, default=32, help="held-out scenarios per candidate (default 32)")
    p.add_argument("--seed", type=int, default=0, help="run seed, the same for every run (default 0)")
    p.add_argument("--out", default="runs/sweep", help="folder of the runs, sweep.json and sweep.png")
    p.add_argument("--tiny", action="store_true", help="a tiny sweep (for tests)")
    args = p.parse_args(argv)
    if args.tiny:
        args.pops, args.evaluations, args.generations, args.seconds, args.fresh = [16], [1, 2], 2, 3.0, 8
    return args


def one_run(args: argparse.Namespace, pop: int, evaluations: int, out: Path) -> dict:
    # the elite and the migrants scale with pop, as btc evolve --pop's (the paper's 64 and 8 of 256)
    config = btlang.EAConfig.preset("default", islands=args.islands, pop=pop, evaluations=evaluations,
                                    generations=args.generations, seconds=args.seconds, seed=args.seed,
                                    real_swarm=False)
    started = time.monotonic()
    run = btlang.evolve(config, out / f"pop{pop}-evals{evaluations}", fresh=args.fresh)
    best = run.fresh[0] if run.fresh else None
    row = {"pop": pop, "evaluations": evaluations, "islands": args.islands, "generations": run.generations,
           "seconds": args.seconds, "seed": args.seed, "directory": str(run.directory),
           "simulations": args.islands * pop * evaluations * run.generations,
           "ea_fitness": run.history[-1].ea_fitness if run.history else None,
           "champion": btlang.to_text(run.champion, width=10_000) if run.champion else None,
           "fresh_mean": best.mean if best else None, "fresh_ci95": best.ci95 if best else None,
           "fresh_n": best.n if best else 0, "fresh_seed": best.seed if best else None,
           "wall_seconds": time.monotonic() - started}
    print(f"pop {pop:>4} x {evaluations} evaluations: fresh fitness {row['fresh_mean']:+.3f} "
          f"± {row['fresh_ci95']:.3f} (95%, {row['fresh_n']} scenarios), {row['wall_seconds']:.0f} s",
          flush=True)
    return row


def draw(rows: list[dict], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for e in sorted({r["evaluations"] for r in rows}):
        mine = sorted((r for r in rows if r["evaluations"] == e), key=lambda r: r["pop"])
        ax.errorbar([r["pop"] for r in mine], [r["fresh_mean"] for r in mine],
                    yerr=[r["fresh_ci95"] for r in mine], marker="o", capsize=3,
                    label=f"{e} evaluation{'s' if e > 1 else ''} per individual")
    ax.set_xscale("log", base=2)
    ax.set_xlabel("population per island")
    ax.set_ylabel("champion's fresh fitness f_raw (95% interval)")
    ax.set_title(f"EA sweep: {rows[0]['islands']} islands, {rows[0]['generations']} generations")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    args = arguments(argv)
    out = Path(args.out)
    try:
        rows = [one_run(args, pop, e, out) for pop in args.pops for e in args.evaluations]
    except btlang.BtlangError as err:
        print(f"sweep: error: {err}", file=sys.stderr)
        return 1
    (out / "sweep.json").write_text(json.dumps({"runs": rows}, indent=1) + "\n")
    draw(rows, out / "sweep.png")
    print(f"wrote {out / 'sweep.json'} and {out / 'sweep.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
