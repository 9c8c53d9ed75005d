"""The trajectory comparison of ``btc equiv``, on logs built by hand and on
logs from the reference interpreter (no simulator needed)."""

from __future__ import annotations

import numpy as np

from btlang.interpreter import Interpreter, Sensors
from btlang.parser import parse
from btlang.reducer import reduce_tree
from btlang.reducer.equiv import compare_trees, first_divergence, group_equivalent
from runtime.trajlog import TrajectoryLog

T, R = 12, 3


def make_log(seed: int = 0) -> TrajectoryLog:
    rng = np.random.default_rng(seed)
    f = lambda *shape: rng.normal(size=shape).astype(np.float32)  # noqa: E731
    return TrajectoryLog(
        poses=f(T + 1, R, 3), frisbee=f(T + 1, 2), vblue=f(T, R, 2), vup=f(T, R, 2), vattr=f(T, R, 2),
        vprox=f(T, R, 2), prox=f(T, R, 8), blue=rng.random((T, R, 3)) < 0.5, wheels=f(T, R, 2),
        status=rng.integers(0, 3, (T, R)).astype(np.int8),
        acting=rng.integers(-1, 9, (T, R)).astype(np.int16),
        relocated=rng.random(T) < 0.1,
    )


def copy(log: TrajectoryLog) -> TrajectoryLog:
    return TrajectoryLog(**{k: np.array(getattr(log, k)) for k in
                            ("poses", "frisbee", "vblue", "vup", "vattr", "vprox", "prox", "blue", "wheels",
                             "status", "acting", "relocated")})


def test_identical_logs_agree():
    a = make_log()
    assert first_divergence(a, copy(a)) is None


def test_signed_zero_is_not_a_difference():
    a = make_log()
    a.wheels[4, 1, 0] = 0.0
    b = copy(a)
    b.wheels[4, 1, 0] = -0.0
    assert first_divergence(a, b) is None


def test_first_divergence_names_seed_tick_robot_quantity_and_values():
    a = make_log()
    b = copy(a)
    b.wheels[5, 2, 1] += 1.0
    b.prox[9, 0, 3] += 1.0
    d = first_divergence(a, b, seed=7)
    assert d is not None
    assert (d.seed, d.tick, d.robot, d.quantity) == (7, 5, 2, "wheels")
    assert np.array_equal(d.a, a.wheels[5, 2]) and np.array_equal(d.b, b.wheels[5, 2])
    text = d.describe()
    assert "seed 7" in text and "tick 5" in text and "robot 2" in text and "wheels" in text


def test_earliest_tick_wins_and_arena_quantities_have_no_robot():
    a = make_log()
    b = copy(a)
    b.wheels[5, 0, 0] += 1.0
    b.frisbee[3, 1] += 1.0
    d = first_divergence(a, b)
    assert d is not None and (d.tick, d.robot, d.quantity) == (3, None, "frisbee")


def test_status_and_acting_are_not_compared_unless_asked():
    a = make_log()
    b = copy(a)
    b.acting[2, 1] += 1
    b.status[6, 0] = (b.status[6, 0] + 1) % 3
    assert first_divergence(a, b) is None
    d = first_divergence(a, b, quantities=("status",))
    assert d is not None and (d.tick, d.robot) == (6, 0)


def test_length_mismatch_is_a_divergence():
    a = make_log()
    b = copy(a)
    b.relocated = b.relocated[:-2]
    d = first_divergence(a, b)
    assert d is not None and "length" in d.quantity


class InterpreterLogger:
    """log(tree, seed): R robots ticked by the reference interpreter on random
    sensors drawn from the seed; the wheels form the log (as the simulator's)."""

    def __call__(self, tree, seed):
        rng = np.random.default_rng(seed)
        wheels = np.zeros((T, R, 2), np.float32)
        status = np.zeros((T, R), np.int8)
        it = Interpreter(tree)
        states = [it.new_state() for _ in range(R)]
        for t in range(T):
            for r in range(R):
                blue = tuple(bool(x) for x in rng.random(3) < 0.5)
                vb = (np.float32(1), np.float32(0)) if blue[1] else (np.float32(0), np.float32(0))
                s = Sensors(vblue=vb, vattr=(np.float32(rng.normal()), np.float32(rng.normal())),
                            blue=blue)  # type: ignore[arg-type]
                res = it.tick(states[r], s, seed=seed, robot=r, tick=t)
                wheels[t, r] = (res.left, res.right)
                status[t, r] = res.status
        return type("Log", (), {"wheels": wheels, "status": status})()


def test_compare_and_group_with_interpreter_logs():
    a = parse("(sel avoiding (seq (invert (invert bfront)) (movv vscr vattr) (movcv vgoal 1 0)) "
              "(seqm (prob 0.5 :key 3) (movv vgoal vattr) running))")
    a_reduced = reduce_tree(a).tree
    b = parse("(sel avoiding (seq bfront (movcv vgoal 1 0)) (movv vgoal vattr))")  # no prob: differs
    log = InterpreterLogger()
    seeds = [0, 1, 2]
    assert compare_trees(a, a_reduced, seeds, log) is None
    d = compare_trees(a, b, seeds, log)
    assert d is not None and d.quantity == "wheels"
    assert group_equivalent([a, b, a_reduced], seeds, log) == [[0, 2], [1]]
