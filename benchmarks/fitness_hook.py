"""Benchmark: what a Python fitness (``btlang.evolve(..., fitness=f)``) costs against the default.

Recorded in docs/benchmarks.md ("A fitness of your own") and docs/api.md. One small evolution
(btlang's default EA, ``--islands`` x ``--pop``, ``--generations``, nine robots x ``--seconds``,
no real swarm, ``--fresh`` held-out scenarios per candidate) run with four fitnesses, in one
process after a warm-up run (so no case pays the compile), alternating the cases for
``--repeats`` rounds:

- ``default``: no function, the paper's f_evo computed inside the kernel (one launch per batch);
- ``f_evo``: ``lambda e: e.f_evo``, the same number through the hook: the same run, generation for
  generation (checked), so its extra time is the recorded run and the Python calls alone;
- ``f_raw``: ``lambda e: e.f_raw``, the trivial function (another run: it selects on f_raw);
- ``f_raw+coop``: ``e.f_raw + 0.5 * push * coop`` from ``e.metrics()`` (the driver
  examples/drivers/custom_fitness.py's objective), a function that does some numpy work.

Per case: the EA's wall time (to the last generation), the fresh evaluation's (the rest of
``evolve``), the whole, and each as a multiple of the default's in the same round. Prints a
markdown table and writes ``benchmarks/results/fitness_hook.json``.

    .venv/bin/python benchmarks/fitness_hook.py                       # about 5 minutes on 2 cores
    .venv/bin/python benchmarks/fitness_hook.py --generations 3 --repeats 1 --seconds 20   # a quick look
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path

import btlang

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import machine, write_result  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "fitness_hook.json"


def paper_f_evo(episode: btlang.Episode) -> float:
    return episode.f_evo


def paper_f_raw(episode: btlang.Episode) -> float:
    return episode.f_raw


def raw_plus_cooperation(episode: btlang.Episode) -> float:
    m = episode.metrics()
    return episode.f_raw + 0.5 * m["push"] * m["coop"]


CASES: dict[str, Callable[[btlang.Episode], float] | None] = {
    "default": None, "f_evo": paper_f_evo, "f_raw": paper_f_raw, "f_raw+coop": raw_plus_cooperation}


def arguments() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--islands", type=int, default=2)
    p.add_argument("--pop", type=int, default=32)
    p.add_argument("--generations", type=int, default=10)
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--fresh", type=int, default=32, help="held-out scenarios per candidate (default 32)")
    p.add_argument("--repeats", type=int, default=2, help="rounds of all cases (default 2)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--work", help="folder for the runs (default: a temporary one)")
    p.add_argument("--out", type=Path, default=RESULTS)
    return p.parse_args()


def config(args: argparse.Namespace, generations: int | None = None) -> btlang.EAConfig:
    elite = max(1, args.pop // 4)
    return btlang.EAConfig.preset("default", islands=args.islands, pop=args.pop, elite=elite,
                                  migrants=min(8, args.pop - elite),
                                  generations=generations or args.generations, seconds=args.seconds,
                                  seed=args.seed, real_swarm=False)


def timed_run(cfg: btlang.EAConfig, directory: Path, fresh: int,
              fitness: Callable[[btlang.Episode], float] | None) -> dict:
    """One ``btlang.evolve``: its EA and fresh wall times and what it found."""
    marks: list[float] = []
    start = time.perf_counter()
    run = btlang.evolve(cfg, directory, fresh=fresh, fitness=fitness,
                        progress=lambda g: marks.append(time.perf_counter()))
    total = time.perf_counter() - start
    ea = marks[-1] - start
    return {"ea_s": ea, "fresh_s": total - ea, "total_s": total, "generations": run.generations,
            "history": [list(g.best) for g in run.history],
            "fresh_mean": run.fresh[0].mean if run.fresh else None, "candidates": len(run.fresh)}


def summary(rows: list[dict]) -> dict[str, dict]:
    """Per case: median seconds and median ratio to the default of the same round."""
    out: dict[str, dict] = {}
    for case in CASES:
        mine = [r for r in rows if r["case"] == case]
        entry: dict = {}
        for what in ("ea_s", "fresh_s", "total_s"):
            entry[what] = statistics.median(r[what] for r in mine)
            ratios = [r[what] / d[what] for r in mine for d in rows
                      if d["case"] == "default" and d["round"] == r["round"]]
            entry[what.replace("_s", "_ratio")] = statistics.median(ratios)
            entry[what.replace("_s", "_ratio_range")] = [min(ratios), max(ratios)]
        out[case] = entry
    return out


def table(results: dict[str, dict]) -> str:
    lines = ["| fitness | EA wall (s) | × default | fresh wall (s) | × default | whole run (s) | × default |",
             "|---|---|---|---|---|---|---|"]
    for case, e in results.items():
        lines.append(f"| {case} | {e['ea_s']:.1f} | {e['ea_ratio']:.2f} | {e['fresh_s']:.1f} | "
                     f"{e['fresh_ratio']:.2f} | {e['total_s']:.1f} | {e['total_ratio']:.2f} |")
    return "\n".join(lines)


def main() -> None:
    args = arguments()
    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="bench-fitness-"))
    cfg = config(args)
    btlang.evolve(config(args, generations=1), work / "warm-up", fresh=0)  # compiles the simulator
    rows = []
    for k in range(args.repeats):
        order = list(CASES) if k % 2 == 0 else list(reversed(CASES))
        for case in order:
            row = timed_run(cfg, work / f"round{k}-{case.replace('+', '-')}", args.fresh, CASES[case])
            rows.append(dict(row, case=case, round=k))
            print(f"round {k} {case:>10}: EA {row['ea_s']:6.1f} s, fresh {row['fresh_s']:6.1f} s "
                  f"({row['candidates']} candidates)", flush=True)
    same = all(r["history"] == d["history"] for r in rows for d in rows
               if r["case"] == "f_evo" and d["case"] == "default" and d["round"] == r["round"])
    results = summary(rows)
    print()
    print(table(results))
    print(f"\nthe f_evo case evolved the default run, generation for generation: {'yes' if same else 'NO'}")
    report = {"date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "machine": machine(),
              "node": platform.node(), "cpus": os.cpu_count(), "python": platform.python_version(),
              "settings": {k: v for k, v in vars(args).items() if k not in ("out", "work")},
              "same_run_with_f_evo": same, "cases": results,
              "rows": [{k: v for k, v in r.items() if k != "history"} for r in rows]}
    write_result(args.out, report)


if __name__ == "__main__":
    main()
