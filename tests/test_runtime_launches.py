"""GPU launches sized for the driver, and the check that every simulation ran every step asked for.

Mesa's software Vulkan driver ends a shader after LOOP_BUDGET loop iterations (docs/runtime.md, "Where
it runs"); the simulator splits GPU runs by ``loop_iterations_per_tick`` and verifies each
simulation's step counter after every run, on every arch.
"""

import numpy as np
import pytest

from btlang.errors import BtlangError
from btlang.parser import parse
from runtime.config import PROFILES, SimConfig
from runtime.simulator import LOOP_BUDGET, Simulator

PUSHER = parse("(sel avoiding (seq bfront (movcv vgoal 1 0)) (movcv vgoal 1 45))")


@pytest.mark.parametrize("profile", PROFILES)
def test_every_valid_swarm_and_tree_size_fits_one_control_step_per_launch(profile):
    config = SimConfig(robots=SimConfig().limits.max_robots, profile=profile)
    sim = Simulator(config, max_sims=2)
    bound = sim.mod.loop_iterations_per_tick(config.limits.max_nodes, 2)
    assert bound <= LOOP_BUDGET
    # the bound grows with what it counts: trees, sub-steps, and batches past one thread per simulation
    assert sim.mod.loop_iterations_per_tick(10, 2) < bound
    assert sim.mod.loop_iterations_per_tick(10, 65537) == 2 * sim.mod.loop_iterations_per_tick(10, 2)


def test_a_kernel_that_stopped_early_is_an_error_not_a_fitness():
    sim = Simulator(SimConfig(robots=3, seconds=1), max_sims=2)
    sim.reset(np.arange(2), seed=5)
    sim.load([PUSHER], np.zeros(2, np.int64))
    sim.run(4)
    assert sim.ticks_per_launch() >= 1
    age = sim.mod.age.to_numpy()
    assert age[:2].tolist() == [4, 4]
    age[1] = 3  # what a truncated launch leaves: simulation 1 one control step behind
    sim.mod.age.from_numpy(age)
    with pytest.raises(BtlangError, match=r"ended a simulation kernel early \(control step 4 of 5\)"):
        sim.run(1)
