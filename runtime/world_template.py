"""Batched swarm simulation in Taichi: the template every generated simulator module is built from.

Runtime stage. ``runtime.world.world_source`` copies this file, replaces the CONSTANTS
block with the numbers of one ``runtime.config.SimConfig`` and the CONTROLLER
block with a tree controller (the bytecode interpreter generated from the node
table, or specialised code for given trees: ``btlang.codegen``); ``btlang.codegen.module``
writes the result to the cache folder and imports it (Taichi kernels must come from
real source files).

One parallel iteration owns one simulation: nine (N_ROBOTS) differential-drive
discs and a frisbee in a walled arena. Each 100 ms control step: sense (8 IR
rays, camera thirds, compass, range-and-bearing), tick every robot's tree, turn
vgoal into wheel speeds, then SUBSTEPS physics sub-steps with position-based
contact projection. The swarm size is a compile-time constant, or (ROBOTS_VARY) each
simulation's own count ``robots[s]`` within fields of N_ROBOTS slots, so that one compiled
module runs every size (``btc scale``); loops over robots run to ``robot_count(s)`` either way,
with the same arithmetic. Random numbers come from the PCG hash keyed by
(seed, scenario, robot, tick, channel), so results do not depend on batch layout
or thread count. Angles turn with ``cos_sin`` (btlang's polynomial, as every
backend computes it alike), and ``loop_iterations_per_tick`` (host driver) sizes
GPU launches for drivers that cap a shader's loop iterations.
"""
# mypy: ignore-errors
# ruff: noqa: E501

import numpy as np
import taichi as ti

from btlang.codegen.taichi_lib import (  # noqa: F401  (some names are used by generated controllers only)
    angle_deg,
    atan2,
    clamp,
    cos_sin,
    hash_key,
    norm,
    pcg,
    py_max,
    rand01,
    sat,
)

# ==== BEGIN CONSTANTS (replaced by runtime.world) ====
MAX_SIMS = 4
N_ROBOTS = 9  # robot slots per simulation (the fields' robot axis)
ROBOTS_VARY = 0  # 0: every simulation has N_ROBOTS robots; 1: simulation s has robots[s] (1..N_ROBOTS)
UNROLL_SPOTS = 1  # 1: the relocation spot search unrolls its robot loop (GPU drivers' loop budget); 0: a loop
MAX_TREES = 4
MAX_NODES = 64
MAX_MEM = 16
COUNT_TICKS = 0
SUBSTEPS = 4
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
FLOOR_DECEL = 2.943  # m/s^2: frisbee-floor friction coefficient times g
SPIN_K = 0.7  # frisbee moment of inertia / (m r^2)
MU_DISC = 0.3  # robot-frisbee friction coefficient
MU_ROBOT = 0.3  # robot-robot friction coefficient
PUSH_CAP = 0.0  # m/s^2: the most frisbee acceleration one robot's drive gives (0: unlimited)
DISC_SHARE = 0.75  # share of a blocked robot-frisbee overlap the frisbee takes: m_robot / (m_robot + m_frisbee)
CAMERA_RANGE = 1.5
CAMERA_OFFSET = 0.0
WHEEL_NOISE = 0.05
IR_NOISE = 0.02
COMPASS_NOISE = 0.0175
RAB_NOISE = 0.035
LATENCY = 1  # control steps by which compass and range-and-bearing lag
CAMERA_LATENCY = 1  # control steps by which the camera lags
LATENCY_FRACTION = 0.0  # a further fraction of a step of compass and R&B latency (interpolated)
LAG_SLOTS = 2  # max(LATENCY + (LATENCY_FRACTION > 0), CAMERA_LATENCY) + 1: the sensor history ring
RANDOMISE = 0  # 1: draw friction, floor friction, wheel noise and latency per scenario (domain)
RANDOM_RANGES = ((0.67, 1.5), (0.5, 2.0), (0.5, 1.5))  # scale factors of MU_DISC, FLOOR_DECEL, WHEEL_NOISE
N_SPOTS = 2
SPOTS = ((0.0, 0.0), (0.1, 0.0))  # relocation candidates, nearest the centre first (host fills `spots`)
PLACE_GAP = 0.01
SUCCESS = 0  # statuses, registers and IR count: from the node table and the robot model
FAILURE = 1
RUNNING = 2
N_IR = 8
N_WREG = 2  # vgoal, vscr
N_SENS = 4  # vblue, vup, vattr, vprox
VZERO = 6  # register index of vzero = (0, 0); indices >= VZERO are constant registers
VFWD = 7  # register index of vfwd = (1, 0)
# ==== END CONSTANTS ====

PI = 3.14159265358979
CH_WHEEL = 1  # left from the hash, right from pcg(hash)
CH_COMPASS = 3
CH_IR = 8  # +k for sensor k
CH_RAB = 32  # neighbour j: pcg(hash + j)
CH_DOMAIN = 40  # +k for domain parameter k (robot and tick slots 0)

vec2 = ti.types.vector(2, ti.f32)
vec3 = ti.types.vector(3, ti.f32)
ivec3 = ti.types.vector(3, ti.i32)
ivec4 = ti.types.vector(4, ti.i32)

# ---- world state, batch axis first -------------------------------------------------------
pose = ti.Vector.field(3, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # x, y, theta
wheels = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # left, right (m/s) after noise
disc = ti.Vector.field(2, ti.f32, shape=MAX_SIMS)  # frisbee centre
disc_vel = ti.Vector.field(2, ti.f32, shape=MAX_SIMS)
disc_spin = ti.field(ti.f32, shape=MAX_SIMS)  # rad/s, anticlockwise
sum_dx = ti.field(ti.f32, shape=MAX_SIMS)
relocated = ti.field(ti.i32, shape=MAX_SIMS)  # frisbee relocations during the last control step
scenario = ti.field(ti.u32, shape=MAX_SIMS)
robots = ti.field(ti.i32, shape=MAX_SIMS)  # swarm size per simulation (read under ROBOTS_VARY only)
age = ti.field(ti.i32, shape=MAX_SIMS)  # control steps since the reset
finished = ti.field(ti.i32, shape=MAX_SIMS)  # canary passes since the reset: CANARY per whole launch
domain = ti.Vector.field(4, ti.f32, shape=MAX_SIMS)  # this scenario's MU_DISC, FLOOR_DECEL, WHEEL_NOISE, latency on (1) / off (0)
heading = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # (cos, sin) of theta at the step start
motion = ti.Vector.field(4, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # v, omega, cos/sin of omega*dt_sub
midway = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # heading at the current sub-step's middle
coarse = ti.Vector.field(3, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # the whole step's exact arc: dx, dy, dtheta
near = ti.field(ti.i32, shape=(MAX_SIMS, N_ROBOTS))  # 1: may touch something this step (sub-stepped)
impulse = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # per frisbee contact: normal, tangential (per mass)
contact = ti.Vector.field(4, ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # per frisbee contact: normal x, y; robot point velocity x, y
closing = ti.field(ti.f32, shape=(MAX_SIMS, N_ROBOTS))  # per frisbee contact: the gap's closing speed, max(gap, 0) / dts

# ---- blackboard and controller state --------------------------------------------------------
tree_of = ti.field(ti.i32, shape=(MAX_SIMS, N_ROBOTS))
wreg = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS, N_WREG))
sens = ti.Vector.field(2, ti.f32, shape=(MAX_SIMS, N_ROBOTS, N_SENS))
prox = ti.field(ti.f32, shape=(MAX_SIMS, N_ROBOTS, N_IR))
blue = ti.field(ti.i32, shape=(MAX_SIMS, N_ROBOTS))  # bits: 1 left, 2 centre, 4 right
lag_blue = ti.field(ti.i32, shape=(MAX_SIMS, N_ROBOTS, LAG_SLOTS))  # camera bits of the last steps (ring)
lag_sens = ti.Vector.field(4, ti.f32, shape=(MAX_SIMS, N_ROBOTS, LAG_SLOTS))  # vup, vattr of the last steps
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


# ---- swarm size -----------------------------------------------------------------------------
@ti.func
def robot_count(s):
    """The robots of simulation s, the bound of every loop over robots: N_ROBOTS (a compile-time
    constant), or under ROBOTS_VARY its own count, so one module serves every swarm size up to N_ROBOTS
    (robots past the count hold slots that nothing reads)."""
    n = N_ROBOTS
    if ti.static(ROBOTS_VARY == 1):
        n = robots[s]
    return n


# ---- registers ------------------------------------------------------------------------------
@ti.func
def read_reg(s, r, idx):
    v = vec2(0.0, 0.0)
    if idx < N_WREG:
        v = wreg[s, r, idx]
    elif idx < VZERO:
        v = sens[s, r, idx - N_WREG]
    elif idx == VFWD:
        v = vec2(1.0, 0.0)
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
    for k in ti.static(range(1, N_IR)):  # unrolled: no loop in the controller's leaves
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


# ==== BEGIN CONTROLLER (replaced by runtime.world) ====
@ti.func
def tick_tree(s, r, tid, seed, tick):
    """Tick robot r's tree once; return its status (this stand-in always fails)."""
    return FAILURE


# ==== END CONTROLLER ====


# ---- sensors --------------------------------------------------------------------------------
@ti.func
def ray_disc(ox, oy, ux, uy, cx, cy, rad):
    """Distance along the unit ray (o, u) to the disc (c, rad); 0 inside; large if missed.

    Branch-free (selects of values computed either way): hits and misses of neighbours' discs do not
    follow a pattern a CPU's branch predictor can learn."""
    wx = cx - ox
    wy = cy - oy
    b = wx * ux + wy * uy
    c2 = wx * wx + wy * wy - rad * rad
    d = b * b - c2
    hit = b - ti.sqrt(ti.max(d, 0.0))  # used only where d >= 0, as it is computed there
    t = ti.select((b > 0.0) & (d >= 0.0), hit, ti.f32(1e9))
    return ti.select(c2 <= 0.0, ti.f32(0.0), t)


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
    nr = robot_count(s)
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
    for j in range(nr):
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
    """Bits of the camera thirds (1 left, 2 centre, 4 right) that see the frisbee.

    A third sees blue when the part of the frisbee's angular interval inside it is not wholly
    covered by one robot nearer than the frisbee (partial covers by several robots are not summed),
    and the frisbee's centre is within CAMERA_RANGE of the camera (CAMERA_OFFSET ahead of the centre)."""
    nr = robot_count(s)
    hd = heading[s, i]
    c = hd[0]
    sn = hd[1]
    body = pose[s, i]
    p = vec2(body[0] + CAMERA_OFFSET * c, body[1] + CAMERA_OFFSET * sn)  # the camera looks out of the front
    f = disc[s]
    dx = f[0] - p[0]
    dy = f[1] - p[1]
    fx = c * dx + sn * dy
    fy = -sn * dx + c * dy
    d2 = fx * fx + fy * fy
    bits = 7
    if d2 > CAMERA_RANGE * CAMERA_RANGE:
        bits = 0
    elif d2 > DISC_RADIUS * DISC_RADIUS:
        bearing = atan2(fy, fx)
        half = atan2(ti.f32(DISC_RADIUS), ti.sqrt(d2 - DISC_RADIUS * DISC_RADIUS))
        lo = bearing - half
        hi = bearing + half
        a = vec3(0.0, 0.0, 0.0)  # visible part [a_k, b_k] of the frisbee in third k
        b = vec3(0.0, 0.0, 0.0)
        seen = ivec3(0, 0, 0)
        for k in ti.static(range(3)):
            a[k] = ti.max(lo, ti.f32(THIRD_EDGES[k + 1]))
            b[k] = ti.min(hi, ti.f32(THIRD_EDGES[k]))
            if a[k] < b[k]:
                seen[k] = 1
        if seen[0] + seen[1] + seen[2] > 0:
            for j in range(nr):
                q = pose[s, j]
                qx = q[0] - p[0]
                qy = q[1] - p[1]
                gx = c * qx + sn * qy
                gy = -sn * qx + c * qy
                g2 = gx * gx + gy * gy
                if j != i and gx > 0.0 and g2 < d2 and g2 > RADIUS * RADIUS:
                    # cheap reject: robot j's disc and the frisbee's must overlap in angle, i.e.
                    # cos(angle between them) > cos(gh + half), from sines R/|g| and r_f/|f| (no atan2)
                    gl = ti.sqrt(g2)
                    fl = ti.sqrt(d2)
                    sg = RADIUS / gl
                    sf = DISC_RADIUS / fl
                    cos_sum = ti.sqrt(1.0 - sg * sg) * ti.sqrt(1.0 - sf * sf) - sg * sf
                    if (gx * fx + gy * fy) / (gl * fl) > cos_sum - 1e-6:
                        gb = atan2(gy, gx)
                        gh = atan2(ti.f32(RADIUS), ti.sqrt(g2 - RADIUS * RADIUS))
                        for k in ti.static(range(3)):
                            if gb - gh <= a[k] and gb + gh >= b[k]:
                                seen[k] = 0
        bits = seen[0] | (seen[1] << 1) | (seen[2] << 2)
    return bits


@ti.func
def blue_vector(bits):
    return blue_dir[bits]


@ti.func
def sense_compass_rab(s, i, seed, tick):
    """(vup, vattr) as one 4-vector, in the robot frame of the (noisy) compass heading."""
    nr = robot_count(s)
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
    for j in range(nr):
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
    """Refresh robot i's sensor registers (camera, compass and range-and-bearing with the profile's latency)."""
    p = pose[s, i]
    th = p[2]
    heading[s, i] = cos_sin(th)
    vprox = sense_ir(s, i, seed, tick)
    bits = sense_camera(s, i)
    up_attr = sense_compass_rab(s, i, seed, tick)
    vup = vec2(up_attr[0], up_attr[1])
    vattr = vec2(up_attr[2], up_attr[3])
    # the sensor history ring: store this step's values, read those of `latency` steps ago (or the
    # oldest since the reset)
    n = age[s]
    lag_blue[s, i, n % LAG_SLOTS] = bits
    lag_sens[s, i, n % LAG_SLOTS] = ti.Vector([vup[0], vup[1], vattr[0], vattr[1]], ti.f32)
    if domain[s][3] > 0.5:
        bits = lag_blue[s, i, (n - ti.min(CAMERA_LATENCY, n)) % LAG_SLOTS]
        late = lag_sens[s, i, (n - ti.min(LATENCY, n)) % LAG_SLOTS]
        if ti.static(LATENCY_FRACTION > 0):
            older = lag_sens[s, i, (n - ti.min(LATENCY + 1, n)) % LAG_SLOTS]
            late = (1.0 - LATENCY_FRACTION) * late + LATENCY_FRACTION * older
            ln = norm(late[0], late[1])
            if ln > 1e-6:
                late[0] /= ln
                late[1] /= ln
        vup = vec2(late[0], late[1])
        vattr = vec2(late[2], late[3])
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
def chord(half, sin_half):
    """sin(half) / half: the exact arc's chord factor (1 for a straight line), given sin(half)."""
    r = ti.f32(1.0)
    if ti.abs(half) > 1e-4:
        r = sin_half / half
    else:
        r = 1.0 - half * half / 6.0
    return r


@ti.func
def drive(s, i, seed, tick, w):
    """Noisy wheel speeds for this control step, and the exact arc they drive (whole step and per sub-step)."""
    h = hash_key(seed, scenario[s], ti.cast(i, ti.u32), ti.cast(tick, ti.u32), ti.u32(CH_WHEEL))
    ul = ti.cast(h >> ti.u32(8), ti.f32) * ti.f32(1.0 / 16777216.0)
    ur = ti.cast(pcg(h) >> ti.u32(8), ti.f32) * ti.f32(1.0 / 16777216.0)
    dom = domain[s]
    left = w[0] * (1.0 + dom[2] * (2.0 * ul - 1.0))
    right = w[1] * (1.0 + dom[2] * (2.0 * ur - 1.0))
    wheels[s, i] = vec2(left, right)
    v = 0.5 * (left + right)
    omega = (right - left) / WHEELBASE
    hd = heading[s, i]
    half = 0.5 * omega * DT / SUBSTEPS
    cs = cos_sin(half)
    ch = cs[0]
    sh = cs[1]
    motion[s, i] = ti.Vector([v * chord(half, sh), omega, ch * ch - sh * sh, 2.0 * ch * sh], ti.f32)
    midway[s, i] = vec2(ch * hd[0] - sh * hd[1], sh * hd[0] + ch * hd[1])
    whole = 0.5 * omega * DT
    cw_sw = cos_sin(whole)
    cw = cw_sw[0]
    sw = cw_sw[1]
    step = v * DT * chord(whole, sw)
    coarse[s, i] = vec3(step * (cw * hd[0] - sw * hd[1]), step * (sw * hd[0] + cw * hd[1]), omega * DT)


# ---- physics --------------------------------------------------------------------------------
@ti.func
def wrap(th):
    if th > PI:
        th -= 2 * PI
    elif th <= -PI:
        th += 2 * PI
    return th


@ti.func
def mark_near(s):
    """Which robots may touch a wall, a robot or the frisbee during this step (they are sub-stepped);
    the others drive their whole arc in one exact step. Returns 1 if any robot is near."""
    nr = robot_count(s)
    reach = 1.5 * V_MAX * DT * (1.0 + 2.0 * WHEEL_NOISE) + 0.002  # a robot's largest move in one step (own and pushed), plus a margin
    any_near = 0
    f = disc[s]
    fv = disc_vel[s]
    disc_reach = reach + norm(fv[0], fv[1]) * DT
    for i in range(nr):
        near[s, i] = 0
    for i in range(nr):
        p = pose[s, i]
        flag = near[s, i]
        if (p[0] > HALF_X - RADIUS - reach or p[0] < -HALF_X + RADIUS + reach
                or p[1] > HALF_Y - RADIUS - reach or p[1] < -HALF_Y + RADIUS + reach):
            flag = 1
        dx = f[0] - p[0]
        dy = f[1] - p[1]
        gap = RADIUS + DISC_RADIUS + disc_reach
        if dx * dx + dy * dy < gap * gap:
            flag = 1
        for j in range(i + 1, nr):
            q = pose[s, j]
            ex = q[0] - p[0]
            ey = q[1] - p[1]
            if ex * ex + ey * ey < (2 * RADIUS + 2 * reach) ** 2:
                flag = 1
                near[s, j] = 1
        near[s, i] = flag
        any_near |= flag
    return any_near


@ti.func
def integrate_robots(s, dts, sub):
    """Near robots: one exact sub-step arc; the others: their whole step's arc at the first sub-step."""
    nr = robot_count(s)
    for i in range(nr):
        p = pose[s, i]
        if near[s, i] == 1:
            m = motion[s, i]
            h = midway[s, i]
            p[0] += m[0] * h[0] * dts
            p[1] += m[0] * h[1] * dts
            p[2] = wrap(p[2] + m[1] * dts)
            midway[s, i] = vec2(m[2] * h[0] - m[3] * h[1], m[3] * h[0] + m[2] * h[1])
        elif sub == 0:
            c = coarse[s, i]
            p[0] += c[0]
            p[1] += c[1]
            p[2] = wrap(p[2] + c[2])
        pose[s, i] = p


@ti.func
def push_disc(s, dts):
    """The frisbee's velocity for this sub-step, and its displacement (returned), by sequential impulses (CONTACT_ITERS passes) over its
    floor friction and its robot contacts together.

    Robots are stepper-driven, so their motion is prescribed, except that with PUSH_CAP > 0 a robot's
    push gives the frisbee at most PUSH_CAP (1 - u / V_MAX) of acceleration (u: its speed along the
    normal); a push that needs more stalls (separate_disc then gives the whole overlap back to the
    robot, DISC_SHARE being 0). Floor: Coulomb friction, at most mu*g*dt of
    speed and mu*g*dt/(k*r) of spin per sub-step (rim contact: torque mu*m*g*r, inertia k*m*r^2). Robot
    contact: inelastic along the normal (speculative: a gap may close within the sub-step), Coulomb
    friction MU_DISC along the tangent, which also spins the frisbee."""
    nr = robot_count(s)
    f = disc[s]
    v = disc_vel[s]
    w = disc_spin[s]
    floor = vec2(0.0, 0.0)  # accumulated floor impulse per unit mass
    twist = ti.f32(0.0)  # accumulated floor spin impulse (rad/s)
    dom = domain[s]
    decel = dom[1]
    cap = decel * dts
    spin_cap = decel * dts / (SPIN_K * DISC_RADIUS)
    touched = False
    mask = 0  # robots within 1 cm of the frisbee: the only possible contacts
    for i in range(nr):
        if near[s, i] == 1:
            a = pose[s, i]
            dx = f[0] - a[0]
            dy = f[1] - a[1]
            if dx * dx + dy * dy < (RADIUS + DISC_RADIUS + 0.01) ** 2:
                mask |= 1 << i
    passes = CONTACT_ITERS
    if mask == 0:
        passes = 1  # the floor alone: one pass is exact
    # the contacts' geometry, fixed while the passes run (they move no robot): listed once, in robot order
    contacts = 0
    for i in range(nr):
        if (mask >> i) & 1 == 1:
            a = pose[s, i]
            dx = f[0] - a[0]
            dy = f[1] - a[1]
            d = ti.sqrt(dx * dx + dy * dy)
            gap = d - (RADIUS + DISC_RADIUS)
            if d > 1e-9:
                nx = dx / d
                ny = dy / d
                m = motion[s, i]
                hd = midway[s, i]
                # the robot's contact point moves at v*heading + omega x (RADIUS n)
                rx = m[0] * hd[0] - m[1] * RADIUS * ny
                ry = m[0] * hd[1] + m[1] * RADIUS * nx
                contact[s, contacts] = ti.Vector([nx, ny, rx, ry], ti.f32)
                closing[s, contacts] = ti.max(gap, 0.0) / dts
                impulse[s, contacts] = vec2(0.0, 0.0)
                contacts += 1
    for _ in range(passes):
        # a pass that changes no bit of the solver's state leaves every later pass nothing to do:
        # stop there (the same result as running them all)
        v0 = v
        w0 = w
        floor0 = floor
        twist0 = twist
        moved = 0
        nf = vec2(floor[0] - v[0], floor[1] - v[1])
        nl = norm(nf[0], nf[1])
        if nl > cap:
            nf = nf * (cap / nl)
        v = vec2(v[0] + nf[0] - floor[0], v[1] + nf[1] - floor[1])
        floor = nf
        nt = ti.min(ti.max(twist - w, -spin_cap), spin_cap)
        w += nt - twist
        twist = nt
        for c in range(contacts):
            g = contact[s, c]
            nx = g[0]
            ny = g[1]
            rx = g[2]
            ry = g[3]
            acc = impulse[s, c]
            vn = (v[0] - rx) * nx + (v[1] - ry) * ny + closing[s, c]
            jn = ti.max(acc[0] - vn, 0.0)
            if ti.static(PUSH_CAP > 0):
                # the drive's force limit, falling linearly to nothing at the top speed, solved together
                # with the frisbee speed it gives, jn = A (1 - (u0 + jn) / V), u0 the speed along n
                # without this contact's impulse (iterated instead, A / V > 1 would oscillate)
                a = PUSH_CAP * dts
                u0 = v[0] * nx + v[1] * ny - acc[0]
                jn = ti.min(jn, ti.max(a * (1.0 - u0 / V_MAX) / (1.0 + a / V_MAX), 0.0))
            djn = jn - acc[0]
            v = vec2(v[0] + djn * nx, v[1] + djn * ny)
            # tangent t = (-ny, nx); the frisbee's contact point moves at v.t - w*DISC_RADIUS
            vt = -(v[0] - rx) * ny + (v[1] - ry) * nx - w * DISC_RADIUS
            lim = dom[0] * jn
            jt = ti.min(ti.max(acc[1] - vt / (1.0 + 1.0 / SPIN_K), -lim), lim)
            djt = jt - acc[1]
            v = vec2(v[0] - djt * ny, v[1] + djt * nx)
            w -= djt / (SPIN_K * DISC_RADIUS)
            impulse[s, c] = vec2(jn, jt)
            if jn > 0.0:
                touched = True
            moved |= changed(acc[0], jn) | changed(acc[1], jt)
        if (moved | changed(v0[0], v[0]) | changed(v0[1], v[1]) | changed(w0, w) | changed(floor0[0], floor[0])
                | changed(floor0[1], floor[1]) | changed(twist0, twist)) == 0:
            break
    disc_vel[s] = v
    disc_spin[s] = w
    # where the frisbee goes this sub-step: pushed, at its new velocity; sliding free, exactly (uniform
    # deceleration along a straight line, stopping within the sub-step if it comes to rest)
    step = v * dts
    if not touched:
        before = vec2(v[0] - floor[0], v[1] - floor[1])
        sp0 = norm(before[0], before[1])
        sp1 = norm(v[0], v[1])
        if sp0 > 0.0:
            dist = 0.5 * (sp0 + sp1) * dts
            if sp1 == 0.0:
                dist = ti.min(dist, sp0 * sp0 / (2.0 * decel))
            step = before * (dist / sp0)
    return step


@ti.func
def changed(a, b):
    """1 if the f32 values a and b differ in any bit (-0.0 and 0.0 do, a NaN and itself do not), else 0."""
    return ti.select(ti.bit_cast(a, ti.u32) != ti.bit_cast(b, ti.u32), 1, 0)


@ti.func
def unit(dx, dy, d):
    """(dx, dy) / d, the contact normal of two overlapping discs ((1, 0) if their centres coincide)."""
    n = vec2(1.0, 0.0)
    if d > 1e-9:
        n = vec2(dx / d, dy / d)
    return n


@ti.func
def separate_robots(s, dts, it):
    """Robot-robot overlaps split equally; on the first pass (it == 0), Coulomb friction (robot_friction times the
    normal correction) cancels the contact points' relative sliding during this sub-step. Returns how many
    pairs overlapped by more than 10 micrometres."""
    nr = robot_count(s)
    found = 0
    for i in range(nr):
        if near[s, i] == 1:
            for j in range(i + 1, nr):
                a = pose[s, i]
                b = pose[s, j]
                dx = b[0] - a[0]
                dy = b[1] - a[1]
                d2 = dx * dx + dy * dy
                if d2 < (2 * RADIUS) * (2 * RADIUS):
                    d = ti.sqrt(d2)
                    n = unit(dx, dy, d)
                    nx = n[0]
                    ny = n[1]
                    half = 0.5 * (2 * RADIUS - d)
                    if half > 5e-6:
                        found += 1
                    tx = ti.f32(0.0)
                    ty = ti.f32(0.0)
                    if it == 0:
                        mi = motion[s, i]
                        mj = motion[s, j]
                        ki = midway[s, i]
                        kj = midway[s, j]
                        # contact points: i at +RADIUS n, j at -RADIUS n; tangent (-ny, nx)
                        ui = -mi[0] * ki[0] * ny + mi[0] * ki[1] * nx + mi[1] * RADIUS
                        uj = -mj[0] * kj[0] * ny + mj[0] * kj[1] * nx - mj[1] * RADIUS
                        slide = (uj - ui) * dts
                        lim = MU_ROBOT * 2.0 * half
                        c = 0.5 * ti.min(ti.max(slide, -lim), lim)
                        tx = -c * ny
                        ty = c * nx
                    pose[s, i] = vec3(a[0] - half * nx + tx, a[1] - half * ny + ty, a[2])
                    pose[s, j] = vec3(b[0] + half * nx - tx, b[1] + half * ny - ty, b[2])
    return found


@ti.func
def separate_disc(s):
    """Residual robot-frisbee overlaps (a blocked push, a turning robot): the frisbee takes DISC_SHARE.
    Returns how many overlapped by more than 10 micrometres."""
    nr = robot_count(s)
    found = 0
    for i in range(nr):
        if near[s, i] == 1:
            a = pose[s, i]
            f = disc[s]
            dx = f[0] - a[0]
            dy = f[1] - a[1]
            d2 = dx * dx + dy * dy
            reach = RADIUS + DISC_RADIUS
            if d2 < reach * reach:
                d = ti.sqrt(d2)
                n = unit(dx, dy, d)
                nx = n[0]
                ny = n[1]
                ov = reach - d
                if ov > 1e-5:
                    found += 1
                disc[s] = vec2(f[0] + DISC_SHARE * ov * nx, f[1] + DISC_SHARE * ov * ny)
                pose[s, i] = vec3(a[0] - (1 - DISC_SHARE) * ov * nx, a[1] - (1 - DISC_SHARE) * ov * ny, a[2])
    return found


@ti.func
def keep_in_arena(s):
    nr = robot_count(s)
    for i in range(nr):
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
def spot_blocked(s, i, x, y):
    p = pose[s, i]
    dx = p[0] - x
    dy = p[1] - y
    return dx * dx + dy * dy < (RADIUS + DISC_RADIUS + PLACE_GAP) ** 2


@ti.func
def spot_is_free(s, x, y):
    nr = robot_count(s)
    free = 1
    if ti.static(UNROLL_SPOTS == 1):
        for i in ti.static(range(N_ROBOTS)):  # unrolled: the spot search may run every sub-step (GPU loop budget)
            if i < nr:
                if spot_blocked(s, i, x, y):
                    free = 0
    else:
        for i in range(nr):  # a loop: the unrolled one costs the CPU compile seconds
            if spot_blocked(s, i, x, y):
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
    disc_spin[s] = 0.0
    relocated[s] = relocated[s] + 1


@ti.func
def physics_substep(s, dts, sub):
    start = disc[s]
    x_before = start[0]
    step = push_disc(s, dts)
    integrate_robots(s, dts, sub)
    disc[s] = start + step
    it = 0
    while it < CONTACT_ITERS:  # projection passes, until nothing overlaps
        found = separate_robots(s, dts, it) + separate_disc(s)
        keep_in_arena(s)
        it += 1
        if found == 0:
            break
    f = disc[s]
    touching = 0
    if f[0] + DISC_RADIUS >= HALF_X:
        f[0] = HALF_X - DISC_RADIUS
        touching = 1
    if f[0] - DISC_RADIUS <= -HALF_X:
        f[0] = -HALF_X + DISC_RADIUS
        touching = 1
    sum_dx[s] = sum_dx[s] + (f[0] - x_before)  # each cell has one writer: no atomic
    disc[s] = f
    if touching == 1:
        relocate_disc(s)


@ti.func
def physics_step(s):
    """One control step of physics: SUBSTEPS sub-steps if anything may touch or the frisbee moves, else
    one exact step (every robot then drives its whole arc; nothing else changes)."""
    busy = mark_near(s)
    fv = disc_vel[s]
    if fv[0] != 0.0 or fv[1] != 0.0 or disc_spin[s] != 0.0:
        busy = 1
    if busy == 1:
        for sub in range(SUBSTEPS):
            physics_substep(s, DT / SUBSTEPS, sub)
    else:
        integrate_robots(s, DT, 0)


@ti.func
def draw_domain(s, seed):
    """This scenario's physics numbers: the profile's, or (RANDOMISE) scaled by keyed-random factors."""
    d = ti.Vector([MU_DISC, FLOOR_DECEL, WHEEL_NOISE, 1.0], ti.f32)
    if RANDOMISE == 1:
        for k in ti.static(range(3)):
            u = rand01(seed, scenario[s], ti.u32(0), ti.u32(0), ti.u32(CH_DOMAIN + k))
            d[k] *= RANDOM_RANGES[k][0] + (RANDOM_RANGES[k][1] - RANDOM_RANGES[k][0]) * u
        u = rand01(seed, scenario[s], ti.u32(0), ti.u32(0), ti.u32(CH_DOMAIN + 3))
        d[3] = 0.0
        if u < 0.5:
            d[3] = 1.0
    domain[s] = d


@ti.func
def control_step(s, seed, tick):
    nr = robot_count(s)
    for i in range(nr):
        sense(s, i, seed, tick)
    age[s] = age[s] + 1
    for i in range(nr):
        w = control(s, i, seed, tick)
        drive(s, i, seed, tick, w)
    relocated[s] = 0
    physics_step(s)


# ---- kernels --------------------------------------------------------------------------------
@ti.kernel
def simulate(n_sims: ti.i32, ticks: ti.i32, tick0: ti.i32, seed: ti.u32, canary: ti.i32):
    """Advance the first n_sims simulations by `ticks` control steps; then `canary` (CANARY) passes
    of a last loop, which a driver that ended the shader early runs once at most."""
    for s in range(n_sims):
        for t in range(ticks):
            control_step(s, seed, tick0 + t)
        for _ in range(canary):
            finished[s] = finished[s] + 1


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
def clear_world(n_sims: ti.i32, seed: ti.u32):
    """Zero the frisbee's motion, the fitness sums and the robots' outputs; draw each scenario's domain."""
    for s in range(n_sims):
        draw_domain(s, seed)
        sum_dx[s] = 0.0
        relocated[s] = 0
        age[s] = 0
        finished[s] = 0
        disc_vel[s] = vec2(0.0, 0.0)
        disc_spin[s] = 0.0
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
CANARY = 2  # passes of simulate's last loop per launch (Simulator checks them)


def loop_passes(iterations):
    """Passes of one entry into a loop of ``iterations`` on lavapipe: one more, the exit test."""
    return iterations + 1


def sims_per_thread(n_sims):
    """Simulations one GPU thread serves: ceil(n_sims / 65536) (Taichi's grid-stride loop)."""
    return -(-n_sims // 65536)


def loop_iterations_per_tick(tree_nodes, n_sims):
    """An upper bound on the loop passes one GPU thread runs per control step (``simulate``).

    Mesa's software Vulkan driver (lavapipe) silently ends a shader after 65535 loop passes counted
    over all its loops, and over the simulations its SIMD lanes run together: a loop runs while any
    lane is in it, and a ``range(k)`` loop costs k + 1 passes (the last one exits) even where every
    lane is masked. So each term below is a loop's worst case over lanes, per entry: ``tree_nodes`` is
    the largest loaded tree (the bytecode walker goes down and up each node at most once per tick),
    and a thread serves ``sims_per_thread(n_sims)`` simulations."""

    loop = loop_passes
    n, k = N_ROBOTS, N_IR
    sensing = loop(n) + n * (loop(k) + loop(n) + n * loop(k) + loop(k)  # sense_ir
                             + loop(n) + loop(n))  # sense_camera, sense_compass_rab
    control = loop(n) + n * (2 * tree_nodes + 1)  # control: tick_tree's walk
    marking = loop(n) + loop(n) + n * loop(n)  # mark_near
    substep = (loop(n) + loop(n) + loop(CONTACT_ITERS) + CONTACT_ITERS * loop(n)  # push_disc
               + loop(n)  # integrate_robots
               + loop(CONTACT_ITERS) + CONTACT_ITERS * (loop(n) + n * loop(n) + loop(n) + loop(n))  # projection
               + loop(N_SPOTS))  # relocate_disc: the spot search, in any sub-step of some lane
    physics = marking + loop(SUBSTEPS) + SUBSTEPS * substep + loop(n)  # loop(n): the idle exact step
    per_sim = 1 + sensing + control + physics  # 1: simulate's step loop
    return per_sim * sims_per_thread(n_sims)


def launch_overhead(n_sims):
    """Loop passes of one launch besides its control steps: the step loop's exit, the canary and the
    grid-stride loop over simulations."""
    per_thread = sims_per_thread(n_sims)
    return per_thread * (1 + loop_passes(CANARY)) + 2 * per_thread + 1  # per simulation: the step loop's exit


def init_tables():
    """Fill the constant lookup fields (call once after import)."""
    spots.from_numpy(np.asarray(SPOTS, np.float32))
    ir_dir.from_numpy(np.stack([IR_COS, IR_SIN], 1).astype(np.float32))
    blue_dir.from_numpy(np.stack([BLUE_X, BLUE_Y], 1).astype(np.float32))
