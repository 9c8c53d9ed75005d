"""Ranking, the modified tournament and "the fittest" (docs/evolution.md).

Ranking (elitism, "fittest", migration): by mean fitness, highest first; ties go to the
individual with more evaluations, then to the smaller id, so the order is deterministic
(``ranked(pop, by="lcb")``: by the tournament's lower bound instead, ``EAConfig.rank``).
The modified tournament draws ``size`` candidates (with replacement) and keeps the one
with the highest 95% lower-confidence fitness (half the fitness after one evaluation),
which puts selection pressure toward consistently fit, low-variance individuals; ties go
to the better-ranked candidate. ``fittest`` picks an island's fittest for the broadcast, the
real swarm and the champion (``EAConfig.fittest_min_evals``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from btlang.evolution.individual import Individual


def rank_key(ind: Individual) -> tuple[float, int, int]:
    return (-ind.mean, -ind.n_evals, ind.id)


def lcb_rank_key(ind: Individual, z: float = 1.96) -> tuple[float, float, int, int]:
    return (-ind.lower_confidence(z), -ind.mean, -ind.n_evals, ind.id)


def ranked(population: Sequence[Individual], by: str = "mean", z: float = 1.96) -> list[Individual]:
    """A new list, fittest first: by mean fitness (the paper's), or with ``by="lcb"`` by the
    tournament's lower-confidence fitness (a single evaluation counts half), so a lucky
    newcomer ranks below a steady individual of the same mean."""
    if by == "lcb":
        return sorted(population, key=lambda ind: lcb_rank_key(ind, z))
    return sorted(population, key=rank_key)


def tournament(rng: np.random.Generator, candidates: Sequence[Individual], size: int = 3,
               z: float = 1.96) -> Individual:
    """The modified tournament over ``candidates`` (assumed ranked, fittest first)."""
    picks = rng.integers(0, len(candidates), size=size)
    best = max((int(i) for i in picks), key=lambda i: (candidates[i].lower_confidence(z), -i))
    return candidates[best]


def fittest(population: Sequence[Individual], min_evals: int = 1, z: float = 1.96) -> Individual:
    """"The fittest" of a ranked population: with ``min_evals`` 1 the first (by mean, the paper's);
    else the highest ``z`` lower-confidence fitness among individuals with at least ``min_evals``
    evaluations (ties: the better ranked), or the first when none has that many."""
    if min_evals > 1:
        seasoned = [(i, ind) for i, ind in enumerate(population) if ind.n_evals >= min_evals]
        if seasoned:
            return max(seasoned, key=lambda p: (p[1].lower_confidence(z), -p[0]))[1]
    return population[0]


def overall_fittest(individuals: Sequence[Individual], min_evals: int = 1) -> Individual | None:
    """A run's result (``btc evolve`` and ``btc island``): the highest 95% lower-confidence
    fitness among evaluated individuals with at least ``min_evals`` evaluations (all evaluated
    ones when none has that many); ties: the higher mean, then the smaller id. None if none
    was evaluated."""
    evaluated = [ind for ind in individuals if ind.n_evals > 0]
    seasoned = [ind for ind in evaluated if ind.n_evals >= min_evals]
    if not evaluated:
        return None
    return max(seasoned or evaluated, key=lambda i: (i.lcb95, i.mean, -i.id))
