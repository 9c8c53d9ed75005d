"""Determinism: one thread and two threads give identical results; both Taichi backends give identical
whole-simulation trajectories."""

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from btlang.parser import parse_program
from runtime import api
from runtime.config import SimConfig

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PUSHER = parse_program((EXAMPLES / "pusher.bt").read_text()).root
SCRIPT = """
import hashlib, numpy as np
from btlang.parser import parse_program
from runtime import api
from runtime.config import SimConfig
tree = parse_program(open(PUSHER_FILE).read()).root
res = api.simulate(tree, SimConfig(seconds=10), sims=24, seed=9)
log = api.log_trajectory(tree, SimConfig(seconds=5), seed=9, scenario=3)
print("HASH", hashlib.sha1(res.sum_dx.tobytes() + log.poses.tobytes() + log.prox.tobytes()).hexdigest())
"""


def _hash_with_threads(n: int) -> str:
    env = dict(os.environ, BTLANG_CPU_THREADS=str(n))
    script = f"PUSHER_FILE = {str(EXAMPLES / 'pusher.bt')!r}\n" + SCRIPT
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    return [line for line in out.stdout.splitlines() if line.startswith("HASH")][0]


def test_one_thread_and_two_threads_identical():
    assert _hash_with_threads(1) == _hash_with_threads(2)


def test_bytecode_and_specialised_trajectories_identical():
    a = api.log_trajectory(PUSHER, SimConfig(seconds=20), seed=2, scenario=1, backend="bytecode")
    b = api.log_trajectory(PUSHER, SimConfig(seconds=20), seed=2, scenario=1, backend="specialised")
    assert a.first_difference(b) is None
    assert a.meta["sum_dx"] == b.meta["sum_dx"]
    ra = api.simulate(PUSHER, SimConfig(seconds=20), sims=4, seed=2, backend="bytecode")
    rb = api.simulate(PUSHER, SimConfig(seconds=20), sims=4, seed=2, backend="specialised")
    assert np.array_equal(ra.sum_dx, rb.sum_dx)
    assert hashlib.sha1(a.poses.tobytes()).digest() == hashlib.sha1(b.poses.tobytes()).digest()


def test_one_long_launch_equals_many_one_tick_launches():
    """Guards against optimiser bugs that carry field values across ticks inside one kernel launch."""
    from btlang.ast import with_prefix
    from btlang.gp import random_tree_of_size
    from runtime.simulator import Simulator

    rng = np.random.default_rng(5)
    trees = [with_prefix(random_tree_of_size(rng, 60, 10)) for _ in range(4)] + [PUSHER]
    sim = Simulator(SimConfig(seconds=20), max_sims=32)
    whole = sim.evaluate(trees, np.arange(5), np.arange(5), 3).sum_dx
    sim.reset(np.arange(5), 3)
    sim.load(trees, np.arange(5))
    steps = sum(sim.run(1).sum_dx.astype(np.float64) for _ in range(200))
    assert np.allclose(whole, steps, atol=1e-5)  # float32 partial sums vs one running sum
    log = sim.run_logged(1)  # and the log path stays consistent with the plain path
    assert log.poses.shape == (2, 9, 3)


def test_controller_in_the_simulator_matches_reference_on_logged_sensors():
    """Replay every robot's logged sensor stream through the reference interpreter."""
    from btlang.ast import with_prefix
    from btlang.gp import random_tree_of_size
    from btlang.interpreter import Interpreter, Sensors

    rng = np.random.default_rng(11)
    for tree in [with_prefix(random_tree_of_size(rng, 50, 10)), PUSHER]:
        log = api.log_trajectory(tree, SimConfig(seconds=8), seed=3, scenario=1)
        interp = Interpreter(tree)
        for r in range(log.robots):
            state = interp.new_state()
            for t in range(log.ticks):
                s = Sensors(
                    vblue=tuple(log.vblue[t, r]),
                    vup=tuple(log.vup[t, r]),
                    vattr=tuple(log.vattr[t, r]),
                    vprox=tuple(log.vprox[t, r]),
                    prox=tuple(log.prox[t, r]),
                    blue=tuple(bool(x) for x in log.blue[t, r]),
                )
                res = interp.tick(state, s, seed=3, sim=1, robot=r, tick=t)
                assert (res.status, res.acting) == (log.status[t, r], log.acting[t, r]), (r, t)


def test_many_simulations_run_in_batches_with_the_same_results(monkeypatch):
    """--sims beyond api.MAX_BATCH runs in batches (bounded memory); every simulation's result
    and the tick counts are those of one big batch."""
    from btlang.parser import parse
    from runtime import api

    tree = parse("(sel avoiding (seq (movcv vgoal 1 10) (prob 0.5)))")
    # 20 simulations in one batch, then in batches of 8, 8 and 4: one compiled size (32 slots)
    whole = api.simulate(tree, SimConfig(seconds=2), sims=20, seed=3)
    counts = api.tick_counts(tree, SimConfig(seconds=2), sims=20, seed=3)
    monkeypatch.setattr(api, "MAX_BATCH", 8)
    told: list[int] = []  # what btc sim's progress bar hears: each batch as it ends
    batched = api.simulate(tree, SimConfig(seconds=2), sims=20, seed=3, done=told.append)
    assert told == [8, 8, 4]
    assert np.array_equal(batched.f_raw, whole.f_raw) and np.array_equal(batched.sum_dx, whole.sum_dx)
    assert len(batched.f_raw) == 20
    assert np.array_equal(api.tick_counts(tree, SimConfig(seconds=2), sims=20, seed=3), counts)
