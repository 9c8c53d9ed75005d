"""Benchmark: the reducer over random trees, and every reduction confirmed.

Recorded in docs/benchmarks.md ("Reducer"). Two populations, both under the fixed prefix
``(sel avoiding EVOLVED)``:

- ``ramped``: ``--trees`` (default 1000) trees of Koza's ramped half-and-half,
  depth up to 6 (``btlang.gp.ramped_half_and_half``), the initial population;
- ``evolved-size``: ``--sized`` (default 200) trees of 134 +- 5 nodes
  (``btlang.gp.random_tree_of_size``), the size of the paper's tree 806768.

Per population: node counts before and after (median, quartiles, the
distribution of the reduction), time per tree (CPU time, median and 95th
percentile; target under 5 ms for a 134-node tree). Every reduction is checked
with the reference interpreter (one robot, random sensor histories, several
seeds); a sample (``--equiv-sample``, default 20 per population, ``all`` for
every tree) is confirmed by the trajectory equivalence checker over 5 seeds of
9 robots for 60 s (``btc equiv``), skipping trees the reducer left unchanged.

Prints a table and writes ``benchmarks/results/reducer.json``.

    python benchmarks/reducer.py --trees 1000 --sized 200 --equiv-sample 20
"""

from __future__ import annotations

import argparse
import platform
import resource
import sys
import time
from pathlib import Path

import numpy as np

from btlang.ast import with_prefix
from btlang.interpreter import Sensors
from btlang.reducer import reduce_tree
from btlang.reducer.equiv import compare_trees, tick_difference
from runtime.api import trajectory_logger

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import machine, write_result  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "reducer.json"
PAPER = {"nodes_before": 134, "nodes_after": 9}
TARGET_MS_134 = 5.0
CHECK_TICKS = 40
CHECK_SEEDS = 3
EQUIV_SEEDS = 5


def random_sensors(rng: np.random.Generator) -> Sensors:
    """Random but consistent-enough sensor inputs for the interpreter check."""
    f = np.float32
    blue = tuple(bool(b) for b in rng.random(3) < 0.3)
    prox = tuple(f(p) if rng.random() < 0.3 else f(0.0) for p in rng.random(8))
    th = rng.uniform(-np.pi, np.pi)
    vec = lambda s: (f(rng.normal() * s), f(rng.normal() * s))  # noqa: E731
    vblue = (f(1.0), f(0.0)) if blue[1] else ((f(0.95), f(0.32)) if blue[0] else (f(0.0), f(0.0)))
    return Sensors(vblue=vblue, vup=(f(np.cos(th)), f(-np.sin(th))), vattr=vec(2.0), vprox=vec(0.5),
                   prox=prox, blue=blue)  # type: ignore[arg-type]


def population(kind: str, n: int, seed: int) -> list:
    from btlang.gp import ramped_half_and_half, random_tree_of_size

    rng = np.random.default_rng(seed)
    if kind == "ramped":
        return [with_prefix(t) for t in ramped_half_and_half(rng, n, max_depth=6)]
    return [with_prefix(random_tree_of_size(rng, 134)) for _ in range(n)]


def measure(trees: list, rng: np.random.Generator) -> dict:
    before: list[int] = []
    after: list[int] = []
    ms: list[float] = []
    rules: dict[str, int] = {}
    mismatches = 0
    reduced = []
    for t in trees:
        t0 = time.process_time()
        r = reduce_tree(t)
        ms.append((time.process_time() - t0) * 1000.0)
        before.append(r.nodes_before)
        after.append(r.nodes_after)
        for k, v in r.fired.items():
            rules[k] = rules.get(k, 0) + v
        reduced.append(r.tree)
        history = [random_sensors(rng) for _ in range(CHECK_TICKS)]
        for s in range(CHECK_SEEDS):
            if tick_difference(t, r.tree, history, seed=s, tick0=int(rng.integers(0, 10_000))) is not None:
                mismatches += 1
                break
    b, a = np.array(before), np.array(after)
    frac = 1.0 - a / b
    return {
        "trees": len(trees),
        "nodes_before": _stats(b),
        "nodes_after": _stats(a),
        "reduction_fraction": _stats(frac),
        "reduction_histogram": {f"{lo}-{lo + 10}%": int(((frac * 100 >= lo) & (frac * 100 < lo + 10)).sum()
                                                     + (lo == 90) * (frac == 1.0).sum())
                                for lo in range(0, 100, 10)},
        "ms_per_tree": _stats(np.array(ms)),
        "interpreter_mismatches": mismatches,
        "rules_fired": dict(sorted(rules.items(), key=lambda kv: -kv[1])),
        "_reduced": reduced,
    }


def _stats(x: np.ndarray) -> dict:
    return {"median": float(np.median(x)), "q1": float(np.percentile(x, 25)),
            "q3": float(np.percentile(x, 75)), "p95": float(np.percentile(x, 95)),
            "min": float(x.min()), "max": float(x.max()), "mean": float(x.mean())}


def confirm(trees: list, reduced: list, sample: int | None, rng: np.random.Generator) -> dict:
    """Trajectory equivalence over EQUIV_SEEDS seeds for a sample of changed trees."""
    changed = [i for i, (t, r) in enumerate(zip(trees, reduced, strict=True)) if t != r]
    if sample is not None and sample < len(changed):
        changed = sorted(rng.choice(changed, size=sample, replace=False).tolist())
    log = trajectory_logger()
    t0 = time.perf_counter()
    failures = []
    for i in changed:
        d = compare_trees(trees[i], reduced[i], list(range(EQUIV_SEEDS)), log)
        if d is not None:
            failures.append({"tree": i, "divergence": d.describe()})
    return {"checked": len(changed), "seeds": EQUIV_SEEDS, "robots": 9, "seconds": 60,
            "failures": failures, "wall_s": time.perf_counter() - t0}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--trees", type=int, default=1000, help="ramped half-and-half trees (default 1000)")
    p.add_argument("--sized", type=int, default=200, help="134-node trees (default 200)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--equiv-sample", default="20",
                   help="changed trees per population confirmed in the simulator ('all', or 0 to skip)")
    p.add_argument("--out", default=str(RESULTS))
    args = p.parse_args(argv)
    sample = None if args.equiv_sample == "all" else int(args.equiv_sample)
    rng = np.random.default_rng(args.seed)
    results: dict = {"machine": machine(), "python": platform.python_version(),
                     "paper": PAPER, "target_ms_134_nodes": TARGET_MS_134, "populations": {}}
    for name, n in (("ramped", args.trees), ("evolved-size", args.sized)):
        if n <= 0:
            continue
        trees = population(name, n, args.seed)
        m = measure(trees, rng)
        reduced = m.pop("_reduced")
        if sample != 0:
            m["equiv"] = confirm(trees, reduced, sample, rng)
        results["populations"][name] = m
    results["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print_table(results)
    write_result(Path(args.out), results)
    bad = any(m["interpreter_mismatches"] or m.get("equiv", {}).get("failures")
              for m in results["populations"].values())
    return 1 if bad else 0


def print_table(results: dict) -> None:
    print(f"reducer benchmark on {results['machine']}")
    head = (f"{'population':<13} {'trees':>5} {'nodes before':>16} {'nodes after':>15} "
            f"{'reduction':>16} {'ms/tree':>14} {'interp':>6} {'equiv':>9}")
    print(head)
    print("-" * len(head))
    for name, m in results["populations"].items():
        nb, na, fr, ms = m["nodes_before"], m["nodes_after"], m["reduction_fraction"], m["ms_per_tree"]
        eq = m.get("equiv")
        eq_text = f"{eq['checked'] - len(eq['failures'])}/{eq['checked']}" if eq else "skipped"
        print(f"{name:<13} {m['trees']:>5} {nb['median']:>6.0f} [{nb['q1']:.0f}-{nb['q3']:.0f}]"
              f"{'':>1} {na['median']:>5.0f} [{na['q1']:.0f}-{na['q3']:.0f}]"
              f"  {100 * fr['median']:>5.1f}% [{100 * fr['q1']:.0f}-{100 * fr['q3']:.0f}]"
              f" {ms['median']:>5.2f} (p95 {ms['p95']:.1f})"
              f" {m['trees'] - m['interpreter_mismatches']:>6} {eq_text:>9}")
    print("nodes: median [quartiles]; reduction: 1 - after/before; ms: CPU time per tree; "
          "interp: reductions agreeing with the reference interpreter; equiv: simulator check, 5 seeds")


if __name__ == "__main__":
    sys.exit(main())
