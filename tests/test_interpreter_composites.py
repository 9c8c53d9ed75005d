"""Node semantics tick by tick with scripted children, as py_trees' tests do.

A scripted child is a real btlang subtree whose status each tick is set by one
sensor register (``(1, 0)``: S, ``(0, 0)``: F, ``(-1, 0)``: R) and which counts
its own ticks into ``vscr.x`` (child A adds 1, B adds 10, C adds 100), so each
tick's trace says which children were ticked, observed from outside the
interpreter.
"""

from __future__ import annotations

import numpy as np
import pytest

from btlang.interpreter import Interpreter, Sensors
from btlang.nodes import STATUS_NAMES
from btlang.parser import parse

f32 = np.float32
CHILD_REGISTERS = {"A": "vattr", "B": "vblue", "C": "vprox"}
STATUS_VECTORS = {"S": (1.0, 0.0), "F": (0.0, 0.0), "R": (-1.0, 0.0)}


def scripted(letter: str) -> str:
    reg = CHILD_REGISTERS[letter]
    weight = 10 ** "ABC".index(letter)
    status = f"(sel (ifanglt {reg} 90) (seq (invert (iflenlt {reg} 0.5)) running))"
    return f"(seq (mulas vscr vup {weight}) {status})"


def sensors_for(statuses: str) -> Sensors:
    """Sensors that make child A, B, C return statuses[0], [1], [2]."""
    values = {
        CHILD_REGISTERS[letter]: tuple(f32(v) for v in STATUS_VECTORS[s])
        for letter, s in zip("ABC", statuses, strict=False)
    }
    return Sensors(vup=(f32(1.0), f32(0.0)), **values)  # type: ignore[arg-type]


def run_script(template: str, script: list[str]) -> list[tuple[str, str]]:
    """(root status, children ticked) per tick for ``template`` with A, B, C scripted."""
    tree = parse(template.format(A=scripted("A"), B=scripted("B"), C=scripted("C")))
    interp = Interpreter(tree)
    state = interp.new_state()
    trace = []
    before = 0
    for t, statuses in enumerate(script):
        result = interp.tick(state, sensors_for(statuses), tick=t)
        total = int(result.regs["vscr"][0])
        delta, before = total - before, total
        ticked = "".join(letter * ((delta // 10**i) % 10) for i, letter in enumerate("ABC"))
        trace.append((STATUS_NAMES[result.status], ticked))
    return trace


def test_scripted_children_return_their_script():
    for s in "SFR":
        assert run_script("{A}", [s]) == [(s, "A")]


def test_seq_ticks_from_the_first_child_every_tick():
    script = ["SSS", "SFS", "SRS", "RSS", "SSS"]
    assert run_script("(seq {A} {B} {C})", script) == [
        ("S", "ABC"), ("F", "AB"), ("R", "AB"), ("R", "A"), ("S", "ABC"),
    ]


def test_sel_ticks_from_the_first_child_every_tick():
    script = ["FFF", "FSF", "FRS", "SFF", "FFS"]
    assert run_script("(sel {A} {B} {C})", script) == [
        ("F", "ABC"), ("S", "AB"), ("R", "AB"), ("S", "A"), ("S", "ABC"),
    ]


def test_seqm_resumes_at_the_running_child_and_resets_when_done():
    script = ["SRS", "FSS", "SRS", "SSR", "SSF", "SSS"]
    assert run_script("(seqm {A} {B} {C})", script) == [
        ("R", "AB"),  # B running: remember B
        ("S", "BC"),  # A's F is never seen: resumed at B
        ("R", "AB"),  # finished last tick, so starts again at A
        ("R", "BC"),  # resumed at B, now C runs
        ("F", "C"),  # resumed at C, which fails: reset
        ("S", "ABC"),
    ]


def test_selm_resumes_at_the_running_child():
    script = ["FRS", "SFR", "SSS", "FFF"]
    assert run_script("(selm {A} {B} {C})", script) == [
        ("R", "AB"), ("R", "BC"), ("S", "C"), ("F", "ABC"),
    ]


def test_preempted_seqm_resumes_where_it_was():
    script = ["FSR", "SSS", "FSS", "FRS"]
    assert run_script("(sel {A} (seqm {B} {C}))", script) == [
        ("R", "ABC"),  # seqm waits at C
        ("S", "A"),  # A pre-empts; seqm is not ticked, so not halted
        ("S", "AC"),  # seqm resumes at C: B is skipped
        ("R", "AB"),
    ]


def test_repeat_counts_successes_and_resets():
    script = ["S", "S", "S", "S", "F", "S", "R", "S", "S"]
    assert [s for s, _ in run_script("(repeat 3 {A})", script)] == list("RRSRFRRRS")


def test_repeat_once_is_its_child():
    assert run_script("(repeat 1 {A})", ["S", "F", "R", "S"]) == [
        ("S", "A"), ("F", "A"), ("R", "A"), ("S", "A"),
    ]


def test_preempted_repeat_keeps_its_count():
    script = ["FS", "SS", "FS", "FS", "FS"]
    assert run_script("(sel {A} (repeat 3 {B}))", script) == [
        ("R", "AB"), ("S", "A"), ("R", "AB"), ("S", "AB"), ("R", "AB"),
    ]


@pytest.mark.parametrize(
    ("decorator", "mapping"),
    [("invert", "FSR"), ("successd", "SSR"), ("failured", "FFR")],
)
def test_decorators_map_statuses(decorator: str, mapping: str):
    trace = run_script(f"({decorator} {{A}})", ["S", "F", "R"])
    assert trace == [(mapping[0], "A"), (mapping[1], "A"), (mapping[2], "A")]


def test_memory_of_two_equal_subtrees_is_kept_apart():
    """Memory is per preorder position, not per (equal) value."""
    trace = run_script("(seq (seqm {A} {B}) (seqm {A} {B}))", ["SR", "SS", "SR"])
    assert trace == [
        ("R", "AB"),  # the first seqm waits at B
        ("S", "ABB"),  # it resumes at B and finishes; the second runs A then B
        ("R", "AB"),  # the first starts again; the second keeps no stale memory
    ]
