"""The batched swarm simulator: host driver of the generated Taichi module (runtime stage).

``Simulator(config, max_sims, backend, arch)`` compiles (or loads from the
cache) one module per process and configuration: fields sized for
``max_sims`` simulations and trees, kernels for physics, sensing and the tree
controller. Per generation a caller only uploads arrays: ``evaluate`` = ``reset``
(scenario poses) + ``load`` (trees) + ``run`` (ticks). ``run`` continues from the
current state, so a "real" swarm can keep its poses while robots load new trees.
``run_recorded`` runs the same control steps one launch at a time and records every
simulation's poses, frisbee centre and wheel speeds (for a fitness computed in Python,
``btlang.evolve(..., fitness=f)``); its results are ``run``'s, bit for bit.

Backends: ``bytecode`` (the interpreter generated from the node table; any
population, no recompile) and ``specialised`` (straight-line Taichi for the
given trees; compiled per set of trees, for champions and cross-checks).

Two ``Simulator`` objects with equal configuration share one module and its
fields; each ``evaluate``/``reset`` claims them, and ``run`` refuses to continue
state that another simulator has since overwritten.

The swarm size is compiled in (``config.robots``), unless ``robot_slots`` is given: then the
fields hold that many robots per simulation and each simulation's own size (1..robot_slots,
``reset(..., robots=)``) is a run-time value, so every size shares one compiled module (``btc
scale``). A simulation's result is the same either way, and whatever else shares its batch.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from btlang.ast import Node, depth, node_count
from btlang.codegen import bytecode, module, specialised
from btlang.errors import BtlangError
from runtime.config import SimConfig
from runtime.fitness import raw_fitness
from runtime.scenario import initial_poses
from runtime.taichi_env import ensure_init
from runtime.trajlog import TrajectoryLog
from runtime.world import world_source

BACKENDS = ("bytecode", "specialised")
# Mesa's software Vulkan driver ends a shader after this many loop iterations over all its loops
# (LP_MAX_TGSI_LOOP_ITERATIONS), without an error: GPU launches are sized to stay below it.
LOOP_BUDGET = 65535
# A module's fields hold a whole capacity class of simulations and trees: a power of two from
# MIN_CAPACITY up to CAPACITY_STEP, then a multiple of CAPACITY_STEP. So callers asking for 3, 12 or
# 30 simulations of one world share one compiled module (a compile costs seconds; the unused slots
# cost only memory, since every kernel runs to the batch's own count).
MIN_CAPACITY = 32
FRAMES_PER_LEVEL = 40  # Python frames Taichi's frontend may need a level of a specialised tree (22 seen)
CAPACITY_STEP = 1024
_MODULES: dict[tuple, object] = {}


def capacity(n: int) -> int:
    """The capacity class that holds ``n`` (>= 1) simulations or trees."""
    if n > CAPACITY_STEP:
        return -(-n // CAPACITY_STEP) * CAPACITY_STEP
    size = MIN_CAPACITY
    while size < n:
        size *= 2
    return size


@dataclass
class EvalResult:
    sum_dx: np.ndarray  # float32 [S]: the frisbee's summed x movement (relocation jumps excluded)
    f_raw: np.ndarray  # float64 [S]: -sum_dx / (t_sim * v_max)
    seconds: float = 0.0  # simulated time


@dataclass(frozen=True)
class Recording:
    """What ``Simulator.run_recorded`` saw of every simulation of the batch, tick by tick: the
    arrays are read-only, simulation-major (index ``k`` is the batch's simulation ``k``), with
    ``robot_slots`` robots per simulation (those past a simulation's own size hold nothing)."""

    result: EvalResult  # the stretch's sum_dx and f_raw, exactly as ``run`` gives them
    poses: np.ndarray  # float32 [S, T+1, robot_slots, 3]: x, y, heading; row 0 the start
    frisbee: np.ndarray  # float32 [S, T+1, 2]: the frisbee's centre; row 0 the start
    wheels: np.ndarray  # float32 [S, T, robot_slots, 2]: wheel speeds applied during each tick (m/s)
    relocated: np.ndarray  # bool [S, T]: the frisbee was relocated (touched a +-x wall) in that tick
    robots: np.ndarray  # int64 [S]: each simulation's swarm size
    scenarios: np.ndarray  # uint32 [S]
    seed: int


def _get_module(
    config: SimConfig, max_sims: int, max_trees: int, count_ticks: bool, controller: str,
    robots_vary: bool = False, arch: str = "cpu",
) -> object:
    unroll = arch != "cpu"  # GPU drivers' loop budgets want the spot search unrolled; the CPU compiles faster
    key = (config.compile_key(), max_sims, max_trees, count_ticks, controller, robots_vary, unroll)
    mod = _MODULES.get(key)
    if mod is None:
        mod = module.load_generated(world_source(config, max_sims, max_trees, controller, count_ticks,
                                                 robots_vary=robots_vary, unroll_spots=unroll))
        mod.init_tables()  # type: ignore[attr-defined]
        _MODULES[key] = mod
    return mod


def _allow_deep_frontend(tree_depth: int) -> None:
    """Let Taichi's frontend compile specialised code for a tree ``tree_depth`` levels deep: it
    inlines one ti.func per node, recursively, about 22 Python frames a level, so Python's default
    limit of 1000 stopped trees deeper than about 44 levels (the parser allows 200). Never lowers it."""
    need = 500 + FRAMES_PER_LEVEL * tree_depth  # shallow trees leave the limit as it is
    if sys.getrecursionlimit() < need:
        sys.setrecursionlimit(need)


class Simulator:
    def __init__(
        self,
        config: SimConfig,
        max_sims: int,
        backend: str = "bytecode",
        arch: str = "cpu",
        max_trees: int | None = None,
        count_ticks: bool = False,
        robot_slots: int | None = None,
        exact: bool = False,
    ):
        """A simulator for up to ``max_sims`` simulations of ``max_trees`` (default ``max_sims``)
        distinct trees, rounded up to their capacity class (``capacity``; ``max_sims`` and
        ``max_trees`` then say what it holds), so that simulators of one world share a compiled
        module and its fields; ``exact``: exactly that many, for a caller that keeps its state
        between runs (the real swarm) and so must not share fields with another simulator."""
        if backend not in BACKENDS:
            raise BtlangError(f"unknown backend {backend!r} (choose from {', '.join(BACKENDS)})")
        if max_sims < 1:
            raise BtlangError("max_sims must be at least 1")
        if robot_slots is not None and not config.robots <= robot_slots <= config.limits.max_robots:
            raise BtlangError(f"robot_slots must be {config.robots}..{config.limits.max_robots} "
                              f"(the swarm size up to the limit), got {robot_slots}")
        ensure_init(arch)
        self.arch = arch
        self.config = config
        self.robots_vary = robot_slots is not None  # each simulation's swarm size set at reset
        self.robot_slots = config.robots if robot_slots is None else robot_slots  # the fields' robot axis
        # the world the module is built for: config itself, or its world with robot_slots robots
        self._module_config = replace(config, robots=self.robot_slots) if self.robots_vary else config
        self._sized: dict[int, SimConfig] = {config.robots: config}  # the world per swarm size
        size = (lambda n: n) if exact else capacity
        self.max_sims = size(max_sims)
        self.max_trees = size(max_trees or max_sims)
        self.backend = backend
        self.count_ticks = count_ticks
        self.mod: Any = None  # the generated Taichi module (fields and kernels)
        if backend == "bytecode":
            self.mod = _get_module(self._module_config, self.max_sims, self.max_trees, count_ticks,
                                   bytecode.interpreter_source(), self.robots_vary, arch)
        self.n_sims = 0
        self.seed = 0
        self.tick = 0
        self._launches = 0  # simulate launches since the reset (each adds CANARY to `finished`)
        self._robot_trees = np.zeros((0, 0), np.int64)
        self._robots = np.zeros(0, np.int64)  # swarm size per simulation
        self._trees: list[Node] = []
        self._tree_nodes = 1  # the largest loaded tree's node count (sizes GPU launches)

    # -- state -------------------------------------------------------------------------------
    def _claim(self) -> None:
        self.mod._owner = self  # type: ignore[union-attr]

    def _check_owner(self) -> None:
        if self.mod is None or getattr(self.mod, "_owner", None) is not self:
            raise BtlangError(
                "simulator state was replaced (another Simulator with the same configuration "
                "ran since); call reset() and load() again"
            )

    def reset(self, scenarios: np.ndarray, seed: int, robots: int | np.ndarray | None = None) -> None:
        """Start fresh scenarios: keyed-random robot poses, frisbee at the centre, controllers cleared.

        ``robots``: the swarm size of every simulation, or one per simulation (default
        ``config.robots``); other sizes than that need a simulator built with ``robot_slots``."""
        scen = np.asarray(scenarios).astype(np.uint32).reshape(-1)
        if not 1 <= len(scen) <= self.max_sims:
            raise BtlangError(f"{len(scen)} simulations; this simulator holds 1..{self.max_sims}")
        counts = np.asarray(self.config.robots if robots is None else robots, np.int64)
        if counts.ndim > 1 or (counts.ndim == 1 and counts.shape != scen.shape):
            raise BtlangError(f"robots must be one swarm size or one per simulation ({len(scen)})")
        counts = np.broadcast_to(counts, scen.shape).copy()
        if not self.robots_vary and (counts != self.config.robots).any():
            raise BtlangError(f"this simulator is built for {self.config.robots} robots; "
                              "give it robot_slots to run other swarm sizes")
        if counts.min() < 1 or counts.max() > self.robot_slots:
            raise BtlangError(f"swarm sizes must be 1..{self.robot_slots} for this simulator")
        self.n_sims = len(scen)
        self.seed = int(seed) & 0xFFFFFFFF
        self.tick = 0
        self._launches = 0
        self._scen = scen
        self._robots = counts
        self._robot_trees = np.zeros((self.n_sims, self.robot_slots), np.int64)  # tree hash per robot
        if self.mod is not None:
            self._upload_world()

    def _world(self, robots: int) -> SimConfig:
        """``config`` with ``robots`` robots (the world of the simulations of that size)."""
        if robots not in self._sized:
            self._sized[robots] = replace(self.config, robots=robots)
        return self._sized[robots]

    def _upload_world(self) -> None:
        mod = self.mod
        s, r = self.max_sims, self.robot_slots
        poses = np.zeros((s, r, 3), np.float32)
        for n in np.unique(self._robots):  # each simulation's poses depend on its own scenario only
            idx = np.nonzero(self._robots == n)[0]
            poses[idx, :n] = initial_poses(self._world(int(n)), self._scen[idx], self.seed)
        mod.pose.from_numpy(poses)
        if self.robots_vary:
            counts = np.zeros(s, np.int32)
            counts[: self.n_sims] = self._robots
            mod.robots.from_numpy(counts)
        mod.disc.from_numpy(np.zeros((s, 2), np.float32))
        scen = np.zeros(s, np.uint32)
        scen[: self.n_sims] = self._scen
        mod.scenario.from_numpy(scen)
        mod.clear_world(self.n_sims, self.seed)
        mod.clear_controllers(self.n_sims, np.ones((s, r), np.int32))
        self._claim()

    def set_world(self, poses: np.ndarray, frisbee: np.ndarray) -> None:
        """Overwrite the poses [n_sims, robot_slots, 3] and frisbee centres [n_sims, 2] (tests,
        experiments)."""
        self._check_owner()
        full = self.mod.pose.to_numpy()
        full[: self.n_sims] = np.asarray(poses, np.float32).reshape(self.n_sims, self.robot_slots, 3)
        self.mod.pose.from_numpy(full)
        disc = self.mod.disc.to_numpy()
        disc[: self.n_sims] = np.asarray(frisbee, np.float32).reshape(self.n_sims, 2)
        self.mod.disc.from_numpy(disc)

    def load(self, trees: list[Node], tree_of_sim: np.ndarray) -> None:
        """Give robots their trees (FULL trees, prefix included); robots whose tree changed start clean."""
        if self._robot_trees.size == 0:
            raise BtlangError("call reset() before load()")
        trees = list(trees)
        if not 1 <= len(trees) <= self.max_trees:
            raise BtlangError(f"{len(trees)} trees; this simulator holds 1..{self.max_trees}")
        tos = np.asarray(tree_of_sim, dtype=np.int64)
        if tos.ndim == 1:
            tos = np.repeat(tos[:, None], self.robot_slots, axis=1)
        if tos.shape != (self.n_sims, self.robot_slots):
            raise BtlangError(
                f"tree_of_sim must have shape [{self.n_sims}] or "
                f"[{self.n_sims}, {self.robot_slots}], got {list(tos.shape)}"
            )
        if tos.min() < 0 or tos.max() >= len(trees):
            raise BtlangError("tree_of_sim names a tree index out of range")
        limit = self.config.limits.max_nodes
        for tree in trees:  # both backends hold the same trees (bytecode arrays have max_nodes rows)
            if node_count(tree) > limit:
                raise BtlangError(f"tree has {node_count(tree)} nodes; the simulator holds at most {limit} "
                                  "(Limits.max_nodes)")
        if self.backend == "specialised":
            distinct = list(dict.fromkeys(trees))
            _allow_deep_frontend(max(depth(t) for t in distinct))
            ctrl = specialised.controller_source(distinct)
            mod = _get_module(self._module_config, self.max_sims, len(distinct), self.count_ticks, ctrl,
                              self.robots_vary, self.arch)
            remap = np.array([distinct.index(t) for t in trees])
            if mod is not self.mod:  # a new module starts from the scenarios' initial world
                self.mod = mod
                self.tick = 0
                self._launches = 0
                self._upload_world()
                self._robot_trees = np.zeros((self.n_sims, self.robot_slots), np.int64)
            tos_dev = remap[tos]
        else:
            tos_dev = tos
            code = bytecode.flatten_population(
                trees, self.config.limits.max_nodes, self.config.limits.max_memory_nodes
            )
            self._upload_code(code)
        self._check_owner()
        ids = np.array([hash(t) for t in trees], np.int64)[tos]  # equal trees, equal hash (Node caches it)
        changed = np.zeros((self.max_sims, self.robot_slots), np.int32)
        changed[: self.n_sims] = ids != self._robot_trees
        self._robot_trees = ids
        full = np.zeros((self.max_sims, self.robot_slots), np.int32)
        full[: self.n_sims] = tos_dev
        self.mod.tree_of.from_numpy(full)
        self.mod.clear_controllers(self.n_sims, changed)
        self._trees = trees
        if self.arch != "cpu":  # only GPU launches are sized by it
            self._tree_nodes = max(node_count(t) for t in dict.fromkeys(trees))

    def _upload_code(self, code: bytecode.Bytecode) -> None:
        mod = self.mod
        t = code.code.shape[0]
        for name in ("code", "arg", "num", "slot"):
            src = getattr(code, name)
            full = np.zeros((self.max_trees,) + src.shape[1:], src.dtype)
            full[:t] = src
            getattr(mod, name).from_numpy(full)

    # -- running -----------------------------------------------------------------------------
    def run(self, ticks: int) -> EvalResult:
        """Advance every simulation by ``ticks`` control steps from the current state; the
        fitness of this stretch (sum_dx counted from its start)."""
        self._check_owner()
        self.mod.zero_sum_dx(self.n_sims)
        self._advance(int(ticks))
        self._check_advanced()
        return self._result(ticks)

    def run_logged(self, ticks: int, sim: int = 0) -> TrajectoryLog:
        """Advance every simulation by ``ticks`` control steps, tick by tick; the trajectory log of
        simulation ``sim`` (every pose, sensor reading and actuator output)."""
        self._check_owner()
        self.mod.zero_sum_dx(self.n_sims)
        return self._run_logged(int(ticks), sim)

    def run_recorded(self, ticks: int) -> Recording:
        """Advance every simulation by ``ticks`` control steps, tick by tick (the same kernels
        and results as ``run``), recording every simulation's poses, frisbee centre, wheel speeds
        and relocations: each field is read whole once per tick."""
        self._check_owner()
        self.mod.zero_sum_dx(self.n_sims)
        ticks = int(ticks)
        n, r = self.n_sims, self.robot_slots
        poses = np.zeros((n, ticks + 1, r, 3), np.float32)
        frisbee = np.zeros((n, ticks + 1, 2), np.float32)
        wheels = np.zeros((n, ticks, r, 2), np.float32)
        relocated = np.zeros((n, ticks), bool)
        self._record_world(poses, frisbee, 0)
        for t in range(ticks):
            self._advance(1)
            self._record_world(poses, frisbee, t + 1)
            wheels[:, t] = self.mod.wheels.to_numpy()[:n]
            relocated[:, t] = self.mod.relocated.to_numpy()[:n] > 0
        self._check_advanced()
        for a in (poses, frisbee, wheels, relocated):
            a.setflags(write=False)
        return Recording(self._result(ticks), poses, frisbee, wheels, relocated, self._robots.copy(),
                         self._scen.copy(), self.seed)

    def _record_world(self, poses: np.ndarray, frisbee: np.ndarray, row: int) -> None:
        """Every simulation's poses and frisbee centre now, as row ``row`` of the recording."""
        poses[:, row] = self.mod.pose.to_numpy()[: self.n_sims]
        frisbee[:, row] = self.mod.disc.to_numpy()[: self.n_sims]

    def ticks_per_launch(self) -> int:
        """Control steps per ``simulate`` launch: the whole run on the CPU; on a GPU as many as keep
        one thread's loop iterations within LOOP_BUDGET (and each launch short)."""
        bound = self.mod.loop_iterations_per_tick(self._tree_nodes, self.n_sims)
        return max(1, (LOOP_BUDGET - self.mod.launch_overhead(self.n_sims)) // bound)

    def _advance(self, ticks: int) -> None:
        """``ticks`` control steps in launches of ``ticks_per_launch`` (one on the CPU)."""
        per_launch = ticks if self.arch == "cpu" else self.ticks_per_launch()
        done = 0
        while done < ticks:
            step = min(per_launch, ticks - done)
            self.mod.simulate(self.n_sims, step, self.tick, self.seed, self.mod.CANARY)
            self.tick += step
            self._launches += 1
            done += step

    def _check_advanced(self) -> None:
        """Every simulation ran every control step asked for, and every launch ran to its end (a
        driver may end a kernel early: then its last loop, the canary, runs once at most)."""
        age = self.mod.age.to_numpy()[: self.n_sims]
        finished = self.mod.finished.to_numpy()[: self.n_sims]
        if not ((age == self.tick).all() and (finished == self.mod.CANARY * self._launches).all()):
            raise BtlangError(
                f"the {self.arch} backend ended a simulation kernel early (control step "
                f"{int(age.min())} of {self.tick}); its results would be wrong: use --arch cpu"
            )

    def _result(self, ticks: int) -> EvalResult:
        seconds = ticks * self.config.dt
        sum_dx = self.mod.sum_dx.to_numpy()[: self.n_sims].copy()
        return EvalResult(
            sum_dx=sum_dx, f_raw=raw_fitness(sum_dx, seconds, self.config.controller.v_max), seconds=seconds
        )

    def _run_logged(self, ticks: int, k: int) -> TrajectoryLog:
        mod = self.mod
        r = int(self._robots[k])
        poses = np.zeros((ticks + 1, r, 3), np.float32)
        frisbee = np.zeros((ticks + 1, 2), np.float32)
        sens = np.zeros((ticks, r, 4, 2), np.float32)
        prox = np.zeros((ticks, r, 8), np.float32)
        blue = np.zeros((ticks, r), np.int32)
        wheels = np.zeros((ticks, r, 2), np.float32)
        status = np.zeros((ticks, r), np.int8)
        acting = np.zeros((ticks, r), np.int16)
        relocated = np.zeros(ticks, bool)
        poses[0] = mod.pose.to_numpy()[k, :r]
        frisbee[0] = mod.disc.to_numpy()[k]
        for t in range(ticks):
            self._advance(1)
            poses[t + 1] = mod.pose.to_numpy()[k, :r]
            frisbee[t + 1] = mod.disc.to_numpy()[k]
            sens[t] = mod.sens.to_numpy()[k, :r]
            prox[t] = mod.prox.to_numpy()[k, :r]
            blue[t] = mod.blue.to_numpy()[k, :r]
            wheels[t] = mod.wheels.to_numpy()[k, :r]
            status[t] = mod.status.to_numpy()[k, :r]
            acting[t] = mod.acting.to_numpy()[k, :r]
            relocated[t] = mod.relocated.to_numpy()[k] > 0
        self._check_advanced()
        bits = np.stack([(blue & 1) != 0, (blue & 2) != 0, (blue & 4) != 0], axis=-1)
        meta = {
            "dt": self.config.dt,
            "seed": self.seed,
            "scenario": int(self._scen[k]),
            "profile": self.config.profile,
            "backend": self.backend,
            "sum_dx": float(mod.sum_dx.to_numpy()[k]),
            # the sizes the behaviour metrics need (btlang.analysis.metrics), as this world has them
            "robot_radius": self.config.robot.radius,
            "frisbee_radius": self.config.arena.frisbee_radius,
        }
        return TrajectoryLog(
            poses=poses,
            frisbee=frisbee,
            vblue=sens[:, :, 0],
            vup=sens[:, :, 1],
            vattr=sens[:, :, 2],
            vprox=sens[:, :, 3],
            prox=prox,
            blue=bits,
            wheels=wheels,
            status=status,
            acting=acting,
            relocated=relocated,
            meta=meta,
        )

    def evaluate(
        self, trees: list[Node], tree_of_sim: np.ndarray, scenarios: np.ndarray, seed: int,
        robots: int | np.ndarray | None = None,
    ) -> EvalResult:
        """Fresh scenarios (of ``robots`` robots, as ``reset``), these trees, ``config.seconds`` of
        simulated time."""
        self.reset(scenarios, seed, robots)
        self.load(trees, tree_of_sim)
        res = self.run(self.config.ticks)
        assert isinstance(res, EvalResult)
        return res

    # -- inspection ----------------------------------------------------------------------------
    def tick_counts(self) -> np.ndarray:
        """int64 [trees, max_nodes]: ticks per node since the counters were zeroed (count_ticks only)."""
        return self.mod.counts.to_numpy()[: len(self._trees)].astype(np.int64)

    def zero_counts(self) -> None:
        self.mod.zero_counts()


_SHARED: dict[tuple, Simulator] = {}


def shared(config: SimConfig, max_sims: int, **options: Any) -> Simulator:
    """This process's one ``Simulator(config, max_sims, **options)``, built on first use: for
    callers that run batch after batch on it (``runtime.api``, a study's chunks), each batch
    resetting and loading it again."""
    key = (config, capacity(max_sims), tuple(sorted(options.items())))
    if key not in _SHARED:
        _SHARED[key] = Simulator(config, max_sims, **options)
    return _SHARED[key]
