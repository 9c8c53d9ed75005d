"""``btc coverage FILE [--sims K]``: nodes never ticked over K simulations.

Uses ``runtime.api.tick_counts``. A node that was never ticked is *empirical*
dead code: it did not run in these scenarios but may in others, so it is
reported apart from what the sound reducer removes (``btc reduce``). ``--model FILE``
simulates with a model file's numbers (``runtime.config.load_model``).
"""

from __future__ import annotations

import argparse

import numpy as np

from btlang.ast import Node, flatten, node_count, with_prefix
from btlang.cli.arguments import duration
from btlang.cli.cmd_reduce import read_tree
from btlang.errors import BtlangError, UsageError
from btlang.parser import to_text
from btlang.reducer import reduce_tree

DEFAULT_SIMS = 16
SHOW_WIDTH = 70


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="a .bt file")
    p.add_argument("--sims", type=int, default=DEFAULT_SIMS, metavar="K",
                   help=f"number of simulations (default {DEFAULT_SIMS})")
    p.add_argument("--robots", type=int, default=9, metavar="N", help="swarm size (default 9)")
    p.add_argument("--seconds", type=duration, default=60.0, metavar="T", help="seconds per run (default 60)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--evolved", action="store_true", help="FILE holds only the evolved part")
    p.add_argument("--model", metavar="FILE",
                   help="a JSON model file overriding robot, arena, controller and physics numbers")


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


def run(args: argparse.Namespace) -> int:
    if args.sims < 1:
        raise UsageError("--sims must be at least 1")
    tree = read_tree(args.file)
    if args.evolved:
        tree = with_prefix(tree)
    try:
        from runtime.api import tick_counts  # type: ignore[import-not-found]
    except ImportError as e:
        raise BtlangError(f"the simulator is not available (runtime.api: {e})") from None
    from runtime.config import SimConfig, load_model

    model = load_model(args.model) if args.model else None
    world = SimConfig(robots=args.robots, seconds=args.seconds).with_model(model)
    counts = np.asarray(tick_counts(tree, world, sims=args.sims, seed=args.seed))
    print("\n".join(report(tree, counts, args.sims)))
    return 0
