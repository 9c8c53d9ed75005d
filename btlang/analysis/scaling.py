"""Performance scaling with swarm size (the paper's section 4.2.2, Figure 4b; docs/analysis.md).

The tree runs in swarms of n robots for every n asked (the paper: 1..16), ``runs`` simulations
each on the same scenario ids and seed; fitness is the mean f_raw with its 95% interval. With no
cooperation a swarm of n would at best reach the linear reference n·f(1); a size where the mean
exceeds it (``superlinear``) is evidence of emergent cooperation. The paper: superlinear up to
n = 7, a plateau near f = 0.3 beyond.

Every size runs in one compiled simulator, built for the largest swarm the limits allow with the
swarm size a run-time value (``runtime.api.simulate``'s ``robot_slots``): one compile for the whole
study (and every later one), and the same results as a simulator built for each size.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from btlang.ast import Node
from btlang.stats import mean_ci95
from runtime.config import MAX_ROBOTS, SimConfig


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
          advance: Callable[[int], None] = lambda n: None) -> list[dict[str, float | int | bool | None]]:
    """One row per size: n, mean, std, ci95, the linear reference n·f(1) (when size 1 is measured)
    and whether the mean is above it (superlinear; the intervals say how sure that is)."""
    from dataclasses import replace

    from runtime import api

    rows: list[dict[str, float | int | bool | None]] = []
    single: float | None = None
    for n in sizes:
        res = api.simulate(tree, replace(world, robots=n), sims=runs, seed=seed,
                           robot_slots=world.limits.max_robots)
        f = np.asarray(res.f_raw, np.float64)
        mean, std, ci = mean_ci95(f)
        if n == 1:
            single = mean
        linear = None if single is None else n * single
        above = None if linear is None or n == 1 else bool(mean > linear)
        rows.append({"robots": n, "mean": mean, "std": std, "ci95": ci, "linear": linear,
                     "superlinear": above})
        advance(1)
    return rows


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
