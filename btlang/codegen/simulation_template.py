"""Batched swarm simulation in Taichi: the template every generated simulator module is built from.

Runtime stage. ``btlang.codegen.module`` copies this file, replaces the CONSTANTS
block with the numbers of one ``runtime.config.SimConfig`` and the CONTROLLER
block with a tree controller (the bytecode interpreter generated from the node
table, or specialised code for given trees), writes the result to the cache
folder and imports it (Taichi kernels must come from real source files).

One parallel iteration owns one simulation: nine (N_ROBOTS) differential-drive
discs and a frisbee in a walled arena. Each 100 ms control step: sense (8 IR
rays, camera thirds, compass, range-and-bearing), tick every robot's tree, turn
vgoal into wheel speeds, then SUBSTEPS physics sub-steps with position-based
contact projection. Random numbers come from the PCG hash keyed by
(seed, scenario, robot, tick, channel), so results do not depend on batch layout
or thread count.
"""
# mypy: ignore-errors
# ruff: noqa: E501

import numpy as np
import taichi as ti

from btlang.codegen.taichi_lib import (  # noqa: F401  (some names are used by generated controllers only)
    angle_deg,
    atan2,
    clamp,
    hash_key,
    norm,
    pcg,
    py_max,
    rand01,
    sat,
)

# ==== BEGIN CONSTANTS (replaced by btlang.codegen.module) ====
MAX_SIMS = 4
N_ROBOTS = 9
MAX_TREES = 4
MAX_NODES = 64
MAX_MEM = 16
COUNT_TICKS = 0
SUBSTEPS = 2
CONTACT_ITERS = 2
DT = 0.1
RADIUS = 0.0375
WHEELBASE = 0.053
V_MAX = 0.13
GOAL_EPS = 1e-6
AVOID_THRESHOLD = 0.1
IR_RANGE = 0.03
IR_COS = (0.9563, 0.6561, 0.0, -0.866, -0.866, 0.0, 0.6561, 0.9563)
IR_SIN = (0.2924, 0.7547, 1.0, 0.5, -0.5, -1.0, -0.7547, -0.2924)
THIRD_EDGES = (0.4887, 0.1629, -0.1629, -0.4887)  # radians: left top, left/centre, centre/right, right bottom
BLUE_X = (0.0, 0.9474, 1.0, 0.9868, 0.9474, 1.0, 0.9868, 1.0)
BLUE_Y = (0.0, 0.3201, 0.0, 0.1622, -0.3201, 0.0, -0.1622, 0.0)
RAB_MIN = 0.075
RAB_MAX = 0.5
HALF_X = 1.0
HALF_Y = 0.75
DISC_RADIUS = 0.11
DISC_DECAY = 0.67
DISC_SHARE = 0.35
WHEEL_NOISE = 0.05
IR_NOISE = 0.02
COMPASS_NOISE = 0.0175
RAB_NOISE = 0.035
LATENCY = 0
N_SPOTS = 2
SPOTS = ((0.0, 0.0), (0.1, 0.0))  # relocation candidates, nearest the centre first (host fills `spots`)
PLACE_GAP = 0.01
# ==== END CONSTANTS ====

PI = 3.14159265358979
SUCCESS = 0
FAILURE = 1
RUNNING = 2
CH_WHEEL = 1  # left from the hash, right from pcg(hash)
CH_COMPASS = 3
CH_IR = 8  # +k for sensor k
CH_RAB = 32  # neighbour j: pcg(hash + j)
N_IR = 8
N_WREG = 2  # vgoal, vscr
N_SENS = 4  # vblue, vup, vattr, vprox
VZERO = 6  # register index of vzero

vec2 = ti.types.vector(2, ti.f32)
vec3 = ti.types.vector(3, ti.f32)
ivec4 = ti.types.vector(4, ti.i32)

# ---- world state, batch axis first -------------------------------------------------------
pose = ti.Vector.field(3, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # x, y, theta
wheels = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # left, right (m/s) after noise
disc = ti.Vector.field(2, ti.f32, shape=MAX_SIMS)  # frisbee centre
disc_vel = ti.Vector.field(2, ti.f32, shape=MAX_SIMS)
sum_dx = ti.field(ti.f32, shape=MAX_SIMS)
relocated = ti.field(ti.i32, shape=MAX_SIMS)  # frisbee relocations during the last control step
scenario = ti.field(ti.u32, shape=MAX_SIMS)
fresh = ti.field(ti.i32, shape=MAX_SIMS)  # 1 until the first control step after a reset
heading = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # (cos, sin) of theta at the step start
motion = ti.Vector.field(4, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # v, omega, cos/sin of omega*dt_sub
midway = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # heading at the current sub-step's middle

# ---- blackboard and controller state --------------------------------------------------------
tree_of = ti.field(ti.i32, shape=(MAX_SIMS, N_ROBOTS))
wreg = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS, N_WREG))
sens = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS, N_SENS))
prox = ti.field(ti.f32, shape=(MAX_SIMS, N_ROBOTS, N_IR))
blue = ti.field(ti.i32, shape=(MAX_SIMS, N_ROBOTS))  # bits: 1 left, 2 centre, 4 right
lag_blue = ti.field(ti.i32, shape=(MAX_SIMS, N_ROBOTS))
lag_sens = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS, 2))  # vup, vattr one step late
mem = ti.field(ti.i32, shape=(MAX_SIMS, N_ROBOTS, MAX_MEM))
status = ti.field(ti.i32, shape=(MAX_SIMS, N_ROBOTS))
acting = ti.field(ti.i32, shape=(MAX_SIMS, N_ROBOTS))

# ---- bytecode: one row per tree, one column per preorder node -------------------------------
code = ti.Vector.field(4, ti.i32, shape=(MAX_TREES, MAX_NODES))  # opcode, parent, first child, next sibling
arg = ti.Vector.field(4, ti.i32, shape=(MAX_TREES, MAX_NODES))  # W, V1, V2, N or key
num = ti.Vector.field(3, ti.f32, shape=(MAX_TREES, MAX_NODES))  # K/A/P constant, cos A, sin A
slot = ti.field(ti.i32, shape=(MAX_TREES, MAX_NODES))  # memory slot of seqm/selm/repeat
counts = ti.field(ti.i32, shape=(MAX_TREES, MAX_NODES))  # ticks per node (COUNT_TICKS only)
spots = ti.Vector.field(2, ti.f32, shape=N_SPOTS)
ir_dir = ti.Vector.field(2, ti.f32, shape=N_IR)  # IR_COS, IR_SIN (host fills)
blue_dir = ti.Vector.field(2, ti.f32, shape=8)  # BLUE_X, BLUE_Y (host fills)


# ---- registers ------------------------------------------------------------------------------
@ti.func
def read_reg(s, r, idx):
    v = vec2(0.0, 0.0)
    if idx < N_WREG:
        v = wreg[s, r, idx]
    elif idx < VZERO:
        v = sens[s, r, idx - N_WREG]
    return v


@ti.func
def write_reg(s, r, idx, x, y, node):
    wreg[s, r, idx] = vec2(sat(x), sat(y))
    if idx == 0:
        acting[s, r] = node


@ti.func
def node_rand(s, r, seed, tick, key):
    return rand01(seed, scenario[s], ti.cast(r, ti.u32), ti.cast(tick, ti.u32), ti.cast(1024 + key, ti.u32))


@ti.func
def max_prox(s, r):
    m = prox[s, r, 0]
    for k in range(1, N_IR):
        m = py_max(m, prox[s, r, k])
    return m


@ti.func
def motor_law(gx, gy):
    n = norm(gx, gy)
    left = ti.f32(0.0)
    right = ti.f32(0.0)
    if not (n < GOAL_EPS):
        phi = atan2(gy, gx)
        forward = py_max(ti.f32(0.0), gx / n)
        turn = clamp((ti.f32(2.0) * phi) / ti.f32(PI), -1.0, 1.0)
        left = ti.f32(V_MAX) * clamp(forward - turn, -1.0, 1.0)
        right = ti.f32(V_MAX) * clamp(forward + turn, -1.0, 1.0)
    return vec2(left, right)


# ==== BEGIN CONTROLLER (replaced by btlang.codegen.module) ====
@ti.func
def tick_tree(s, r, tid, seed, tick):
    """Tick robot r's tree once; return its status (this stand-in always fails)."""
    return FAILURE


# ==== END CONTROLLER ====


# ---- sensors --------------------------------------------------------------------------------
@ti.func
def ray_disc(ox, oy, ux, uy, cx, cy, rad):
    """Distance along the unit ray (o, u) to the disc (c, rad); 0 inside; large if missed."""
    wx = cx - ox
    wy = cy - oy
    b = wx * ux + wy * uy
    c2 = wx * wx + wy * wy - rad * rad
    t = ti.f32(1e9)
    if c2 <= 0.0:
        t = 0.0
    elif b > 0.0:
        d = b * b - c2
        if d >= 0.0:
            t = b - ti.sqrt(d)
    return t


@ti.func
def ray_walls(ox, oy, ux, uy):
    t = ti.f32(1e9)
    if ux > 1e-9:
        t = ti.min(t, (HALF_X - ox) / ux)
    if ux < -1e-9:
        t = ti.min(t, (-HALF_X - ox) / ux)
    if uy > 1e-9:
        t = ti.min(t, (HALF_Y - oy) / uy)
    if uy < -1e-9:
        t = ti.min(t, (-HALF_Y - oy) / uy)
    return ti.max(t, 0.0)


@ti.func
def noise(seed, s, r, tick, channel):
    """Uniform in [-1, 1)."""
    return (
        2.0 * rand01(seed, scenario[s], ti.cast(r, ti.u32), ti.cast(tick, ti.u32), ti.cast(channel, ti.u32))
        - 1.0
    )


@ti.func
def sense_ir(s, i, seed, tick):
    """The eight IR readings into prox[s, i, :] (ray from the body edge to walls and robots); returns vprox."""
    p = pose[s, i]
    hd = heading[s, i]
    c = hd[0]
    sn = hd[1]
    near_wall = (
        p[0] > HALF_X - 2 * RADIUS - IR_RANGE
        or p[0] < -HALF_X + 2 * RADIUS + IR_RANGE
        or p[1] > HALF_Y - 2 * RADIUS - IR_RANGE
        or p[1] < -HALF_Y + 2 * RADIUS + IR_RANGE
    )
    for k in range(N_IR):
        d = ir_dir[k]
        ux = c * d[0] - sn * d[1]
        uy = sn * d[0] + c * d[1]
        t = ti.f32(1e9)
        if near_wall:
            t = ray_walls(p[0] + RADIUS * ux, p[1] + RADIUS * uy, ux, uy)
        prox[s, i, k] = t
    reach = 3 * RADIUS + IR_RANGE
    for j in range(N_ROBOTS):
        q = pose[s, j]
        dx = q[0] - p[0]
        dy = q[1] - p[1]
        if j != i and dx * dx + dy * dy < reach * reach:
            for k in range(N_IR):
                d = ir_dir[k]
                ux = c * d[0] - sn * d[1]
                uy = sn * d[0] + c * d[1]
                t = ray_disc(p[0] + RADIUS * ux, p[1] + RADIUS * uy, ux, uy, q[0], q[1], RADIUS)
                prox[s, i, k] = ti.min(prox[s, i, k], t)
    vx = ti.f32(0.0)
    vy = ti.f32(0.0)
    for k in range(N_IR):
        t = prox[s, i, k]
        reading = ti.f32(0.0)
        if t < IR_RANGE:
            reading = 1.0 - t / IR_RANGE
            reading = ti.min(ti.max(reading + IR_NOISE * noise(seed, s, i, tick, CH_IR + k), 0.0), 1.0)
        prox[s, i, k] = reading
        d = ir_dir[k]
        vx += reading * d[0]
        vy += reading * d[1]
    return vec2(vx, vy)


@ti.func
def sense_camera(s, i):
    """Bits of the camera thirds (1 left, 2 centre, 4 right) that see the frisbee disc."""
    p = pose[s, i]
    hd = heading[s, i]
    c = hd[0]
    sn = hd[1]
    f = disc[s]
    dx = f[0] - p[0]
    dy = f[1] - p[1]
    fx = c * dx + sn * dy
    fy = -sn * dx + c * dy
    d2 = fx * fx + fy * fy
    bits = 7
    if d2 > DISC_RADIUS * DISC_RADIUS:
        bearing = atan2(fy, fx)
        half = atan2(ti.f32(DISC_RADIUS), ti.sqrt(d2 - DISC_RADIUS * DISC_RADIUS))
        lo = bearing - half
        hi = bearing + half
        bits = 0
        if lo < THIRD_EDGES[0] and hi > THIRD_EDGES[1]:
            bits |= 1
        if lo < THIRD_EDGES[1] and hi > THIRD_EDGES[2]:
            bits |= 2
        if lo < THIRD_EDGES[2] and hi > THIRD_EDGES[3]:
            bits |= 4
    return bits


@ti.func
def blue_vector(bits):
    return blue_dir[bits]


@ti.func
def sense_compass_rab(s, i, seed, tick):
    """(vup, vattr) as one 4-vector, in the robot frame of the (noisy) compass heading."""
    p = pose[s, i]
    e = COMPASS_NOISE * noise(seed, s, i, tick, CH_COMPASS)  # small angle: rotate and renormalise
    h = heading[s, i]
    c = h[0] - e * h[1]
    sn = h[1] + e * h[0]
    inv = 1.0 / ti.sqrt(c * c + sn * sn)
    c *= inv
    sn *= inv
    ax = ti.f32(0.0)
    ay = ti.f32(0.0)
    base = hash_key(seed, scenario[s], ti.cast(i, ti.u32), ti.cast(tick, ti.u32), ti.u32(CH_RAB))
    for j in range(N_ROBOTS):
        q = pose[s, j]
        dx = q[0] - p[0]
        dy = q[1] - p[1]
        d2 = dx * dx + dy * dy
        if j != i and d2 >= RAB_MIN * RAB_MIN and d2 <= RAB_MAX * RAB_MAX:
            u = ti.cast(pcg(base + ti.cast(j, ti.u32)) >> ti.u32(8), ti.f32) * ti.f32(1.0 / 16777216.0)
            eb = RAB_NOISE * (2.0 * u - 1.0)  # small-angle rotation of the bearing
            d = ti.sqrt(d2)
            bx = (c * dx + sn * dy) / d
            by = (-sn * dx + c * dy) / d
            ax += bx - eb * by
            ay += by + eb * bx
    return ti.Vector([c, -sn, ax, ay], ti.f32)


@ti.func
def sense(s, i, seed, tick):
    """Refresh robot i's sensor registers (with the profile's latency)."""
    p = pose[s, i]
    th = p[2]
    heading[s, i] = vec2(ti.cos(th), ti.sin(th))
    vprox = sense_ir(s, i, seed, tick)
    bits = sense_camera(s, i)
    up_attr = sense_compass_rab(s, i, seed, tick)
    vup = vec2(up_attr[0], up_attr[1])
    vattr = vec2(up_attr[2], up_attr[3])
    if LATENCY > 0 and fresh[s] == 0:
        late_bits = lag_blue[s, i]
        late_vup = lag_sens[s, i, 0]
        late_vattr = lag_sens[s, i, 1]
        lag_blue[s, i] = bits
        lag_sens[s, i, 0] = vup
        lag_sens[s, i, 1] = vattr
        bits = late_bits
        vup = late_vup
        vattr = late_vattr
    else:
        lag_blue[s, i] = bits
        lag_sens[s, i, 0] = vup
        lag_sens[s, i, 1] = vattr
    blue[s, i] = bits
    sens[s, i, 0] = blue_vector(bits)
    sens[s, i, 1] = vup
    sens[s, i, 2] = vattr
    sens[s, i, 3] = vprox


# ---- control --------------------------------------------------------------------------------
@ti.func
def control(s, i, seed, tick):
    """Tick robot i's tree (sets status and acting); return the motor law's wheel speeds."""
    acting[s, i] = -1
    status[s, i] = tick_tree(s, i, tree_of[s, i], seed, tick)
    g = wreg[s, i, 0]
    return motor_law(g[0], g[1])


@ti.func
def drive(s, i, seed, tick, w):
    """Noisy wheel speeds for this control step, and the sub-step rotation they imply."""
    h = hash_key(seed, scenario[s], ti.cast(i, ti.u32), ti.cast(tick, ti.u32), ti.u32(CH_WHEEL))
    ul = ti.cast(h >> ti.u32(8), ti.f32) * ti.f32(1.0 / 16777216.0)
    ur = ti.cast(pcg(h) >> ti.u32(8), ti.f32) * ti.f32(1.0 / 16777216.0)
    left = w[0] * (1.0 + WHEEL_NOISE * (2.0 * ul - 1.0))
    right = w[1] * (1.0 + WHEEL_NOISE * (2.0 * ur - 1.0))
    wheels[s, i] = vec2(left, right)
    omega = (right - left) / WHEELBASE
    half = 0.5 * omega * DT / SUBSTEPS
    ch = ti.cos(half)
    sh = ti.sin(half)
    motion[s, i] = ti.Vector([0.5 * (left + right), omega, ch * ch - sh * sh, 2.0 * ch * sh], ti.f32)
    hd = heading[s, i]
    midway[s, i] = vec2(ch * hd[0] - sh * hd[1], sh * hd[0] + ch * hd[1])


# ---- physics --------------------------------------------------------------------------------
@ti.func
def integrate_robots(s, dts):
    """Midpoint rule; the midway heading turns by omega*dts per sub-step (no trig here)."""
    for i in range(N_ROBOTS):
        p = pose[s, i]
        m = motion[s, i]
        h = midway[s, i]
        p[0] += m[0] * h[0] * dts
        p[1] += m[0] * h[1] * dts
        p[2] += m[1] * dts
        midway[s, i] = vec2(m[2] * h[0] - m[3] * h[1], m[3] * h[0] + m[2] * h[1])
        if p[2] > PI:
            p[2] -= 2 * PI
        elif p[2] <= -PI:
            p[2] += 2 * PI
        pose[s, i] = p


@ti.func
def separate_robots(s):
    for i in range(N_ROBOTS):
        for j in range(i + 1, N_ROBOTS):
            a = pose[s, i]
            b = pose[s, j]
            dx = b[0] - a[0]
            dy = b[1] - a[1]
            d2 = dx * dx + dy * dy
            if d2 < (2 * RADIUS) * (2 * RADIUS):
                d = ti.sqrt(d2)
                nx = ti.f32(1.0)
                ny = ti.f32(0.0)
                if d > 1e-9:
                    nx = dx / d
                    ny = dy / d
                half = 0.5 * (2 * RADIUS - d)
                pose[s, i] = vec3(a[0] - half * nx, a[1] - half * ny, a[2])
                pose[s, j] = vec3(b[0] + half * nx, b[1] + half * ny, b[2])


@ti.func
def push_disc(s, dts):
    for i in range(N_ROBOTS):
        a = pose[s, i]
        f = disc[s]
        dx = f[0] - a[0]
        dy = f[1] - a[1]
        d2 = dx * dx + dy * dy
        reach = RADIUS + DISC_RADIUS
        if d2 < reach * reach:
            d = ti.sqrt(d2)
            nx = ti.f32(1.0)
            ny = ti.f32(0.0)
            if d > 1e-9:
                nx = dx / d
                ny = dy / d
            ov = reach - d
            disc[s] = vec2(f[0] + DISC_SHARE * ov * nx, f[1] + DISC_SHARE * ov * ny)
            disc_vel[s] += vec2(nx, ny) * (DISC_SHARE * ov / dts)
            pose[s, i] = vec3(a[0] - (1 - DISC_SHARE) * ov * nx, a[1] - (1 - DISC_SHARE) * ov * ny, a[2])


@ti.func
def keep_in_arena(s):
    for i in range(N_ROBOTS):
        p = pose[s, i]
        p[0] = ti.min(ti.max(p[0], -HALF_X + RADIUS), HALF_X - RADIUS)
        p[1] = ti.min(ti.max(p[1], -HALF_Y + RADIUS), HALF_Y - RADIUS)
        pose[s, i] = p
    f = disc[s]
    fv = disc_vel[s]
    if f[1] > HALF_Y - DISC_RADIUS:
        f[1] = HALF_Y - DISC_RADIUS
        fv[1] = ti.min(fv[1], 0.0)
    if f[1] < -HALF_Y + DISC_RADIUS:
        f[1] = -HALF_Y + DISC_RADIUS
        fv[1] = ti.max(fv[1], 0.0)
    disc[s] = f
    disc_vel[s] = fv


@ti.func
def spot_is_free(s, x, y):
    free = 1
    for i in range(N_ROBOTS):
        p = pose[s, i]
        dx = p[0] - x
        dy = p[1] - y
        if dx * dx + dy * dy < (RADIUS + DISC_RADIUS + PLACE_GAP) ** 2:
            free = 0
    return free


@ti.func
def relocate_disc(s):
    """Put the frisbee back at the free spot nearest the centre (the centre if none is free)."""
    f = vec2(0.0, 0.0)
    k = 0
    while k < N_SPOTS:
        c = spots[k]
        if spot_is_free(s, c[0], c[1]) == 1:
            f = c
            break
        k += 1
    disc[s] = f
    disc_vel[s] = vec2(0.0, 0.0)
    relocated[s] += 1


@ti.func
def physics_substep(s, dts):
    start = disc[s]
    x_before = start[0]
    integrate_robots(s, dts)
    disc[s] = start + disc_vel[s] * dts
    disc_vel[s] *= DISC_DECAY
    for _ in range(CONTACT_ITERS):
        separate_robots(s)
        push_disc(s, dts)
        keep_in_arena(s)
    f = disc[s]
    touching = 0
    if f[0] + DISC_RADIUS >= HALF_X:
        f[0] = HALF_X - DISC_RADIUS
        touching = 1
    if f[0] - DISC_RADIUS <= -HALF_X:
        f[0] = -HALF_X + DISC_RADIUS
        touching = 1
    sum_dx[s] += f[0] - x_before
    disc[s] = f
    if touching == 1:
        relocate_disc(s)


@ti.func
def control_step(s, seed, tick):
    for i in range(N_ROBOTS):
        sense(s, i, seed, tick)
    fresh[s] = 0
    for i in range(N_ROBOTS):
        w = control(s, i, seed, tick)
        drive(s, i, seed, tick, w)
    relocated[s] = 0
    for _ in range(SUBSTEPS):
        physics_substep(s, DT / SUBSTEPS)


# ---- kernels --------------------------------------------------------------------------------
@ti.kernel
def simulate(n_sims: ti.i32, ticks: ti.i32, tick0: ti.i32, seed: ti.u32):
    """Advance the first n_sims simulations by `ticks` control steps."""
    for s in range(n_sims):
        for t in range(ticks):
            control_step(s, seed, tick0 + t)


@ti.kernel
def tick_controllers(n_sims: ti.i32, n_robots: ti.i32, seed: ti.u32, tick: ti.i32):
    """Tick harness: tick every tree once on the sensor fields as uploaded (no physics)."""
    for s in range(n_sims):
        for i in range(n_robots):
            wheels[s, i] = control(s, i, seed, tick)


@ti.kernel
def clear_controllers(n_sims: ti.i32, changed: ti.types.ndarray(dtype=ti.i32, ndim=2)):
    """Zero the writable registers and node memory of every robot whose tree changed."""
    for s, i in ti.ndrange(n_sims, N_ROBOTS):
        if changed[s, i] != 0:
            for k in range(N_WREG):
                wreg[s, i, k] = vec2(0.0, 0.0)
            for m in range(MAX_MEM):
                mem[s, i, m] = 0


@ti.kernel
def clear_world(n_sims: ti.i32):
    for s in range(n_sims):
        sum_dx[s] = 0.0
        relocated[s] = 0
        fresh[s] = 1
        disc_vel[s] = vec2(0.0, 0.0)
        for i in range(N_ROBOTS):
            wheels[s, i] = vec2(0.0, 0.0)
            status[s, i] = FAILURE
            acting[s, i] = -1


@ti.kernel
def zero_sum_dx(n_sims: ti.i32):
    for s in range(n_sims):
        sum_dx[s] = 0.0


@ti.kernel
def zero_counts():
    for t, n in counts:
        counts[t, n] = 0


# ---- host driver ----------------------------------------------------------------------------
def init_tables():
    """Fill the constant lookup fields (call once after import)."""
    spots.from_numpy(np.asarray(SPOTS, np.float32))
    ir_dir.from_numpy(np.stack([IR_COS, IR_SIN], 1).astype(np.float32))
    blue_dir.from_numpy(np.stack([BLUE_X, BLUE_Y], 1).astype(np.float32))
