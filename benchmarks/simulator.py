"""Simulator throughput benchmark (recorded in docs/benchmarks.md, "Simulator").

Robot control-steps per second for nine robots, 60 s runs, a seeded population
of ~130-node random trees under the avoiding prefix, batches of 256/1024/4096
simulations, for each backend; compile time apart (cold: empty caches; cached:
Taichi offline cache warm); peak memory; and the wall time of one 256-individual
generation. Each case runs in its own process (so peak RSS is per case).
Rows for the GPU arches follow wherever Taichi can use them: Vulkan (on a machine
without a GPU, Mesa's software driver: a CPU, for the record) and CUDA.

    .venv/bin/python benchmarks/simulator.py [--quick] [--out benchmarks/results/simulator.json]

Prints a table and writes JSON. Wall and CPU seconds are both reported: on a
shared machine CPU time shows what the code costs when other jobs steal cores.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import machine, write_result  # noqa: E402
from runtime.taichi_env import arch_usable  # noqa: E402

ROBOTS = 9
SECONDS = 60.0
TREE_NODES = 130
POPULATION = 256

CASE = r"""
import json, os, resource, sys, time
import numpy as np
t_import = time.perf_counter()
from btlang.ast import node_count, with_prefix
from btlang.gp import random_tree_of_size
from runtime.config import SimConfig
from runtime.simulator import Simulator
backend, sims, n_trees, repeats = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
arch = sys.argv[5]
rng = np.random.default_rng(2019)
trees = [with_prefix(random_tree_of_size(rng, %(nodes)d, 10)) for _ in range(n_trees)]
cfg = SimConfig(robots=%(robots)d, seconds=%(seconds)r)
t0 = time.perf_counter()
sim = Simulator(cfg, max_sims=sims, backend=backend, max_trees=n_trees, arch=arch)
tree_of_sim = np.arange(sims) %% n_trees
t1 = time.perf_counter()
c1 = time.process_time()
sim.reset(np.arange(sims), 1)
sim.load(trees, tree_of_sim)           # specialised: generates and imports the module here
sim.run(1)                             # first launch: Taichi compiles (or loads from its cache)
t2 = time.perf_counter()
c2 = time.process_time()
best_wall, best_cpu = 1e9, 1e9
for _ in range(repeats):
    w, c = time.perf_counter(), time.process_time()
    res = sim.evaluate(trees, tree_of_sim, np.arange(sims), seed=7)
    best_wall = min(best_wall, time.perf_counter() - w)
    best_cpu = min(best_cpu, time.process_time() - c)
steps = sims * cfg.ticks * cfg.robots
print("RESULT " + json.dumps({
    "backend": backend, "arch": arch, "sims": sims, "trees": n_trees,
    "mean_tree_nodes": float(np.mean([node_count(t) for t in trees])),
    "setup_s": t1 - t0, "compile_s": t2 - t1, "compile_cpu_s": c2 - c1,
    "wall_s": best_wall, "cpu_s": best_cpu,
    "steps_per_s": steps / best_wall, "steps_per_cpu_s": steps / best_cpu,
    "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    "f_raw_mean": float(res.f_raw.mean()),
}))
"""


def run_case(backend: str, sims: int, n_trees: int, repeats: int, cache: str, arch: str = "cpu") -> dict:
    src = CASE % {"nodes": TREE_NODES, "robots": ROBOTS, "seconds": SECONDS}
    env = dict(os.environ, BTLANG_CACHE=cache)
    out = subprocess.run(
        [sys.executable, "-c", src, backend, str(sims), str(n_trees), str(repeats), arch],
        capture_output=True,
        text=True,
        env=env,
        timeout=3600,
    )
    if out.returncode != 0:
        raise SystemExit(f"case {backend}/{sims} failed:\n{out.stderr[-3000:]}")
    line = [x for x in out.stdout.splitlines() if x.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT ") :])


# batches per GPU arch: the software Vulkan driver is a slow CPU; a CUDA GPU wants big batches
GPU_BATCHES = {"vulkan": (256,), "cuda": (1024, 4096, 16384)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="batches 256 and 1024 only, one repeat")
    ap.add_argument("--out", default="benchmarks/results/simulator.json")
    args = ap.parse_args()
    batches = (256, 1024) if args.quick else (256, 1024, 4096)
    repeats = 1 if args.quick else 2
    rows = []
    with tempfile.TemporaryDirectory(prefix="btlang-bench-") as cache:
        # bytecode: a population of 256 distinct trees; cold (empty cache) then cached compile
        for sims in batches:
            rows.append({"case": "bytecode cold", **run_case("bytecode", sims, POPULATION, repeats, cache)})
            rows.append({"case": "bytecode cached", **run_case("bytecode", sims, POPULATION, 1, cache)})
        # specialised: one tree for every simulation (a population would compile one module per tree set)
        for sims in batches:
            rows.append({"case": "specialised 1 tree", **run_case("specialised", sims, 1, repeats, cache)})
        rows.append({"case": "bytecode 1 tree", **run_case("bytecode", 1024, 1, repeats, cache)})
        for arch, gpu_batches in GPU_BATCHES.items():
            if not arch_usable(arch):
                print(f"{arch}: not usable here, no rows")
                continue
            for sims in gpu_batches:
                row = run_case("bytecode", sims, POPULATION, 1, cache, arch)
                rows.append({"case": f"bytecode {arch}", **row})
    gen = next(r for r in rows if r["case"] == "bytecode cached" and r["sims"] == 256)
    summary = {
        "machine": machine(),
        "processor": platform.processor() or platform.platform(),
        "load_average_at_end": os.getloadavg(),
        "python": platform.python_version(),
        "robots": ROBOTS,
        "seconds": SECONDS,
        "tree_nodes_target": TREE_NODES,
        "generation_256_wall_s": gen["wall_s"],
        "rows": rows,
    }
    print(
        f"{'case':20} {'sims':>5} {'trees':>5} {'compile s':>9} {'cpu':>6} "
        f"{'run wall s':>10} {'run cpu s':>9} "
        f"{'Msteps/s':>9} {'Msteps/cpu-s':>12} {'peak MB':>8}"
    )
    for r in rows:
        print(
            f"{r['case']:20} {r['sims']:5d} {r['trees']:5d} {r['compile_s']:9.2f} {r['compile_cpu_s']:6.2f} "
            f"{r['wall_s']:10.3f} "
            f"{r['cpu_s']:9.3f} {r['steps_per_s'] / 1e6:9.2f} {r['steps_per_cpu_s'] / 1e6:12.2f} "
            f"{r['peak_rss_mb']:8.0f}"
        )
    print(f"one generation (256 individuals x 60 s x 9 robots): {gen['wall_s']:.3f} s wall")
    print(f"finished at {time.strftime('%Y-%m-%d %H:%M:%S')}")
    write_result(Path(args.out), summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
