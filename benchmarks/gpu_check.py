"""The GPU check: one short prepared script for a machine with a GPU (issue 10).

Runs the checks of ``tests/test_backend_vulkan.py`` on ``--arch`` (cuda by default), as a user would
with ``btc sim``, each arch in its own process, then the simulator throughput rows for that arch:

- batch independence: simulation 0 alone and in a batch of 32, bit for bit;
- determinism: the same batch twice, bit for bit;
- agreement with the CPU: per simulation on 5-s runs (max |difference|), and the 60-s means over
  256 runs with their 95% intervals;
- robot control-steps/s for 256 random ~130-node trees at each batch size (``benchmarks/simulator.py``).

    .venv/bin/python benchmarks/gpu_check.py [--arch cuda|vulkan] [--quick] [--out FILE]

Prints a table and writes JSON (default ``benchmarks/results/gpu_check_<arch>.json``). Not a test:
record its figures in docs/benchmarks.md with the card they came from.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import simulator as throughput  # noqa: E402  (benchmarks/simulator.py)

from benchmarks.common import machine, write_result  # noqa: E402
from runtime.taichi_env import arch_usable  # noqa: E402

PUSHER = str(ROOT / "examples" / "pusher.bt")


def btc_sim(arch: str, *args: str) -> list[float]:
    done = subprocess.run(
        [sys.executable, "-m", "btlang.cli.main", "sim", PUSHER, *args, "--arch", arch, "--json"],
        cwd=ROOT, capture_output=True, text=True, timeout=3600,
    )
    if done.returncode != 0:
        raise SystemExit(f"btc sim --arch {arch} failed: {done.stderr.strip()[-2000:]}")
    return json.loads(done.stdout)["fitness"]


def gpu_name() -> str:
    try:
        return subprocess.run(["nvidia-smi", "-L"], capture_output=True, text=True, timeout=60).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        return "unknown (no nvidia-smi)"


def mean_ci(xs: list[float]) -> tuple[float, float]:
    a = np.asarray(xs)
    return float(a.mean()), float(1.96 * a.std(ddof=1) / np.sqrt(len(a)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", default="cuda", choices=("cuda", "vulkan"))
    ap.add_argument("--quick", action="store_true", help="64 runs for the means, one throughput batch")
    ap.add_argument("--out")
    args = ap.parse_args()
    if not arch_usable(args.arch):
        print(f"--arch {args.arch}: not usable on this machine", file=sys.stderr)
        return 1
    runs = 64 if args.quick else 256
    t0 = time.perf_counter()
    one = btc_sim(args.arch, "--sims", "1", "--seed", "7")
    batch = btc_sim(args.arch, "--sims", "32", "--seed", "7")
    again = btc_sim(args.arch, "--sims", "32", "--seed", "7")
    short_gpu = btc_sim(args.arch, "--sims", "64", "--seed", "7", "--seconds", "5")
    short_cpu = btc_sim("cpu", "--sims", "64", "--seed", "7", "--seconds", "5")
    long_gpu = btc_sim(args.arch, "--sims", str(runs), "--seed", "4242")
    long_cpu = btc_sim("cpu", "--sims", str(runs), "--seed", "4242")
    checks = {
        "batch_independent": batch[0] == one[0],
        "deterministic": batch == again,
        "short_max_abs_diff": float(np.max(np.abs(np.array(short_gpu) - np.array(short_cpu)))),
        "long_mean_gpu": mean_ci(long_gpu),
        "long_mean_cpu": mean_ci(long_cpu),
        "runs": runs,
        "checks_wall_s": time.perf_counter() - t0,
    }
    batches = throughput.GPU_BATCHES[args.arch][:1] if args.quick else throughput.GPU_BATCHES[args.arch]
    rows = []
    with tempfile.TemporaryDirectory(prefix="btlang-gpu-") as cache:
        for arch in ("cpu", args.arch):
            for sims in batches:
                row = throughput.run_case("bytecode", sims, throughput.POPULATION, 1, cache, arch)
                rows.append(row)
    print(f"arch {args.arch}: batch independent {checks['batch_independent']}, "
          f"deterministic {checks['deterministic']}, 5-s max |f - f_cpu| {checks['short_max_abs_diff']:.2e}")
    g, c = checks["long_mean_gpu"], checks["long_mean_cpu"]
    print(f"60-s mean over {runs} runs: {args.arch} {g[0]:.4f} ± {g[1]:.4f}, cpu {c[0]:.4f} ± {c[1]:.4f}")
    print(f"{'arch':8} {'sims':>6} {'compile s':>9} {'run wall s':>10} {'Msteps/s':>9}")
    for r in rows:
        rate = r["steps_per_s"] / 1e6
        print(f"{r['arch']:8} {r['sims']:6d} {r['compile_s']:9.2f} {r['wall_s']:10.3f} {rate:9.2f}")
    out = args.out or f"benchmarks/results/gpu_check_{args.arch}.json"
    summary = {
        "machine": machine(), "processor": platform.processor() or platform.platform(),
        "gpu": gpu_name() if args.arch == "cuda" else "",
        "checks": checks,
        "rows": rows,
    }
    write_result(Path(out), summary)
    return 0 if checks["batch_independent"] and checks["deterministic"] else 1


if __name__ == "__main__":
    sys.exit(main())
