"""Screen physics settings for the calibration's scaling shape (docs/benchmarks.md, Calibration).

For each model (a ``--model``-style JSON object, or settings drawn at random) it measures the
paper's tree 806768 in swarms of 1, 2, 3, 5, 7 and 9 robots and its tuned form alone and in nine,
``--runs`` fresh 60 s runs each (seed CALIBRATION_SEED, scenario ids 0..runs-1, the default profile
and scenario), in one compiled simulator per model (the swarm size a run-time value), and prints
f and f(n)/(n f(1)) per setting:

    .venv/bin/python benchmarks/scaling_screen.py --runs 256 '{}' '{"physics": {"push_accel": 9}}'
    .venv/bin/python benchmarks/scaling_screen.py --runs 192 --random 16 --seed 2 \\
        --out benchmarks/results/scaling_force_screen_random.json

``--random N`` draws N force-limited settings: ``push_accel`` log-uniform in 6..40 m/s^2,
``contact_friction`` 0.4..1.2, ``frisbee_friction`` 0.15..0.6, ``robot_friction`` 0.1..1.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.calibration import CALIBRATION_SEED, load_tree  # noqa: E402
from benchmarks.common import machine, write_result  # noqa: E402
from btlang.analysis.scaling import scale  # noqa: E402
from runtime.config import MAX_ROBOTS, SimConfig  # noqa: E402

SIZES = {"806768": (1, 2, 3, 5, 7, 9), "806768_tuned": (1, 9)}


def random_models(n: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    return [{"physics": {"push_accel": round(float(np.exp(rng.uniform(np.log(6), np.log(40)))), 2),
                         "contact_friction": round(float(rng.uniform(0.4, 1.2)), 2),
                         "frisbee_friction": round(float(rng.uniform(0.15, 0.6)), 2),
                         "robot_friction": round(float(rng.uniform(0.1, 1.0)), 2)}} for _ in range(n)]


def screen(model: dict, runs: int) -> dict:
    """Each tree's mean f_raw per swarm size (``btlang.analysis.scaling.scale``, one compiled
    simulator for every size), and 806768's f(n) / (n f(1))."""
    t0 = time.perf_counter()
    world = SimConfig(robots=MAX_ROBOTS, seconds=60).with_model(model or None)
    rows: dict[str, list[dict[str, Any]]] = {
        name: scale(load_tree(name), list(sizes), runs, CALIBRATION_SEED, world)
        for name, sizes in SIZES.items()}
    f = {name: {int(r["robots"]): float(r["mean"]) for r in rs} for name, rs in rows.items()}
    ratio = {int(r["robots"]): (float(r["mean"]) / float(r["linear"]) if r["linear"] else None)
             for r in rows["806768"] if r["robots"] != 1}
    return {"model": model, "runs": runs, "f": f, "ratio": ratio, "wall_s": time.perf_counter() - t0}


def line(row: dict) -> str:
    o, t = row["f"]["806768"], row["f"]["806768_tuned"]
    ratios = " ".join(f"{n}:{r:.2f}" if r is not None else f"{n}:-" for n, r in row["ratio"].items())
    return (f"{json.dumps(row['model'])}  806768 " + " ".join(f"x{n} {v:.3f}" for n, v in o.items())
            + "  tuned " + " ".join(f"x{n} {v:.3f}" for n, v in t.items()) + f"  f/(n f1) {ratios}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("models", nargs="*", help="JSON models (as for --model); '{}' is the default")
    p.add_argument("--runs", type=int, default=256)
    p.add_argument("--random", type=int, default=0, help="also this many randomly drawn settings")
    p.add_argument("--seed", type=int, default=2, help="seed of the random draw")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "scaling_screen.json")
    args = p.parse_args(argv)
    models = [json.loads(m) for m in args.models] + random_models(args.random, args.seed)
    rows = []
    for model in models:
        rows.append(screen(model, args.runs))
        print(line(rows[-1]), flush=True)
    write_result(args.out, {"machine": machine(), "seed": CALIBRATION_SEED, "argv": sys.argv[1:],
                            "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
