"""What the physics costs: simulator throughput with each physics setting changed, in one run.

The bytecode simulator on the same population as benchmarks/simulator.py (256 seeded random trees
of ~130 nodes under the avoiding prefix, 1024 simulations, 9 robots, 60 s), best of two
evaluations, each case in its own process, the cases alternated over ``--repeats`` rounds so that
the ratios come from the same run. ``--baseline DIR`` adds the default physics of another checkout
(e.g. ``git worktree add /tmp/before <commit>``), run with that checkout on ``PYTHONPATH``.

    .venv/bin/python benchmarks/physics_cost.py [--repeats 2] [--baseline DIR]
        [--out benchmarks/results/physics_cost.json]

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
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import machine, write_result  # noqa: E402
from runtime.config import profile  # noqa: E402

_FAST = profile("fast")
_S, _C = _FAST.substeps, _FAST.contact_iterations
CASES = [  # (name, physics overrides of the default profile)
    ("default (calibrated)", {}),
    (f"contact passes 1 (not {_C})", {"contact_iterations": 1}),
    (f"sub-steps 4 of 8 passes (not {_S} of {_C})", {"substeps": 4, "contact_iterations": 8}),
    (f"sub-steps and passes doubled ({2 * _S}, {2 * _C})",
     {"substeps": 2 * _S, "contact_iterations": 2 * _C}),
    ("compass one whole step late (no fraction)", {"latency": 1, "latency_fraction": 0.0}),
    ("no latency", {"latency": 0, "camera_latency": 0, "latency_fraction": 0.0}),
]

PROBE = r"""
import json, sys, time
import numpy as np
from btlang.ast import with_prefix
from btlang.gp import random_tree_of_size
from runtime.config import SimConfig
from runtime.simulator import Simulator
physics = json.loads(sys.argv[1])
rng = np.random.default_rng(2019)
trees = [with_prefix(random_tree_of_size(rng, 130, 10)) for _ in range(256)]
cfg = SimConfig(robots=9, seconds=60)
if physics:
    cfg = cfg.with_model({"physics": physics})
sim = Simulator(cfg, max_sims=1024, max_trees=256)
tos = np.arange(1024) % 256
sim.reset(np.arange(1024), 1)
sim.load(trees, tos)
sim.run(1)
best = 1e9
for _ in range(2):
    t = time.perf_counter()
    sim.evaluate(trees, tos, np.arange(1024), seed=7)
    best = min(best, time.perf_counter() - t)
print("RESULT " + json.dumps({"steps_per_s": 1024 * cfg.ticks * 9 / best, "wall_s": best}))
"""


def probe(checkout: Path, physics: dict, cache: str) -> float:
    env = dict(os.environ, PYTHONPATH=str(checkout), BTLANG_CACHE=cache)
    out = subprocess.run([sys.executable, "-c", PROBE, json.dumps(physics)], capture_output=True,
                         text=True, env=env, cwd=checkout, timeout=1800)
    if out.returncode != 0:
        raise SystemExit(f"probe failed in {checkout}:\n{out.stderr[-3000:]}")
    line = [x for x in out.stdout.splitlines() if x.startswith("RESULT ")][-1]
    return float(json.loads(line[len("RESULT "):])["steps_per_s"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--baseline", type=Path, help="another checkout whose default physics to add")
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/physics_cost.json"))
    args = ap.parse_args()
    runs: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory(prefix="btlang-cost-") as mine, \
            tempfile.TemporaryDirectory(prefix="btlang-cost-base-") as theirs:
        for r in range(args.repeats):
            if args.baseline:
                runs.setdefault("baseline", []).append(probe(args.baseline.resolve(), {}, theirs))
            for name, physics in CASES:
                runs.setdefault(name, []).append(probe(ROOT, physics, mine))
            print(f"round {r + 1}/{args.repeats} done", flush=True)
    ref = max(runs["default (calibrated)"])
    print(f"| {'physics':<40} | {'M robot-steps/s (each round)':>30} | {'best vs default':>15} |")
    print(f"|{'-' * 42}|{'-' * 32}|{'-' * 17}|")
    for name, values in runs.items():
        label = f"baseline: {args.baseline}" if name == "baseline" else name
        each = ", ".join(f"{v / 1e6:.2f}" for v in values)
        print(f"| {label:<40} | {each:>30} | {max(values) / ref:>15.2f} |")
    summary = {
        "machine": machine(), "processor": platform.processor() or platform.platform(),
        "python": platform.python_version(), "baseline": str(args.baseline) if args.baseline else None,
        "cases": {name: values for name, values in runs.items()},
    }
    write_result(Path(args.out), summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
