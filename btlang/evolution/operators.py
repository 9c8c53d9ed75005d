"""The variation operators an island uses, bundled so a test can inject its own.

``gp_operators(config)`` binds the typed genetic operators of ``btlang.gp`` to the EA's
settings: the initial population (ramped half-and-half), a new random tree (one ramped
half-and-half draw: depth 2..init_depth, grow or full, within the size limit), subtree
crossover, parameter mutation and point mutation (``p`` is their per-parameter and
per-node probability), subtree mutation (applied to a replacement with probability
``p_mutsubtree`` by the island), and re-keying of duplicated randomness keys. Every
function takes the island's ``numpy.random.Generator`` first.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from btlang.ast import Node
from btlang.evolution.config import EAConfig

Rng = np.random.Generator


@dataclass(frozen=True)
class Operators:
    init: Callable[[Rng, int], list[Node]]
    random: Callable[[Rng], Node]
    crossover: Callable[[Rng, Node, Node], Node]
    mutparam: Callable[[Rng, Node], Node]
    mutpoint: Callable[[Rng, Node], Node]
    mutsubtree: Callable[[Rng, Node], Node]
    fresh_keys: Callable[[Node], Node]


def gp_operators(config: EAConfig) -> Operators:
    from btlang import gp

    limit = config.size_limit

    def init(rng: Rng, n: int) -> list[Node]:
        return list(gp.ramped_half_and_half(rng, n, max_depth=config.init_depth, size_limit=limit))

    def random(rng: Rng) -> Node:
        depth = int(rng.integers(2, config.init_depth + 1))
        method = "grow" if rng.random() < 0.5 else "full"
        return gp.random_tree(rng, depth, method, size_limit=limit)

    return Operators(
        init=init,
        random=random,
        crossover=lambda rng, a, b: gp.crossover(rng, a, b, size_limit=limit),
        mutparam=lambda rng, t: gp.mutate_params(rng, t, p=config.p_mutparam),
        mutpoint=lambda rng, t: gp.mutate_point(rng, t, p=config.p_mutpoint),
        mutsubtree=lambda rng, t: gp.mutate_subtree(rng, t, max_depth=config.subtree_depth, size_limit=limit),
        fresh_keys=gp.fresh_keys,
    )
