"""Analysis-suite benchmark: the perturbation and scaling studies at the paper's sizes, timed as a
user runs them (docs/analysis.md, issue 13's targets).

- ``btc perturb examples/806768.bt examples/forward.bt``: 100 000 two-robot 8-s runs per tree
  (target: at most 15 s per tree on two cores);
- ``btc scale examples/806768.bt``: sizes 1..16, 1000 runs each (target: at most 30 s).

Each command runs twice in fresh processes: the first pays Taichi's compiles of every new world
(scaling: one module for every swarm size), the second finds them in Taichi's offline cache, as a
user's second study does. ``--cold`` gives both runs a new, empty cache folder (``BTLANG_CACHE``), so
that the first run compiles everything whatever ran before; without it the first run may find
compiles left by earlier work. Prints a table beside the paper's numbers and writes JSON.

    .venv/bin/python benchmarks/analysis.py [--only scale] [--cold] [--out benchmarks/results/analysis.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import machine, write_result  # noqa: E402

BTC = [sys.executable, "-m", "btlang.cli.main"]
PAPER = {"scale": "superlinear to n = 7, a plateau near f = 0.3 (Figure 4b)",
         "perturb": "806768 keeps its median as the distance grows; forward clusters at 0 (Figure 4a)"}


def timed(args: list[str], cache: str | None = None) -> tuple[float, float, dict]:
    """Wall seconds, CPU seconds (user + system, all threads) and the JSON output of one ``btc`` run."""
    env = dict(os.environ, BTLANG_CACHE=cache) if cache else None
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([*BTC, *args, "--json", str(out), "--no-figure"], check=True, cwd=ROOT, env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
        return wall, cpu, json.loads(out.read_text())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/analysis.json"))
    ap.add_argument("--sims", type=int, default=100_000, help="perturbation runs per tree")
    ap.add_argument("--runs", type=int, default=1000, help="scaling runs per size")
    ap.add_argument("--only", choices=sorted(PAPER), help="run this study alone")
    ap.add_argument("--cold", action="store_true",
                    help="a new, empty cache folder for each study: its first run compiles everything")
    args = ap.parse_args()
    studies = {
        "perturb": ["perturb", "examples/806768.bt", "examples/forward.bt", "--sims", str(args.sims)],
        "scale": ["scale", "examples/806768.bt", "--runs", str(args.runs)],
    }
    if args.only:
        studies = {args.only: studies[args.only]}
    results: dict = {"machine": machine(), "platform": platform.platform(),
                     "python": platform.python_version(), "cold": args.cold, "studies": {}}
    for name, cmd in studies.items():
        with tempfile.TemporaryDirectory(prefix="btlang-cache-") as cache:
            first, first_cpu, _ = timed(cmd, cache if args.cold else None)
            second, second_cpu, data = timed(cmd, cache if args.cold else None)
        results["studies"][name] = {"command": "btc " + " ".join(cmd), "first_s": first, "cached_s": second,
                                    "first_cpu_s": first_cpu, "cached_cpu_s": second_cpu,
                                    "data": data, "paper": PAPER[name]}
        print(f"{name}: {first:.1f} s (CPU {first_cpu:.1f} s), then {second:.1f} s (CPU {second_cpu:.1f} s) "
              "with the compiles cached", flush=True)
    print()
    print("| study | command | first run | compiles cached | target |")
    print("|---|---|---|---|---|")
    for name, target in (("perturb", "≤ 15 s per tree"), ("scale", "≤ 30 s")):
        if name in results["studies"]:
            s = results["studies"][name]
            print(f"| {name} | `{s['command']}` | {s['first_s']:.1f} s | {s['cached_s']:.1f} s | {target} |")
    print()
    if "perturb" in results["studies"]:
        perturb = results["studies"]["perturb"]["data"]
        print("Perturbation, median fitness per distance bin (m):")
        for tree in ("806768", "forward"):
            rows = [r for r in perturb["rows"] if r["tree"] == tree]
            nan = float("nan")
            cells = " ".join(f"{r['centre_m']:.2f}:{nan if r['median'] is None else r['median']:+.3f}"
                             for r in rows)
            print(f"  {tree:8} mean {perturb['mean_fitness'][tree]:+.4f}  {cells}")
    if "scale" in results["studies"]:
        scale = results["studies"]["scale"]["data"]
        print(f"Scaling: superlinear range {scale['superlinear_range']} (paper: {PAPER['scale']})")
        print("| robots | " + " | ".join(str(r["robots"]) for r in scale["rows"]) + " |")
        print("| mean | " + " | ".join(f"{r['mean']:.3f}" for r in scale["rows"]) + " |")
        print("| n·f(1) | " + " | ".join(f"{r['linear']:.3f}" for r in scale["rows"]) + " |")
    write_result(Path(args.out), results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
