"""Calibration benchmark: the simulator against the paper's published figures for tree 806768.

Fresh 60 s runs (held-out scenarios: seed CALIBRATION_SEED, scenario ids 0..N-1) of the paper's
reduced tree 806768 (Eq. 5) and its hand-tuned form (Table 3) in the default profile and the default
evaluation scenario (frisbee at the centre, robots anywhere), beside the paper's numbers:

- 806768 and tuned, 9 robots (Table 3: 0.27 +- 0.044 and 0.30 +- 0.041 over 1000 runs), with Welch's
  t-test between them;
- 806768 and tuned, 1 robot (Figure 4c: 0.039 and 0.12);
- 806768 at 1..16 robots (Figure 4b: superlinear to 7 robots, a plateau near 0.3);
- `forward` (avoid, else straight ahead), 9 robots (Figure 4a: clusters around 0);
- convergence: 806768 with the profile's sub-steps and contact passes, and with both doubled.

    .venv/bin/python benchmarks/calibration.py [--runs 1000] [--model FILE] [--profile fast]
        [--out benchmarks/results/calibration.json]

Prints a table and writes JSON. Every figure is f_raw (no derating, no penalty) averaged over the
runs, with a 95% confidence interval of the mean (t distribution).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import machine, write_result  # noqa: E402
from btlang.parser import parse, parse_file  # noqa: E402
from btlang.stats import mean_ci95  # noqa: E402
from runtime import api  # noqa: E402
from runtime.config import SimConfig, load_model  # noqa: E402

CALIBRATION_SEED = 806768  # evolution never uses it: EA scenarios are keyed by their own run seeds
FORWARD = "(sel avoiding (movcv vgoal 1 0))"

# (case, tree, robots, paper mean, paper std, tolerance on our mean)
CASES = [
    ("806768, 9 robots", "806768", 9, 0.27, 0.044, 0.03),
    ("806768 tuned, 9 robots", "806768_tuned", 9, 0.30, 0.041, 0.03),
    ("806768, 1 robot", "806768", 1, 0.039, None, 0.02),
    ("806768 tuned, 1 robot", "806768_tuned", 1, 0.12, None, 0.03),
    ("forward, 9 robots", "forward", 9, 0.0, None, 0.02),
]


def load_tree(name: str):
    if name == "forward":
        return parse(FORWARD)
    return parse_file(str(ROOT / "examples" / f"{name}.bt")).root


def measure(tree, robots: int, runs: int, profile: str, model: dict | None,
            seed: int = CALIBRATION_SEED) -> dict:
    t0 = time.perf_counter()
    world = SimConfig(robots=robots, seconds=60, profile=profile).with_model(model)
    res = api.simulate(tree, world, sims=runs, seed=seed)
    f = np.asarray(res.f_raw, np.float64)
    mean, std, half = mean_ci95(f)
    return {"mean": mean, "std": std, "ci95": half, "n": len(f),
            "median": float(np.median(f)), "wall_s": time.perf_counter() - t0, "values": f.tolist()}


def doubled(profile: str, model: dict | None) -> dict:
    phys = SimConfig(profile=profile).with_model(model).physics
    out = dict(model or {})
    out["physics"] = {**out.get("physics", {}), "substeps": 2 * phys.substeps,
                      "contact_iterations": 2 * phys.contact_iterations}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="fresh runs per case (default 1000)")
    ap.add_argument("--profile", default="fast")
    ap.add_argument("--model", help="a model file (docs/runtime.md) applied on top of the profile")
    ap.add_argument("--seed", type=int, default=CALIBRATION_SEED,
                    help=f"scenario seed (default {CALIBRATION_SEED}; another checks a choice made on it)")
    ap.add_argument("--no-scaling", action="store_true", help="skip the 1..16 robots sweep")
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/calibration.json"))
    args = ap.parse_args()
    model = load_model(args.model) if args.model else None
    trees = {name: load_tree(name) for name in ("806768", "806768_tuned", "forward")}
    rows, results = [], {}
    for case, name, robots, paper, paper_std, tol in CASES:
        m = measure(trees[name], robots, args.runs, args.profile, model, args.seed)
        ok = abs(m["mean"] - paper) <= tol
        results[case] = {**m, "paper": paper, "paper_std": paper_std, "tolerance": tol, "within": ok}
        rows.append((case, paper, paper_std, m, tol, ok))
        print(f"  {case}: {m['mean']:+.4f} +- {m['ci95']:.4f} ({m['wall_s']:.1f} s)", flush=True)
    a = np.array(results["806768, 9 robots"]["values"])
    b = np.array(results["806768 tuned, 9 robots"]["values"])
    welch = stats.ttest_ind(b, a, equal_var=False, alternative="greater")
    scaling = {}
    if not args.no_scaling:
        for n in range(1, 17):
            m = measure(trees["806768"], n, args.runs, args.profile, model, args.seed)
            scaling[n] = {k: m[k] for k in ("mean", "std", "ci95", "n")}
            print(f"  806768, {n} robots: {m['mean']:+.4f}", flush=True)
    conv_model = doubled(args.profile, model)
    conv = measure(trees["806768"], 9, args.runs, args.profile, conv_model, args.seed)
    base = results["806768, 9 robots"]
    delta = conv["mean"] - base["mean"]

    print()
    print(f"Calibration, {args.runs} fresh 60 s runs per case, profile {args.profile!r}"
          f"{', model ' + args.model if args.model else ''}, seed {args.seed}, start random")
    print(f"| {'case':<24} | {'paper':>14} | {'btlang mean +- 95% CI':>22} | {'std':>6} | {'within':>8} |")
    print(f"|{'-' * 26}|{'-' * 16}|{'-' * 24}|{'-' * 8}|{'-' * 10}|")
    for case, paper, paper_std, m, tol, ok in rows:
        p = f"{paper:.3f}" + (f" +- {paper_std:.3f}" if paper_std else "")
        print(f"| {case:<24} | {p:>14} | {m['mean']:>+10.4f} +- {m['ci95']:.4f}    | {m['std']:6.3f} | "
              f"{('yes' if ok else 'NO') + f' ({tol})':>8} |")
    print(f"Welch t-test, tuned > 806768 (9 robots): t = {welch.statistic:.2f}, p = {welch.pvalue:.2e}")
    if scaling:
        f1 = scaling[1]["mean"]
        print("| robots | " + " | ".join(f"{n:>5}" for n in scaling) + " |")
        print("| f      | " + " | ".join(f"{scaling[n]['mean']:5.3f}" for n in scaling) + " |")
        if f1 > 0:
            ratios = " | ".join(f"{scaling[n]['mean'] / (n * f1):5.2f}" for n in scaling)
            print(f"| f/(n f1)| {ratios} |")
    print(f"Convergence: 806768, 9 robots, sub-steps and contact passes doubled: "
          f"{conv['mean']:+.4f} (delta {delta:+.4f}; target |delta| < 0.005)")
    for r in results.values():
        r.pop("values")
    summary = {
        "machine": machine(), "processor": platform.processor() or platform.platform(),
        "python": platform.python_version(), "runs": args.runs, "profile": args.profile,
        "model": model, "seed": args.seed, "cases": results,
        "welch_tuned_gt_original": {"t": float(welch.statistic), "p": float(welch.pvalue)},
        "scaling": scaling,
        "convergence": {"doubled_mean": conv["mean"], "delta": delta, "model": conv_model},
        "physics": SimConfig(profile=args.profile).with_model(model).physics.__dict__,
    }
    write_result(Path(args.out), summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
