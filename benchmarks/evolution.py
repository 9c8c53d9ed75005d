"""Benchmark: the island-model EA at the paper's defaults for a fixed wall time.

Spec section 7 / issue #5. Nine islands of 256 individuals, one 60 s evaluation of nine
robots each per generation (all islands in one simulator launch), for ``--wall-minutes``
of wall time (default 10). Records, per generation, the wall time, the EA fitness (as the
paper's Table 2: the mean over islands of each island's fittest individual's mean fitness),
the best island's, and the population mean of the generation's evaluations; reports
generations per minute and compile time apart. Paper anchor: 84
generations of 12.2 s, final mean EA fitness 0.21 (best 0.30). Targets: 84 generations
on all nine islands in under 15 minutes, mean EA fitness >= 0.21 at the end.

Prints a table and writes ``benchmarks/results/evolution.json``. Smaller runs:

    python benchmarks/evolution.py --wall-minutes 3 --islands 3 --pop 64 --seconds 20
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time
from pathlib import Path

import numpy as np

from btlang.evolution.config import EAConfig
from btlang.evolution.run import Evolution, write_atomic

RESULTS = Path(__file__).resolve().parent / "results" / "evolution.json"
PAPER = {"generations": 84, "seconds_per_generation": 12.2, "ea_fitness": 0.21, "best_run_ea_fitness": 0.30}


def main(argv: list[str] | None = None) -> int:
    d = EAConfig()
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--wall-minutes", type=float, default=10.0, help="wall time to evolve for (default 10)")
    p.add_argument("--max-generations", type=int, default=None, help="stop after this many generations")
    p.add_argument("--islands", type=int, default=d.islands)
    p.add_argument("--pop", type=int, default=d.pop)
    p.add_argument("--seconds", type=float, default=d.seconds)
    p.add_argument("--robots", type=int, default=d.robots)
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--backend", default=d.backend)
    p.add_argument("--arch", default=d.arch)
    p.add_argument("--out", type=Path, default=RESULTS)
    args = p.parse_args(argv)

    elite = max(1, round(args.pop * d.elite / d.pop))
    migrants = min(d.migrants, args.pop - elite)
    config = EAConfig(islands=args.islands, pop=args.pop, elite=elite, migrants=migrants,
                      seconds=args.seconds, robots=args.robots, seed=args.seed, backend=args.backend,
                      arch=args.arch, real_swarm=False, generations=args.max_generations or 10**6)
    t0 = time.perf_counter()
    evo = Evolution.new(config)
    evo.evaluate([evo.islands[0].population[0].tree], np.zeros(1, dtype=np.uint32))  # compile
    compile_s = time.perf_counter() - t0
    rows = []
    start = time.perf_counter()
    limit = args.wall_minutes * 60.0
    print(f"{config.islands} islands x {config.pop} x {config.robots} robots x {config.seconds:g}s; "
          f"compile+init {compile_s:.1f}s; evolving for {args.wall_minutes:g} min", flush=True)
    print(f"{'gen':>4} {'wall s':>8} {'EA fit':>7} {'best':>7} {'pop mean':>8} {'sims/s':>8}")
    while not evo.done and time.perf_counter() - start < limit:
        s = evo.step()
        wall = time.perf_counter() - start
        row = {"generation": s.generation + 1, "wall_s": round(wall, 2), "ea_fitness": s.ea_fitness,
               "best": float(max(s.best)), "population_mean": s.population_mean,
               "sims_per_s": round(s.sims_per_second, 1)}
        rows.append(row)
        print(f"{row['generation']:>4} {wall:8.1f} {row['ea_fitness']:+7.3f} {row['best']:+7.3f} "
              f"{row['population_mean']:+8.3f} {row['sims_per_s']:8.0f}", flush=True)
    wall = time.perf_counter() - start
    gens = len(rows)
    per_min = gens / (wall / 60.0) if wall > 0 else 0.0
    robot_steps = gens * config.islands * config.pop * config.robots * round(config.seconds / 0.1)
    result = {
        "machine": f"{platform.machine()} {os.cpu_count()}-core {platform.system()}",
        "python": sys.version.split()[0],
        "config": config.to_dict(),
        "compile_and_init_s": round(compile_s, 2),
        "wall_s": round(wall, 2),
        "generations": gens,
        "generations_per_minute": round(per_min, 3),
        "seconds_per_generation": round(wall / gens, 2) if gens else None,
        "robot_steps_per_s": round(robot_steps / wall, 0) if wall > 0 else None,
        "final_ea_fitness": rows[-1]["ea_fitness"] if rows else None,
        "final_best_fitness": rows[-1]["best"] if rows else None,
        "final_population_mean": rows[-1]["population_mean"] if rows else None,
        "minutes_for_84_generations": round(84 / per_min, 1) if per_min else None,
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "paper": PAPER,
        "curve": rows,
    }
    print(f"\n{gens} generations in {wall:.0f}s: {per_min:.2f} generations/min "
          f"(84 generations would take {result['minutes_for_84_generations']} min); "
          f"final EA fitness {result['final_ea_fitness']:.3f}, best {result['final_best_fitness']:.3f}, "
          f"population mean {result['final_population_mean']:.3f}; "
          f"peak RSS {result['peak_rss_mb']} MB")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
