"""Ranking and the modified tournament (spec section 5).

Ranking (elitism, "fittest", migration): by mean fitness, highest first; ties go to the
individual with more evaluations, then to the smaller id, so the order is deterministic.
The modified tournament draws ``size`` candidates (with replacement) and keeps the one
with the highest 95% lower-confidence fitness (half the fitness after one evaluation),
which puts selection pressure toward consistently fit, low-variance individuals; ties go
to the better-ranked candidate.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from btlang.evolution.individual import Individual


def rank_key(ind: Individual) -> tuple[float, int, int]:
    return (-ind.mean, -ind.n_evals, ind.id)


def ranked(population: Sequence[Individual]) -> list[Individual]:
    """A new list, fittest first."""
    return sorted(population, key=rank_key)


def tournament(rng: np.random.Generator, candidates: Sequence[Individual], size: int = 3,
               z: float = 1.96) -> Individual:
    """The modified tournament over ``candidates`` (assumed ranked, fittest first)."""
    picks = rng.integers(0, len(candidates), size=size)
    best = max((int(i) for i in picks), key=lambda i: (candidates[i].lower_confidence(z), -i))
    return candidates[best]
