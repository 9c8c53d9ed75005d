"""The GPU code path on Taichi's Vulkan backend, run on Mesa's software driver (lavapipe) here.

Taichi holds one arch per process, so every Vulkan run is its own process (``btc sim``, as a user
runs it, or a short script); the CPU figures they are compared with come from this process.
What is checked is what docs/runtime.md ("Backends") promises for Vulkan: per-simulation results
independent of the batch size and of the layout of trees and scenarios in it, the same results on
every run, and the CPU's results within the documented tolerance. A small part of the suite: a
check of the code path, not a benchmark.

Skipped where no Vulkan device is usable, unless BTLANG_REQUIRE_VULKAN=1 (``.ci/run`` installs the
software driver and sets it, so CI runs these).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from btlang.parser import parse
from runtime.config import SimConfig
from runtime.simulator import Simulator
from runtime.taichi_env import arch_usable

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
TIMEOUT = 600
SHORT_TOLERANCE = 1e-4  # docs/runtime.md: per simulation, runs of up to 5 s
MEAN_TOLERANCE = 0.05  # 60-s means over 32 simulations: about 2.7 standard errors of their difference


@pytest.fixture(scope="module")
def vulkan() -> None:
    if not arch_usable("vulkan"):
        if os.environ.get("BTLANG_REQUIRE_VULKAN") == "1":
            pytest.fail("BTLANG_REQUIRE_VULKAN=1, but no Vulkan device is usable (mesa-vulkan-drivers)")
        pytest.skip("no usable Vulkan device (Debian: apt-get install mesa-vulkan-drivers)")


def btc_sim_vulkan(*args: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-m", "btlang.cli.main", "sim", *args, "--arch", "vulkan", "--json"],
        cwd=ROOT, capture_output=True, text=True, timeout=TIMEOUT,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def cpu_fitness(trees: list[str], tree_of_sim: list[int], scenarios: list[int], seconds: float) -> np.ndarray:
    sim = Simulator(SimConfig(robots=9, seconds=seconds), max_sims=32)
    nodes = [parse((EXAMPLES / t).read_text()) for t in trees]
    return sim.evaluate(nodes, np.array(tree_of_sim), np.array(scenarios), seed=7).f_raw


def test_btc_sim_on_vulkan_is_batch_independent_deterministic_and_agrees_with_the_cpu(vulkan):
    pusher = str(EXAMPLES / "pusher.bt")
    one = btc_sim_vulkan(pusher, "--sims", "1", "--seed", "7")
    batch = btc_sim_vulkan(pusher, "--sims", "32", "--seed", "7")
    again = btc_sim_vulkan(pusher, "--sims", "32", "--seed", "7")
    # bit for bit (JSON floats round-trip exactly): alone or in a batch of 32, and on every run
    assert batch["fitness"][0] == one["fitness"][0]
    assert batch["fitness"] == again["fitness"]
    # 60-s runs separate chaotically after a few seconds (as any last-bit change does), so the
    # CPU agreement over a full run is statistical; a truncated kernel (the bug this guards
    # against) scored 0.02 against 0.14
    cpu = cpu_fitness(["pusher.bt"], [0] * 32, list(range(32)), 60.0)
    assert abs(float(np.mean(batch["fitness"])) - float(cpu.mean())) < MEAN_TOLERANCE


LAYOUT_SCRIPT = r"""
import json, sys
import numpy as np
from btlang.parser import parse
from runtime.config import SimConfig
from runtime.simulator import Simulator
from runtime.taichi_env import arch_usable
trees = [parse(open(f"examples/{name}").read()) for name in ("pusher.bt", "806768.bt")]
sim = Simulator(SimConfig(robots=9, seconds=float(sys.argv[1])), max_sims=32, arch="vulkan", max_trees=2)
runs = {}
for name, tree_of_sim, scenarios in json.loads(sys.argv[2]):
    runs[name] = sim.evaluate(trees, np.array(tree_of_sim), np.array(scenarios), seed=7).f_raw.tolist()
print(json.dumps(runs))
"""


def test_vulkan_results_do_not_depend_on_the_layout_and_match_the_cpu_on_short_runs(vulkan):
    # (tree, scenario) pairs: pusher on 0..3, 806768 on 4..7, interleaved and reversed in one batch
    pairs = [(0, s) for s in range(4)] + [(1, s) for s in range(4, 8)]
    mixed = pairs[::2] + pairs[1::2][::-1]
    layouts = [
        ["alone", [0], [0]],
        ["in_order", [t for t, _ in pairs], [s for _, s in pairs]],
        ["mixed", [t for t, _ in mixed], [s for _, s in mixed]],
    ]
    done = subprocess.run(
        [sys.executable, "-c", LAYOUT_SCRIPT, "5", json.dumps(layouts)],
        cwd=ROOT, capture_output=True, text=True, timeout=TIMEOUT,
    )
    assert done.returncode == 0, done.stderr
    runs = json.loads(done.stdout)
    by_pair = dict(zip(pairs, runs["in_order"], strict=True))
    assert dict(zip(mixed, runs["mixed"], strict=True)) == by_pair
    assert runs["alone"][0] == by_pair[(0, 0)]
    cpu = cpu_fitness(["pusher.bt", "806768.bt"], [t for t, _ in pairs], [s for _, s in pairs], 5.0)
    assert np.abs(np.array(runs["in_order"]) - cpu).max() < SHORT_TOLERANCE
    assert np.abs(cpu).max() > 0.01  # the frisbee moved: the comparison is not of zeros
