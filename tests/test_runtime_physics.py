"""Physics invariants of the batched simulator: contacts, arena, frisbee pushing, relocation."""

from pathlib import Path

import numpy as np
import pytest

from btlang.parser import parse, parse_program
from runtime.config import SimConfig
from runtime.simulator import Simulator

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

R = 0.0375
DISC = 0.11
TOL = 0.005  # allowed interpenetration (m) of the position-based contact projection
FORWARD = parse("(sel avoiding (movcv vgoal 1 0))")
PUSHER = parse_program((EXAMPLES / "pusher.bt").read_text()).root
STILL = parse("(movcv vgoal 0 0)")


@pytest.fixture(scope="module")
def sim8():
    return Simulator(SimConfig(seconds=20), max_sims=32)


@pytest.mark.parametrize(
    "tree", [FORWARD, PUSHER, parse("(movcv vgoal 1 10)")], ids=["forward", "pusher", "curve"]
)
def test_no_interpenetration_and_everything_stays_in_the_arena(sim8, tree):
    sim8.reset(np.arange(8), 3)
    sim8.load([tree], np.zeros(8, int))
    for _ in range(150):
        sim8.run(1)
        p = sim8.mod.pose.to_numpy()[:8]
        f = sim8.mod.disc.to_numpy()[:8]
        d = np.linalg.norm(p[:, :, None, :2] - p[:, None, :, :2], axis=-1) + np.eye(9)
        assert d.min() > 2 * R - TOL
        assert np.linalg.norm(p[:, :, :2] - f[:, None], axis=-1).min() > R + DISC - TOL
        assert (np.abs(p[..., 0]) <= 1 - R + 1e-6).all() and (np.abs(p[..., 1]) <= 0.75 - R + 1e-6).all()
        assert (np.abs(f[:, 0]) <= 1 - DISC + 1e-6).all() and (np.abs(f[:, 1]) <= 0.75 - DISC + 1e-6).all()


def test_frisbee_moves_only_when_pushed(sim8):
    sim8.reset(np.arange(8), 1)
    sim8.load([STILL], np.zeros(8, int))
    res = sim8.run(100)
    assert np.all(res.sum_dx == 0) and np.all(sim8.mod.disc.to_numpy()[:8] == 0)
    # one robot drives into the frisbee from +x: it moves toward -x, then slides to rest
    sim8.reset(np.arange(1), 1)
    sim8.load([parse("(movcv vgoal 1 0)")], np.zeros(1, int))
    poses = np.array([[[0.3, 0.0, np.pi]] + [[-0.9 + 0.1 * i, 0.7, 0.0] for i in range(8)]], np.float32)
    sim8.set_world(poses, np.zeros((1, 2)))
    sim8.run(20)
    assert sim8.mod.disc.to_numpy()[0, 0] < -0.01


def test_relocation_jump_is_not_counted():
    sim = Simulator(SimConfig(robots=1, seconds=5), max_sims=64)  # shares the tick harness module
    sim.reset(np.arange(1), 0)
    sim.load([parse("(movcv vgoal 1 0)")], np.zeros(1, int))
    x0 = -1 + DISC + 0.01
    sim.set_world(np.array([[[x0 + DISC + R + 0.002, 0.0, np.pi]]]), np.array([[x0, 0.0]]))
    log = sim.run_logged(20)
    assert log.relocated.any()
    k = int(np.argmax(log.relocated))
    assert np.hypot(*log.frisbee[k + 1]) < 0.05  # back near the centre
    assert -0.012 < log.meta["sum_dx"] < 0  # only the 1 cm it was pushed, not the ~0.9 m jump back


def test_same_seed_same_result_and_scenarios_do_not_depend_on_batch_slot(sim8):
    a = sim8.evaluate([PUSHER], np.zeros(8, int), np.arange(8), seed=4)
    b = sim8.evaluate([PUSHER], np.zeros(8, int), np.arange(8), seed=4)
    c = sim8.evaluate([PUSHER], np.zeros(3, int), np.array([6, 2, 5]), seed=4)
    d = sim8.evaluate([PUSHER], np.zeros(8, int), np.arange(8), seed=5)
    assert np.array_equal(a.sum_dx, b.sum_dx)
    assert np.array_equal(c.sum_dx, a.sum_dx[[6, 2, 5]])
    assert not np.array_equal(a.sum_dx, d.sum_dx)


def test_run_continues_and_load_keeps_poses(sim8):
    sim8.reset(np.arange(2), 0)
    sim8.load([FORWARD], np.zeros(2, int))
    sim8.run(50)
    before = sim8.mod.pose.to_numpy()[:2].copy()
    sim8.load([PUSHER, FORWARD], np.array([[0] * 9, [1] * 9]))
    assert np.array_equal(sim8.mod.pose.to_numpy()[:2], before)
    assert np.all(sim8.mod.wreg.to_numpy()[0] == 0)  # sim 0 changed trees: registers cleared
    assert np.any(sim8.mod.wreg.to_numpy()[1] != 0)  # sim 1 kept its tree and registers
    sim8.run(10)
    assert sim8.tick == 60
