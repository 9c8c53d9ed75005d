"""The paper's perturbation study as a function (``btlang.perturb``; docs/api.md, docs/analysis.md).

``btc perturb`` without the terminal: the same starts, simulations, bins and figure
(``btlang.analysis.perturb.study``), so ``perturb(trees, sims=N, seed=S)`` gives the numbers of
``btc perturb FILES --sims N --seed S`` and its table row for row.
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

__all__ = ["Perturbation", "perturb"]

SIMS = 100_000  # the paper's runs per tree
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
        from btlang.analysis.figures import figure_format
        from btlang.analysis.perturb import draw_study

        where = check.path("path", path)
        figure_format(where)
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
    check.whole("seed", seed, low=0, high=2**32 - 1)
    spread = _sigma(sigma)
    check.engine(engine, address)
    if address is not None:
        from btlang.evolution.ray_engine import check_address

        check_address(address)
    result = study(list(named.items()), world, sims, bins, spread, seed, engine=engine, address=address)
    fitness = {name: _frozen(f) for name, f in zip(result.names, result.fitness, strict=True)}
    return Perturbation(named, world, seed, spread, _frozen(result.starts.distance), fitness,
                        _frozen(result.edges), result.rejected, result)


def _frozen(values: np.ndarray) -> np.ndarray:
    a: np.ndarray = np.array(values, dtype=np.float64)
    a.setflags(write=False)
    return a
