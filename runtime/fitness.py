"""Fitness of a simulated run (docs/runtime.md).

f_raw = -sum_dx / (t_sim * v_max): the frisbee's x progress toward -x, relative
to one robot driving flat out. f_evo derates trees that use more than half the
per-tree program memory (a budget of ``memory_budget_nodes`` evolved nodes,
prefix excluded) and penalises runs where the frisbee never moved.
"""

from __future__ import annotations

from typing import overload

import numpy as np

from btlang.config import DEFAULT_CONTROLLER


@overload
def raw_fitness(sum_dx: float, t_sim: float, v_max: float = ...) -> float: ...
@overload
def raw_fitness(sum_dx: np.ndarray, t_sim: float, v_max: float = ...) -> np.ndarray: ...
def raw_fitness(
    sum_dx: float | np.ndarray, t_sim: float, v_max: float = DEFAULT_CONTROLLER.v_max
) -> float | np.ndarray:
    """f_raw = -sum_dx / (t_sim * v_max); float or ndarray like ``sum_dx``."""
    if np.ndim(sum_dx) == 0:
        return -float(sum_dx) / (t_sim * v_max) + 0.0  # + 0.0: no negative zero
    return -np.asarray(sum_dx, dtype=np.float64) / (t_sim * v_max) + 0.0


def evo_fitness(
    f_raw: float | np.ndarray, sum_dx: float | np.ndarray, evolved_node_count: int | np.ndarray,
    budget: int = DEFAULT_CONTROLLER.memory_budget_nodes,
) -> float | np.ndarray:
    """f_evo = r_derate * (f_raw - k_penalty).

    k_penalty = 1 where sum_dx == 0; r_memfree = 1 - evolved_node_count / budget;
    r_derate = 2 * r_memfree if r_memfree < 0.5 else 1. Arguments broadcast.
    """
    scalar = np.ndim(f_raw) == 0 and np.ndim(sum_dx) == 0 and np.ndim(evolved_node_count) == 0
    f = np.asarray(f_raw, dtype=np.float64)
    dx = np.asarray(sum_dx, dtype=np.float64)
    n = np.asarray(evolved_node_count, dtype=np.float64)
    k_penalty = np.where(dx == 0.0, 1.0, 0.0)
    r_memfree = 1.0 - n / budget
    r_derate = np.where(r_memfree < 0.5, 2.0 * r_memfree, 1.0)
    out = r_derate * (f - k_penalty)
    return float(out) if scalar else out
