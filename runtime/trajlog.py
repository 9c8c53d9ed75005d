"""Trajectory logs: everything one simulation did, tick by tick (format: docs/trajectory-log.md).

Runtime stage output, read by ``btc render``, the equivalence checker and the
behaviour metrics. Plain numpy arrays, saved as one ``.npz`` file
(``numpy.load`` reads it directly; ``TrajectoryLog.load`` wraps it).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, fields

import numpy as np

from btlang.errors import BtlangError

ARRAYS = (
    "poses",
    "frisbee",
    "vblue",
    "vup",
    "vattr",
    "vprox",
    "prox",
    "blue",
    "wheels",
    "status",
    "acting",
    "relocated",
)


@dataclass
class TrajectoryLog:
    poses: np.ndarray  # float32 [T+1, R, 3]: x, y, theta (world frame, m and rad); row 0 = start
    frisbee: np.ndarray  # float32 [T+1, 2]
    vblue: np.ndarray  # float32 [T, R, 2]: sensor registers as the tree saw them at tick t
    vup: np.ndarray  # float32 [T, R, 2]
    vattr: np.ndarray  # float32 [T, R, 2]
    vprox: np.ndarray  # float32 [T, R, 2]
    prox: np.ndarray  # float32 [T, R, 8]: IR readings
    blue: np.ndarray  # bool [T, R, 3]: camera thirds left, centre, right
    wheels: np.ndarray  # float32 [T, R, 2]: left, right wheel speed applied during tick t (m/s)
    status: np.ndarray  # int8 [T, R]: root status (0 S, 1 F, 2 R)
    acting: np.ndarray  # int16 [T, R]: preorder index of the node that last wrote vgoal, -1 none
    relocated: np.ndarray  # bool [T]: the frisbee was put back at the centre during tick t
    meta: dict = field(default_factory=dict)  # dt, seed, scenario, profile, backend, tree text

    @property
    def ticks(self) -> int:
        return int(self.status.shape[0])

    @property
    def robots(self) -> int:
        return int(self.status.shape[1])

    def save(self, path: str) -> None:
        """Write ``path`` (.npz) atomically."""
        arrays = {name: getattr(self, name) for name in ARRAYS}
        arrays["meta"] = np.array(json.dumps(self.meta))
        tmp = f"{path}.{os.getpid()}.tmp.npz"
        np.savez_compressed(tmp, **arrays)
        os.replace(tmp, path)

    @staticmethod
    def load(path: str) -> TrajectoryLog:
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in ARRAYS}
                meta = json.loads(str(data["meta"])) if "meta" in data else {}
        except (OSError, KeyError, ValueError) as e:
            reason = str(e).split(". ")[0]
            raise BtlangError(
                f"{path}: not a btlang trajectory log (.npz from `btc sim --log`): {reason}"
            ) from None
        return TrajectoryLog(**arrays, meta=meta)

    def first_difference(self, other: TrajectoryLog) -> tuple[int, str] | None:
        """(tick, array name) of the first tick where the two logs differ, or None if identical."""
        for t in range(max(self.ticks, other.ticks) + 1):
            for f in fields(self):
                if f.name == "meta":
                    continue
                a, b = getattr(self, f.name), getattr(other, f.name)
                if t >= len(a) or t >= len(b):
                    if len(a) != len(b) and t >= min(len(a), len(b)):
                        return t, f.name
                    continue
                if not np.array_equal(a[t], b[t]):
                    return t, f.name
        return None
