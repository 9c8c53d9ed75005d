"""The world model's generated Taichi module: its template and the numbers it is built with (runtime stage).

``world_template.py`` holds the swarm world in Taichi (arena, robots, frisbee, physics, sensors,
task, fitness accumulation) with a CONSTANTS block and a CONTROLLER block. ``world_source``
fills the first with the numbers of one ``SimConfig`` (plus field sizes) and the second with a
controller backend's source (``btlang.codegen``), through ``btlang.codegen.module.build_source``;
``tree_module_source`` is such a module for one tree's specialised controller, as ``btc compile``
writes it.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

from btlang import f32math as fm
from btlang.ast import Node
from btlang.codegen.module import build_source
from btlang.nodes import FAILURE, REGISTERS, RUNNING, SENSOR_REGISTERS, SUCCESS, WRITABLE
from runtime.config import SimConfig

TEMPLATE = Path(__file__).with_name("world_template.py")
GRAVITY = 9.81  # m/s^2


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


def constants(config: SimConfig, max_sims: int, max_trees: int, count_ticks: bool = False,
              robots_vary: bool = False, unroll_spots: bool = True) -> dict[str, object]:
    """The CONSTANTS block's values for a ``runtime.config.SimConfig``; with ``robots_vary``
    ``config.robots`` is the number of robot slots, each simulation's count set at run time;
    ``unroll_spots`` unrolls the frisbee's spot search over robots (for GPU loop budgets; the CPU
    compiles faster without)."""
    rob, arena, phys, ctl, lim = config.robot, config.arena, config.physics, config.controller, config.limits
    cos_sin = [fm.cos_sin_deg(a) for a in rob.ir_angles]
    third = math.radians(rob.camera_fov) / 3
    bx, by = blue_table(rob.camera_third_centres)
    return {
        "MAX_SIMS": max_sims,
        "N_ROBOTS": config.robots,
        "ROBOTS_VARY": int(robots_vary),
        "UNROLL_SPOTS": int(unroll_spots),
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
        "PUSH_CAP": phys.push_accel,
        "MU_ROBOT": phys.robot_friction,
        # a force-limited drive (push_accel > 0) moves the frisbee by its impulses only: an overlap
        # left over is the robot's to give back
        "DISC_SHARE": 0.0 if phys.push_accel > 0 else phys.mass_ratio / (1.0 + phys.mass_ratio),
        "CAMERA_RANGE": rob.camera_range,
        "CAMERA_OFFSET": rob.camera_offset,
        "WHEEL_NOISE": phys.wheel_noise,
        "IR_NOISE": phys.ir_noise,
        "COMPASS_NOISE": math.radians(phys.compass_noise),
        "RAB_NOISE": math.radians(phys.rab_noise),
        "LATENCY": phys.latency,
        "CAMERA_LATENCY": phys.camera_latency,
        "LATENCY_FRACTION": phys.latency_fraction,
        "LAG_SLOTS": max(phys.latency + (phys.latency_fraction > 0), phys.camera_latency) + 1,
        "RANDOMISE": int(phys.randomise),
        "RANDOM_RANGES": phys.random_ranges,
        "N_SPOTS": len(relocation_spots()),
        "SPOTS": relocation_spots(),
        "PLACE_GAP": arena.start_margin,
        "SUCCESS": SUCCESS,
        "FAILURE": FAILURE,
        "RUNNING": RUNNING,
        "N_IR": len(rob.ir_angles),
        "N_WREG": len(WRITABLE),
        "N_SENS": len(SENSOR_REGISTERS),
        "VZERO": REGISTERS["vzero"].index,
        "VFWD": REGISTERS["vfwd"].index,
    }


def world_source(config: SimConfig, max_sims: int, max_trees: int, controller: str,
                 count_ticks: bool = False, header: str = "", robots_vary: bool = False,
                 unroll_spots: bool = True) -> str:
    """The source of one simulator module: the world template for ``config`` and ``controller``
    (with ``robots_vary``, for every swarm size up to ``config.robots``)."""
    consts = constants(config, max_sims, max_trees, count_ticks, robots_vary, unroll_spots)
    return build_source(TEMPLATE.read_text(encoding="utf-8"), consts, controller, header=header)


COMPILE_SLOTS = 1024  # simulation slots of btc compile's module and btlang.generated_code's, by default


def tree_module_source(tree: Node, config: SimConfig, sims: int, origin: str,
                       model_file: str | None = None) -> str:
    """``btc compile``'s module for one tree: the world for ``config`` with ``sims`` simulation
    slots and the specialised controller of ``tree``, under a header naming the tree (``origin``,
    e.g. its file), the configuration and ``model_file`` when one was applied."""
    from btlang import __version__
    from btlang.codegen import specialised
    from btlang.parser import to_text

    header = (
        f"Generated by `btc compile` (btc {__version__}) from {origin}.\n"
        "Specialised Taichi simulator: physics and sensors from runtime/world_template.py,\n"
        "one ti.func per tree node below the CONTROLLER marker. Import after ti.init(...)\n"
        "(btlang must be importable), call init_tables(), then the kernels.\n"
        f"Configuration: {config.robots} robots, profile {config.profile!r}, {sims} simulation slots"
        + (f", model {model_file}" if model_file else "") + ".\n\n"
        "Tree:\n" + to_text(tree)
    )
    return world_source(config, sims, 1, specialised.controller_source([tree]), header=header)
