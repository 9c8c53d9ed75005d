"""One compiled simulator for every swarm size (``Simulator(..., robot_slots=)``, ``btc scale``).

Fields sized for ``robot_slots`` robots, each simulation's own swarm size a run-time value: every
simulation must give bit for bit what the simulator compiled for its size gives (the existing path,
one module per size), whatever sizes, scenarios and trees share its batch.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from btlang.errors import BtlangError
from btlang.parser import parse_program
from runtime import api, simulator
from runtime.config import MAX_ROBOTS, SimConfig
from runtime.simulator import Simulator

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TREES = {name: parse_program((EXAMPLES / f"{name}.bt").read_text()).root
         for name in ("806768", "evolved130")}  # evolved130: memory nodes, prob, repeat
SIZES = (1, 2, 9, MAX_ROBOTS)  # 1, 2 and 9 are compiled for other tests already


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a).tobytes()


@pytest.mark.parametrize("robots", SIZES)
@pytest.mark.parametrize("tree", sorted(TREES))
def test_the_shared_simulator_gives_each_size_what_its_own_simulator_gives(robots, tree):
    world = SimConfig(robots=robots, seconds=8)
    for seed in (0, 11):
        own = api.simulate(TREES[tree], world, sims=12, seed=seed)
        shared = api.simulate(TREES[tree], world, sims=12, seed=seed, robot_slots=MAX_ROBOTS)
        assert _bits(shared.sum_dx) == _bits(own.sum_dx), (tree, robots, seed)
        assert _bits(shared.f_raw) == _bits(own.f_raw)


def test_whole_trajectories_agree_with_the_per_size_simulator():
    tree, world = TREES["806768"], SimConfig(robots=2, seconds=6)
    logs = []
    for slots in (None, MAX_ROBOTS):
        sim = Simulator(world if slots is None else replace(world, robots=slots), 32, robot_slots=slots)
        sim.reset(np.array([4, 5, 6]), 3, robots=2)
        sim.load([tree], np.zeros(3, np.int64))
        logs.append(sim.run_logged(world.ticks, sim=1))
    own, shared = logs
    for name in ("poses", "frisbee", "vblue", "vup", "vattr", "vprox", "prox", "blue", "wheels",
                 "status", "acting", "relocated"):
        a, b = getattr(own, name), getattr(shared, name)
        assert a.shape == b.shape and _bits(a) == _bits(b), name
    assert own.meta["sum_dx"] == shared.meta["sum_dx"]


@pytest.fixture(scope="module")
def shared_sim():
    return Simulator(SimConfig(robots=MAX_ROBOTS, seconds=3), 32, robot_slots=MAX_ROBOTS)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(1, MAX_ROBOTS), st.integers(0, 10_000)), min_size=1, max_size=10),
       st.integers(0, 2**32 - 1), st.sampled_from(sorted(TREES)))
def test_a_simulation_ignores_the_swarm_sizes_beside_it(shared_sim, runs, seed, tree):
    """Mixed sizes in one batch: each simulation equals the same scenario run alone at its size."""
    sizes = np.array([n for n, _ in runs])
    scen = np.array([k for _, k in runs])
    mixed = shared_sim.evaluate([TREES[tree]], np.zeros(len(runs), np.int64), scen, seed, robots=sizes)
    for e, (n, k) in enumerate(runs):
        alone = shared_sim.evaluate([TREES[tree]], np.zeros(1, np.int64), np.array([k]), seed, robots=n)
        assert _bits(mixed.sum_dx[e:e + 1]) == _bits(alone.sum_dx), (n, k, seed)


def test_btc_scale_compiles_one_simulator_for_every_size(monkeypatch):
    from btlang.analysis.scaling import scale

    built: list[tuple] = []
    real = Simulator.__init__

    def counting(self, config, max_sims, *args, **kwargs):
        built.append((config.robots, kwargs.get("robot_slots")))
        real(self, config, max_sims, *args, **kwargs)

    monkeypatch.setattr(simulator, "_SHARED", {})  # no simulator built before this test counts
    monkeypatch.setattr(Simulator, "__init__", counting)
    rows = scale(TREES["806768"], [1, 2, 9], 4, 2, SimConfig(seconds=2))
    assert [r["robots"] for r in rows] == [1, 2, 9]
    assert built == [(MAX_ROBOTS, MAX_ROBOTS)]
    for r, n in zip(rows, (1, 2, 9), strict=True):
        own = api.simulate(TREES["806768"], SimConfig(robots=n, seconds=2), sims=4, seed=2)
        assert r["mean"] == float(np.mean(own.f_raw.astype(np.float64)))


def test_swarm_sizes_a_simulator_cannot_hold_are_refused(shared_sim):
    with pytest.raises(BtlangError, match="robot_slots must be 9..16"):
        Simulator(SimConfig(robots=9), 32, robot_slots=4)
    with pytest.raises(BtlangError, match="swarm sizes must be 1..16"):
        shared_sim.reset(np.arange(2), 0, robots=np.array([3, 17]))
    with pytest.raises(BtlangError, match="one swarm size or one per simulation"):
        shared_sim.reset(np.arange(2), 0, robots=np.array([3, 4, 5]))
    fixed = Simulator(SimConfig(robots=9), 32)
    fixed.reset(np.arange(2), 0, robots=9)  # its own size is fine
    with pytest.raises(BtlangError, match="built for 9 robots"):
        fixed.reset(np.arange(2), 0, robots=4)


def test_the_cpu_spot_search_is_a_loop_and_gpus_keep_it_unrolled():
    from runtime.world import constants

    assert constants(SimConfig(), 4, 4)["UNROLL_SPOTS"] == 1  # btc compile's module, as before
    assert Simulator(SimConfig(robots=9), 32).mod.UNROLL_SPOTS == 0
