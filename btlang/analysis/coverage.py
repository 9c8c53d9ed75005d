"""Nodes never ticked over many simulations (``btc coverage``, ``btlang.coverage``).

``runtime.api.tick_counts`` counts each node's ticks, summed over robots, control steps and
simulations. A node never ticked is *empirical* dead code: it did not run in these scenarios but
may in others, so it is reported apart from what the sound reducer removes (``btc reduce``).
"""

from __future__ import annotations

import numpy as np

from btlang.ast import Node, flatten, node_count
from btlang.errors import BtlangError
from btlang.parser import to_text
from btlang.reducer import reduce_tree
from runtime.config import SimConfig

DEFAULT_SIMS = 16  # simulations counted (btc coverage --sims, btlang.coverage)
SHOW_WIDTH = 70  # characters of a never-ticked subtree's text in the report


def tick_counts(tree: Node, world: SimConfig, sims: int, seed: int) -> np.ndarray:
    """int64 per preorder node of ``tree`` (run as given): its ticks over ``sims`` simulations
    (scenarios 0..sims-1 under ``seed``) in ``world``."""
    try:
        from runtime.api import tick_counts as count  # type: ignore[import-not-found]
    except ImportError as e:
        raise BtlangError(f"the simulator is not available (runtime.api: {e})") from None
    return np.asarray(count(tree, world, sims=sims, seed=seed))


def never_ticked(tree: Node, counts: np.ndarray) -> list[tuple[int, Node]]:
    """The topmost never-ticked nodes (preorder index, subtree): their
    descendants are never ticked either."""
    flat = flatten(tree)
    if len(counts) != len(flat):
        raise BtlangError(f"tick counts cover {len(counts)} nodes, the tree has {len(flat)}")
    parent = {c: fn.index for fn in flat for c in fn.children}
    out = []
    for fn in flat:
        if counts[fn.index] == 0 and (fn.index not in parent or counts[parent[fn.index]] != 0):
            out.append((fn.index, fn.node))
    return out


def report(tree: Node, counts: np.ndarray, sims: int) -> list[str]:
    """``btc coverage``'s lines: how many nodes were never ticked, each topmost such subtree, and
    what the sound reduction keeps."""
    dead = never_ticked(tree, counts)
    n_dead = sum(node_count(n) for _, n in dead)
    lines = [f"empirical dead code: {n_dead} of {node_count(tree)} nodes never ticked over {sims} simulations"
             f" ({len(dead)} subtrees)"]
    for i, n in dead:
        text = to_text(n, width=10_000)
        if len(text) > SHOW_WIDTH:
            text = text[: SHOW_WIDTH - 3] + "..."
        lines.append(f"  node {i:4d} ({node_count(n)} nodes): {text}")
    r = reduce_tree(tree)
    lines.append(f"sound reduction (btc reduce): {r.nodes_before} -> {r.nodes_after} nodes, "
                 "kept apart: never-ticked code may still run in other scenarios")
    return lines
