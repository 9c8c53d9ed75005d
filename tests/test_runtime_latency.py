"""Sensor latency (``latency``, ``camera_latency``, ``latency_fraction``): a sensor-blind tree drives
the same trajectory whatever the latency, so a delayed run's readings are the undelayed run's from
earlier ticks (docs/runtime.md, Latency)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from btlang.errors import BtlangError
from btlang.parser import parse
from runtime.config import SimConfig, load_model, profile
from runtime.simulator import Simulator

TICKS = 40
BLIND = parse("(movcv vgoal 1 70)")  # turns on the spot and drives: never reads a sensor


def logged(**physics):
    """Scenario 3 of a 5-robot swarm (noise as in `fast`) with the given latencies (no fraction of a
    step unless given), logged."""
    phys = dataclasses.replace(profile("fast"), **{"latency_fraction": 0.0, **physics})
    sim = Simulator(SimConfig(robots=5, physics_override=phys), max_sims=1)
    sim.reset(np.array([3]), 11)
    sim.load([BLIND], np.zeros(1, int))
    return sim.run_logged(TICKS)


@pytest.fixture(scope="module")
def immediate():
    return logged(latency=0, camera_latency=0)


def earlier(a: np.ndarray, steps: int) -> np.ndarray:
    """``a`` as read ``steps`` ticks late: tick t sees tick t - steps (tick 0 before that)."""
    return a[np.maximum(np.arange(len(a)) - steps, 0)]


@pytest.mark.parametrize("compass,camera", [(1, 0), (0, 2), (2, 1), (3, 3)])
def test_whole_step_latencies_read_earlier_ticks(immediate, compass, camera):
    log = logged(latency=compass, camera_latency=camera)
    assert np.array_equal(log.poses, immediate.poses)  # the same trajectory: the tree reads nothing
    assert np.array_equal(log.prox, immediate.prox) and np.array_equal(log.vprox, immediate.vprox)
    assert np.array_equal(log.vup, earlier(immediate.vup, compass))
    assert np.array_equal(log.vattr, earlier(immediate.vattr, compass))
    assert np.array_equal(log.blue, earlier(immediate.blue, camera))
    assert np.array_equal(log.vblue, earlier(immediate.vblue, camera))
    assert immediate.vup[1:].std(axis=0).min() > 0.1  # the robots turn, so a lag is visible


@pytest.mark.parametrize("compass,fraction", [(0, 0.3), (0, 0.6), (1, 0.5), (2, 1.0)])
def test_a_fraction_of_a_step_interpolates_compass_and_range_and_bearing(immediate, compass, fraction):
    log = logged(latency=compass, camera_latency=1, latency_fraction=fraction)
    assert np.array_equal(log.poses, immediate.poses)
    late, older = earlier(immediate.vup, compass), earlier(immediate.vup, compass + 1)
    mix = (1 - fraction) * late.astype(np.float64) + fraction * older
    want = mix / np.linalg.norm(mix, axis=-1, keepdims=True)
    assert np.allclose(log.vup, want, atol=2e-6)
    attr = ((1 - fraction) * earlier(immediate.vattr, compass)
            + fraction * earlier(immediate.vattr, compass + 1))
    assert np.allclose(log.vattr, attr, atol=2e-6)
    assert np.array_equal(log.blue, earlier(immediate.blue, 1))  # the camera keeps its own latency


@pytest.mark.parametrize("bad", [-0.1, 1.5])
def test_a_fraction_outside_a_step_is_refused(tmp_path, bad):
    p = tmp_path / "m.json"
    p.write_text(f'{{"physics": {{"latency_fraction": {bad}}}}}')
    with pytest.raises(BtlangError, match=rf"physics\.latency_fraction: must be in \[0, 1\], got {bad:g}$"):
        load_model(str(p))
