"""The paper's studies of a tree as functions (``btlang.perturb``, ``btlang.scale``; docs/api.md,
docs/analysis.md).

``btc perturb`` and ``btc scale`` without the terminal: the same simulations, tables and figures
(``btlang.analysis.perturb.study``, ``btlang.analysis.scaling``), so ``perturb(trees, sims=N,
seed=S)`` gives the numbers of ``btc perturb FILES --sims N --seed S`` and ``scale(tree,
runs=N)`` those of ``btc scale FILE --runs N``, table row for row.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from btlang.analysis.perturb import SIGMA, Study
from btlang.api import arguments as check
from btlang.ast import Node
from btlang.errors import UsageError
from runtime.config import MAX_ROBOTS, SimConfig

__all__ = ["Perturbation", "Scaling", "perturb", "scale"]

SIMS = 100_000  # the paper's runs per tree
SCALE_RUNS = 1000  # btc scale's runs per swarm size
MAX_BINS = 1000


@dataclass(frozen=True, eq=False)
class Perturbation:
    """What ``perturb`` returns. ``distance``: float64 [sims], each start's mean distance of the
    robots' centres from the frisbee's (m), the same starts for every tree; ``fitness[name]``:
    float64 [sims], f_raw of that tree from each start; ``edges``: the ``bins + 1`` bin edges (m);
    ``rejected``: configurations drawn and rejected as overlapping. ``table()``: ``btc perturb``'s
    rows (per tree and bin: range, runs, min, median, mean, max); ``figure(path)``: the paper's
    Figure 4a (.png or .svg). The arrays are read-only."""

    trees: Mapping[str, Node]
    config: SimConfig
    seed: int
    sigma: tuple[float, float, float]
    distance: np.ndarray
    fitness: Mapping[str, np.ndarray]
    edges: np.ndarray
    rejected: int
    _study: Study

    def table(self) -> list[dict[str, Any]]:
        """``btc perturb``'s rows, in its order (each tree's bins in turn)."""
        return self._study.rows()

    def figure(self, path: str | os.PathLike[str]) -> None:
        """Write the paper's Figure 4a (``btc perturb -o``) to ``path`` (.png or .svg)."""
        from btlang.analysis.perturb import draw_study

        where = check.figure_path(path)
        draw_study(self._study, where)

    def __repr__(self) -> str:
        means = ", ".join(f"{name} {float(np.mean(f)):+.4f}" for name, f in self.fitness.items())
        return (f"Perturbation({len(self.distance)} starts of {self.config.robots} robots x "
                f"{self.config.seconds:g} s, seed {self.seed}: mean fitness {means})")


def _named(trees: Any) -> dict[str, Node]:
    if isinstance(trees, Node):
        return {"tree": trees}
    if isinstance(trees, Mapping) and trees:
        named = {}
        for name, tree in trees.items():
            if not isinstance(name, str) or not name:
                raise UsageError(f"trees must be named by non-empty strings, got {name!r:.40}")
            named[name] = check.tree(f"trees[{name!r}]", tree)
        return named
    raise UsageError("trees must be a tree or a non-empty mapping of names to trees, "
                     f"got {type(trees).__name__}")


def _sigma(sigma: Any) -> tuple[float, float, float]:
    if (not isinstance(sigma, Sequence) or isinstance(sigma, str) or len(sigma) != 3
            or not all(type(v) in (int, float) and math.isfinite(v) and v >= 0 for v in sigma)):
        raise UsageError(f"sigma must be three finite numbers at least 0 (m, m, rad), got {sigma!r:.60}")
    return (float(sigma[0]), float(sigma[1]), float(sigma[2]))


def perturb(trees: Node | Mapping[str, Node], config: SimConfig | None = None, *, sims: int = SIMS,
            bins: int = 10, sigma: Sequence[float] = SIGMA, seed: int = 0, engine: str = "local",
            address: str | None = None) -> Perturbation:
    """The paper's perturbation study (section 4.2.1, Figure 4a), as ``btc perturb`` runs it: each
    robot's start drawn from N(0, diag(sigma)²) around the frisbee at the origin (x, y in m, θ in
    rad; configurations with overlaps drawn again), ``sims`` starts under ``seed``, every tree from
    the same starts, in ``config``'s world (default ``SimConfig(robots=2, seconds=8.0)``, the
    paper's two robots for 8 s); fitness against the mean starting distance in ``bins`` bins.

    ``trees``: one tree (named ``tree``), or a mapping of names to trees (run as given: an evolved
    tree needs its prefix). ``engine="ray"`` runs the simulations in chunks as Ray tasks (a local
    Ray, or the cluster at ``address``), with the same numbers. Raises ``UsageError`` for bad
    arguments and ``BtlangError`` for a world the simulator refuses or an unreachable ``address``."""
    from btlang.analysis.perturb import study

    named = _named(trees)
    world = SimConfig(robots=2, seconds=8.0) if config is None else check.instance(
        "config", config, SimConfig, "btlang.SimConfig(...)")
    check.whole("config.robots", world.robots, high=MAX_ROBOTS)
    check.whole("sims", sims)
    check.whole("bins", bins, high=MAX_BINS)
    check.seed("seed", seed)
    spread = _sigma(sigma)
    check.reachable_engine(engine, address)  # before any simulation
    result = study(list(named.items()), world, sims, bins, spread, seed, engine=engine, address=address)
    fitness = {name: _frozen(f) for name, f in zip(result.names, result.fitness, strict=True)}
    return Perturbation(named, world, seed, spread, _frozen(result.starts.distance), fitness,
                        _frozen(result.edges), result.rejected, result)


def _frozen(values: np.ndarray) -> np.ndarray:
    a: np.ndarray = np.array(values, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Scaling:
    """What ``scale`` returns. ``fitness[n]``: float64 [runs], f_raw of the tree in swarms of n
    robots on scenario ids 0..runs-1 (read-only); ``table()``: ``btc scale``'s rows (``robots``,
    ``mean``, ``std``, ``ci95``, ``linear``: the reference n·f(1) when size 1 ran, ``superlinear``:
    the mean above it); ``superlinear``: (2, m), the sizes from 2 up to the last of the first
    unbroken superlinear run, or None; ``figure(path)``: the paper's Figure 4b (.png or .svg)."""

    tree: Node
    config: SimConfig
    seed: int
    fitness: Mapping[int, np.ndarray]

    def table(self) -> list[dict[str, Any]]:
        from btlang.analysis.scaling import rows_of

        return rows_of(list(self.fitness), list(self.fitness.values()))

    @property
    def superlinear(self) -> tuple[int, int] | None:
        from btlang.analysis.scaling import superlinear_range

        return superlinear_range(self.table())

    def figure(self, path: str | os.PathLike[str]) -> None:
        """Write the paper's Figure 4b (``btc scale -o``) to ``path`` (.png or .svg)."""
        from btlang.analysis.scaling import draw_scaling

        where = check.figure_path(path)
        runs = len(next(iter(self.fitness.values())))
        title = f"{runs} runs per size, {self.config.seconds:g} s, seed {self.seed}"
        draw_scaling(self.table(), title, where)

    def __repr__(self) -> str:
        from btlang.analysis.scaling import summary

        return f"Scaling(sizes {list(self.fitness)}, seed {self.seed}: {summary(self.table())})"


def _sizes(sizes: Any) -> list[int]:
    if isinstance(sizes, (str, bytes)) or not isinstance(sizes, (Sequence, range)) or not sizes:
        raise UsageError(f"sizes must be a non-empty sequence of swarm sizes 1..{MAX_ROBOTS}, "
                         f"got {sizes!r:.40}")
    for n in sizes:
        if type(n) is not int or not 1 <= n <= MAX_ROBOTS:
            raise UsageError(f"sizes must be swarm sizes 1..{MAX_ROBOTS}, got {n!r:.40}")
    return sorted(set(sizes))


def scale(tree: Node, sizes: Sequence[int] | None = None, config: SimConfig | None = None, *,
          runs: int = SCALE_RUNS, seed: int = 0, engine: str = "local",
          address: str | None = None) -> Scaling:
    """The paper's scaling study (section 4.2.2, Figure 4b), as ``btc scale`` runs it: ``tree`` (run
    as given, prefix included) in swarms of each of ``sizes`` robots (default None: 1..16), ``runs``
    simulations each on scenario ids 0..runs-1 under ``seed``, in ``config``'s world (default
    ``SimConfig()``: 60 s, the fast physics; its ``robots`` is replaced by each size), every size in
    one compiled simulator. ``engine="ray"`` runs each size's simulations in chunks as Ray tasks
    (``address``: a cluster), with the same numbers. Raises ``UsageError`` for bad arguments and
    ``BtlangError`` for a world the simulator refuses or an unreachable ``address``."""
    from btlang.analysis.scaling import simulate_sizes

    check.tree("tree", tree)
    chosen = list(range(1, MAX_ROBOTS + 1)) if sizes is None else _sizes(sizes)
    world = check.world(config)
    check.whole("runs", runs, low=2)
    check.seed("seed", seed)
    check.reachable_engine(engine, address)  # before any simulation
    fitness = simulate_sizes(tree, chosen, runs, seed, world, engine=engine, address=address)
    return Scaling(tree, world, seed, {n: _frozen(f) for n, f in zip(chosen, fitness, strict=True)})
