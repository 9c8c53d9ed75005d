"""Fitness formulas (docs/runtime.md) on constructed cases and on a simulated run."""

import math
from pathlib import Path

import numpy as np
import pytest

from btlang.parser import parse_program
from runtime import api
from runtime.config import SimConfig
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


def test_fitness_types_follow_the_arguments_and_zero_is_positive():
    """Scalars give a Python float, anything array-like an array of float64 (float32 inputs, as the
    simulator's sum_dx is, are not computed in float32); a frisbee that did not move scores +0."""
    assert type(raw_fitness(-0.13, 1.0)) is float
    assert math.copysign(1.0, raw_fitness(0.0, 60.0)) == 1.0  # not -0.0
    arr = raw_fitness(np.zeros(3, np.float32), 60.0)
    assert arr.dtype == np.float64 and all(math.copysign(1.0, x) == 1.0 for x in arr)
    dx32 = np.array([-0.1234567], np.float32)
    assert raw_fitness(dx32, 7.0)[0] == -float(dx32[0]) / (7.0 * 0.13)  # float64 arithmetic
    assert type(evo_fitness(0.5, -1.0, 10)) is float
    for f, dx, n in [(np.array([0.5]), -1.0, 10), (0.5, np.array([-1.0]), 10), (0.5, -1.0, np.array([10])),
                     (np.array([0.5]), np.array([-1.0]), np.array([10]))]:
        got = evo_fitness(f, dx, n)
        assert isinstance(got, np.ndarray) and got.shape == (1,) and got.dtype == np.float64
        assert got[0] == 0.5
    f32 = np.array([0.1], np.float32)
    assert evo_fitness(f32, np.array([-1.0]), np.array([10]))[0] == float(f32[0])  # no float32 rounding


def test_penalty_and_derating_combine():
    """A large tree whose frisbee never moved: the derating scales the penalised fitness."""
    assert evo_fitness(0.5, 0.0, 192) == pytest.approx(0.5 * (0.5 - 1.0))  # r_derate 0.5, k_penalty 1
    assert evo_fitness(-0.2, 0.0, 224) == pytest.approx(0.25 * (-0.2 - 1.0))
    got = evo_fitness(np.array([0.3, 0.3]), np.array([0.0, -0.5]), np.array([200, 200]))
    assert np.allclose(got, [2 * (1 - 200 / 256) * (0.3 - 1.0), 2 * (1 - 200 / 256) * 0.3])


def test_simulated_fitness_is_minus_sum_dx_over_time_and_speed():
    tree = parse_program((EXAMPLES / "pusher.bt").read_text()).root
    res = api.simulate(tree, SimConfig(seconds=10), sims=3, seed=1)
    assert np.allclose(res.f_raw, -res.sum_dx.astype(np.float64) / (10 * 0.13))
