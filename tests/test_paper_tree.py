"""The paper's tree 806768 (Jones et al. 2019, Eq. 5, Table 3) as examples/806768.bt and
examples/806768_tuned.bt: 9 nodes, exactly four numbers, and ``btc tick`` computes
vgoal as Eq. 5 does, written out here in float32 numpy arithmetic (independently of the
interpreter), for hypothesis-drawn sensor values in both behaviours and under the
avoiding prefix."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.ast import iter_preorder, node_count
from btlang.cli.main import main
from btlang.parser import parse_file, to_text
from btlang.reducer import reduce_tree

f32 = np.float32
EXAMPLES = Path(__file__).parent.parent / "examples"
ORIGINAL = EXAMPLES / "806768.bt"
TUNED = EXAMPLES / "806768_tuned.bt"
# Table 3: (A, B, C degrees, D)
PARAMS = {ORIGINAL: (6.55, -20.7, 39.0, 12.3), TUNED: (2.0, -48.0, 70.3, 48.0)}
LIMIT = 1e6
THRESHOLD = f32(0.1)  # avoid_threshold


def btc(*argv: str) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(list(argv))
    return code, out.getvalue()


def sat(x: np.float32) -> np.float32:
    return f32(np.clip(x, f32(-LIMIT), f32(LIMIT)))


def eq5(params, vblue, vup, vprox, prox) -> tuple[tuple[np.float32, np.float32], str, int]:
    """(vgoal, status, acting line) for one tick of the tree, from Eq. 5 and the prefix."""
    a, b, c, d = (f32(params[0]), f32(params[1]), params[2], f32(params[3]))
    bx, by = f32(vblue[0]), f32(vblue[1])
    ux, uy = f32(vup[0]), f32(vup[1])
    px, py = f32(vprox[0]), f32(vprox[1])
    if max(f32(p) for p in prox) > THRESHOLD:  # collision avoidance pre-empts: vgoal = -vprox
        return (sat(-px), sat(-py)), "R", 2
    if (bx, by) == (1, 0):  # B1: facing the frisbee (bfront)
        gx = sat(np.add(by, np.multiply(b, ux, dtype=f32), dtype=f32))
        gy = sat(np.add(px, np.multiply(a, uy, dtype=f32), dtype=f32))
        return (gx, gy), "S", 6
    cos_c, sin_c = f32(math.cos(math.radians(c))), f32(math.sin(math.radians(c)))  # (1, angle C)
    gx = sat(np.add(cos_c, np.multiply(d, bx, dtype=f32), dtype=f32))
    gy = sat(np.add(sin_c, np.multiply(d, by, dtype=f32), dtype=f32))
    return (gx, gy), "S", 9


@pytest.mark.parametrize("path", [ORIGINAL, TUNED], ids=lambda p: p.name)
def test_the_tree_has_nine_nodes_and_exactly_the_four_numbers(path):
    assert btc("check", str(path)) == (0, f"{path}: ok, 9 nodes, depth 3\n")
    tree = parse_file(str(path)).root
    assert node_count(tree) == 9
    numbers = [p for n in iter_preorder(tree) for p in n.params if not isinstance(p, str)]
    a, b, c, d = PARAMS[path]
    assert numbers == [b, a, c, d]  # preorder: B (line 5), A (line 6), C (line 8), D (line 9)
    assert btc("fmt", "--check", str(path)) == (0, "")


def test_the_tuned_tree_differs_only_in_its_parameters():
    original, tuned = parse_file(str(ORIGINAL)).root, parse_file(str(TUNED)).root
    shape = [(n.op, tuple(p for p in n.params if isinstance(p, str))) for n in iter_preorder(original)]
    assert shape == [(n.op, tuple(p for p in n.params if isinstance(p, str))) for n in iter_preorder(tuned)]


@pytest.mark.parametrize("path", [ORIGINAL, TUNED], ids=lambda p: p.name)
def test_the_reducer_leaves_the_reduced_tree_alone(path):
    tree = parse_file(str(path)).root
    r = reduce_tree(tree)
    assert r.tree == tree and r.steps == 0
    assert to_text(r.tree) == to_text(tree)


# Sensor values as btc tick reads them (JSON numbers within +-1e6), exact in float32.
comp = st.one_of(
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.5]),
    st.floats(-1.0, 1.0, width=32),
    st.floats(-1e5, 1e5, width=32),  # large enough that B*vup.x or A*vup.y + vprox.x saturates
)
vector = st.tuples(comp, comp)
# vblue: (1, 0) exactly when the robot faces the frisbee (bfront); otherwise any other
# direction the camera reports (zero, or a vector off the x axis)
unit = st.floats(-math.pi, math.pi).map(lambda t: (float(f32(math.cos(t))), float(f32(math.sin(t)))))
facing = st.just((1.0, 0.0))
not_facing = st.one_of(
    st.just((0.0, 0.0)),
    st.sampled_from([(0.9473966, 0.32006), (0.9473966, -0.32006), (0.9867563, 0.1622), (0.9867563, -0.1622)]),
    unit.filter(lambda v: v[1] != 0.0),
    vector.filter(lambda v: v[1] != 0.0),
)
AT_THRESHOLD = float(THRESHOLD)  # a reading equal to the threshold does not trigger avoiding
low_prox = st.lists(
    st.one_of(st.just(0.0), st.just(0.1), st.just(AT_THRESHOLD), st.floats(0.0, AT_THRESHOLD, width=32)),
    min_size=8,
    max_size=8,
)
high_prox = st.lists(st.floats(0.0, 1.0, width=32), min_size=8, max_size=8).filter(
    lambda p: max(f32(x) for x in p) > THRESHOLD
)


@st.composite
def tick_inputs(draw, avoid: bool = False):
    return {
        "vblue": list(draw(st.one_of(facing, not_facing))),
        "vup": list(draw(st.one_of(unit, vector))),
        "vattr": list(draw(vector)),
        "vprox": list(draw(vector)),
        "prox": draw(high_prox if avoid else low_prox),
    }


histories = st.lists(st.one_of(tick_inputs(), tick_inputs(avoid=True)), min_size=1, max_size=6)


def _check(path: Path, history: list[dict]) -> list[str]:
    code, out = btc("tick", str(path), "--sensors", json.dumps(history), "--json")
    assert code == 0
    lines = out.splitlines()
    assert len(lines) == len(history)
    branches = []
    for t, (line, s) in enumerate(zip(lines, history, strict=True)):
        got = json.loads(line)
        (gx, gy), status, acting_line = eq5(PARAMS[path], s["vblue"], s["vup"], s["vprox"], s["prox"])
        where = f"tick {t}: {s} -> {got}"
        assert got["tick"] == t
        assert f32(got["vgoal"][0]) == gx and f32(got["vgoal"][1]) == gy, where
        assert got["vscr"] == [0, 0], where
        assert got["status"] == status and got["acting"] == acting_line - 1, where
        branches.append({2: "avoid", 6: "B1", 9: "B2"}[acting_line])
    return branches


@settings(max_examples=120, deadline=None)
@given(history=histories, which=st.sampled_from([ORIGINAL, TUNED]))
def test_btc_tick_computes_eq5(history, which):
    _check(which, history)


@settings(max_examples=40, deadline=None)
@given(
    b1=tick_inputs().filter(lambda s: s["vblue"] == [1.0, 0.0]),
    b2=tick_inputs().filter(lambda s: s["vblue"] != [1.0, 0.0]),
    avoid=tick_inputs(avoid=True),
)
def test_both_behaviours_and_the_prefix_in_one_history(b1, b2, avoid):
    assert _check(ORIGINAL, [b1, b2, avoid, b1]) == ["B1", "B2", "avoid", "B1"]


def test_eq5_by_hand():
    # B1 with vup = (-1, 0) (facing -x): vgoal = (0 + 20.7, 0 + 0) -> drive forward;
    # B2 with nothing blue: the unit vector at 39 degrees.
    code, out = btc("tick", str(ORIGINAL), "--sensors", '[{"vblue": [1, 0], "vup": [-1, 0]}, {}]')
    assert code == 0
    first, second = out.splitlines()
    assert "vgoal (20.7, 0)" in first and "acting 6:maddc" in first and "left 0.13  right 0.13" in first
    c, s = f32(math.cos(math.radians(39))), f32(math.sin(math.radians(39)))
    assert f"vgoal ({np.format_float_positional(c, unique=True, trim='-')}, " in second
    assert f"{np.format_float_positional(s, unique=True, trim='-')})" in second and "acting 9:mulas" in second
    # written components saturate at +-1e6: 0 + (-20.7)(-1e5) and 999999 + 6.55e5
    sensors = '{"vblue": [1, 0], "vup": [-100000, 100000], "vprox": [999999, -5]}'
    code, out = btc("tick", str(ORIGINAL), "--sensors", sensors)
    assert code == 0 and "vgoal (1000000, 1000000)" in out
    # the camera's centre third alone gives vblue = (1, 0): bfront, behaviour B1
    code, out = btc("tick", str(ORIGINAL), "--sensors", '{"blue": [0, 1, 0], "vup": [0, 1]}')
    assert code == 0 and "vgoal (0, 6.55)" in out and "acting 6:maddc" in out
