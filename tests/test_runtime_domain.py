"""Domain randomisation (``randomise``): per-scenario friction, floor friction, wheel noise and latency."""

import dataclasses

import numpy as np
import pytest

from btlang.parser import parse
from runtime.config import RANDOM_RANGES, SimConfig, profile, randomised
from runtime.simulator import Simulator

G = 9.81
TREE = parse("(sel avoiding (movcv vgoal 1 0))")


def domains(physics, scenarios, seed=3):
    sim = Simulator(SimConfig(physics_override=physics), max_sims=64)
    sim.reset(np.asarray(scenarios), seed)
    return sim.mod.domain.to_numpy()[: len(scenarios)].astype(np.float64)


def test_off_every_scenario_has_the_profile_numbers():
    fast = profile("fast")
    d = domains(fast, np.arange(64))
    want = [fast.contact_friction, fast.frisbee_friction * G, fast.wheel_noise, 1.0]  # latency on
    assert np.allclose(d, np.tile(want, (64, 1)), rtol=1e-6)


def test_on_each_scenario_draws_within_the_documented_ranges():
    fast = profile("fast")
    d = domains(dataclasses.replace(fast, randomise=True), np.arange(64))
    base = [fast.contact_friction, fast.frisbee_friction * G, fast.wheel_noise]
    for k, (lo, hi) in enumerate(RANDOM_RANGES):
        scale = d[:, k] / base[k]
        assert (scale >= lo - 1e-6).all() and (scale <= hi + 1e-6).all()
        assert scale.max() - scale.min() > 0.5 * (hi - lo)  # spread over the range, not one value
    assert set(d[:, 3]) == {0.0, 1.0}  # the profile's latencies on, or none
    # keyed by (seed, scenario): the same scenario in another batch slot draws the same domain
    again = domains(dataclasses.replace(fast, randomise=True), np.array([40, 7, 12]))
    assert np.array_equal(again, d[[40, 7, 12]])


def test_randomised_switches_it_on_in_a_model():
    cfg = SimConfig().with_model(randomised({"physics": {"wheel_noise": 0.2}}))
    assert cfg.physics.randomise and cfg.physics.wheel_noise == pytest.approx(0.2)
    assert not SimConfig().physics.randomise
