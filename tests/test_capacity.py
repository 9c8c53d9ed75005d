"""Simulators of one world share a compiled module whatever batch size each asks for (capacity
classes, ``runtime.simulator.capacity``), except the real swarm's, whose state lives on between
segments and must not be overwritten by another simulator of the same world."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from btlang.evolution.config import EAConfig
from btlang.evolution.realswarm import RealSwarm
from btlang.parser import parse
from runtime.config import SimConfig
from runtime.simulator import Simulator, capacity

PUSHER = parse("(sel avoiding (seq bfront (movcv vgoal 1 0)) (movcv vgoal 0.5 30))")


def classes_up_to(n: int) -> list[int]:
    """Every capacity class up to the first at or above n: 32, 64, ..., 1024, 2048, 3072, ..."""
    out = [32 * 2**k for k in range(6)]  # 32..1024
    while out[-1] < n:
        out.append(out[-1] + 1024)
    return out


@given(st.integers(1, 50_000))
def test_a_capacity_is_the_smallest_class_that_holds_the_batch(n):
    assert capacity(n) == min(c for c in classes_up_to(n) if c >= n)


def test_simulators_of_one_world_share_a_module_and_give_each_scenario_its_result():
    world = SimConfig(robots=2, seconds=2.0)
    small, larger = Simulator(world, 3), Simulator(world, 20)
    assert small.mod is larger.mod and small.max_sims == larger.max_sims == 32
    a = small.evaluate([PUSHER], np.zeros(3, np.int64), np.arange(3), seed=4)
    b = larger.evaluate([PUSHER], np.zeros(20, np.int64), np.arange(20), seed=4)
    assert np.array_equal(a.sum_dx, b.sum_dx[:3])
    assert Simulator(world, 3, exact=True).mod is not small.mod


def test_the_real_swarm_keeps_its_world_while_a_simulator_of_the_same_world_runs():
    # a run evolving in the real swarm's own world: its evaluations use that world too
    config = EAConfig(robots=2, seconds=4.0, swap_every=4.0, profile="reality", start="left")
    swarm = RealSwarm(config)
    first = swarm.run_segment(0.0, [PUSHER])
    assert config.simulation().compile_key() == config.reality().compile_key()
    other = Simulator(config.simulation(), 2)
    other.evaluate([PUSHER], np.zeros(2, np.int64), np.arange(2), seed=1)
    second = swarm.run_segment(4.0, [PUSHER])  # carries on from where the first segment ended
    again = RealSwarm(config)
    assert [again.run_segment(t, [PUSHER]).f_real for t in (0.0, 4.0)] == [first.f_real, second.f_real]
