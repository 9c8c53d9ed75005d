"""Defaults of the genetic operators (docs/evolution.md): one place for every number.

The generation ranges of the parameters come from the node table
(``btlang.nodes.GENERATE_RANGES``) and the size limit from the controller's
memory budget (``btlang.config.ControllerConfig.memory_budget_nodes``); the rest
is here. Pass ``GPConfig(...)`` with other values to any operator.
"""

from __future__ import annotations

from dataclasses import dataclass

from btlang.config import DEFAULT_CONTROLLER

SIZE_LIMIT = DEFAULT_CONTROLLER.memory_budget_nodes  # nodes of the evolved part, prefix excluded


@dataclass(frozen=True)
class GPConfig:
    # Ramped half-and-half (Koza): depths min_depth..max_depth, half "full", half "grow".
    # Depth counts nodes on the longest root-to-leaf path (a leaf has depth 1, as
    # ``btlang.ast.depth``), so depth 2 is a root with leaf children.
    min_depth: int = 2
    max_depth: int = 6
    # Children of a generated variadic composite (seq, sel, seqm, selm); 2..3 keeps a full
    # depth-6 tree at 36 nodes on average (at most 364, regrown when above the size limit).
    min_children: int = 2
    max_children: int = 3
    # "grow": probability that a non-root node above the depth limit is a leaf; None means
    # Koza's choice, uniform over all node kinds (leaves are then 17/25 of the table).
    grow_leaf_prob: float | None = None
    # Node kinds never generated. Empty: the prefix's `avoiding` may appear inside evolved
    # trees (it is a pre-designed sub-behaviour, paper section 2).
    exclude: tuple[str, ...] = ()
    # Generated numbers are rounded to this many decimals (readable trees; N is integral).
    decimals: tuple[tuple[str, int], ...] = (("K", 2), ("A", 1), ("P", 3))
    # Parameter mutation: Gaussian step with this standard deviation, as a fraction of the
    # parameter's generation range (K: 5.0, A: 36 degrees, P: 0.1), clipped to the legal range.
    sigma_fraction: float = 0.1
    # Crossover and subtree mutation pick an inner node with this probability (Koza's 90%).
    inner_point_prob: float = 0.9
    # Subtree mutation: the new subtree is a "grow" tree of depth 1..subtree_max_depth.
    subtree_max_depth: int = 4
    # Attempts before a size-limited operator gives up (regrows, or returns its input).
    max_tries: int = 16
    size_limit: int = SIZE_LIMIT


DEFAULT_GP = GPConfig()

# Evolved-size trees (``random_tree_of_size``: benchmarks, examples): evolved trees are
# bigger than the initial population (paper: 134 nodes), so a deeper, bushier "grow".
EVOLVED_SIZE_GP = GPConfig(max_depth=10, grow_leaf_prob=0.2)
