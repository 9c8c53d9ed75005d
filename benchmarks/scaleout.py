"""Ray benchmark: an experiment of several runs sequentially against on a local Ray, one run's
simulations on Ray actors against in one process, and Ray's own overheads (issue 15).

- ``btc experiment --runs N`` with the README job's settings at a shorter length (``--generations``),
  ``--engine local`` then ``--engine ray``, each in a fresh process (the compiled modules already in
  Taichi's offline cache: both are timed second);
- ``btc evolve`` of the same settings, in one process and with ``--engine ray``;
- Ray's overheads: starting a local Ray, the first task's round trip (a worker process starts),
  an actor's creation, and the round trip of a call on a live actor (what one generation's
  migration-free evaluation adds per actor);
- the expected wall time of the paper's 20-run experiment on k machines of c cores, worked out
  from the measured per-generation cost of one single-threaded run (runs are independent tasks).

Prints a table and writes JSON.

    .venv/bin/python benchmarks/scaleout.py [--runs 4] [--generations 12]
        [--out benchmarks/results/scaleout.json]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import machine, write_result  # noqa: E402

BTC = [sys.executable, "-m", "btlang.cli.main"]
JOB = ["--islands", "6", "--pop", "128", "--fresh", "64", "--quiet"]  # the README's main job, shorter


def timed(args: list[str], cwd: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([*BTC, *args], check=True, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def ray_overheads() -> dict[str, float]:
    import ray

    t0 = time.perf_counter()
    ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    started = time.perf_counter() - t0

    @ray.remote
    def nothing() -> int:
        return 1

    @ray.remote
    class Echo:
        def call(self, x: int) -> int:
            return x

    t0 = time.perf_counter()
    ray.get(nothing.remote())
    first_task = time.perf_counter() - t0
    t0 = time.perf_counter()
    actor = Echo.remote()  # type: ignore[attr-defined]
    ray.get(actor.call.remote(0))
    actor_created = time.perf_counter() - t0
    t0 = time.perf_counter()
    for i in range(100):
        ray.get(actor.call.remote(i))
    call = (time.perf_counter() - t0) / 100
    ray.shutdown()
    return {"start_local_ray_s": started, "first_task_s": first_task, "actor_creation_s": actor_created,
            "actor_call_round_trip_ms": call * 1000}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=4, help="runs of the experiment (default 4)")
    ap.add_argument("--generations", type=int, default=12, help="generations per run (default 12)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/scaleout.json"))
    args = ap.parse_args()
    job = [*JOB, "--generations", str(args.generations)]
    results: dict = {"machine": machine(), "platform": platform.platform(),
                     "python": platform.python_version(), "runs": args.runs, "generations": args.generations,
                     "settings": job}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        # warm Taichi's offline cache for both thread settings (in-process and Ray's workers)
        timed(["experiment", "--runs", "1", *job, "--out", str(work / "warm-local")], ROOT)
        timed(["experiment", "--runs", "2", *job, "--out", str(work / "warm-ray"), "--engine", "ray"], ROOT)
        t_local = timed(["experiment", "--runs", str(args.runs), *job, "--out", str(work / "local")], ROOT)
        t_ray = timed(["experiment", "--runs", str(args.runs), *job, "--out", str(work / "ray"),
                       "--engine", "ray"], ROOT)
        same = (work / "local" / "table2.json").read_text() == (work / "ray" / "table2.json").read_text()
        e_local = timed(["evolve", *job, "--out", str(work / "evolve-local")], ROOT)
        e_ray = timed(["evolve", *job, "--out", str(work / "evolve-ray"), "--engine", "ray"], ROOT)
    results["experiment"] = {"local_s": t_local, "ray_s": t_ray, "speedup": t_local / t_ray,
                             "same_table2": same}
    results["evolve"] = {"local_s": e_local, "ray_s": e_ray, "speedup": e_local / e_ray}
    results["overheads"] = ray_overheads()
    # a run's cost on one core: the Ray experiment ran cpu_count runs at a time, one core each
    cores = os.cpu_count() or 1
    per_run_one_core = t_ray / math.ceil(args.runs / cores)
    per_generation = per_run_one_core / args.generations
    results["projection"] = {
        "per_generation_one_core_s": per_generation,
        "paper_20_runs_of_79_generations": {
            f"{k} machines x {c} cores": math.ceil(20 / (k * c)) * 79 * per_generation
            for k, c in ((1, 2), (1, 16), (4, 16), (20, 1))},
    }
    ov = results["overheads"]
    print(f"machine: {results['machine']}")
    print(f"{'what':<52} {'local':>9} {'ray':>9} {'speedup':>8}")
    print(f"{f'btc experiment --runs {args.runs} ({args.generations} gens)':<52} {t_local:9.1f} {t_ray:9.1f} "
          f"{t_local / t_ray:8.2f}   same Table 2: {same}")
    print(f"{f'btc evolve ({args.generations} gens)':<52} {e_local:9.1f} {e_ray:9.1f} {e_local / e_ray:8.2f}")
    print(f"Ray: start {ov['start_local_ray_s']:.1f} s, first task {ov['first_task_s']:.2f} s, actor "
          f"{ov['actor_creation_s']:.2f} s, actor call {ov['actor_call_round_trip_ms']:.2f} ms")
    print(f"one generation of one run on one core: {per_generation:.2f} s; "
          "the paper's 20 runs x 79 generations:")
    for where, secs in results["projection"]["paper_20_runs_of_79_generations"].items():
        print(f"  {where:<22} {secs / 60:7.1f} min")
    write_result(Path(args.out), results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
