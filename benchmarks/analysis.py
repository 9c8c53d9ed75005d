"""Analysis-suite benchmark: the perturbation and scaling studies at the paper's sizes, timed as a
user runs them (docs/analysis.md, issue 13's targets).

- ``btc perturb examples/806768.bt examples/forward.bt``: 100 000 two-robot 8-s runs per tree
  (target: at most 15 s per tree on two cores);
- ``btc scale examples/806768.bt``: sizes 1..16, 1000 runs each (target: at most 30 s).

Each command runs twice in fresh processes: the first pays Taichi's compiles of every new world (a
module per swarm size), the second finds them in Taichi's offline cache, as a user's second study
does. Prints a table beside the paper's numbers and writes JSON.

    .venv/bin/python benchmarks/analysis.py [--out benchmarks/results/analysis.json]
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from btlang.files import atomic_write  # noqa: E402

BTC = [sys.executable, "-m", "btlang.cli.main"]
PAPER = {"scale": "superlinear to n = 7, a plateau near f = 0.3 (Figure 4b)",
         "perturb": "806768 keeps its median as the distance grows; forward clusters at 0 (Figure 4a)"}


def timed(args: list[str]) -> tuple[float, dict]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        t0 = time.perf_counter()
        subprocess.run([*BTC, *args, "--json", str(out), "--no-figure"], check=True, cwd=ROOT,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - t0, json.loads(out.read_text())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/analysis.json"))
    ap.add_argument("--sims", type=int, default=100_000, help="perturbation runs per tree")
    ap.add_argument("--runs", type=int, default=1000, help="scaling runs per size")
    args = ap.parse_args()
    studies = {
        "perturb": ["perturb", "examples/806768.bt", "examples/forward.bt", "--sims", str(args.sims)],
        "scale": ["scale", "examples/806768.bt", "--runs", str(args.runs)],
    }
    results: dict = {"machine": f"{platform.machine()} {os.cpu_count()} cores, {platform.platform()}",
                     "python": platform.python_version(), "studies": {}}
    for name, cmd in studies.items():
        first, _ = timed(cmd)
        second, data = timed(cmd)
        results["studies"][name] = {"command": "btc " + " ".join(cmd), "first_s": first, "cached_s": second,
                                    "data": data, "paper": PAPER[name]}
        print(f"{name}: {first:.1f} s, then {second:.1f} s with the compiles cached", flush=True)
    perturb = results["studies"]["perturb"]["data"]
    scale = results["studies"]["scale"]["data"]
    print()
    print("| study | command | first run | compiles cached | target |")
    print("|---|---|---|---|---|")
    for name, target in (("perturb", "≤ 15 s per tree"), ("scale", "≤ 30 s")):
        s = results["studies"][name]
        print(f"| {name} | `{s['command']}` | {s['first_s']:.1f} s | {s['cached_s']:.1f} s | {target} |")
    print()
    print("Perturbation, median fitness per distance bin (m):")
    for tree in ("806768", "forward"):
        rows = [r for r in perturb["rows"] if r["tree"] == tree]
        nan = float("nan")
        cells = " ".join(f"{r['centre_m']:.2f}:{nan if r['median'] is None else r['median']:+.3f}"
                         for r in rows)
        print(f"  {tree:8} mean {perturb['mean_fitness'][tree]:+.4f}  {cells}")
    print(f"Scaling: superlinear range {scale['superlinear_range']} (paper: {PAPER['scale']})")
    print("| robots | " + " | ".join(str(r["robots"]) for r in scale["rows"]) + " |")
    print("| mean | " + " | ".join(f"{r['mean']:.3f}" for r in scale["rows"]) + " |")
    print("| n·f(1) | " + " | ".join(f"{r['linear']:.3f}" for r in scale["rows"]) + " |")
    atomic_write(args.out, json.dumps(results, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
