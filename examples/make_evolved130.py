"""Regenerate ``examples/evolved130.bt``: an evolved-size random controller.

The paper's evolved trees had about 130 nodes (tree 806768: 134). This picks the
first seed whose "grow" tree (``btlang.gp.EVOLVED_SIZE_GP``: depth limit 10, leaf
probability 0.2; Koza's depth-6 trees are far smaller) has exactly TARGET nodes
in its evolved part, and writes it under the fixed ``(sel avoiding ...)`` prefix.

    .venv/bin/python examples/make_evolved130.py [--target 130] [--out examples/evolved130.bt]
"""

from __future__ import annotations

import argparse
import itertools
import os
from pathlib import Path

import numpy as np

from btlang.ast import Node, node_count, with_prefix
from btlang.gp import EVOLVED_SIZE_GP, random_tree
from btlang.parser import to_text

TARGET = 130
HERE = Path(__file__).resolve().parent


def first_seed_of_size(target: int) -> tuple[int, Node]:
    for seed in itertools.count():
        rng = np.random.default_rng(seed)
        tree = random_tree(rng, EVOLVED_SIZE_GP.max_depth, "grow", size_limit=256, config=EVOLVED_SIZE_GP)
        if node_count(tree) == target:
            return seed, tree
    raise AssertionError("unreachable")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--target", type=int, default=TARGET, help="nodes in the evolved part (prefix excluded)")
    ap.add_argument("--out", type=Path, default=None, help="default: examples/evolved<TARGET>.bt")
    args = ap.parse_args()
    out = args.out or HERE / f"evolved{args.target}.bt"
    seed, tree = first_seed_of_size(args.target)
    full = with_prefix(tree)
    header = (
        f"; A random controller of evolved size: {args.target} evolved nodes, "
        f"{node_count(full)} with the prefix.\n"
        f"; Made by examples/make_evolved130.py: btlang.gp.random_tree(numpy.random.default_rng({seed}),\n"
        f";   10, \"grow\", config=EVOLVED_SIZE_GP) under (sel avoiding ...).\n"
    )
    tmp = out.with_suffix(out.suffix + ".tmp")
    tmp.write_text(header + to_text(full) + "\n", encoding="utf-8")
    os.replace(tmp, out)
    print(f"{out}: seed {seed}, {args.target} evolved nodes")


if __name__ == "__main__":
    main()
