"""The reference interpreter, the bytecode interpreter and the specialised code agree exactly.

Random trees (btlang.testing.trees) on random sensor histories: identical root
statuses, writable registers, wheel speeds and acting node at every tick. Many
examples share one kernel launch per tick (runtime.harness).
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from btlang.ast import with_prefix
from btlang.codegen import bytecode
from btlang.interpreter import Interpreter
from btlang.nodes import NODES
from btlang.testing import sensor_histories, trees
from runtime.harness import run_histories

CASES = st.lists(st.tuples(trees(max_leaves=16), sensor_histories(1, 8)), min_size=1, max_size=24)


def reference(tree, history, seed, sim):
    interp = Interpreter(tree)
    state = interp.new_state()
    return [interp.tick(state, s, seed=seed, sim=sim, robot=0, tick=t) for t, s in enumerate(history)]


def same(a, b) -> bool:
    return np.float32(a) == np.float32(b)


def assert_agree(cases, seed, backend):
    tree_list = [t for t, _ in cases]
    hists = [h for _, h in cases]
    sims = [1000 + 7 * e for e in range(len(cases))]
    got = run_histories(tree_list, hists, seed=seed, sims=sims, backend=backend)
    assert len(got) == len(cases), f"{backend} gave {len(got)} examples of {len(cases)}"
    for e, (tree, hist) in enumerate(cases):
        want = reference(tree, hist, seed, sims[e])
        assert len(want) == len(hist) > 0, f"example {e}: reference gave {len(want)} ticks"
        assert len(got[e]) == len(want), f"example {e}: {backend} gave {len(got[e])} ticks of {len(want)}"
        for t, (w, g) in enumerate(zip(want, got[e], strict=True)):
            where = f"example {e} tick {t} tree {tree!r}"
            assert w.status == g.status, where
            assert w.acting == g.acting, where
            assert same(w.left, g.left) and same(w.right, g.right), where
            for name in ("vgoal", "vscr"):
                assert same(w.regs[name][0], g.regs[name][0]) and same(w.regs[name][1], g.regs[name][1]), (
                    f"{where} {name} {w.regs[name]} {g.regs[name]}"
                )


def test_every_node_kind_has_a_snippet_in_every_backend():
    assert bytecode.covered_kinds() == set(NODES)
    from btlang.codegen import specialised
    from btlang.testing import LEAVES

    for kind in LEAVES:  # the specialised generator raises for a node it does not know
        assert specialised._leaf(kind.name, _params(kind), 0, 1)


def _params(kind):
    vals = {"W": "vgoal", "V": "vblue", "X": "vgoal.y", "S": "vblue.x", "K": 1.0, "A": 30.0, "P": 0.5, "N": 2}
    return tuple(vals[a] for a in kind.params)


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large]
)
@given(CASES, st.integers(0, 2**32 - 1))
def test_bytecode_matches_reference(cases, seed):
    assert_agree(cases, seed, "bytecode")


@settings(
    max_examples=2, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large]
)
@given(
    st.lists(st.tuples(trees(max_leaves=10), sensor_histories(1, 6)), min_size=8, max_size=12),
    st.integers(0, 2**32 - 1),
)
def test_specialised_matches_reference(cases, seed):
    assert_agree(cases, seed, "specialised")


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sensor_histories(20, 30))
def test_prefixed_memory_tree_agrees_on_long_histories(hist):
    from btlang.parser import parse

    tree = with_prefix(
        parse(
            "(seqm (repeat 3 (prob 0.5 :key 1)) (selm (iflenlt vattr 1) (running)) "
            "(mulas vscr vattr 2) (movv vgoal vscr))"
        )
    )
    assert_agree([(tree, hist)] * 3, 5, "bytecode")


COMPONENT_TREES = [
    # examples/806768.bt and examples/806768_tuned.bt
    "(sel avoiding (seq bfront (maddc vgoal.x vblue.y vup.x -20.7) (maddc vgoal.y vprox.x vup.y 6.55))"
    " (seq (rotav vgoal vfwd 39) (mulas vgoal vblue 12.3)))",
    "(sel avoiding (seq bfront (maddc vgoal.x vblue.y vup.x -48) (maddc vgoal.y vprox.x vup.y 2))"
    " (seq (rotav vgoal vfwd 70.3) (mulas vgoal vblue 48)))",
    # every writable component as target, components of every kind of register as sources,
    # accumulation across ticks (saturates), and vfwd read whole and by component
    "(seq (maddc vgoal.x vgoal.x vattr.y 900) (maddc vgoal.y vfwd.x vgoal.x -1)"
    " (maddc vscr.x vscr.x vprox.y 2.5) (maddc vscr.y vzero.x vfwd.y 7) (mulas vgoal vscr 0.5))",
    "(seq (movv vscr vfwd) (maddc vscr.y vscr.x vblue.x -3) (ifanglt vscr 60)"
    " (maddc vgoal.y vscr.y vup.y 1e-3) (maddc vgoal.x vup.x vfwd.x 0.25))",
    "(sel (iflenlt vfwd 1) (ifanglt vfwd 0) (seq (ifprob vfwd 0.5 :key 3) (addv vgoal vfwd vattr))"
    " (rotav vgoal vfwd -90))",
    "(seqm (maddc vgoal.x vprox.y vattr.x -1000) running (maddc vgoal.y vgoal.x vgoal.x 1000))",
]


@pytest.mark.parametrize("backend", ["bytecode", "specialised"])
@settings(
    max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large]
)
@given(
    st.lists(sensor_histories(4, 10), min_size=len(COMPONENT_TREES), max_size=len(COMPONENT_TREES)),
    st.integers(0, 2**32 - 1),
)
def test_component_nodes_and_vfwd_agree(backend, hists, seed):
    from btlang.parser import parse

    assert_agree([(parse(t), h) for t, h in zip(COMPONENT_TREES, hists, strict=True)], seed, backend)


def test_a_tree_as_deep_as_the_parser_allows_compiles_specialised_and_agrees():
    """Taichi's frontend inlines one ti.func per node, recursively: a tree 50 levels deep once ran
    Python out of stack there (RecursionError) where the bytecode ran it. (Not a hypothesis test:
    the fix raises Python's recursion limit, which hypothesis would warn about.)"""
    from btlang.interpreter import Sensors
    from btlang.parser import parse
    from btlang.parser.parser import MAX_NESTING
    from btlang.testing import blue_vector

    levels = MAX_NESTING - 4  # the inner part is 3 levels, the prefix one more
    inner = "(seqm (seq bleft (movcv vgoal 1 20)) (selm bright (mulas vscr vattr 2)) (movv vgoal vscr))"
    tree = with_prefix(parse("(invert " * levels + inner + ")" * levels))
    f = np.float32
    history = [Sensors(vblue=blue_vector((k % 2 == 0, False, k % 3 == 0)), vup=(f(0.6), f(-0.8)),
                       vattr=(f(0.3 * k), f(-0.2)), vprox=(f(0.0), f(0.0)), prox=(f(0.0),) * 8,
                       blue=(k % 2 == 0, False, k % 3 == 0)) for k in range(8)]
    assert_agree([(tree, history)], 7, "specialised")
