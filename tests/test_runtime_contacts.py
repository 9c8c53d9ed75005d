"""Contact physics on scripted pushes, against mechanics worked out by hand.

The oracles are geometry and Newton's laws, not the simulator: a frictionless push moves the
frisbee along the contact normal; the frisbee never outruns the robot that pushes it; Coulomb floor
friction stops a sliding frisbee after v^2 / (2 mu g); a free robot drives an exact circular arc;
finer sub-steps change a scripted push by less than a millimetre; a robot in between hides the
frisbee from the camera, and so does distance.
"""

import dataclasses
import math

import numpy as np
import pytest

from btlang.parser import parse
from runtime.config import SimConfig, profile
from runtime.simulator import Simulator

R = 0.0375
DISC = 0.11
V = 0.13
G = 9.81
QUIET = dataclasses.replace(profile("fast"), wheel_noise=0.0, ir_noise=0.0, compass_noise=0.0, rab_noise=0.0)
AHEAD = parse("(movcv vgoal 1 0)")
STILL = parse("(movcv vgoal 0 0)")


def make(physics=QUIET, robots=1, sims=4, **robot):
    cfg = SimConfig(robots=robots, physics_override=physics)
    if robot:
        cfg = dataclasses.replace(cfg, robot=dataclasses.replace(cfg.robot, **robot))
    return Simulator(cfg, max_sims=sims)


def start(sim, poses, frisbees, tree=AHEAD):
    n = len(poses)
    sim.reset(np.arange(n), 0)
    sim.load([tree], np.zeros(n, int))
    sim.set_world(np.asarray(poses, np.float32), np.asarray(frisbees, np.float32))


@pytest.fixture(scope="module")
def one():
    return make()


def test_a_frictionless_push_moves_the_frisbee_along_the_contact_normal():
    sim = make(dataclasses.replace(QUIET, contact_friction=0.0))
    offsets = [0.0, 0.03, 0.06, 0.09]
    # robots facing -x, their centres offset in y by b, 2 mm short of touching
    poses = [[[math.sqrt((R + DISC + 0.002) ** 2 - b * b), b, math.pi]] for b in offsets]
    start(sim, poses, [[0.0, 0.0]] * 4)
    sim.run(1)
    d = sim.mod.disc.to_numpy()[:4]
    for (x, y), b in zip(d, offsets, strict=True):
        assert x < -0.003  # it was pushed
        # the normal from robot to frisbee at first touch: (-cos beta, -sin beta), sin beta = b / (R + DISC)
        beta = math.asin(b / (R + DISC))
        assert math.atan2(-y, -x) == pytest.approx(beta, abs=0.03)


def test_friction_at_the_contact_keeps_an_off_centre_frisbee_on_the_robot_nose():
    slips = []
    for mu in (0.0, QUIET.contact_friction):  # the default profile's friction (its simulator is `one`'s)
        sim = make(dataclasses.replace(QUIET, contact_friction=mu))
        start(sim, [[[R + DISC + 0.002, 0.04, math.pi]]], [[0.0, 0.0]])
        sim.run(30)
        p = sim.mod.pose.to_numpy()[0, 0]
        d = sim.mod.disc.to_numpy()[0]
        slips.append(abs(d[1] - p[1]))  # sideways offset between robot and frisbee after 3 s
    assert slips[1] < slips[0] - 0.01


def test_the_frisbee_never_outruns_its_pusher_and_stops_by_floor_friction(one):
    start(one, [[[R + DISC + 0.02, 0.01, math.pi]]], [[0.0, 0.0]])
    top = 0.0
    for _ in range(40):
        one.run(1)
        v = one.mod.disc_vel.to_numpy()[0]
        top = max(top, float(np.hypot(*v)))
    # contact point speed of a robot driving straight: V; spin adds nothing to the centre's speed
    assert 0.9 * V < top <= V * 1.001
    one.load([STILL], np.zeros(1, int))  # the robot stops; the frisbee slides v^2 / (2 mu g) at most
    x0 = one.mod.disc.to_numpy()[0].copy()
    one.run(10)
    x1 = one.mod.disc.to_numpy()[0]
    assert np.hypot(*(x1 - x0)) <= top**2 / (2 * QUIET.frisbee_friction * G) + 1e-4
    assert np.all(one.mod.disc_vel.to_numpy()[0] == 0) and one.mod.disc_spin.to_numpy()[0] == 0


def test_a_sliding_frisbee_decelerates_by_mu_g(one):
    start(one, [[[0.8, 0.6, 0.0]]], [[0.0, 0.0]], tree=STILL)
    vel = one.mod.disc_vel.to_numpy()
    vel[0] = (0.3, 0.4)  # 0.5 m/s, far from everything
    one.mod.disc_vel.from_numpy(vel)
    one.run(10)
    moved = np.hypot(*one.mod.disc.to_numpy()[0])
    mu_g = QUIET.frisbee_friction * G
    assert moved == pytest.approx(0.5**2 / (2 * mu_g), rel=0.03)
    d = one.mod.disc.to_numpy()[0]
    assert math.atan2(d[1], d[0]) == pytest.approx(math.atan2(0.4, 0.3), abs=1e-4)  # straight line


def test_a_free_robot_drives_an_exact_arc_whether_sub_stepped_or_not(one):
    # (movcv vgoal 1 20): phi = 20 deg, forward cos 20, turn 2*20/180; wheels clamped to [-1, 1] * V
    phi = math.radians(20)
    turn = 2 * 20 / 180
    left, right = V * min(math.cos(phi) - turn, 1.0), V * min(math.cos(phi) + turn, 1.0)
    v, w = (left + right) / 2, (right - left) / 0.053
    ends = []
    for x0 in (0.0, 1 - R - 0.005):  # in the open (one exact step) and against the +x wall (sub-stepped)
        start(one, [[[x0 - 0.5, 0.3, -math.pi / 2]]], [[-0.7, -0.5]], tree=parse("(movcv vgoal 1 20)"))
        one.run(1)
        ends.append(one.mod.pose.to_numpy()[0, 0] - np.array([x0 - 0.5, 0.3, -math.pi / 2]))
    th = -math.pi / 2
    want = [v / w * (math.sin(th + w * 0.1) - math.sin(th)), -v / w * (math.cos(th + w * 0.1) - math.cos(th)),
            w * 0.1]
    for got in ends:
        assert np.allclose(got, want, atol=2e-6)


def test_finer_sub_steps_change_scripted_pushes_little_and_less_and_less():
    # three 5 s scripted pushes (one robot; two robots at once; a robot pushing a robot): the frisbee
    # travels up to 0.6 m; the physics converges, so halving the sub-step changes where things end up
    # by millimetres, and by less each time (a sub-step-dependent law, such as a decay applied per
    # sub-step, moves them by centimetres); from the profile's own step count up
    ends = []
    for n in (QUIET.substeps, 2 * QUIET.substeps, 4 * QUIET.substeps):
        sim = make(dataclasses.replace(QUIET, substeps=n), robots=2, sims=3)
        poses = [
            [[0.2, 0.02, math.pi], [0.3, -0.1, 2.8]],
            [[0.18, -0.06, math.pi - 0.2], [-0.3, 0.0, 0.1]],
            [[0.0, 0.2, -math.pi / 2], [0.25, 0.03, math.pi]],
        ]
        start(sim, poses, [[0.0, 0.0]] * 3)
        sim.run(50)
        robots = sim.mod.pose.to_numpy()[:3, :, :2].reshape(3, 4)
        ends.append(np.concatenate([sim.mod.disc.to_numpy()[:3], robots], 1))
    assert np.abs(ends[0][:, :2]).max() > 0.4  # the frisbee did travel
    first, second = np.abs(ends[1] - ends[0]).max(), np.abs(ends[2] - ends[1]).max()
    assert first < 0.004 and second < 0.003 and second < first


@pytest.fixture(scope="module")
def camera():
    return make(robots=2, sims=1)


def blue_bits(sim, poses, frisbee):
    start(sim, [poses], [frisbee], tree=STILL)
    left, centre, right = sim.run_logged(1).blue[0, 0]  # robot 0's thirds at the first tick
    return int(left) | int(centre) << 1 | int(right) << 2


def test_a_robot_in_between_hides_the_frisbee(camera):
    # robot 0 at x=0.9 faces -x toward the frisbee at the centre (7 degrees wide: the centre third only);
    # robot 1, 10 cm ahead of it, is 44 degrees wide
    assert blue_bits(camera, [[0.9, 0.0, math.pi], [0.8, 0.0, 0.0]], [0.0, 0.0]) == 0
    # moved aside (out of the line of sight): the centre third sees blue again
    assert blue_bits(camera, [[0.9, 0.0, math.pi], [0.8, 0.2, 0.0]], [0.0, 0.0]) == 2
    # robot 1 behind the frisbee hides nothing
    assert blue_bits(camera, [[0.9, 0.0, math.pi], [-0.3, 0.0, 0.0]], [0.0, 0.0]) == 2


def test_a_partly_covered_third_still_sees_blue(camera):
    # robot 1 covers bearings -4.4..37.8 degrees of robot 0's view; the frisbee spans -7..7
    assert blue_bits(camera, [[0.9, 0.0, math.pi], [0.8, 0.03, 0.0]], [0.0, 0.0]) == 2


def test_the_camera_has_a_range_limit():
    sim = make(robots=1, sims=1, camera_range=0.5)
    assert blue_bits(sim, [[0.45, 0.0, math.pi]], [0.0, 0.0]) == 7  # 28 degrees wide: all thirds
    assert blue_bits(sim, [[0.55, 0.0, math.pi]], [0.0, 0.0]) == 0


PARKED = [0.85, 0.6, 0.0]  # a second robot far from the frisbee, pressed into the +x wall


def push_speeds(push_accel, layouts, seconds=4.0):
    """For each layout (a simulation: two robots, each a y offset of a head-on push toward -x from 2
    mm short of touching, or PARKED), the frisbee's mean speed over the last second, and the deepest
    robot-frisbee overlap seen; all in one simulator."""
    sim = make(dataclasses.replace(QUIET, push_accel=push_accel), robots=2, sims=len(layouts))
    poses = [[r if isinstance(r, list) else [math.sqrt((R + DISC + 0.002) ** 2 - r * r), r, math.pi]
              for r in layout] for layout in layouts]
    start(sim, poses, [[0.0, 0.0]] * len(layouts))
    deepest = 0.0
    steps = int(round(seconds * 10))
    for k in range(steps):
        if k == steps - 10:
            x0 = sim.mod.disc.to_numpy()[: len(layouts), 0].copy()
        sim.run(1)
        d = sim.mod.disc.to_numpy()
        for s, p in enumerate(sim.mod.pose.to_numpy()[: len(layouts)]):
            deepest = max(deepest, *(R + DISC - math.hypot(d[s, 0] - q[0], d[s, 1] - q[1]) for q in p[:2]))
    return x0 - sim.mod.disc.to_numpy()[: len(layouts), 0], deepest


def test_a_force_limited_drive_pushes_at_the_speed_where_its_force_meets_floor_friction():
    # a drive force falling linearly from push_accel (per frisbee mass) at rest to nothing at the
    # top speed V meets Coulomb floor friction mu g where (1 - v / V) push_accel = mu g
    mu_g = QUIET.frisbee_friction * G
    (alone, side_by_side), deepest = push_speeds(1.5 * mu_g, [[0.0, PARKED], [-0.04, 0.04]])
    assert alone == pytest.approx(V * (1 - 1 / 1.5), rel=0.05)
    assert deepest < 0.002  # a stalled robot takes its overlap back; it does not drive through
    assert side_by_side > 1.5 * alone  # two robots: twice the force at every speed, so faster


def test_a_drive_weaker_than_floor_friction_cannot_move_the_frisbee():
    (speed,), deepest = push_speeds(0.8 * QUIET.frisbee_friction * G, [[0.0, PARKED]], seconds=2.0)
    assert abs(speed) < 0.002 * V  # what the sub-step's finite impulse passes leave of "at rest"
    assert deepest < 0.002
