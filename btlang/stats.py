"""Small statistics helpers (no scipy): the 95% confidence half-width of a mean.

``t975(df)`` is Student's t quantile at 0.975: exact (to 4 decimals) from a table for
df = 1..30; for df > 30 the Cornish-Fisher expansion of the t quantile about the normal
quantile z = 1.959964 (three terms; error below 1e-4 at df = 31, smaller beyond), which
tends to z as df grows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Z975 = 1.959963984540054
T975_TABLE = (  # df = 1 .. 30
    12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281,
    2.2010, 2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860,
    2.0796, 2.0739, 2.0687, 2.0639, 2.0595, 2.0555, 2.0518, 2.0484, 2.0452, 2.0423,
)


def t975(df: int) -> float:
    """Student's t quantile 0.975 with ``df`` degrees of freedom (df >= 1)."""
    if df < 1:
        raise ValueError(f"t975 needs df >= 1, got {df}")
    if df <= len(T975_TABLE):
        return T975_TABLE[df - 1]
    z = Z975
    g1 = (z**3 + z) / 4
    g2 = (5 * z**5 + 16 * z**3 + 3 * z) / 96
    g3 = (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / 384
    return z + g1 / df + g2 / df**2 + g3 / df**3


def mean_ci95(values: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """(mean, sample std (ddof 1), 95% half-width t975(n-1)*std/sqrt(n)) of ``values``;
    std and half-width are NaN for fewer than two values."""
    x = np.asarray(values, dtype=np.float64).reshape(-1)
    n = len(x)
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(np.mean(x))
    if n < 2:
        return mean, float("nan"), float("nan")
    std = float(np.std(x, ddof=1))
    return mean, std, t975(n - 1) * std / math.sqrt(n)
