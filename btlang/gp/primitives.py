"""The primitive sets of the genetic operators, read from the node table.

Nothing here names a node kind: leaves, inner nodes, parameter kinds and the
same-signature classes used by point mutation all come from ``btlang.nodes``,
so a new row of the table is generated, mutated and checked automatically.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import TypeVar

import numpy as np

from btlang.ast import Node
from btlang.gp.config import GPConfig
from btlang.nodes import (
    GENERATE_RANGES,
    NODES,
    PARAM_RANGES,
    READABLE,
    READABLE_COMPONENTS,
    WRITABLE,
    WRITABLE_COMPONENTS,
    NodeKind,
)

# The register-like argument kinds and what each may name: whole registers (W, V) or one
# component of a register (X: of a writable one, S: of any).
NAME_CHOICES: dict[str, tuple[str, ...]] = {
    "W": WRITABLE,
    "V": READABLE,
    "X": WRITABLE_COMPONENTS,
    "S": READABLE_COMPONENTS,
}
NAME_KINDS = tuple(NAME_CHOICES)

T = TypeVar("T")


def choice(rng: np.random.Generator, items: Sequence[T]) -> T:
    """One item, uniformly (the ``Generator.choice`` of a Python sequence)."""
    return items[int(rng.integers(len(items)))]


@lru_cache(maxsize=64)
def leaf_kinds(config: GPConfig) -> tuple[NodeKind, ...]:
    return tuple(k for k in NODES.values() if k.is_leaf and k.name not in config.exclude)


@lru_cache(maxsize=64)
def inner_kinds(config: GPConfig) -> tuple[NodeKind, ...]:
    return tuple(k for k in NODES.values() if not k.is_leaf and k.name not in config.exclude)


@lru_cache(maxsize=64)
def same_signature(kind: NodeKind, config: GPConfig) -> tuple[NodeKind, ...]:
    """The other generatable kinds with exactly ``kind``'s signature."""
    return tuple(
        k for k in NODES.values()
        if k.signature == kind.signature and k.name != kind.name and k.name not in config.exclude
    )


def registers(code: str) -> tuple[str, ...]:
    """The names an argument of kind ``code`` (W, V, X or S) may take."""
    return NAME_CHOICES[code]


def random_number(rng: np.random.Generator, code: str, config: GPConfig) -> float | int:
    lo, hi = GENERATE_RANGES[code]
    if code == "N":
        return int(rng.integers(int(lo), int(hi) + 1))
    x = round(float(rng.uniform(lo, hi)), dict(config.decimals).get(code, 17))
    return min(max(x, lo), hi) + 0.0  # + 0.0 turns -0.0 into 0.0


def random_param(rng: np.random.Generator, code: str, config: GPConfig) -> str | float | int:
    if code in NAME_KINDS:
        return choice(rng, registers(code))
    return random_number(rng, code, config)


def perturb_number(rng: np.random.Generator, code: str, value: float | int, config: GPConfig) -> float | int:
    """A Gaussian step (K, A, P) or a step of one (N), kept in the legal range."""
    lo, hi = PARAM_RANGES[code]
    if code == "N":
        step = 1 if rng.random() < 0.5 else -1
        if not lo <= value + step <= hi:
            step = -step
        return int(min(max(int(value) + step, lo), hi))
    glo, ghi = GENERATE_RANGES[code]
    x = float(value) + float(rng.normal(0.0, config.sigma_fraction * (ghi - glo)))
    x = round(x, dict(config.decimals).get(code, 17))
    return min(max(x, lo), hi) + 0.0


def other_register(rng: np.random.Generator, code: str, name: str) -> str:
    """A different register (W, V) or component (X, S) of the same kind (the same one
    if it is the only one): a component may change register, letter or both."""
    others = tuple(r for r in registers(code) if r != name)
    return choice(rng, others) if others else name


def random_params(rng: np.random.Generator, kind: NodeKind, config: GPConfig) -> list:
    """Freshly drawn parameters of ``kind``, in signature order."""
    return [random_param(rng, code, config) for code in kind.params]


def assemble(kind: NodeKind, params: Sequence, children: Sequence[Node], key: int | None = None) -> Node:
    """A node of ``kind``: ``params`` and ``children`` placed in signature order
    (the ``C+`` slot takes all remaining children)."""
    args: list = []
    ps, kids = list(params), list(children)
    for code in kind.signature:
        if code == "C":
            args.append(kids.pop(0))
        elif code == "C+":
            args.extend(kids)
            kids = []
        else:
            args.append(ps.pop(0))
    return Node(kind.name, tuple(args), key)


def random_node(rng: np.random.Generator, kind: NodeKind, children: Sequence[Node], config: GPConfig) -> Node:
    """A node of ``kind`` with freshly drawn parameters. Probabilistic nodes get
    no key here (``fresh_keys`` assigns them)."""
    return assemble(kind, random_params(rng, kind, config), children)


def n_children(rng: np.random.Generator, kind: NodeKind, config: GPConfig) -> int:
    if not kind.variadic:
        return kind.n_children_min
    lo = max(kind.n_children_min, config.min_children)
    hi = max(lo, config.max_children)
    return int(rng.integers(lo, hi + 1))
