"""The hand-designed pusher (examples/pusher.bt) beats driving forward, over 32 simulations of nine robots."""

from pathlib import Path

import numpy as np

from btlang.parser import parse, parse_program
from runtime import api
from runtime.config import SimConfig

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_pusher_beats_forward():
    pusher = parse_program((EXAMPLES / "pusher.bt").read_text()).root
    forward = parse("(sel avoiding (movcv vgoal 1 0))")
    p = api.simulate(pusher, SimConfig(robots=9, seconds=30), sims=32, seed=0)
    f = api.simulate(forward, SimConfig(robots=9, seconds=30), sims=32, seed=0)
    assert p.f_raw.mean() > f.f_raw.mean() + 2 * np.sqrt((p.f_raw.var() + f.f_raw.var()) / 32)
