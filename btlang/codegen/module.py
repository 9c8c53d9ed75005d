"""Assemble, cache and import generated simulator modules (code generation stage).

A module is ``simulation_template.py`` with its CONSTANTS block replaced by the
numbers of one ``SimConfig`` (plus field sizes) and its CONTROLLER block by a
tree controller: the bytecode interpreter or specialised code. The source is
content-addressed (``sim_<sha>.py`` in the cache folder) and imported with
importlib, because Taichi re-reads kernel source from real files. The folder
is ``$BTLANG_CACHE`` or ``.cache/`` at the repository root; Taichi's offline
cache lives beside it in ``ticache/``, so a second process skips the backend
compile.
"""

from __future__ import annotations

import hashlib
import importlib.util
import itertools
import math
import os
import sys
from pathlib import Path
from types import ModuleType

from btlang import f32math as fm
from btlang.files import atomic_write

TEMPLATE = Path(__file__).with_name("simulation_template.py")
CONST_BEGIN = "# ==== BEGIN CONSTANTS"
CONST_END = "# ==== END CONSTANTS ===="
CTRL_BEGIN = "# ==== BEGIN CONTROLLER"
CTRL_END = "# ==== END CONTROLLER ===="
GRAVITY = 9.81  # m/s^2


def cache_dir() -> Path:
    env = os.environ.get("BTLANG_CACHE")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / ".cache"


def _f32(x: float) -> float:
    return float(fm.f32(x))


def blue_table(centres: tuple[float, float, float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """vblue per set of lit thirds (bits: 1 left, 2 centre, 4 right): unit vector at the mean centre angle.

    The camera's one rule for vblue: the simulator's table, and `btc tick` when it derives vblue."""
    xs, ys = [0.0], [0.0]
    for bits in range(1, 8):
        lit = [centres[b] for b in range(3) if bits & (1 << b)]
        c, s = fm.cos_sin_deg(sum(lit) / len(lit))
        xs.append(float(c))
        ys.append(float(s))
    return tuple(xs), tuple(ys)


def relocation_spots(step: float = 0.04, reach: float = 0.6) -> tuple[tuple[float, float], ...]:
    """Grid points within ``reach`` of the centre, nearest first (ties: by angle)."""
    n = int(reach / step)
    pts = [
        (i * step, j * step)
        for i, j in itertools.product(range(-n, n + 1), repeat=2)
        if math.hypot(i * step, j * step) <= reach
    ]
    pts.sort(key=lambda p: (round(math.hypot(*p), 9), math.atan2(p[1], p[0])))
    return tuple((round(x, 6), round(y, 6)) for x, y in pts)


def constants(config, max_sims: int, max_trees: int, count_ticks: bool = False) -> dict[str, object]:
    """The CONSTANTS block's values for a ``runtime.config.SimConfig``."""
    rob, arena, phys, ctl, lim = config.robot, config.arena, config.physics, config.controller, config.limits
    cos_sin = [fm.cos_sin_deg(a) for a in rob.ir_angles]
    third = math.radians(rob.camera_fov) / 3
    bx, by = blue_table(rob.camera_third_centres)
    return {
        "MAX_SIMS": max_sims,
        "N_ROBOTS": config.robots,
        "MAX_TREES": max_trees,
        "MAX_NODES": lim.max_nodes,
        "MAX_MEM": lim.max_memory_nodes,
        "COUNT_TICKS": int(count_ticks),
        "SUBSTEPS": phys.substeps,
        "CONTACT_ITERS": phys.contact_iterations,
        "DT": config.dt,
        "RADIUS": rob.radius,
        "WHEELBASE": rob.wheelbase,
        "V_MAX": _f32(ctl.v_max),
        "GOAL_EPS": _f32(ctl.goal_eps),
        "AVOID_THRESHOLD": _f32(ctl.avoid_threshold),
        "IR_RANGE": rob.ir_range,
        "IR_COS": tuple(float(c) for c, _ in cos_sin),
        "IR_SIN": tuple(float(s) for _, s in cos_sin),
        "THIRD_EDGES": (1.5 * third, 0.5 * third, -0.5 * third, -1.5 * third),
        "BLUE_X": bx,
        "BLUE_Y": by,
        "RAB_MIN": rob.rab_min,
        "RAB_MAX": rob.rab_max,
        "HALF_X": arena.half_x,
        "HALF_Y": arena.half_y,
        "DISC_RADIUS": arena.frisbee_radius,
        "FLOOR_DECEL": phys.frisbee_friction * GRAVITY,
        "SPIN_K": phys.frisbee_inertia,
        "MU_DISC": phys.contact_friction,
        "MU_ROBOT": phys.robot_friction,
        "DISC_SHARE": phys.mass_ratio / (1.0 + phys.mass_ratio),
        "CAMERA_RANGE": rob.camera_range,
        "CAMERA_OFFSET": rob.camera_offset,
        "WHEEL_NOISE": phys.wheel_noise,
        "IR_NOISE": phys.ir_noise,
        "COMPASS_NOISE": math.radians(phys.compass_noise),
        "RAB_NOISE": math.radians(phys.rab_noise),
        "LATENCY": phys.latency,
        "CAMERA_LATENCY": phys.camera_latency,
        "LAG_SLOTS": max(phys.latency, phys.camera_latency) + 1,
        "RANDOMISE": int(phys.randomise),
        "RANDOM_RANGES": phys.random_ranges,
        "N_SPOTS": len(relocation_spots()),
        "SPOTS": relocation_spots(),
        "PLACE_GAP": arena.start_margin,
    }


def build_source(consts: dict[str, object], controller: str, header: str = "") -> str:
    text = TEMPLATE.read_text()
    a, b = text.index(CONST_BEGIN), text.index(CONST_END)
    block = "# ==== CONSTANTS (generated) ====\n" + "".join(f"{k} = {v!r}\n" for k, v in consts.items())
    text = text[:a] + block + text[b:]
    a, b = text.index(CTRL_BEGIN), text.index(CTRL_END)
    text = text[:a] + "# ==== CONTROLLER (generated) ====\n" + controller.rstrip() + "\n\n\n" + text[b:]
    if header:
        text = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) + text
    return text


def load_generated(src: str, prefix: str = "bt_sim") -> ModuleType:
    """Write ``src`` to the cache folder (atomically, content-addressed) and import it.

    A cached file is used only if its content is ``src`` exactly (the hash in its name is
    the hash of what it must hold): a truncated, stale or tampered file is written again.
    The module is compiled from ``src`` itself, never from a cached ``.pyc``; the file is
    there because Taichi reads kernel source back from it."""
    h = hashlib.sha256(src.encode()).hexdigest()[:16]
    name = f"{prefix}_{h}"
    if name in sys.modules:
        return sys.modules[name]
    folder = cache_dir() / "generated"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.py"
    if not _holds(path, src):
        atomic_write(path, src)
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        exec(compile(src, str(path), "exec", dont_inherit=True), mod.__dict__)  # not our __future__s
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return mod


def _holds(path: Path, src: str) -> bool:
    try:
        return path.read_text(encoding="utf-8") == src
    except (OSError, UnicodeDecodeError):
        return False
