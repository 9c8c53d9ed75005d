"""Trajectory logs: everything one simulation did, tick by tick (format: docs/trajectory-log.md).

Runtime stage output, read by ``btc render``, the equivalence checker and the
behaviour metrics. Plain numpy arrays, saved as one ``.npz`` file
(``numpy.load`` reads it directly; ``TrajectoryLog.load`` wraps it).
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from btlang.errors import BtlangError
from btlang.files import atomic_file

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


# Each array's shape in ticks T, robots R (docs/trajectory-log.md): "T1" is T + 1.
SHAPES = {"poses": ("T1", "R", 3), "frisbee": ("T1", 2), "vblue": ("T", "R", 2), "vup": ("T", "R", 2),
          "vattr": ("T", "R", 2), "vprox": ("T", "R", 2), "prox": ("T", "R", 8), "blue": ("T", "R", 3),
          "wheels": ("T", "R", 2), "status": ("T", "R"), "acting": ("T", "R"), "relocated": ("T",)}


MAX_UNPACKED_BYTES = 2**31  # a 60-s log of 16 robots unpacks to under 2 MB

# Each array's numpy dtype kind: floats, booleans, integers.
KINDS = {name: "f" for name in SHAPES} | {"blue": "b", "relocated": "b", "status": "iu", "acting": "iu"}


def _shape_problem(arrays: dict[str, np.ndarray]) -> str | None:
    """What makes the arrays' shapes disagree with one log of T ticks and R robots, or None."""
    status = arrays["status"]
    if status.ndim != 2:
        return f"status has shape {status.shape}, expected (ticks, robots)"
    sizes = {"T": status.shape[0], "T1": status.shape[0] + 1, "R": status.shape[1]}
    for name, spec in SHAPES.items():
        if arrays[name].dtype.kind not in KINDS[name]:
            return f"{name} holds {arrays[name].dtype} values"
        want = tuple(sizes[d] if isinstance(d, str) else d for d in spec)
        if arrays[name].shape != want:
            return f"{name} has shape {arrays[name].shape}, expected {want} for {sizes['T']} ticks of " \
                   f"{sizes['R']} robots"
    return None


def _number(v: Any) -> bool:
    return type(v) in (int, float) and math.isfinite(v)


MAX_NODE_INDEX = 1 << 15  # acting holds int16 preorder indices (-1: no node)
# meta keys the analyses read, and what each must be when present (other keys pass through)
META_KINDS: dict[str, tuple[str, Callable[[Any], bool]]] = {
    "tree": ("text", lambda v: isinstance(v, str)),
    "dt": ("a positive number", lambda v: _number(v) and v > 0),
    "robot_radius": ("a positive number", lambda v: _number(v) and v > 0),
    "frisbee_radius": ("a positive number", lambda v: _number(v) and v > 0),
    "sum_dx": ("a number", _number),
    "seed": ("a whole number", lambda v: type(v) is int),
    "scenario": ("a whole number", lambda v: type(v) is int),
}


HEADER_READERS = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}


def _declared_size_problem(path: str) -> str | None:
    """A member of the archive whose header declares more than MAX_UNPACKED_BYTES (a few bytes of
    header can ask for terabytes), or None."""
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            if not info.filename.endswith(".npy"):
                continue
            with archive.open(info) as member:
                version = np.lib.format.read_magic(member)
                read_header = HEADER_READERS.get(version)
                if read_header is None:
                    return f"{info.filename[:-4]} is an .npy file of version {version}"
                shape, _, dtype = read_header(member)
            size = math.prod(shape) * dtype.itemsize
            if size > MAX_UNPACKED_BYTES:
                return f"{info.filename[:-4]} declares {size} bytes, more than {MAX_UNPACKED_BYTES}"
    return None


def _value_problem(arrays: dict[str, np.ndarray], meta: Any) -> str | None:
    """Values no simulation writes (a NaN pose, a status other than 0, 1, 2, a node index out of
    range) or a meta entry of the wrong kind, or None."""
    for name, kind in KINDS.items():
        if kind == "f" and not np.isfinite(arrays[name]).all():
            return f"{name} holds values that are not finite"
    if arrays["status"].size and not np.isin(arrays["status"], (0, 1, 2)).all():
        return "status holds values other than 0, 1, 2"
    acting = arrays["acting"]
    if acting.size and not (acting.min() >= -1 and acting.max() < MAX_NODE_INDEX):
        return f"acting holds node indices outside -1..{MAX_NODE_INDEX - 1}"
    if not isinstance(meta, dict):
        return "its meta is not a JSON object"
    for key, (what, ok) in META_KINDS.items():
        if key in meta and not ok(meta[key]):
            return f"its meta's {key} is not {what}"
    return None


@dataclass
class TrajectoryLog:
    """Everything one simulation did, tick by tick, as numpy arrays (docs/trajectory-log.md);
    ``save(path)`` writes it as ``.npz``, ``TrajectoryLog.load(path)`` reads one back."""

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

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write ``path`` (.npz) atomically."""
        arrays = {name: getattr(self, name) for name in ARRAYS}
        arrays["meta"] = np.array(json.dumps(self.meta))
        with atomic_file(path, binary=True) as f:
            np.savez_compressed(f, **arrays)

    @staticmethod
    def load(path: str) -> TrajectoryLog:
        """The log in ``path``, every array checked for its shape (a BtlangError says what is
        wrong: not an .npz archive, an array missing, a shape that does not fit the others)."""
        def bad(reason: str) -> BtlangError:
            return BtlangError(f"{path}: not a btlang trajectory log (.npz from `btc sim --log`): {reason}")

        try:
            with open(path, "rb") as f:
                if f.read(4) != b"PK\x03\x04":
                    raise bad("not an .npz archive")
            with zipfile.ZipFile(path) as archive:  # a small file must not unpack into all memory
                unpacked = sum(info.file_size for info in archive.infolist())
            if unpacked > MAX_UNPACKED_BYTES:
                raise bad(f"it would unpack to {unpacked} bytes, more than {MAX_UNPACKED_BYTES}")
            declared = _declared_size_problem(path)
            if declared:
                raise bad(declared)
            with np.load(path, allow_pickle=False) as data:
                missing = [name for name in ARRAYS if name not in data]
                if missing:
                    raise bad(f"no array {missing[0]!r}")
                arrays = {name: data[name] for name in ARRAYS}
                meta = json.loads(str(data["meta"])) if "meta" in data else {}
        except BtlangError:
            raise
        except (OSError, KeyError, ValueError, EOFError, RecursionError, zipfile.BadZipFile) as e:
            raise bad(str(e).split(". ")[0] or type(e).__name__) from None
        problem = _shape_problem(arrays) or _value_problem(arrays, meta)
        if problem:
            raise bad(problem)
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
