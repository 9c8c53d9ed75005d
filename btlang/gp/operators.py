"""Genetic operators over the evolved part of a tree (docs/evolution.md).

Subtree crossover, parameter mutation, point mutation and subtree mutation.
Every operator takes an explicit ``numpy.random.Generator``, returns a new tree
(inputs are immutable values and never change), keeps the tree typed by the node
table, keeps randomness keys unique, and respects the hard size limit: an
operator whose result would exceed it retries, then returns its input.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from btlang.ast import Node, get_subtree, leaf_count, node_count, nth_path
from btlang.gp.config import DEFAULT_GP, SIZE_LIMIT, GPConfig
from btlang.gp.generate import random_tree
from btlang.gp.keys import fresh_keys, graft
from btlang.gp.primitives import NAME_KINDS, choice, other_register, perturb_number, same_signature

Path = tuple[int, ...]


def pick_point(rng: np.random.Generator, tree: Node, config: GPConfig = DEFAULT_GP) -> Path:
    """A random node's path: an inner node with probability ``inner_point_prob``
    (when the tree has one), else a leaf; uniform within each class (Koza)."""
    n_leaves = leaf_count(tree)
    n_inner = node_count(tree) - n_leaves
    if n_inner and rng.random() < config.inner_point_prob:
        return nth_path(tree, int(rng.integers(n_inner)), leaf=False)
    return nth_path(tree, int(rng.integers(n_leaves)), leaf=True)


def crossover(
    rng: np.random.Generator, a: Node, b: Node, size_limit: int = SIZE_LIMIT, config: GPConfig = DEFAULT_GP
) -> Node:
    """Subtree crossover: ``a`` with a random subtree replaced by a random subtree
    of ``b`` (one child). ``a`` itself when no try fits in ``size_limit``."""
    for _ in range(config.max_tries):
        path_a, path_b = pick_point(rng, a, config), pick_point(rng, b, config)
        child = graft(a, path_a, get_subtree(b, path_b))
        if node_count(child) <= size_limit:
            return child
    return a


def arg_codes(node: Node) -> tuple[str, ...]:
    """The signature code of each of ``node``'s arguments (``C+`` expanded)."""
    return _arg_codes(node.kind.signature, len(node.args))


@lru_cache(maxsize=1024)
def _arg_codes(sig: tuple[str, ...], n_args: int) -> tuple[str, ...]:
    codes: list[str] = []
    for code in sig:
        if code == "C+":
            codes.extend(["C"] * (n_args - (len(sig) - 1)))
        else:
            codes.append(code)
    return tuple(codes)


def mutate_params(
    rng: np.random.Generator, tree: Node, p: float = 0.05, config: GPConfig = DEFAULT_GP
) -> Node:
    """Each parameter, in preorder, mutated with probability ``p``: a Gaussian step
    clipped to the legal range (K, A, P), a step of one (N), or another register
    (W, V) or register component (X, S) of the same kind."""

    rand = rng.random

    def walk(n: Node) -> Node:
        if not n.args:
            return n
        args: list | None = None
        new: Node | str | float | int
        kind = n.kind
        codes = _arg_codes(kind.signature, len(n.args)) if kind.variadic else kind.signature
        for i, (code, arg) in enumerate(zip(codes, n.args, strict=True)):
            if code == "C":
                new = walk(arg)  # a child returned anew always differs
                if new is arg:
                    continue
            elif rand() >= p:
                continue
            else:
                if code in NAME_KINDS:
                    new = other_register(rng, code, arg)
                else:
                    new = perturb_number(rng, code, arg, config)
                if new == arg:  # a parameter may come back the same
                    continue
            if args is None:
                args = list(n.args)
            args[i] = new
        return n if args is None else Node(n.op, tuple(args), n.key)

    return walk(tree)


def mutate_point(
    rng: np.random.Generator, tree: Node, p: float = 0.05, config: GPConfig = DEFAULT_GP
) -> Node:
    """Each node, in preorder, replaced with probability ``p`` by another node kind
    with the same signature, keeping its arguments (a node without such a kind
    stays). A node that becomes probabilistic gets a fresh key."""

    rand = rng.random

    def walk(n: Node) -> Node:
        op, key = n.op, n.key
        if rand() < p:
            others = same_signature(n.kind, config)
            if others:
                new_kind = choice(rng, others)
                op, key = new_kind.name, (key if new_kind.stochastic else None)
        args: list | None = None
        if n.children:
            for i, a in enumerate(n.args):
                if isinstance(a, Node):
                    new = walk(a)
                    if new is not a:
                        if args is None:
                            args = list(n.args)
                        args[i] = new
        if args is None:
            return n if op == n.op else Node(op, n.args, key)
        return Node(op, tuple(args), key)

    return fresh_keys(walk(tree))


def mutate_subtree(
    rng: np.random.Generator,
    tree: Node,
    max_depth: int = DEFAULT_GP.subtree_max_depth,
    size_limit: int = SIZE_LIMIT,
    config: GPConfig = DEFAULT_GP,
) -> Node:
    """A random subtree replaced by a new "grow" tree of depth 1..``max_depth``;
    ``tree`` itself when no try fits in ``size_limit``."""
    for _ in range(config.max_tries):
        path = pick_point(rng, tree, config)
        room = size_limit - (node_count(tree) - node_count(get_subtree(tree, path)))
        if room < 1:
            continue
        d = int(rng.integers(1, max_depth + 1))
        child = graft(tree, path, random_tree(rng, d, "grow", room, config))
        if node_count(child) <= size_limit:
            return child
    return tree
