"""Evolve controllers for an objective of your own: push the frisbee, and push it together.

    python examples/drivers/custom_fitness.py [--weight 1.0] [--islands 2] [--pop 32]
                                              [--generations 30] [--robots 9] [--seconds 60]
                                              [--fresh 64] [--seed 0] [--out runs/cooperative] [--tiny]

One run of btlang's default EA (``btlang.evolve``, without the real swarm) with a fitness function
of this script's own instead of the paper's f_evo: every simulation, a ``btlang.Episode``, scores

    f_raw + w * push * coop

where f_raw is the paper's fitness of that simulation (the frisbee's progress toward -x), ``push``
the mean fraction of the swarm in the pushing zone and ``coop`` how aligned the pushing robots'
headings are (0..1), both from ``episode.metrics()`` (the paper's behaviour metrics, docs/analysis.md),
and w is ``--weight``. ``coop`` alone would pay a lone pusher in full (one robot is perfectly aligned
with itself); times ``push`` it pays many robots pushing the same way. The same function picks the
champion: the candidates are evaluated on ``--fresh`` held-out scenarios with it.

Prints the champion, its fresh fitness by this objective (mean and 95% interval), its paper's
fitness f_raw on the same scenarios, and the behaviour metrics of its first fresh scenario; writes
them to ``OUT/custom_fitness.json`` (the run is ``OUT/run``: every ``btc runs`` command reads it;
``btc evolve --resume`` cannot continue it, the store cannot hold this function). A Python fitness
costs a recorded, tick-by-tick simulation (docs/benchmarks.md, "A fitness of your own"): at the
default size about a minute on two cores (60 s on the 2-core VM). ``--tiny`` (what the tests
run): two islands of 16, 2 generations of 3 s, 8 fresh scenarios. Uses only ``btlang.__all__``
(docs/api.md).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import btlang


def arguments(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--weight", type=float, default=1.0, help="w, the weight of push * coop (default 1)")
    p.add_argument("--islands", type=int, default=2, help="islands (default 2)")
    p.add_argument("--pop", type=int, default=32, help="population per island (default 32)")
    p.add_argument("--generations", type=int, default=30, help="generations (default 30)")
    p.add_argument("--robots", type=int, default=9, help="swarm size (default 9)")
    p.add_argument("--seconds", type=float, default=60.0,
                   help="simulated seconds per evaluation (default 60)")
    p.add_argument("--fresh", type=int, default=64, help="held-out scenarios per candidate (default 64)")
    p.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    p.add_argument("--out", default="runs/cooperative", help="folder of the run and custom_fitness.json")
    p.add_argument("--tiny", action="store_true", help="a tiny run (for tests)")
    args = p.parse_args(argv)
    if args.tiny:
        args.pop, args.generations, args.seconds, args.fresh = 16, 2, 3.0, 8
    return args


def cooperative(weight: float) -> Callable[[btlang.Episode], float]:
    """The fitness function: f_raw + weight * push * coop of one simulation."""
    def cooperative_fitness(episode: btlang.Episode) -> float:
        m = episode.metrics()
        return episode.f_raw + weight * m["push"] * m["coop"]

    return cooperative_fitness


def evolve(args: argparse.Namespace, out: Path) -> btlang.Run:
    # the elite and the migrants scale with pop, as btc evolve --pop's (the paper's 64 and 8 of 256)
    config = btlang.EAConfig.preset("default", islands=args.islands, pop=args.pop,
                                    generations=args.generations, robots=args.robots,
                                    seconds=args.seconds, seed=args.seed, real_swarm=False)

    def progress(g: btlang.Generation) -> None:
        if g.generation % 5 == 0 or g.generation + 1 == args.generations:
            print(f"generation {g.generation + 1:>3}/{args.generations}: EA fitness {g.ea_fitness:+.3f} "
                  f"(f_raw + {args.weight:g} push*coop, the EA's own figure)", flush=True)

    return btlang.evolve(config, out / "run", fresh=args.fresh, fitness=cooperative(args.weight),
                         progress=progress)


def champion_figures(run: btlang.Run) -> dict:
    """The champion's fresh figures: by the objective (the run's own), and f_raw and the behaviour
    metrics on the same held-out scenarios."""
    best = run.fresh[0]
    world = btlang.SimConfig(robots=best.robots, seconds=best.seconds, profile=best.profile, start=best.start)
    paper = btlang.simulate(run.champion, world, sims=best.n, seed=best.seed, logs=1)
    return {"champion": btlang.to_text(run.champion, width=10_000), "directory": str(run.directory),
            "fitness": run.fitness, "fresh": {"mean": best.mean, "ci95": best.ci95, "n": best.n,
                                              "seed": best.seed, "start": best.start},
            "f_raw": {"mean": paper.mean, "ci95": paper.ci95},
            "metrics_scenario_0": btlang.metrics(paper.logs[0])}


def main(argv: list[str] | None = None) -> int:
    args = arguments(argv)
    out = Path(args.out)
    started = time.monotonic()
    try:
        run = evolve(args, out)
        if not run.fresh:
            raise btlang.BtlangError("the run has no fresh evaluation (give --fresh 1 or more)")
        figures = dict(champion_figures(run), weight=args.weight, wall_seconds=time.monotonic() - started)
    except btlang.BtlangError as err:
        print(f"custom_fitness: error: {err}", file=sys.stderr)
        return 1
    fresh, paper = figures["fresh"], figures["f_raw"]
    print(f"\nchampion ({run.fitness}):\n{btlang.to_text(run.champion)}")
    print(f"fresh fitness f_raw + {args.weight:g} push*coop over {fresh['n']} held-out runs: "
          f"{fresh['mean']:+.4f} ± {fresh['ci95']:.4f} (95%), seed {fresh['seed']}")
    print(f"the paper's fitness f_raw on the same runs: {paper['mean']:+.4f} ± {paper['ci95']:.4f} (95%)")
    print("behaviour metrics, first held-out run: "
          + "  ".join(f"{k} {v:.3f}" for k, v in figures["metrics_scenario_0"].items()))
    (out / "custom_fitness.json").write_text(json.dumps(figures, indent=1) + "\n")
    print(f"wrote {out / 'custom_fitness.json'} ({figures['wall_seconds']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
