"""Resilience to perturbation (the paper's section 4.2.1, Figure 4a; docs/analysis.md).

The frisbee starts at (0, 0); each robot's pose (x, y, θ) is drawn from
N((0, 0, 0), diag(σx, σy, σθ)²) (the paper: σ = 0.2 m, 0.2 m, 1.5 rad), and a whole configuration
is drawn again while any robot overlaps another robot, the frisbee or a wall. Every valid
configuration is simulated for a short run (the paper: two robots, 8 s, 100 000 runs per tree)
and its fitness set against the mean starting distance of the robots from the frisbee's centre.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from btlang.ast import Node
from btlang.errors import BtlangError
from runtime.config import SimConfig

SIGMA = (0.2, 0.2, 1.5)  # m, m, rad: the paper's spread of starting poses
MAX_DRAW_ROUNDS = 1000  # rounds of drawing before a study with too few valid starts gives up
BATCH = 16384  # simulations per launch (memory stays bounded whatever --sims asks for)


@dataclass(frozen=True)
class Starts:
    poses: np.ndarray  # float64 [n, R, 3]
    distance: np.ndarray  # float64 [n]: mean distance of the robots' centres from the frisbee's (m)
    drawn: int  # configurations examined in order until n were valid (n of them valid, the rest rejected)


def valid(poses: np.ndarray, config: SimConfig) -> np.ndarray:
    """bool [n]: no robot overlaps another robot, the frisbee at the origin, or a wall."""
    r, big_r = config.robot.radius, config.arena.frisbee_radius
    xy = poses[..., :2]
    inside = ((np.abs(xy[..., 0]) <= config.arena.half_x - r) &
              (np.abs(xy[..., 1]) <= config.arena.half_y - r)).all(axis=1)
    clear_of_frisbee = (np.hypot(xy[..., 0], xy[..., 1]) >= r + big_r).all(axis=1)
    gaps = np.linalg.norm(xy[:, :, None, :] - xy[:, None, :, :], axis=-1)
    robots = poses.shape[1]
    gaps[:, np.arange(robots), np.arange(robots)] = np.inf
    clear_of_each_other = (gaps >= 2 * r).all(axis=(1, 2))
    return inside & clear_of_frisbee & clear_of_each_other


def draw_starts(config: SimConfig, n: int, rng: np.random.Generator,
                sigma: tuple[float, float, float] = SIGMA) -> Starts:
    """``n`` valid starting configurations of ``config.robots`` robots (rejection sampling)."""
    out: list[np.ndarray] = []
    have = drawn = 0
    for _ in range(MAX_DRAW_ROUNDS):
        want = max(2 * (n - have), 64)
        poses = rng.normal(0.0, 1.0, size=(want, config.robots, 3)) * np.asarray(sigma)
        good = np.flatnonzero(valid(poses, config))[: n - have]
        # configurations examined in order up to the last one taken (the rest are never looked at)
        drawn += int(good[-1]) + 1 if have + len(good) == n else want
        out.append(poses[good])
        have += len(good)
        if have == n:
            break
    if have < n:
        raise BtlangError(f"only {have} of {n} starting configurations are valid after {drawn} draws: "
                          f"{config.robots} robots do not fit around the frisbee with spread {sigma}")
    poses = np.concatenate(out)
    distance = np.hypot(poses[..., 0], poses[..., 1]).mean(axis=1)
    return Starts(poses, distance, drawn)


def simulate_starts(tree: Node, config: SimConfig, starts: Starts, seed: int,
                    advance: Callable[[int], None] = lambda n: None, engine: str = "local",
                    address: str | None = None) -> np.ndarray:
    """f_raw of ``tree`` (a full tree, prefix included) from every start, frisbee at (0, 0), in
    chunks of ``BATCH`` simulations (scenario ids lo..hi-1): here, or with ``engine="ray"`` each
    chunk a Ray task (``btlang.evolution.ray_engine.map_chunks``), the same numbers either way."""
    n = len(starts.poses)
    chunks = [(tree, config, starts.poses[lo:min(lo + BATCH, n)], lo, seed, min(n, BATCH))
              for lo in range(0, n, BATCH)]
    if engine == "ray":
        from btlang.evolution.ray_engine import map_chunks

        parts = map_chunks(simulate_chunk, chunks, address, lambda i: advance(len(chunks[i][2])))
        return np.concatenate(parts)
    f = np.empty(n)
    for chunk in chunks:
        lo, size = chunk[3], len(chunk[2])
        f[lo:lo + size] = simulate_chunk(*chunk)
        advance(size)
    return f


def simulate_chunk(tree: Node, config: SimConfig, poses: np.ndarray, first: int, seed: int,
                   slots: int) -> np.ndarray:
    """f_raw of ``tree`` from each of ``poses`` (scenario ids first, first+1, ...), in a simulator
    of ``slots`` simulations (one per process and configuration, compiled once)."""
    sim = _simulator(config, slots)
    k = len(poses)
    sim.reset(np.arange(first, first + k), seed)
    sim.load([tree], np.zeros(k, np.int64))
    sim.set_world(poses, np.zeros((k, 2)))
    return np.asarray(sim.run(config.ticks).f_raw, dtype=np.float64)


_SIMULATORS: dict[tuple[SimConfig, int], Any] = {}


def _simulator(config: SimConfig, slots: int) -> Any:
    from runtime.simulator import Simulator

    sim = _SIMULATORS.get((config, slots))
    if sim is None:
        sim = _SIMULATORS[(config, slots)] = Simulator(config, max_sims=slots)
    return sim


def bin_edges(distance: np.ndarray, bins: int) -> np.ndarray:
    """``bins`` equal-width bins over the observed distances."""
    lo, hi = float(distance.min()), float(distance.max())
    if hi <= lo:
        hi = lo + 1e-9
    return np.linspace(lo, hi, bins + 1)


def binned(distance: np.ndarray, fitness: np.ndarray, edges: np.ndarray) -> list[dict[str, float | int]]:
    """Per bin: its range and centre (m), and the count, min, median, mean and max of fitness."""
    index = np.clip(np.searchsorted(edges, distance, side="right") - 1, 0, len(edges) - 2)
    rows: list[dict[str, float | int]] = []
    for b in range(len(edges) - 1):
        f = fitness[index == b]
        stats = {"min": float(f.min()), "median": float(np.median(f)), "mean": float(f.mean()),
                 "max": float(f.max())} if len(f) else dict.fromkeys(("min", "median", "mean", "max"),
                                                                      float("nan"))
        rows.append({"bin": b + 1, "from_m": float(edges[b]), "to_m": float(edges[b + 1]),
                     "centre_m": float((edges[b] + edges[b + 1]) / 2), "runs": int(len(f)), **stats})
    return rows
