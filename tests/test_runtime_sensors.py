"""Sensors against hand-computed cases (noise-free profile): IR to a wall, camera thirds, vup, vattr."""

import dataclasses
import math

import numpy as np
import pytest

from btlang.parser import parse
from runtime.config import SimConfig, profile
from runtime.simulator import Simulator

R = 0.0375
QUIET = dataclasses.replace(profile("fast"), wheel_noise=0.0, ir_noise=0.0, compass_noise=0.0, rab_noise=0.0)
ANGLES = (17, 49, 90, 150, -150, -90, -49, -17)


@pytest.fixture(scope="module")
def sim():
    return Simulator(SimConfig(robots=2, physics_override=QUIET), max_sims=1)


def sense(sim, poses, frisbee=(0.0, 0.0)):
    sim.reset(np.arange(1), 0)
    sim.load([parse("(movcv vgoal 0 0)")], np.zeros(1, int))
    sim.set_world(np.array([poses], np.float32), np.array([frisbee], np.float32))
    return sim.run_logged(1)


def test_ir_sees_a_wall_at_a_known_distance(sim):
    gap = 0.005
    log = sense(sim, [[1 - R - gap, 0.0, 0.0], [-0.8, 0.6, 0.0]], frisbee=(-0.5, -0.4))
    want = []
    for a in ANGLES:
        ux, _uy = math.cos(math.radians(a)), math.sin(math.radians(a))
        ox = 1 - R - gap + R * ux
        t = (1 - ox) / ux if ux > 0 else math.inf
        want.append(max(0.0, 1 - t / 0.03) if t < 0.03 else 0.0)
    assert np.allclose(log.prox[0, 0], want, atol=1e-5)
    assert want[0] > 0.5 and want[1] > 0 and want[2] == 0  # sanity of the hand computation
    vx = sum(p * math.cos(math.radians(a)) for p, a in zip(want, ANGLES, strict=False))
    vy = sum(p * math.sin(math.radians(a)) for p, a in zip(want, ANGLES, strict=False))
    assert np.allclose(log.vprox[0, 0], [vx, vy], atol=1e-5)
    assert np.all(log.prox[0, 1] == 0)  # the other robot is far from everything


def test_ir_sees_a_robot_in_front_but_not_the_frisbee(sim):
    log = sense(
        sim, [[0.3, 0.0, math.pi], [0.3 - 2 * R - 0.015, 0.0, 0.0]], frisbee=(0.3 - R - 0.11 - 0.001, 0.3)
    )
    # robot 1 is 15 mm in front of robot 0 (facing -x): ray from the body edge at 17 degrees to its disc
    u = np.array([math.cos(math.radians(180 - 17)), math.sin(math.radians(180 - 17))])
    o = np.array([0.3, 0.0]) + R * u
    w = np.array([0.3 - 2 * R - 0.015, 0.0]) - o
    b = w @ u
    t = b - math.sqrt(b * b - (w @ w - R * R))
    assert log.prox[0, 0, 0] == pytest.approx(1 - t / 0.03, abs=1e-5)
    assert log.prox[0, 0, 0] == pytest.approx(log.prox[0, 0, 7], abs=1e-6) and log.prox[0, 0, 0] > 0.2
    # robot 0 at (0.3, 0) facing -x has the frisbee right above, within IR range: still unseen
    log2 = sense(sim, [[0.3, 0.0, math.pi / 2], [-0.8, -0.6, 0.0]], frisbee=(0.3, R + 0.11 + 0.005))
    assert np.all(log2.prox[0, 0] == 0)


@pytest.mark.parametrize(
    "x, heading_deg, bits",
    [
        (-0.8, 0.0, (False, True, False)),
        (-0.3, 0.0, (True, True, True)),
        (-0.8, -20.0, (True, False, False)),
        (-0.8, 20.0, (False, False, True)),
        (-0.8, 40.0, (False, False, False)),
        (-0.8, 180.0, (False, False, False)),
    ],
)
def test_camera_thirds_see_the_frisbee_at_known_bearings(sim, x, heading_deg, bits):
    # frisbee at the centre: 0.8 m away it spans +-7.9 degrees, 0.3 m away +-21.5 degrees
    log = sense(sim, [[x, 0.0, math.radians(heading_deg)], [0.8, 0.6, 0.0]])
    assert tuple(log.blue[0, 0]) == bits
    vb = log.vblue[0, 0]
    want = {(True, False, False): 18.67, (False, False, True): -18.67}.get(bits, 0.0)
    if not any(bits):
        assert np.all(vb == 0)
    elif want == 0.0:
        assert vb[0] == 1.0 and vb[1] == 0.0  # exactly straight ahead: bfront succeeds
    else:
        assert np.allclose(vb, [math.cos(math.radians(want)), math.sin(math.radians(want))], atol=1e-6)


def test_vup_is_world_x_in_the_robot_frame_and_vattr_points_at_neighbours(sim):
    th = math.radians(30)
    log = sense(sim, [[-0.5, 0.4, th], [-0.2, 0.4, 0.0]])
    assert np.allclose(log.vup[0, 0], [math.cos(th), -math.sin(th)], atol=1e-6)
    # the neighbour is 0.3 m away along world +x: bearing -30 degrees in robot 0's frame
    assert np.allclose(log.vattr[0, 0], [math.cos(-th), math.sin(-th)], atol=1e-6)
    assert np.allclose(log.vattr[0, 1], [-1.0, 0.0], atol=1e-6)
    far = sense(sim, [[-0.8, 0.4, 0.0], [0.8, -0.4, 0.0]])
    assert np.all(far.vattr[0] == 0)
