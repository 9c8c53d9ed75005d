"""Random trees for the initial population and for new individuals (docs/evolution.md).

Koza's two methods, typed by the node table: ``full`` puts inner nodes on every
level above the depth limit and leaves on it; ``grow`` picks any kind until the
limit (the root is always inner, so a depth-d grow tree has depth 2..d).
``ramped_half_and_half`` ramps the depth limit over 2..max_depth, half full and
half grow. A tree above the size limit is regrown.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from btlang.ast import Node, node_count
from btlang.gp.config import DEFAULT_GP, EVOLVED_SIZE_GP, SIZE_LIMIT, GPConfig
from btlang.gp.keys import fresh_keys
from btlang.gp.primitives import (
    assemble,
    choice,
    inner_kinds,
    leaf_kinds,
    n_children,
    random_node,
    random_params,
)

METHODS = ("full", "grow")


@lru_cache(maxsize=64)
def _grow_leaf_prob(config: GPConfig) -> float:
    if config.grow_leaf_prob is not None:
        return config.grow_leaf_prob
    n_leaf, n_inner = len(leaf_kinds(config)), len(inner_kinds(config))
    return n_leaf / (n_leaf + n_inner)


def _build(rng: np.random.Generator, depth_left: int, method: str, is_root: bool, config: GPConfig) -> Node:
    leaves, inner = leaf_kinds(config), inner_kinds(config)
    if depth_left <= 1 or not inner:
        return random_node(rng, choice(rng, leaves), (), config)
    if method == "grow" and not is_root and rng.random() < _grow_leaf_prob(config):
        return random_node(rng, choice(rng, leaves), (), config)
    kind = choice(rng, inner)
    k = n_children(rng, kind, config)
    params = random_params(rng, kind, config)  # drawn before the subtrees, in preorder
    kids = [_build(rng, depth_left - 1, method, False, config) for _ in range(k)]
    return assemble(kind, params, kids)


def random_tree(
    rng: np.random.Generator,
    max_depth: int,
    method: str = "grow",
    size_limit: int = SIZE_LIMIT,
    config: GPConfig = DEFAULT_GP,
) -> Node:
    """A random typed tree of depth at most ``max_depth`` (exactly, for "full"),
    with at most ``size_limit`` nodes, keys assigned. Regrown up to
    ``config.max_tries`` times when too big, then a smaller depth is tried."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, not {method!r}")
    if max_depth < 1:
        raise ValueError(f"max_depth must be at least 1, not {max_depth}")
    for depth_limit in range(max_depth, 0, -1):
        for _ in range(config.max_tries):
            tree = _build(rng, depth_limit, method, True, config)
            if node_count(tree) <= size_limit:
                return fresh_keys(tree)
    return fresh_keys(_build(rng, 1, method, True, config))


def ramp_depths(max_depth: int, config: GPConfig = DEFAULT_GP) -> tuple[int, ...]:
    lo = min(config.min_depth, max_depth)
    return tuple(range(lo, max_depth + 1))


def ramped_half_and_half(
    rng: np.random.Generator,
    n: int,
    max_depth: int = DEFAULT_GP.max_depth,
    size_limit: int = SIZE_LIMIT,
    config: GPConfig = DEFAULT_GP,
) -> list[Node]:
    """``n`` trees: individual i has depth limit ``depths[(i // 2) % len(depths)]``
    and method full (even i) or grow (odd i), so every (depth, method) pair
    appears once ``n >= 2 * len(depths)``."""
    depths = ramp_depths(max_depth, config)
    return [
        random_tree(rng, depths[(i // 2) % len(depths)], METHODS[i % 2], size_limit, config)
        for i in range(n)
    ]


def random_tree_of_size(
    rng: np.random.Generator,
    target: int,
    tolerance: int = 5,
    config: GPConfig = EVOLVED_SIZE_GP,
) -> Node:
    """A "grow" tree with ``target +- tolerance`` nodes (redrawn until it fits): the
    evolved-size trees of benchmarks and examples. Depth-6 Koza trees are much
    smaller (about 5 nodes for grow), so the default config has a deeper limit
    (``config.max_depth`` 10) and a lower leaf probability (0.2)."""
    limit = max(config.size_limit, target + tolerance)
    while True:
        tree = random_tree(rng, config.max_depth, "grow", limit, config)
        if abs(node_count(tree) - target) <= tolerance:
            return tree
