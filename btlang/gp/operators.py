"""Genetic operators over the evolved part of a tree (spec section 5).

Subtree crossover, parameter mutation, point mutation and subtree mutation.
Every operator takes an explicit ``numpy.random.Generator``, returns a new tree
(inputs are immutable values and never change), keeps the tree typed by the node
table, keeps randomness keys unique, and respects the hard size limit: an
operator whose result would exceed it retries, then returns its input.
"""

from __future__ import annotations

import numpy as np

from btlang.ast import Node, get_subtree, iter_with_paths, node_count
from btlang.gp.config import DEFAULT_GP, SIZE_LIMIT, GPConfig
from btlang.gp.generate import random_tree
from btlang.gp.keys import fresh_keys, graft
from btlang.gp.primitives import NAME_KINDS, choice, other_register, perturb_number, same_signature

Path = tuple[int, ...]


def pick_point(rng: np.random.Generator, tree: Node, config: GPConfig = DEFAULT_GP) -> Path:
    """A random node's path: an inner node with probability ``inner_point_prob``
    (when the tree has one), else a leaf; uniform within each class (Koza)."""
    inner: list[Path] = []
    leaves: list[Path] = []
    for path, n in iter_with_paths(tree):
        (inner if n.children else leaves).append(path)
    if inner and rng.random() < config.inner_point_prob:
        return choice(rng, inner)
    return choice(rng, leaves)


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


def arg_codes(node: Node) -> list[str]:
    """The signature code of each of ``node``'s arguments (``C+`` expanded)."""
    sig = node.kind.signature
    codes: list[str] = []
    for code in sig:
        if code == "C+":
            codes.extend(["C"] * (len(node.args) - (len(sig) - 1)))
        else:
            codes.append(code)
    return codes


def mutate_params(
    rng: np.random.Generator, tree: Node, p: float = 0.05, config: GPConfig = DEFAULT_GP
) -> Node:
    """Each parameter, in preorder, mutated with probability ``p``: a Gaussian step
    clipped to the legal range (K, A, P), a step of one (N), or another register
    (W, V) or register component (X, S) of the same kind."""

    def walk(n: Node) -> Node:
        args: list = []
        for code, arg in zip(arg_codes(n), n.args, strict=True):
            if code == "C":
                args.append(walk(arg))
            elif rng.random() >= p:
                args.append(arg)
            elif code in NAME_KINDS:
                args.append(other_register(rng, code, arg))
            else:
                args.append(perturb_number(rng, code, arg, config))
        new = tuple(args)
        return n if new == n.args else Node(n.op, new, n.key)

    return walk(tree)


def mutate_point(
    rng: np.random.Generator, tree: Node, p: float = 0.05, config: GPConfig = DEFAULT_GP
) -> Node:
    """Each node, in preorder, replaced with probability ``p`` by another node kind
    with the same signature, keeping its arguments (a node without such a kind
    stays). A node that becomes probabilistic gets a fresh key."""

    def walk(n: Node) -> Node:
        op, key = n.op, n.key
        if rng.random() < p:
            others = same_signature(n.kind, config)
            if others:
                new_kind = choice(rng, others)
                op, key = new_kind.name, (key if new_kind.stochastic else None)
        args = tuple(walk(a) if isinstance(a, Node) else a for a in n.args)
        if op == n.op and args == n.args:
            return n
        return Node(op, args, key)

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
