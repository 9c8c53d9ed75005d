"""`btc tick` derives vblue and vprox from the raw camera thirds and IR readings the way the
simulator does: over every tick and robot of a logged run, the values `btc tick` would derive from
the logged raw readings equal, bit for bit, the registers the simulator handed the tree."""

from pathlib import Path

import numpy as np

from btlang.analysis.ticks import derived_vblue, derived_vprox, sensors_from_json
from btlang.parser import parse_program
from runtime import api
from runtime.config import RobotModel, SimConfig

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_tick_derives_the_simulators_vblue_and_vprox():
    tree = parse_program((EXAMPLES / "pusher.bt").read_text(encoding="utf-8")).root
    log = api.log_trajectory(tree, SimConfig(robots=9, seconds=30), seed=5, scenario=2)
    model = RobotModel()
    blue, vblue = log.blue, log.vblue
    prox, vprox = log.prox, log.vprox
    seen = np.zeros(8, bool)  # which sets of lit thirds the run exercised
    for t in range(log.ticks):
        for r in range(log.robots):
            flags = tuple(bool(b) for b in blue[t, r])
            seen[sum(1 << i for i, b in enumerate(flags) if b)] = True
            assert derived_vblue(flags, model) == tuple(vblue[t, r]), (t, r, flags)
            assert derived_vprox(tuple(prox[t, r]), model) == tuple(vprox[t, r]), (t, r)
    assert seen[0] and seen[2] and seen[1] | seen[4]  # nothing, the centre, and a side third


def test_every_set_of_lit_thirds_points_at_their_mean_centre():
    """Independent oracle: Python's math on the model's third centres, within float32 rounding."""
    import math

    model = RobotModel()
    for bits in range(8):
        flags = [bool(bits & (1 << i)) for i in range(3)]
        got = sensors_from_json({"blue": flags}).vblue
        lit = [c for c, f in zip(model.camera_third_centres, flags, strict=True) if f]
        want = (0.0, 0.0) if not lit else (math.cos(math.radians(sum(lit) / len(lit))),
                                           math.sin(math.radians(sum(lit) / len(lit))))
        assert np.allclose(got, want, atol=2e-7), (flags, got, want)
