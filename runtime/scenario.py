"""Evaluation scenarios: the frisbee at the centre and robots at keyed-random poses (docs/runtime.md).

Runtime stage, host side (numpy). A scenario id fully determines the start:
robot i's candidate positions and heading are ``rand01(seed, scenario, i,
attempt, channel)``, accepted when clear of the frisbee, the walls and the
robots placed before it. ``start="left"`` draws x below ``start_left_x`` (the
paper's real-world protocol); ``start="mixed"`` makes each scenario one or the other,
left when ``rand01(seed, scenario, 0, 0, CH_START) < 0.5`` (half of them on average).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from btlang.errors import BtlangError
from btlang.rng import rand01_np

if TYPE_CHECKING:
    from runtime.config import SimConfig

CH_X, CH_Y, CH_HEADING, CH_START = 100, 101, 102, 103
MAX_ATTEMPTS = 200


def initial_poses(config: SimConfig, scenarios: np.ndarray, seed: int) -> np.ndarray:
    """float32 [S, R, 3] poses (x, y, theta); the frisbee starts at (0, 0)."""
    scen = np.asarray(scenarios, dtype=np.uint64).reshape(-1)
    n_s, n_r = len(scen), config.robots
    rad = config.robot.radius
    arena = config.arena
    gap = arena.start_margin
    lo_x = -arena.half_x + rad + gap
    if config.start == "mixed":
        left = rand01_np(seed, scen, 0, 0, CH_START) < 0.5
    else:
        left = np.full(n_s, config.start == "left")
    hi_x_all = np.where(left, arena.start_left_x, arena.half_x) - rad - gap
    lo_y, hi_y = -arena.half_y + rad + gap, arena.half_y - rad - gap
    poses = np.zeros((n_s, n_r, 3), np.float64)
    for i in range(n_r):
        todo = np.ones(n_s, bool)
        for attempt in range(MAX_ATTEMPTS):
            idx = np.nonzero(todo)[0]
            if len(idx) == 0:
                break
            hi_x = hi_x_all[idx]
            x = lo_x + (hi_x - lo_x) * rand01_np(seed, scen[idx], i, attempt, CH_X)
            y = lo_y + (hi_y - lo_y) * rand01_np(seed, scen[idx], i, attempt, CH_Y)
            ok = np.hypot(x, y) >= rad + arena.frisbee_radius + gap
            for j in range(i):
                ok &= np.hypot(x - poses[idx, j, 0], y - poses[idx, j, 1]) >= 2 * rad + gap
            good = idx[ok]
            poses[good, i, 0] = x[ok]
            poses[good, i, 1] = y[ok]
            todo[good] = False
        if todo.any():
            raise BtlangError(f"could not place {n_r} robots without overlap (start={config.start!r})")
        poses[:, i, 2] = (2 * rand01_np(seed, scen, i, 0, CH_HEADING) - 1) * np.pi
    return poses.astype(np.float32)
