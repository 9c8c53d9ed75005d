"""A study's simulations in chunks on Ray (``btc perturb --engine ray``) give the numbers of the
local study: the chunks are scenario-id ranges and a simulation's randomness is keyed by its id,
not by the chunk or the process it runs in; the local Ray is stopped afterwards."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from runwatch import ray_processes, wait_until_ray_is_gone

import btlang.analysis.perturb as perturb
from btlang.parser import parse_file
from runtime.config import SimConfig

# one local Ray at a time, these tests in one process (tests/conftest.py)
pytestmark = [pytest.mark.usefixtures("ray_alone"), pytest.mark.xdist_group("ray")]

TREE = Path(__file__).resolve().parent.parent / "examples" / "806768.bt"


def test_perturbation_chunks_on_ray_and_here_give_the_same_fitness(monkeypatch):
    tree = parse_file(str(TREE)).root
    world = SimConfig(robots=2, seconds=2.0)
    starts = perturb.draw_starts(world, 150, np.random.default_rng(4), (0.2, 0.2, 1.5))
    whole = perturb.simulate_starts(tree, world, starts, seed=9)  # one chunk
    monkeypatch.setattr(perturb, "BATCH", 64)  # three chunks: 0..63, 64..127, 128..149
    seen: list[int] = []
    chunked = perturb.simulate_starts(tree, world, starts, seed=9, advance=seen.append)
    assert seen == [64, 64, 22]
    assert np.array_equal(chunked, whole)
    before = ray_processes()
    on_ray = perturb.simulate_starts(tree, world, starts, seed=9, engine="ray")
    assert np.array_equal(on_ray, whole)
    assert len(set(whole.tolist())) > 50  # the starts differ, and so do many fitnesses
    wait_until_ray_is_gone(before)
