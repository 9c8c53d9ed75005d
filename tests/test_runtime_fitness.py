"""Fitness formulas (docs/runtime.md) on constructed cases and on a simulated run."""

from pathlib import Path

import numpy as np
import pytest

from btlang.parser import parse_program
from runtime import api
from runtime.fitness import evo_fitness, raw_fitness

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_raw_fitness_rewards_progress_toward_minus_x():
    assert raw_fitness(-0.13, 1.0) == pytest.approx(1.0)  # one robot's top speed for the whole run
    assert raw_fitness(0.26, 10.0) == pytest.approx(-0.2)
    assert raw_fitness(0.0, 60.0) == 0.0
    assert np.allclose(raw_fitness(np.array([-7.8, 7.8]), 60.0), [1.0, -1.0])


def test_evo_fitness_penalty_and_memory_derating():
    assert evo_fitness(0.5, -1.0, 10) == pytest.approx(0.5)  # small tree: no derating
    assert evo_fitness(0.5, 0.0, 10) == pytest.approx(-0.5)  # frisbee never moved: k_penalty 1
    assert evo_fitness(0.5, -1.0, 128) == pytest.approx(0.5)  # r_memfree exactly 0.5: r_derate 1
    assert evo_fitness(0.5, -1.0, 192) == pytest.approx(0.25)  # r_memfree 0.25: r_derate 0.5
    assert evo_fitness(0.5, -1.0, 256) == pytest.approx(0.0)
    got = evo_fitness(np.array([0.5, 0.5]), np.array([-1.0, 0.0]), np.array([192, 10]))
    assert np.allclose(got, [0.25, -0.5])
    assert evo_fitness(0.4, -1.0, 50, budget=64) == pytest.approx(2 * (1 - 50 / 64) * 0.4)


def test_simulated_fitness_is_minus_sum_dx_over_time_and_speed():
    tree = parse_program((EXAMPLES / "pusher.bt").read_text()).root
    res = api.simulate(tree, sims=3, seconds=10, seed=1)
    assert np.allclose(res.f_raw, -res.sum_dx.astype(np.float64) / (10 * 0.13))
