"""Resilience to perturbation (the paper's section 4.2.1, Figure 4a; docs/analysis.md).

The frisbee starts at (0, 0); each robot's pose (x, y, θ) is drawn from
N((0, 0, 0), diag(σx, σy, σθ)²) (the paper: σ = 0.2 m, 0.2 m, 1.5 rad), and a whole configuration
is drawn again while any robot overlaps another robot, the frisbee or a wall. Every valid
configuration is simulated for a short run (the paper: two robots, 8 s, 100 000 runs per tree)
and its fitness set against the mean starting distance of the robots from the frisbee's centre.

``study`` runs a whole study (every tree from the same starts) and returns a ``Study``: its
table (``rows``: per tree and distance bin) and its figure (``draw_study``), what ``btc perturb``
prints and draws and ``btlang.perturb`` returns.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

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
    chunk on a Ray worker (``btlang.evolution.ray_engine.map_chunks``), the same numbers either way."""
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
    from runtime.simulator import shared

    sim = shared(config, slots)
    k = len(poses)
    sim.reset(np.arange(first, first + k), seed)
    sim.load([tree], np.zeros(k, np.int64))
    sim.set_world(poses, np.zeros((k, 2)))
    return np.asarray(sim.run(config.ticks).f_raw, dtype=np.float64)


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


@dataclass(frozen=True, eq=False)
class Study:
    """A perturbation study: ``fitness[k]`` is f_raw of tree ``names[k]`` from each of ``starts``
    (the same starts for every tree), ``edges`` the distance bins of the table and figure."""

    names: tuple[str, ...]
    world: SimConfig
    starts: Starts
    fitness: tuple[np.ndarray, ...]
    edges: np.ndarray
    seed: int
    sigma: tuple[float, float, float]

    @property
    def rejected(self) -> int:
        """Configurations drawn and rejected (a robot overlapping another, the frisbee or a wall)."""
        return self.starts.drawn - len(self.starts.poses)

    @property
    def title(self) -> str:
        return (f"{self.world.robots} robots, {self.world.seconds:g} s, {len(self.starts.poses)} starts "
                f"({self.rejected} rejected), seed {self.seed}")

    def rows(self) -> list[dict[str, float | int | str]]:
        """``btc perturb``'s table: per tree and bin, the bin's range and the fitness statistics."""
        return [{"tree": name, **row} for name, f in zip(self.names, self.fitness, strict=True)
                for row in binned(self.starts.distance, f, self.edges)]


def study(trees: Sequence[tuple[str, Node]], world: SimConfig, sims: int, bins: int,
          sigma: tuple[float, float, float], seed: int, advance: Callable[[int], None] = lambda n: None,
          engine: str = "local", address: str | None = None) -> Study:
    """Every ``(name, tree)`` (a full tree, run as written) from the same ``sims`` starts drawn with
    ``sigma`` under ``seed``, binned in ``bins`` equal-width distance bins."""
    starts = draw_starts(world, sims, np.random.default_rng(seed), sigma)
    fitness = tuple(simulate_starts(tree, world, starts, seed, advance, engine, address) for _, tree in trees)
    return Study(tuple(name for name, _ in trees), world, starts, fitness, bin_edges(starts.distance, bins),
                 seed, sigma)


def draw_study(result: Study, path: str) -> None:
    """The paper's Figure 4a for ``result``: per distance bin, a violin of each tree's fitness."""
    from btlang.analysis.figures import COLOURS, new_figure, save_figure

    edges = result.edges
    width = (edges[1] - edges[0]) * 0.8 / len(result.names)
    centres = (edges[:-1] + edges[1:]) / 2
    index = np.clip(np.searchsorted(edges, result.starts.distance, side="right") - 1, 0, len(edges) - 2)
    with new_figure(width=8.0) as (fig, ax):
        for k, (name, fitness) in enumerate(zip(result.names, result.fitness, strict=True)):
            data = [fitness[index == b] for b in range(len(centres))]
            where = [c + (k - (len(result.names) - 1) / 2) * width for c in centres]
            keep = [i for i, d in enumerate(data) if len(d) > 1]
            if not keep:
                continue
            parts = ax.violinplot([data[i] for i in keep], positions=[where[i] for i in keep], widths=width,
                                  showextrema=True, showmedians=True)
            colour = COLOURS[k % len(COLOURS)]
            for body in parts["bodies"]:  # type: ignore[attr-defined]
                body.set_facecolor(colour)
                body.set_alpha(0.4)
            for line in ("cmins", "cmaxes", "cbars", "cmedians"):
                parts[line].set_color(colour)
            ax.plot([], [], color=colour, lw=6, alpha=0.5, label=name)
        ax.set_xlabel("mean starting distance of the robots from the frisbee (m)")
        ax.set_ylabel("fitness f (dimensionless)")
        ax.set_title(result.title)
        ax.legend(loc="upper right")
        save_figure(fig, path)
