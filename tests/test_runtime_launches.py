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
    assert bound + sim.mod.launch_overhead(2) <= LOOP_BUDGET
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
    age[1] = 3  # what a launch ended early leaves: simulation 1 one control step behind
    sim.mod.age.from_numpy(age)
    with pytest.raises(BtlangError, match=r"ended a simulation kernel early \(control step 4 of 5\)"):
        sim.run(1)


def test_a_launch_ended_within_its_last_step_is_an_error():
    # a driver that ends the shader in a launch's last control step leaves the step counters right,
    # but its last loop (the canary) runs once at most
    sim = Simulator(SimConfig(robots=3, seconds=1), max_sims=2)
    sim.reset(np.arange(2), seed=5)
    sim.load([PUSHER], np.zeros(2, np.int64))
    sim.run(4)
    finished = sim.mod.finished.to_numpy()
    assert finished[:2].tolist() == [sim.mod.CANARY] * 2
    finished[0] -= 1
    sim.mod.finished.from_numpy(finished)
    with pytest.raises(BtlangError, match="ended a simulation kernel early"):
        sim.run(1)


def test_specialised_trees_loaded_mid_run_restart_the_world_without_a_false_alarm():
    sim = Simulator(SimConfig(robots=2, seconds=1), max_sims=1, backend="specialised")
    sim.reset(np.arange(1), seed=5)
    sim.load([PUSHER], np.zeros(1, np.int64))
    sim.run(3)
    other = parse("(sel avoiding (movcv vgoal 1 30))")
    sim.load([other], np.zeros(1, np.int64))  # a new module: the world restarts from the scenario
    assert sim.run(2).f_raw.shape == (1,)
    assert sim.tick == 2
