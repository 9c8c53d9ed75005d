"""Hypothesis strategies for btlang values: random valid trees and sensor inputs.

Trees are built from the node table, so a new node kind is covered without
touching this file. Used by the parser round-trip tests, the reducer's
law tests, the backend-agreement tests and the genetic-operator tests.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from btlang.ast import Node, assign_keys
from btlang.interpreter import Sensors
from btlang.nodes import (
    NODES,
    PARAM_RANGES,
    READABLE,
    READABLE_COMPONENTS,
    WRITABLE,
    WRITABLE_COMPONENTS,
    NodeKind,
)

LEAVES = tuple(k for k in NODES.values() if k.is_leaf)
INNER = tuple(k for k in NODES.values() if not k.is_leaf)

# Numbers that matter for the laws: exact zeros of both signs, ones, range ends,
# right angles, and arbitrary finite floats within range.
_SPECIAL: dict[str, list[float]] = {
    "K": [0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 12.3],
    "A": [0.0, -0.0, 90.0, -90.0, 180.0, -180.0, 45.0, 18.67],
    "P": [0.0, 1.0, 0.5, 0.25],
    "N": [1, 2, 3, 9],
}


def numbers(kind_code: str) -> st.SearchStrategy:
    lo, hi = PARAM_RANGES[kind_code]
    if kind_code == "N":
        return st.integers(int(lo), int(hi))
    if kind_code == "K":
        lo, hi = -50.0, 50.0  # wider values are legal but make registers saturate at once
    return st.one_of(
        st.sampled_from(_SPECIAL[kind_code]),
        st.floats(lo, hi, allow_nan=False, allow_infinity=False, width=32),
    )


def _reads(everything: tuple[str, ...], writable: tuple[str, ...], dataflow: bool) -> st.SearchStrategy:
    """A read argument; with ``dataflow``, a writable register (component) half of the time."""
    if dataflow:
        return st.one_of(st.sampled_from(writable), st.sampled_from(everything))
    return st.sampled_from(everything)


def _params(kind: NodeKind, dataflow: bool = False) -> st.SearchStrategy:
    parts = []
    for a in kind.params:
        if a == "W":
            parts.append(st.sampled_from(WRITABLE))
        elif a == "V":
            parts.append(_reads(READABLE, WRITABLE, dataflow))
        elif a == "X":
            parts.append(st.sampled_from(WRITABLE_COMPONENTS))
        elif a == "S":
            parts.append(_reads(READABLE_COMPONENTS, WRITABLE_COMPONENTS, dataflow))
        else:
            parts.append(numbers(a))
    return st.tuples(*parts)


def _leaf(kinds: tuple[NodeKind, ...], dataflow: bool = False) -> st.SearchStrategy[Node]:
    return st.sampled_from(kinds).flatmap(lambda k: _params(k, dataflow).map(lambda p: Node(k.name, p)))


def _inner(children: st.SearchStrategy[Node], max_children: int) -> st.SearchStrategy[Node]:
    def build(k: NodeKind) -> st.SearchStrategy[Node]:
        if k.variadic:
            kids = st.lists(children, min_size=2, max_size=max_children)
        else:
            kids = st.lists(children, min_size=k.n_children_min, max_size=k.n_children_min)
        return st.tuples(_params(k), kids).map(lambda pk: Node(k.name, tuple(pk[0]) + tuple(pk[1])))

    return st.sampled_from(INNER).flatmap(build)


def trees(
    max_leaves: int = 24, max_children: int = 4, leaves: tuple[NodeKind, ...] = LEAVES
) -> st.SearchStrategy[Node]:
    """Random valid trees (keys assigned to probabilistic nodes)."""
    return st.recursive(
        _leaf(leaves), lambda ch: _inner(ch, max_children), max_leaves=max_leaves
    ).map(assign_keys)


# Leaves that write or read registers: the actions and the register queries.
DATAFLOW_LEAVES = tuple(k for k in LEAVES if k.group == "action" or
                        (k.group == "query" and any(a in ("V", "S") for a in k.params)))


def dataflow_trees(max_leaves: int = 24, max_children: int = 4) -> st.SearchStrategy[Node]:
    """Random valid trees biased toward register data flow: half the leaves are writes or
    register queries, and half the register reads name a writable register (vgoal, vscr) or
    one of its components, so that a write followed by a read of the same register, the
    case the reducer's liveness and dead-write guards must get right, is common (uniform
    trees read a writable register in about one read of five)."""
    leaf = st.one_of(_leaf(DATAFLOW_LEAVES, dataflow=True), _leaf(LEAVES, dataflow=True))
    return st.recursive(leaf, lambda ch: _inner(ch, max_children), max_leaves=max_leaves).map(assign_keys)


def _vec(scale: float = 3.0) -> st.SearchStrategy:
    comp = st.one_of(
        st.sampled_from([0.0, -0.0, 1.0, -1.0]),
        st.floats(-scale, scale, allow_nan=False, allow_infinity=False, width=32),
    )
    return st.tuples(comp, comp).map(lambda v: (np.float32(v[0]), np.float32(v[1])))


_BLUE_ANGLES = {  # the vblue a camera with these thirds lit reports (docs/language.md)
    (False, False, False): None,
    (True, False, False): 18.67,
    (False, True, False): 0.0,
    (False, False, True): -18.67,
    (True, True, False): 9.335,
    (False, True, True): -9.335,
    (True, True, True): 0.0,
    (True, False, True): 0.0,
}


def blue_vector(blue: tuple[bool, bool, bool]) -> tuple[np.float32, np.float32]:
    ang = _BLUE_ANGLES[blue]
    if ang is None:
        return np.float32(0.0), np.float32(0.0)
    if ang == 0.0:
        return np.float32(1.0), np.float32(0.0)
    r = np.radians(ang)
    return np.float32(np.cos(r)), np.float32(np.sin(r))


@st.composite
def sensors(draw: st.DrawFn) -> Sensors:
    """Consistent sensor inputs: vblue agrees with the camera thirds, vprox with
    the IR readings' direction; other vectors free."""
    blue = draw(st.tuples(st.booleans(), st.booleans(), st.booleans()))
    prox = draw(
        st.lists(
            st.one_of(st.just(0.0), st.floats(0.0, 1.0, width=32)), min_size=8, max_size=8
        )
    )
    angles = np.radians([17, 49, 90, 150, -150, -90, -49, -17])
    px = np.float32(sum(np.float32(p) * np.float32(np.cos(a)) for p, a in zip(prox, angles, strict=True)))
    py = np.float32(sum(np.float32(p) * np.float32(np.sin(a)) for p, a in zip(prox, angles, strict=True)))
    up_angle = draw(st.floats(-np.pi, np.pi))
    return Sensors(
        vblue=blue_vector(blue),
        vup=(np.float32(np.cos(up_angle)), np.float32(-np.sin(up_angle))),
        vattr=draw(_vec(5.0)),
        vprox=(px, py),
        prox=tuple(np.float32(p) for p in prox),
        blue=blue,
    )


def sensor_histories(min_ticks: int = 1, max_ticks: int = 12) -> st.SearchStrategy[list[Sensors]]:
    return st.lists(sensors(), min_size=min_ticks, max_size=max_ticks)
