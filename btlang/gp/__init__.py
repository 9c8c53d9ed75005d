"""Genetic programming over behaviour trees: generation, crossover, mutation.

The evolved part of a controller (no ``(sel avoiding ...)`` prefix) is bred with
operators typed by the node table (``btlang.nodes``); every operator takes an
explicit ``numpy.random.Generator`` and returns a new tree within the size limit.
See ``docs/gp.md``.
"""

from btlang.gp.config import DEFAULT_GP, EVOLVED_SIZE_GP, SIZE_LIMIT, GPConfig
from btlang.gp.generate import METHODS, ramped_half_and_half, random_tree, random_tree_of_size
from btlang.gp.keys import fresh_keys, graft
from btlang.gp.operators import crossover, mutate_params, mutate_point, mutate_subtree, pick_point
from btlang.gp.size import memfree
from btlang.gp.validate import check_tree

__all__ = [
    "DEFAULT_GP",
    "EVOLVED_SIZE_GP",
    "METHODS",
    "SIZE_LIMIT",
    "GPConfig",
    "check_tree",
    "crossover",
    "fresh_keys",
    "graft",
    "memfree",
    "mutate_params",
    "mutate_point",
    "mutate_subtree",
    "pick_point",
    "ramped_half_and_half",
    "random_tree",
    "random_tree_of_size",
]
