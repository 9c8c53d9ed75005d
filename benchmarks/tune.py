"""Tuning benchmark: ``btc tune examples/806768.bt`` against the paper's hand tuning (Table 3).

Runs ``btc tune`` on the paper's tree 806768 (default settings unless flags follow ``--``), timing
the whole command, then scores the original tree, the tuned tree and the paper's hand-tuned tree
(examples/806768_tuned.bt) on the same fresh scenarios (the comparison seed, ids 0..RUNS-1, 60 s,
9 robots, and 1 robot for context) with Welch's t-test (two-sided, scipy) between them. Targets:
the command within 5 minutes, tuned > hand-tuned with p < 0.0001.

    .venv/bin/python benchmarks/tune.py [--runs 1000] [--out benchmarks/results/tune.json]
        [-- BTC-TUNE-FLAGS...]

Prints a table and writes JSON.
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

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import machine, write_result  # noqa: E402
from btlang.analysis.tune import COMPARE_SEED as DEFAULT_COMPARE_SEED  # noqa: E402
from btlang.analysis.tune import tunable_constants  # noqa: E402
from btlang.parser import parse_file  # noqa: E402
from btlang.stats import mean_ci95  # noqa: E402
from runtime import api  # noqa: E402
from runtime.config import SimConfig  # noqa: E402

TARGET_S = 300.0
PAPER = {"806768": (0.27, 0.044), "806768_tuned": (0.30, 0.041)}  # Table 3, 9 robots, 1000 runs


def fresh(tree: object, robots: int, runs: int, seed: int) -> np.ndarray:
    return np.asarray(api.simulate(tree, SimConfig(robots=robots, seconds=60), sims=runs,  # type: ignore[arg-type]
                                   seed=seed).f_raw, np.float64)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="fresh runs per tree (default 1000)")
    ap.add_argument("--seed", type=int, default=DEFAULT_COMPARE_SEED,
                    help="the fresh scenarios' seed (default btc tune's --compare-seed, "
                         f"{DEFAULT_COMPARE_SEED})")
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/tune.json"))
    ap.add_argument("flags", nargs="*", help="extra btc tune flags (after --)")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        tuned_path = os.path.join(tmp, "tuned.bt")
        json_path = os.path.join(tmp, "tune.json")
        cmd = [str(ROOT / ".venv/bin/btc"), "tune", str(ROOT / "examples/806768.bt"), "-o", tuned_path,
               "--json", json_path, "--no-figure", *args.flags]
        print("$", " ".join(cmd), flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=tmp, text=True, capture_output=True)
        wall = time.perf_counter() - t0
        print(proc.stdout, proc.stderr[-2000:], sep="\n", flush=True)
        if proc.returncode != 0:
            print(f"btc tune failed with exit {proc.returncode}")
            return 1
        report = json.loads(Path(json_path).read_text())
        tuned_text = Path(tuned_path).read_text()
        tuned = parse_file(tuned_path).root

    trees = {"806768": parse_file(str(ROOT / "examples/806768.bt")).root,
             "806768_tuned (paper)": parse_file(str(ROOT / "examples/806768_tuned.bt")).root,
             "btc tune": tuned}
    scores: dict[str, dict[int, np.ndarray]] = {}
    for name, tree in trees.items():
        scores[name] = {r: fresh(tree, r, args.runs, args.seed) for r in (9, 1)}
    results: dict[str, dict] = {}
    for name, tree in trees.items():
        row: dict = {"parameters": [c.value for c in tunable_constants(tree)]}
        for r in (9, 1):
            m, s, h = mean_ci95(scores[name][r])
            row[f"robots_{r}"] = {"mean": m, "std": s, "ci95": h}
        results[name] = row
    welch = {}
    for base in ("806768", "806768_tuned (paper)"):
        for r in (9, 1):
            t = stats.ttest_ind(scores["btc tune"][r], scores[base][r], equal_var=False)
            welch[f"btc tune vs {base}, {r} robots"] = {"t": float(t.statistic), "p": float(t.pvalue)}

    settings = report["settings"]
    print()
    print(f"Tuning 806768: btc tune {' '.join(args.flags) or '(defaults)'}: {wall:.1f} s wall "
          f"(target <= {TARGET_S:.0f} s), {report['evals']} evaluations x {settings['sims']} scenarios, "
          f"population {settings['popsize']}, seed {settings['seed']}, "
          f"single weight {settings['single_weight']}")
    print(f"Fresh scenarios: seed {args.seed}, ids 0..{args.runs - 1}, 60 s")
    print(f"| {'tree':<22} | {'A':>7} | {'B':>7} | {'C (deg)':>7} | {'D':>7} | {'9 robots mean +- CI':>19} "
          f"| {'std':>6} | {'1 robot mean +- CI':>19} | {'paper (9)':>13} |")
    print("|" + "|".join("-" * w for w in (24, 9, 9, 9, 9, 21, 8, 21, 15)) + "|")
    for name, row in results.items():
        b, a, c, d = row["parameters"]  # preorder: B (node 5), A (node 6), C (node 8), D (node 9)
        nine, one = row["robots_9"], row["robots_1"]
        paper = PAPER.get(name.split(" ")[0]) if name != "btc tune" else None
        ptxt = f"{paper[0]:.2f} +- {paper[1]:.3f}" if paper else "-"
        print(f"| {name:<22} | {a:>7.4g} | {b:>7.4g} | {c:>7.4g} | {d:>7.4g} | "
              f"{nine['mean']:>8.4f} +- {nine['ci95']:.4f} | {nine['std']:6.4f} | "
              f"{one['mean']:>8.4f} +- {one['ci95']:.4f} | {ptxt:>13} |")
    for k, v in welch.items():
        print(f"Welch {k}: t = {v['t']:+.2f}, p = {v['p']:.3g}")
    beat = welch["btc tune vs 806768_tuned (paper), 9 robots"]
    ok = wall <= TARGET_S and beat["t"] > 0 and beat["p"] < 1e-4
    print(f"target (<= {TARGET_S:.0f} s and better than the paper's tuning with p < 0.0001): "
          f"{'met' if ok else 'NOT met'}")
    summary = {
        "machine": machine(), "processor": platform.processor() or platform.platform(),
        "python": platform.python_version(), "command": cmd[1:], "flags": args.flags, "wall_s": wall,
        "target_s": TARGET_S, "target_met": ok, "runs": args.runs, "seed": args.seed,
        "settings": settings, "evals": report["evals"], "stop": report["stop"],
        "btc_tune_comparison": report["comparison"], "results": results, "welch": welch,
        "tuned_tree": tuned_text, "history": report["history"], "paper": PAPER,
    }
    write_result(Path(args.out), summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
