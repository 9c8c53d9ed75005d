"""Robot model, arena, physics profiles and simulation settings (docs/runtime.md).

Every default number of the simulator lives here. ``SimConfig`` is the one value
that selects a compiled simulator: two equal configs share one Taichi module.
The controller numbers (v_max, avoid threshold, memory budget) come from
``btlang.config.ControllerConfig``.

A *model file* (``--model FILE`` on ``btc sim``, ``equiv``, ``coverage``, ``compile``,
``evolve`` and ``island``) overrides any of these numbers without code: ``load_model``
reads and validates it, ``SimConfig.with_model`` applies it (docs/runtime.md).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from btlang.config import DEFAULT_CONTROLLER, ControllerConfig
from btlang.errors import BtlangError


@dataclass(frozen=True)
class RobotModel:
    """The paper's Table 1 robot (Xpuck-like), in metres, seconds and degrees."""

    diameter: float = 0.075
    wheelbase: float = 0.053
    ir_angles: tuple[float, ...] = (17.0, 49.0, 90.0, 150.0, -150.0, -90.0, -49.0, -17.0)
    ir_range: float = 0.030  # beyond the body; P = 1 at contact, linearly 0 at the range
    camera_fov: float = 56.0  # split into three equal thirds
    camera_third_centres: tuple[float, float, float] = (18.67, 0.0, -18.67)  # degrees: left, centre, right
    camera_range: float = 1.5  # metres, camera to frisbee centre: blue beyond it is not detected
    camera_offset: float = 0.0  # metres ahead of the robot's centre where the camera sits
    rab_min: float = 0.075  # range-and-bearing: neighbours between these centre distances
    rab_max: float = 0.5

    @property
    def radius(self) -> float:
        return self.diameter / 2


@dataclass(frozen=True)
class ArenaConfig:
    half_x: float = 1.0  # walls at x = +-half_x
    half_y: float = 0.75  # walls at y = +-half_y
    frisbee_diameter: float = 0.22  # assumed; the paper does not give it
    start_left_x: float = -0.6  # start="left": robots at x < this
    start_margin: float = 0.01  # extra clearance between objects when placing them

    @property
    def frisbee_radius(self) -> float:
        return self.frisbee_diameter / 2


@dataclass(frozen=True)
class PhysicsProfile:
    """How the world is simulated; ``fast`` for evolution, ``reality`` for the reality gap.

    docs/runtime.md gives every number's meaning, unit and where it came from."""

    name: str
    substeps: int  # physics sub-steps per 100 ms control step (only steps with a possible contact)
    contact_iterations: int  # sequential-impulse / projection passes per sub-step
    frisbee_friction: float  # frisbee-floor Coulomb friction coefficient: deceleration mu * g
    frisbee_inertia: float  # frisbee moment of inertia / (m r^2): 0.5 a uniform disc, 1 a thin ring
    contact_friction: float  # robot-frisbee Coulomb friction coefficient (tangential)
    robot_friction: float  # robot-robot Coulomb friction coefficient (tangential)
    mass_ratio: float  # robot mass / frisbee mass: how an overlap is shared when a push is blocked
    wheel_noise: float  # each wheel speed times (1 + wheel_noise * u), u uniform in [-1, 1]
    ir_noise: float  # added to non-zero IR readings (uniform), result clamped to [0, 1]
    compass_noise: float  # degrees, uniform, on the heading used for vup and R&B bearings
    rab_noise: float  # degrees, uniform, on each range-and-bearing bearing
    latency: int  # control steps by which compass and range-and-bearing lag (0..3)
    camera_latency: int  # control steps by which the camera lags (0..3)
    randomise: bool = False  # domain randomisation: per-scenario friction, floor friction, noise, latency
    # The most acceleration one robot's drive gives the frisbee (m/s^2); a push needing more stalls the
    # robot. 0: unlimited (the robot's commanded motion always wins).
    push_accel: float = 0.0
    # A further fraction of a control step of compass and range-and-bearing latency (0..1): they read
    # (1 - f) of the reading `latency` steps ago and f of the one before (vup renormalised).
    latency_fraction: float = 0.0

    @property
    def random_ranges(self) -> tuple[tuple[float, float], ...]:
        """Scale-factor ranges of contact_friction, frisbee_friction, wheel_noise under ``randomise``."""
        return RANDOM_RANGES


# Domain randomisation (``randomise``): each scenario scales these profile numbers by a keyed-random
# factor drawn uniformly in the range, and has the profile's latencies or none, with equal chances.
RANDOM_RANGES: tuple[tuple[float, float], ...] = (
    (0.67, 1.5),  # contact_friction
    (0.5, 2.0),  # frisbee_friction
    (0.5, 1.5),  # wheel_noise
)


PROFILES: dict[str, PhysicsProfile] = {
    # Evolution, the paper's way round (its section 3.5): sensor latencies and a large motion noise (it
    # used ten times the measured real noise). Friction, inertia, mass ratio, wheel noise and the
    # latencies (camera one control step, 100 ms; compass and range-and-bearing 0.595 of one, 60 ms: the
    # paper measured them but does not publish them) are fitted to the paper's figures for tree 806768
    # by benchmarks/calibration.py at 6 sub-steps of 12 passes, where they converge (docs/runtime.md).
    "fast": PhysicsProfile(
        name="fast",
        substeps=6,
        contact_iterations=12,
        frisbee_friction=0.459,
        frisbee_inertia=0.811,
        contact_friction=0.577,
        robot_friction=0.5,
        mass_ratio=5.5,
        wheel_noise=0.207,
        ir_noise=0.05,
        compass_noise=3.0,
        rab_noise=5.0,
        latency=0,
        camera_latency=1,
        latency_fraction=0.595,
    ),
    # The stand-in for the physical arena: a different world, not a harsher copy: finer physics, other
    # friction, contact and mass values, real-sized (smaller) noise, whole-step latencies.
    "reality": PhysicsProfile(
        name="reality",
        substeps=8,
        contact_iterations=12,
        frisbee_friction=0.35,
        frisbee_inertia=0.7,
        contact_friction=0.45,
        robot_friction=0.3,
        mass_ratio=2.5,
        wheel_noise=0.05,
        ir_noise=0.03,
        compass_noise=2.0,
        rab_noise=3.0,
        latency=1,
        camera_latency=1,
    ),
}


def profile(name: str) -> PhysicsProfile:
    try:
        return PROFILES[name]
    except KeyError:
        raise BtlangError(f"unknown physics profile {name!r} (choose from {', '.join(PROFILES)})") from None


MAX_ROBOTS = 16  # the largest swarm a simulator module is built for (the paper's scaling study: 1..16)


@dataclass(frozen=True)
class Limits:
    """Sizes of the preallocated bytecode fields (changing them recompiles)."""

    max_nodes: int = 320  # nodes per tree, prefix included (evolved trees: 256 + 2)
    max_memory_nodes: int = 320  # seqm/selm/repeat nodes per tree (= max_nodes: no valid tree is refused)
    max_robots: int = MAX_ROBOTS


STARTS = ("random", "left", "mixed")  # runtime.scenario.initial_poses


@dataclass(frozen=True)
class SimConfig:
    """One simulated world: swarm size, seconds per run, control step, physics profile (``fast``
    or ``reality``), start poses (``random``, ``left`` or ``mixed``) and the robot, arena,
    controller and physics numbers (docs/runtime.md). Frozen; ``with_model`` applies a model file."""

    robots: int = 9
    seconds: float = 60.0
    dt: float = 0.1  # control step (s)
    profile: str = "fast"
    # "random": anywhere, not overlapping; "left": x < start_left_x; "mixed": either, per scenario
    start: str = "random"
    robot: RobotModel = field(default_factory=RobotModel)
    arena: ArenaConfig = field(default_factory=ArenaConfig)
    controller: ControllerConfig = DEFAULT_CONTROLLER
    limits: Limits = field(default_factory=Limits)
    physics_override: PhysicsProfile | None = None  # use this instead of the named profile (tests, sweeps)

    def __post_init__(self) -> None:
        if not 1 <= self.robots <= self.limits.max_robots:
            raise BtlangError(f"swarm size must be 1..{self.limits.max_robots}, got {self.robots}")
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise BtlangError(f"the control step dt must be a positive number of seconds, got {self.dt:g}")
        if not (math.isfinite(self.seconds) and self.seconds >= self.dt):
            raise BtlangError(f"seconds must be a finite number, at least one control step ({self.dt:g} s), "
                              f"got {self.seconds:g}")
        if self.start not in STARTS:
            raise BtlangError(f"start must be one of {', '.join(STARTS)}, got {self.start!r}")
        profile(self.profile)
        self._check_model_together()

    def _check_model_together(self) -> None:
        """The relations between model numbers that no single range can say."""
        r, a = self.robot, self.arena
        checks = [
            (r.wheelbase <= r.diameter, f"robot.wheelbase ({r.wheelbase:g}) must not exceed robot.diameter "
                                        f"({r.diameter:g}): the wheels sit inside the body"),
            (r.rab_min < r.rab_max,
             f"robot.rab_min ({r.rab_min:g}) must be below robot.rab_max ({r.rab_max:g})"),
            (abs(a.start_left_x) < a.half_x, f"arena.start_left_x ({a.start_left_x:g}) must lie inside the "
                                             f"arena (|x| < half_x = {a.half_x:g})"),
            (a.start_left_x - (-a.half_x) >= 2 * (r.radius + a.start_margin),
             f"arena.start_left_x ({a.start_left_x:g}) leaves no room for a robot between it and the wall "
             f"at -{a.half_x:g}"),
            (a.frisbee_diameter < 2 * min(a.half_x, a.half_y),
             f"arena.frisbee_diameter ({a.frisbee_diameter:g}) must fit inside the arena"),
            (r.diameter < 2 * min(a.half_x, a.half_y),
             f"robot.diameter ({r.diameter:g}) must fit inside the arena"),
        ]
        for ok, message in checks:
            if not ok:
                raise BtlangError(f"model: {message}")

    @property
    def ticks(self) -> int:
        return int(round(self.seconds / self.dt))

    @property
    def physics(self) -> PhysicsProfile:
        return self.physics_override or profile(self.profile)

    def compile_key(self) -> tuple:
        """What the compiled module depends on (seconds and start do not matter)."""
        return (self.robots, self.dt, self.physics, self.robot, self.arena, self.controller, self.limits)

    def with_model(self, model: dict | None) -> SimConfig:
        """This configuration with a model's overrides applied (see ``load_model``).

        ``robot``, ``arena`` and ``controller`` replace fields of those dataclasses; ``physics``
        replaces fields of the named profile (``self.physics``), as ``physics_override``. An empty
        or ``None`` model returns ``self`` unchanged."""
        if not model:
            return self
        model = validate_model(model)
        changes: dict[str, Any] = {}
        for section, attr in (("robot", "robot"), ("arena", "arena"), ("controller", "controller")):
            if model.get(section):
                changes[attr] = replace(getattr(self, attr), **_as_fields(model[section]))
        if model.get("physics"):
            changes["physics_override"] = replace(self.physics, **_as_fields(model["physics"]))
        return replace(self, **changes) if changes else self


# --- model files ------------------------------------------------------------------------
# section name -> the dataclass whose fields it overrides
MODEL_SECTIONS: dict[str, type] = {
    "robot": RobotModel,
    "arena": ArenaConfig,
    "controller": ControllerConfig,
    "physics": PhysicsProfile,
}
_NOT_OVERRIDABLE = {"physics": {"name"}}  # the profile's name comes from --profile
_TUPLE_LENGTHS = {"ir_angles": len(RobotModel().ir_angles), "camera_third_centres": 3}  # fixed by the sensors
_AT_LEAST_ONE = {"substeps", "contact_iterations", "memory_budget_nodes"}
# Upper bounds of the integer fields (more sub-steps or passes than this is a hang, not a model).
_INT_MAX = {"substeps": 64, "contact_iterations": 256, "memory_budget_nodes": 4096}
# Physical ranges of every number of a model (a test holds each float field to having one):
# name -> (low, high, low included); outside them the physics breaks or means nothing.
_FLOAT_RANGES: dict[str, tuple[float, float, bool]] = {
    # robot (metres, degrees)
    "diameter": (0.0, 1.0, False),
    "wheelbase": (0.0, 1.0, False),
    "ir_range": (0.0, 1.0, False),
    "camera_fov": (0.0, 360.0, False),
    "rab_min": (0.0, 100.0, True),
    "rab_max": (0.0, 100.0, False),
    # arena (metres)
    "half_x": (0.0, 100.0, False),
    "half_y": (0.0, 100.0, False),
    "frisbee_diameter": (0.0, 10.0, False),
    "start_left_x": (-100.0, 100.0, True),
    "start_margin": (0.0, 1.0, True),
    # controller (m/s; the IR reading is in [0, 1])
    "v_max": (0.0, 10.0, False),
    "goal_eps": (0.0, 1.0, False),
    "avoid_threshold": (0.0, 1.0, True),
    # lists: every element
    "ir_angles": (-180.0, 180.0, True),
    "camera_third_centres": (-180.0, 180.0, True),
    # physics
    "frisbee_friction": (0.0, 5.0, False),
    "frisbee_inertia": (0.0, 1.0, False),
    "contact_friction": (0.0, 5.0, True),
    "robot_friction": (0.0, 5.0, True),
    "mass_ratio": (0.0, 1e3, False),
    "push_accel": (0.0, 1e3, True),
    "latency_fraction": (0.0, 1.0, True),
    "wheel_noise": (0.0, 1.0, True),
    "ir_noise": (0.0, 1.0, True),
    "compass_noise": (0.0, 180.0, True),
    "rab_noise": (0.0, 180.0, True),
    "camera_range": (0.0, 1e3, False),
    "camera_offset": (0.0, 0.0375, True),
}


def model_fields(section: str) -> dict[str, str]:
    """Field name -> its type annotation (as text) for one model section."""
    skip = _NOT_OVERRIDABLE.get(section, set())
    return {f.name: str(f.type) for f in fields(MODEL_SECTIONS[section]) if f.name not in skip}


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_value(where: str, name: str, kind: str, value: object) -> object:
    """``value`` converted to the field's type (floats as float, tuples as lists), or BtlangError."""
    if kind == "bool":
        if not isinstance(value, bool):
            raise BtlangError(f"{where}.{name}: expected true or false, got {json.dumps(value)}")
        return value
    if kind == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            raise BtlangError(f"{where}.{name}: expected a whole number, got {json.dumps(value)}")
        if name in _AT_LEAST_ONE and value < 1:
            raise BtlangError(f"{where}.{name}: must be at least 1, got {value}")
        if name in ("latency", "camera_latency") and not 0 <= value <= 3:
            raise BtlangError(f"{where}.{name}: must be 0..3 control steps, got {value}")
        if name in _INT_MAX and value > _INT_MAX[name]:
            raise BtlangError(f"{where}.{name}: must be at most {_INT_MAX[name]}, got {value}")
        return value
    if kind == "float":
        if not _number(value):
            raise BtlangError(f"{where}.{name}: expected a number, got {json.dumps(value)}")
        value = float(value)  # type: ignore[arg-type]
        if name in _FLOAT_RANGES:
            lo, hi, closed = _FLOAT_RANGES[name]
            if not ((lo <= value if closed else lo < value) and value <= hi):
                raise BtlangError(f"{where}.{name}: must be in {'[' if closed else '('}{lo:g}, {hi:g}], "
                                  f"got {value:g}")
        return value
    if kind.startswith("tuple"):
        if not isinstance(value, list) or not value or not all(_number(v) for v in value):
            raise BtlangError(f"{where}.{name}: expected a non-empty list of numbers, "
                              f"got {json.dumps(value)}")
        want = _TUPLE_LENGTHS.get(name)
        if want is not None and len(value) != want:
            raise BtlangError(f"{where}.{name}: expected {want} numbers, got {len(value)}")
        if name in _FLOAT_RANGES:
            lo, hi, _ = _FLOAT_RANGES[name]
            outside = [v for v in value if not lo <= v <= hi]
            if outside:
                raise BtlangError(f"{where}.{name}: every number must be in [{lo:g}, {hi:g}], "
                                  f"got {outside[0]:g}")
        return [float(v) for v in value]
    raise BtlangError(f"{where}.{name}: a {kind} field cannot be set from a model file")


def validate_model(data: object, origin: str = "model") -> dict:
    """A checked, normalised copy of a model (JSON-ready: lists, not tuples).

    Keys starting with ``_`` (e.g. ``"_comment"``) are ignored at both levels. An unknown
    section or field, or a value of the wrong type, is a BtlangError naming it."""
    if not isinstance(data, dict):
        raise BtlangError(f"{origin}: a model must be a JSON object of sections, got {type(data).__name__}")
    out: dict[str, dict] = {}
    for section, values in data.items():
        if not isinstance(section, str) or section.startswith("_"):
            continue
        if section not in MODEL_SECTIONS:
            raise BtlangError(f"{origin}: unknown model section {section!r} "
                              f"(choose from {', '.join(MODEL_SECTIONS)})")
        if not isinstance(values, dict):
            raise BtlangError(f"{origin}: section {section!r} must be a JSON object of field names, "
                              f"got {json.dumps(values)}")
        legal = model_fields(section)
        checked: dict[str, object] = {}
        for name, value in values.items():
            if name.startswith("_"):
                continue
            if name not in legal:
                raise BtlangError(f"{origin}: unknown field {name!r} in section {section!r} "
                                  f"(choose from {', '.join(legal)})")
            checked[name] = _check_value(f"{origin}: {section}", name, legal[name], value)
        if checked:
            out[section] = checked
    return out


def load_model(path: str | Path) -> dict:
    """Read and validate a model file: a JSON object with optional sections ``robot``,
    ``arena``, ``controller`` and ``physics`` (each an object of field overrides;
    ``physics`` applies on top of the named profile). Errors are BtlangError."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise BtlangError(f"{path}: cannot read model file: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise BtlangError(f"{path}: model file is not UTF-8 text") from None
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as e:
        raise BtlangError(f"{path}: model file is not valid JSON: {str(e) or 'nested too deeply'}") from None
    return validate_model(data, origin=str(path))


def randomised(model: dict | None) -> dict:
    """``model`` (a validated model dict, or None) with domain randomisation switched on."""
    out = dict(model or {})
    out["physics"] = {**out.get("physics", {}), "randomise": True}
    return out


def _as_fields(values: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
