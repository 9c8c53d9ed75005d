"""Baselines: the frisbee scenario written without btlang, timed beside btlang's simulator.

Recorded in docs/benchmarks.md ("Baselines"). Three versions of the same task (nine robots, one frisbee,
2 m x 1.5 m arena, 100 ms control steps, the controller ``(sel avoiding (movcv vgoal 1 0))``:
drive forward, turn away from obstacles):

1. ``pytrees_pymunk``: what a Python user would write: py_trees behaviours ticking on a
   blackboard, driving a pymunk rigid-body world, one simulation at a time.
2. ``numpy``: the same task vectorised over a batch of simulations with numpy arrays.
3. ``btlang``: ``runtime.simulator.Simulator`` with the bytecode backend.

The physics and sensors of the baselines are simplified (IR range as a distance test, no
noise); they do at least as little work per robot step as btlang's simulator, so the ratios
are conservative. Prints a table and writes ``benchmarks/results/baselines.json``.

    python benchmarks/baselines.py [--seconds 60] [--sims 256] [--pytrees-sims 2]
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import machine, write_result  # noqa: E402

ROBOTS = 9
DT = 0.1
V_MAX = 0.13
WHEELBASE = 0.053
R_ROBOT = 0.0375
R_FRISBEE = 0.11
HALF_W, HALF_H = 1.0, 0.75
IR_ANGLES = np.radians([17, 49, 90, 150, -150, -90, -49, -17])
IR_RANGE = 0.03
AVOID_THRESHOLD = 0.1
SUBSTEPS = 4


def start_poses(rng: np.random.Generator) -> np.ndarray:
    poses: list[tuple[float, float, float]] = []
    while len(poses) < ROBOTS:
        x = rng.uniform(-HALF_W + R_ROBOT, HALF_W - R_ROBOT)
        y = rng.uniform(-HALF_H + R_ROBOT, HALF_H - R_ROBOT)
        if math.hypot(x, y) < R_FRISBEE + R_ROBOT + 0.01:
            continue
        if all(math.hypot(x - p[0], y - p[1]) > 2 * R_ROBOT + 0.01 for p in poses):
            poses.append((x, y, rng.uniform(-math.pi, math.pi)))
    return np.array(poses)


def motor_law(gx: float, gy: float) -> tuple[float, float]:
    n = math.hypot(gx, gy)
    if n < 1e-6:
        return 0.0, 0.0
    phi = math.atan2(gy, gx)
    fwd = max(0.0, gx / n)
    turn = max(-1.0, min(1.0, 2 * phi / math.pi))
    return V_MAX * max(-1.0, min(1.0, fwd - turn)), V_MAX * max(-1.0, min(1.0, fwd + turn))


# --- 1. py_trees + pymunk -------------------------------------------------------------


def run_pytrees_pymunk(seconds: float, seed: int) -> float:
    import py_trees
    import pymunk

    space = pymunk.Space()
    space.damping = 0.2
    static = space.static_body
    corners = [(-1, -0.75), (1, -0.75), (1, 0.75), (-1, 0.75)]
    for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
        seg = pymunk.Segment(static, a, b, 0.005)
        seg.friction = 0.5
        space.add(seg)
    frisbee = pymunk.Body(0.1, pymunk.moment_for_circle(0.1, 0, R_FRISBEE))
    frisbee.position = (0, 0)
    fshape = pymunk.Circle(frisbee, R_FRISBEE)
    fshape.friction = 0.3
    space.add(frisbee, fshape)
    rng = np.random.default_rng(seed)
    bodies = []
    for x, y, th in start_poses(rng):
        b = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        b.position = (x, y)
        b.angle = th
        s = pymunk.Circle(b, R_ROBOT)
        space.add(b, s)
        bodies.append(b)

    class Avoiding(py_trees.behaviour.Behaviour):
        def __init__(self, bb):
            super().__init__("avoiding")
            self.bb = bb

        def update(self):
            prox = self.bb["prox"]
            if max(prox) > AVOID_THRESHOLD:
                px = sum(p * math.cos(a) for p, a in zip(prox, IR_ANGLES, strict=True))
                py = sum(p * math.sin(a) for p, a in zip(prox, IR_ANGLES, strict=True))
                self.bb["vgoal"] = (-px, -py)
                return py_trees.common.Status.RUNNING
            return py_trees.common.Status.FAILURE

    class Forward(py_trees.behaviour.Behaviour):
        def __init__(self, bb):
            super().__init__("movcv")
            self.bb = bb

        def update(self):
            self.bb["vgoal"] = (1.0, 0.0)
            return py_trees.common.Status.SUCCESS

    trees = []
    boards = []
    for _ in bodies:
        bb: dict = {"vgoal": (0.0, 0.0), "prox": [0.0] * 8}
        root = py_trees.composites.Selector("root", memory=False, children=[Avoiding(bb), Forward(bb)])
        trees.append(py_trees.trees.BehaviourTree(root))
        boards.append(bb)

    dx = 0.0
    for _ in range(int(round(seconds / DT))):
        for i, b in enumerate(bodies):
            x, y = b.position
            th = b.angle
            prox = []
            for a in IR_ANGLES:
                sx, sy = x + R_ROBOT * math.cos(th + a), y + R_ROBOT * math.sin(th + a)
                hit = space.point_query_nearest((sx, sy), IR_RANGE, pymunk.ShapeFilter())
                d = IR_RANGE
                if hit is not None and hit.shape is not fshape and hit.shape.body is not b:
                    d = max(0.0, hit.distance)
                prox.append(1.0 - d / IR_RANGE)
            boards[i]["prox"] = prox
            trees[i].tick()
            left, right = motor_law(*boards[i]["vgoal"])
            v = 0.5 * (left + right)
            w = (right - left) / WHEELBASE
            b.velocity = (v * math.cos(th), v * math.sin(th))
            b.angular_velocity = w
        x0 = frisbee.position.x
        for _ in range(SUBSTEPS):
            space.step(DT / SUBSTEPS)
        dx += frisbee.position.x - x0
    return dx


# --- 2. numpy, vectorised over simulations ---------------------------------------------


def run_numpy(seconds: float, sims: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pose = np.stack([start_poses(rng) for _ in range(sims)])  # [S, R, 3]
    fr = np.zeros((sims, 2))
    fv = np.zeros((sims, 2))
    sum_dx = np.zeros(sims)
    ca, sa = np.cos(IR_ANGLES), np.sin(IR_ANGLES)
    for _ in range(int(round(seconds / DT))):
        x, y, th = pose[..., 0], pose[..., 1], pose[..., 2]
        # IR sensor points [S, R, 8]
        sx = x[..., None] + R_ROBOT * np.cos(th[..., None] + IR_ANGLES)
        sy = y[..., None] + R_ROBOT * np.sin(th[..., None] + IR_ANGLES)
        d = np.full(sx.shape, IR_RANGE)
        d = np.minimum(d, np.maximum(0, HALF_W - sx))
        d = np.minimum(d, np.maximum(0, sx + HALF_W))
        d = np.minimum(d, np.maximum(0, HALF_H - sy))
        d = np.minimum(d, np.maximum(0, sy + HALF_H))
        ddx = sx[:, :, None, :] - x[:, None, :, None]
        ddy = sy[:, :, None, :] - y[:, None, :, None]
        dist = np.sqrt(ddx**2 + ddy**2) - R_ROBOT
        eye = np.eye(ROBOTS, dtype=bool)[None, :, :, None]
        dist = np.where(eye, np.inf, dist)
        d = np.minimum(d, np.maximum(0, dist.min(axis=2)))
        prox = 1 - d / IR_RANGE
        px = (prox * ca).sum(-1)
        py = (prox * sa).sum(-1)
        avoid = prox.max(-1) > AVOID_THRESHOLD
        gx = np.where(avoid, -px, 1.0)
        gy = np.where(avoid, -py, 0.0)
        n = np.hypot(gx, gy)
        phi = np.arctan2(gy, gx)
        fwd = np.maximum(0, gx / np.maximum(n, 1e-12))
        turn = np.clip(2 * phi / np.pi, -1, 1)
        stop = n < 1e-6
        left = np.where(stop, 0, V_MAX * np.clip(fwd - turn, -1, 1))
        right = np.where(stop, 0, V_MAX * np.clip(fwd + turn, -1, 1))
        v = 0.5 * (left + right)
        w = (right - left) / WHEELBASE
        x0 = fr[:, 0].copy()
        h = DT / SUBSTEPS
        for _ in range(SUBSTEPS):
            pose[..., 0] += v * np.cos(pose[..., 2]) * h
            pose[..., 1] += v * np.sin(pose[..., 2]) * h
            pose[..., 2] += w * h
            pose[..., 0] = np.clip(pose[..., 0], -HALF_W + R_ROBOT, HALF_W - R_ROBOT)
            pose[..., 1] = np.clip(pose[..., 1], -HALF_H + R_ROBOT, HALF_H - R_ROBOT)
            # robot-frisbee contact: push the frisbee out along the centre line
            ox = fr[:, None, 0] - pose[..., 0]
            oy = fr[:, None, 1] - pose[..., 1]
            od = np.hypot(ox, oy)
            pen = np.maximum(0, R_ROBOT + R_FRISBEE - od)
            push = pen / np.maximum(od, 1e-9)
            fv += np.stack([(push * ox).sum(-1), (push * oy).sum(-1)], -1) / h * 0.5
            fr += np.stack([(push * ox).sum(-1), (push * oy).sum(-1)], -1)
            fr += fv * h
            fv *= 0.9
            fr[:, 0] = np.clip(fr[:, 0], -HALF_W + R_FRISBEE, HALF_W - R_FRISBEE)
            fr[:, 1] = np.clip(fr[:, 1], -HALF_H + R_FRISBEE, HALF_H - R_FRISBEE)
        sum_dx += fr[:, 0] - x0
    return sum_dx


# --- 3. btlang ------------------------------------------------------------------------


def run_btlang(seconds: float, sims: int, seed: int) -> tuple[float, float]:
    """(compile seconds, run seconds) for the bytecode backend."""
    from btlang.ast import with_prefix
    from btlang.parser import parse
    from runtime.config import SimConfig
    from runtime.simulator import Simulator

    tree = with_prefix(parse("(movcv vgoal 1 0)"))
    t0 = time.perf_counter()
    sim = Simulator(SimConfig(robots=ROBOTS, seconds=seconds), max_sims=sims)
    one_tree = np.zeros(sims, dtype=np.int32)
    sim.evaluate([tree], one_tree, np.zeros(sims, dtype=np.uint32), seed)  # compile + first launch
    t1 = time.perf_counter()
    sim.evaluate([tree], one_tree, np.arange(sims, dtype=np.uint32), seed)
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--sims", type=int, default=256, help="batch for numpy and btlang")
    ap.add_argument("--pytrees-sims", type=int, default=2, help="sequential py_trees+pymunk runs")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "baselines.json"))
    args = ap.parse_args(argv)
    steps = int(round(args.seconds / DT)) * ROBOTS
    rows = []

    t0 = time.perf_counter()
    for s in range(args.pytrees_sims):
        run_pytrees_pymunk(args.seconds, s)
    t = time.perf_counter() - t0
    rows.append(("py_trees + pymunk", args.pytrees_sims, t, steps * args.pytrees_sims / t))

    t0 = time.perf_counter()
    run_numpy(args.seconds, args.sims, 0)
    t = time.perf_counter() - t0
    rows.append(("numpy vectorised", args.sims, t, steps * args.sims / t))

    try:
        compile_s, t = run_btlang(args.seconds, args.sims, 0)
        rows.append(("btlang bytecode (Taichi CPU)", args.sims, t, steps * args.sims / t))
    except ImportError as e:
        print(f"btlang simulator not available: {e}", file=sys.stderr)
        compile_s = float("nan")

    base = rows[0][3]
    print(f"{'version':32} {'sims':>6} {'wall s':>9} {'robot-steps/s':>14} {'x py_trees':>11}")
    for name, n, t, rate in rows:
        print(f"{name:32} {n:6d} {t:9.3f} {rate:14.3e} {rate / base:11.1f}")
    print(f"btlang compile (first launch, apart): {compile_s:.2f} s; peak RSS {peak_rss_mb():.0f} MB")
    result = {
        "machine": machine(),
        "seconds": args.seconds,
        "rows": [
            {"version": n, "sims": s, "wall_s": t, "robot_steps_per_s": r, "ratio_to_pytrees": r / base}
            for n, s, t, r in rows
        ],
        "btlang_compile_s": compile_s,
        "peak_rss_mb": peak_rss_mb(),
    }
    write_result(Path(args.out), result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
