"""Performance scaling with swarm size (the paper's section 4.2.2, Figure 4b; docs/analysis.md).

The tree runs in swarms of n robots for every n asked (the paper: 1..16), ``runs`` simulations
each on the same scenario ids and seed; fitness is the mean f_raw with its 95% interval. With no
cooperation a swarm of n would at best reach the linear reference n·f(1); a size where the mean
exceeds it (``superlinear``) is evidence of emergent cooperation. The paper: superlinear up to
n = 7, a plateau near f = 0.3 beyond.

Every size runs in one compiled simulator, built for the largest swarm the limits allow with the
swarm size a run-time value (``runtime.api.simulate``'s ``robot_slots``): one compile for the whole
study (and every later one), and the same results as a simulator built for each size. On Ray
(``engine="ray"``) each size's runs are split into chunks of scenario ids, one Ray call each; a
simulation's randomness is keyed by (seed, scenario id, robot, tick), not by its batch, so the
chunks put back in order are the local study's f_raw, and its rows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from btlang.ast import Node
from btlang.stats import mean_ci95
from runtime.config import MAX_ROBOTS, SimConfig

RAY_CHUNK = 256  # simulations per chunk on Ray (btc scale --engine ray)


def parse_sizes(text: str) -> list[int]:
    """``1-16``, ``1,2,4,8`` or a mix (``1-4,8,16``) as sorted distinct sizes; ValueError if bad."""
    sizes: set[int] = set()
    for part in text.split(","):
        lo, sep, hi = part.strip().partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise ValueError(f"{part.strip()!r} is not a size or a range such as 1-16") from None
        if not (1 <= a <= MAX_ROBOTS and 1 <= b <= MAX_ROBOTS):
            raise ValueError(f"sizes must lie in 1..{MAX_ROBOTS}")
        if a > b:
            raise ValueError(f"{part.strip()!r} runs backwards")
        sizes.update(range(a, b + 1))
    if not sizes or min(sizes) < 1 or max(sizes) > MAX_ROBOTS:
        raise ValueError(f"sizes must lie in 1..{MAX_ROBOTS}")
    return sorted(sizes)


def scale(tree: Node, sizes: list[int], runs: int, seed: int, world: SimConfig,
          advance: Callable[[int], None] = lambda n: None, engine: str = "local",
          address: str | None = None) -> list[dict[str, float | int | bool | None]]:
    """One row per size: n, mean, std, ci95, the linear reference n·f(1) (when size 1 is measured)
    and whether the mean is above it (superlinear; the intervals say how sure that is). With
    ``engine="ray"`` each size's runs go in chunks of scenario ids to Ray workers (a local Ray, or
    the cluster at ``address``): the same rows. ``advance(1)`` as each size is done."""
    return rows_of(sizes, simulate_sizes(tree, sizes, runs, seed, world, advance, engine, address))


def simulate_sizes(tree: Node, sizes: list[int], runs: int, seed: int, world: SimConfig,
                   advance: Callable[[int], None] = lambda n: None, engine: str = "local",
                   address: str | None = None) -> list[np.ndarray]:
    """f_raw of every size's ``runs`` simulations (scenario ids 0..runs-1), in ``sizes``' order."""
    if engine == "ray":
        return _on_ray(tree, sizes, runs, seed, world, advance, address)
    return _here(tree, sizes, runs, seed, world, advance)


def rows_of(sizes: list[int], fitness: list[np.ndarray]) -> list[dict[str, float | int | bool | None]]:
    """``scale``'s rows from each size's f_raw."""
    rows: list[dict[str, float | int | bool | None]] = []
    single: float | None = None
    for n, f in zip(sizes, fitness, strict=True):
        mean, std, ci = mean_ci95(f)
        if n == 1:
            single = mean
        linear = None if single is None else n * single
        above = None if linear is None or n == 1 else bool(mean > linear)
        rows.append({"robots": n, "mean": mean, "std": std, "ci95": ci, "linear": linear,
                     "superlinear": above})
    return rows


def summary(rows: list[dict[str, float | int | bool | None]]) -> str:
    """One line: where scaling is superlinear, if anywhere."""
    span = superlinear_range(rows)
    if span:
        return f"superlinear for n = {span[0]}..{span[1]}"
    return "superlinear at no size from 2 up" if any(r["robots"] == 1 for r in rows) else \
        "no linear reference (size 1 not run)"


def draw_scaling(rows: list[dict[str, Any]], title: str, path: str) -> None:
    """The paper's Figure 4b: mean fitness by swarm size with 95% intervals, the linear reference
    n·f(1) and the superlinear range shaded."""
    from btlang.analysis.figures import COLOURS, new_figure, save_figure

    span = superlinear_range(rows)
    with new_figure() as (fig, ax):
        n = [r["robots"] for r in rows]
        ax.errorbar(n, [r["mean"] for r in rows], yerr=[r["ci95"] or 0.0 for r in rows], fmt="o-",
                    color=COLOURS[0], capsize=3, label="mean fitness, 95% interval")
        linear = [(r["robots"], r["linear"]) for r in rows if r["linear"] is not None]
        if linear:
            ax.plot(*zip(*linear, strict=True), "--", color="0.4", label="linear reference n·f(1)")
        if span is not None:
            ax.axvspan(span[0] - 0.5, span[1] + 0.5, color=COLOURS[2], alpha=0.12,
                       label=f"superlinear, n = {span[0]}..{span[1]}")
        ax.set_xlabel("swarm size n (robots)")
        ax.set_ylabel("fitness f (dimensionless)")
        ax.set_xticks(n)
        ax.set_title(title)
        ax.legend(loc="upper left")
        save_figure(fig, path)


def _here(tree: Node, sizes: list[int], runs: int, seed: int, world: SimConfig,
          advance: Callable[[int], None]) -> list[np.ndarray]:
    """f_raw of every size's runs, in this process (one compiled simulator for every size)."""
    from runtime import api

    out = []
    for n in sizes:
        res = api.simulate(tree, replace(world, robots=n), sims=runs, seed=seed,
                           robot_slots=world.limits.max_robots)
        out.append(np.asarray(res.f_raw, np.float64))
        advance(1)
    return out


def _on_ray(tree: Node, sizes: list[int], runs: int, seed: int, world: SimConfig,
            advance: Callable[[int], None], address: str | None) -> list[np.ndarray]:
    """f_raw of every size's runs, each size's scenario ids 0..runs-1 in chunks of ``RAY_CHUNK``,
    every chunk on a Ray worker (``btlang.evolution.ray_engine.map_chunks``), put back in order."""
    from btlang.evolution.ray_engine import map_chunks

    slots = min(runs, RAY_CHUNK)
    chunks = [(tree, world, n, lo, min(runs, lo + RAY_CHUNK) - lo, seed, slots)
              for n in sizes for lo in range(0, runs, RAY_CHUNK)]
    left = {n: -(-runs // RAY_CHUNK) for n in sizes}  # chunks still out, per size

    def done(i: int) -> None:
        n = chunks[i][2]
        left[n] -= 1
        if not left[n]:
            advance(1)

    parts = map_chunks(simulate_chunk, chunks, address, done)
    per = len(parts) // len(sizes)
    return [np.concatenate(parts[k * per:(k + 1) * per]) for k in range(len(sizes))]


def simulate_chunk(tree: Node, world: SimConfig, robots: int, first: int, count: int, seed: int,
                   slots: int) -> np.ndarray:
    """f_raw of ``tree`` in swarms of ``robots`` on scenario ids first..first+count-1, in a
    simulator of at least ``slots`` simulations built for every swarm size up to ``world``'s limit
    (one per process and configuration, compiled once): what ``runtime.api.simulate(...,
    robot_slots=)`` gives those scenarios."""
    from runtime.api import batch_simulator

    # runtime.api.simulate's own simulator, so a worker finds the local study's compiled module
    # in Taichi's offline cache
    sim = batch_simulator(world, slots, robot_slots=world.limits.max_robots)
    ids = np.arange(first, first + count)
    res = sim.evaluate([tree], np.zeros(count, np.int64), ids, seed, robots=robots)
    return np.asarray(res.f_raw, np.float64)


def superlinear_range(rows: list[dict[str, float | int | bool | None]]) -> tuple[int, int] | None:
    """(2, m): the sizes from 2 up to the last size m of the first unbroken run of superlinear
    sizes starting at 2, or None when size 2 is not superlinear (or size 1 was not measured)."""
    top = None
    for r in rows:
        n = r["robots"]
        if n == 1:
            continue
        if not r["superlinear"] or n != (top or 1) + 1:
            break
        top = int(n)  # type: ignore[arg-type]
    return None if top is None else (2, top)
