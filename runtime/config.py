"""Robot model, arena, physics profiles and simulation settings (spec sections 3 and 4).

Every default number of the simulator lives here. ``SimConfig`` is the one value
that selects a compiled simulator: two equal configs share one Taichi module.
The controller numbers (v_max, avoid threshold, memory budget) come from
``btlang.config.ControllerConfig``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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
    """How the world is simulated; ``fast`` for evolution, ``reality`` for the reality gap."""

    name: str
    substeps: int  # physics sub-steps per 100 ms control step
    contact_iterations: int  # position-projection passes per sub-step
    frisbee_friction: float  # 1/s: frisbee velocity decays as exp(-friction * t)
    frisbee_share: float  # fraction of a robot-frisbee overlap the frisbee takes (the rest: the robot)
    wheel_noise: float  # each wheel speed times (1 + wheel_noise * u), u uniform in [-1, 1]
    ir_noise: float  # added to non-zero IR readings (uniform), result clamped to [0, 1]
    compass_noise: float  # degrees, uniform, on the heading used for vup and R&B bearings
    rab_noise: float  # degrees, uniform, on each range-and-bearing bearing
    latency: int  # control steps by which camera, compass and R&B lag (0 or 1)


PROFILES: dict[str, PhysicsProfile] = {
    "fast": PhysicsProfile(
        name="fast",
        substeps=2,
        contact_iterations=2,
        frisbee_friction=8.0,
        frisbee_share=0.35,
        wheel_noise=0.05,
        ir_noise=0.02,
        compass_noise=1.0,
        rab_noise=2.0,
        latency=0,
    ),
    "reality": PhysicsProfile(
        name="reality",
        substeps=5,
        contact_iterations=3,
        frisbee_friction=5.0,
        frisbee_share=0.3,
        wheel_noise=0.1,
        ir_noise=0.05,
        compass_noise=3.0,
        rab_noise=5.0,
        latency=1,
    ),
}


def profile(name: str) -> PhysicsProfile:
    try:
        return PROFILES[name]
    except KeyError:
        raise BtlangError(f"unknown physics profile {name!r} (choose from {', '.join(PROFILES)})") from None


@dataclass(frozen=True)
class Limits:
    """Sizes of the preallocated bytecode fields (changing them recompiles)."""

    max_nodes: int = 320  # nodes per tree, prefix included (evolved trees: 256 + 2)
    max_memory_nodes: int = 320  # seqm/selm/repeat nodes per tree (= max_nodes: no valid tree is refused)
    max_robots: int = 16


@dataclass(frozen=True)
class SimConfig:
    robots: int = 9
    seconds: float = 60.0
    dt: float = 0.1  # control step (s)
    profile: str = "fast"
    start: str = "random"  # "random": anywhere, not overlapping; "left": x < start_left_x
    robot: RobotModel = field(default_factory=RobotModel)
    arena: ArenaConfig = field(default_factory=ArenaConfig)
    controller: ControllerConfig = DEFAULT_CONTROLLER
    limits: Limits = field(default_factory=Limits)
    physics_override: PhysicsProfile | None = None  # use this instead of the named profile (tests, sweeps)

    def __post_init__(self) -> None:
        if not 1 <= self.robots <= self.limits.max_robots:
            raise BtlangError(f"swarm size must be 1..{self.limits.max_robots}, got {self.robots}")
        if self.seconds <= 0 or self.dt <= 0:
            raise BtlangError("seconds and dt must be positive")
        if self.start not in ("random", "left"):
            raise BtlangError(f"start must be 'random' or 'left', got {self.start!r}")
        profile(self.profile)

    @property
    def ticks(self) -> int:
        return int(round(self.seconds / self.dt))

    @property
    def physics(self) -> PhysicsProfile:
        return self.physics_override or profile(self.profile)

    def compile_key(self) -> tuple:
        """What the compiled module depends on (seconds and start do not matter)."""
        return (self.robots, self.dt, self.physics, self.robot, self.arena, self.controller, self.limits)
