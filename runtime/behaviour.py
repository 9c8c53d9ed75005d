"""The five behaviour metrics of the paper's section 4.1, from simulated arrays (docs/analysis.md).

Runtime stage, beside the trajectory logs they read: ``btlang.analysis`` computes them for logs and
real-swarm segments, and a fitness function of ``btlang.evolve`` for each simulation it scores
(``Episode.metrics()``), so they live below both.

For a log of T ticks and R robots, with robot poses p_i(t) = (x, y, θ) and frisbee centre c(t) at
the end of tick t (``poses[1:]``, ``frisbee[1:]``), wheel speeds v_l(i, t), v_r(i, t) applied during
tick t (``wheels``), robot radius r and frisbee radius R:

- ``energy``: mean over t of Σ_i |v_l| + |v_r| (m/s);
- ``push``: mean over t of the fraction of robots with |p_i - c| ≤ R + 1.5 r (the pushing zone);
- ``loiter``: mean over t of the fraction with R + 1.5 r < |p_i - c| ≤ 3 R;
- ``coop``: mean over t of |Σ_{i pushing} (cos θ_i, sin θ_i)| / (number pushing), 0 when none push;
- ``accel``: mean over t = 2..T of Σ_i |Δv_l / Δt| + |Δv_r / Δt| (m/s²; NaN for a one-tick log).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from btlang.errors import BtlangError

METRICS = ("energy", "push", "loiter", "coop", "accel")
PUSH_ROBOT_RADII = 1.5  # the pushing zone reaches this many robot radii beyond the frisbee's edge
LOITER_FRISBEE_RADII = 3.0  # the loitering zone's outer edge, in frisbee radii from its centre


@dataclass(frozen=True)
class Geometry:
    """The sizes the metrics need (m) and the control step (s)."""

    robot_radius: float
    frisbee_radius: float
    dt: float

    @classmethod
    def of_log(cls, meta: dict[str, Any], default: Geometry) -> Geometry:
        """The log's own sizes where its meta carries them (validated), else ``default``'s."""
        values = {}
        for name in ("robot_radius", "frisbee_radius", "dt"):
            v = meta.get(name, getattr(default, name))
            if type(v) not in (int, float) or not math.isfinite(v) or v <= 0:
                raise BtlangError(f"the log's meta {name} is {v!r:.40}, not a positive number")
            values[name] = float(v)
        return cls(**values)


def behaviour_metrics(poses: np.ndarray, frisbee: np.ndarray, wheels: np.ndarray,
                      geometry: Geometry) -> dict[str, float]:
    """The five metrics (``METRICS``) of one log's arrays: poses [T+1, R, 3], frisbee [T+1, 2],
    wheels [T, R, 2]."""
    pose = np.asarray(poses, np.float64)[1:]
    centre = np.asarray(frisbee, np.float64)[1:]
    v = np.asarray(wheels, np.float64)
    ticks = v.shape[0]
    if ticks == 0 or pose.shape[0] != ticks or centre.shape[0] != ticks:
        raise BtlangError("behaviour metrics need a log of at least one tick")
    distance = np.hypot(pose[..., 0] - centre[:, None, 0], pose[..., 1] - centre[:, None, 1])
    push_zone = geometry.frisbee_radius + PUSH_ROBOT_RADII * geometry.robot_radius
    pushing = distance <= push_zone
    loitering = ~pushing & (distance <= LOITER_FRISBEE_RADII * geometry.frisbee_radius)
    heading = np.stack([np.cos(pose[..., 2]), np.sin(pose[..., 2])], axis=-1) * pushing[..., None]
    n_push = pushing.sum(axis=1)
    resultant = np.hypot(*heading.sum(axis=1).T)
    coop = np.divide(resultant, n_push, out=np.zeros(ticks), where=n_push > 0)
    accel = (np.abs(np.diff(v, axis=0)) / geometry.dt).sum(axis=(1, 2))
    return {
        "energy": float(np.abs(v).sum(axis=(1, 2)).mean()),
        "push": float(pushing.mean()),
        "loiter": float(loitering.mean()),
        "coop": float(coop.mean()),
        "accel": float(accel.mean()) if ticks > 1 else float("nan"),
    }
