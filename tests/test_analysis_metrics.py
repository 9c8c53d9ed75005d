"""Behaviour metrics (btlang.analysis.metrics, btc metrics) on hand-built logs whose metrics are
known in closed form, and on real logs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from btlang.analysis.metrics import METRICS, Geometry, behaviour_metrics
from btlang.cli.main import main
from btlang.errors import BtlangError

G = Geometry(robot_radius=0.04, frisbee_radius=0.1, dt=0.1)  # push zone 0.16 m, loiter to 0.3 m


def log_arrays(positions: list[list[tuple[float, float, float]]], wheels: list[list[tuple[float, float]]]):
    """poses [T+1, R, 3] (row 0 a start far away), frisbee at the origin, wheels [T, R, 2]."""
    p = np.array(positions, np.float64)
    poses = np.concatenate([np.full((1, *p.shape[1:]), 5.0), p])
    return poses, np.zeros((len(p) + 1, 2)), np.array(wheels, np.float64)


def test_zones_headings_and_speeds_in_closed_form():
    # tick 1: robot 0 pushing (0.15 m) facing 0, robot 1 pushing (0.16 m, on the edge) facing pi/2,
    #         robot 2 loitering (0.2 m), robot 3 far (1 m)
    # tick 2: robots 0 and 1 pushing, both facing 0; robot 2 exactly at 3 R (loitering); robot 3 far
    t1 = [(0.15, 0, 0), (0, 0.16, math.pi / 2), (0.2, 0, 1.0), (1.0, 0, 0)]
    t2 = [(-0.1, 0, 0), (0, -0.12, 0), (0, 0.3, 2.0), (0, 0.5, 0)]
    wheels = [[(0.1, -0.1)] * 4, [(0.05, 0.05)] * 4]
    m = behaviour_metrics(*log_arrays([t1, t2], wheels), G)
    assert m["push"] == pytest.approx((2 / 4 + 2 / 4) / 2)
    assert m["loiter"] == pytest.approx((1 / 4 + 1 / 4) / 2)
    # tick 1: |(1, 0) + (0, 1)| / 2 = sqrt(2)/2; tick 2: |(1, 0) + (1, 0)| / 2 = 1
    assert m["coop"] == pytest.approx((math.sqrt(2) / 2 + 1) / 2)
    assert m["energy"] == pytest.approx((4 * 0.2 + 4 * 0.1) / 2)
    # one change of speed: per robot |0.05 - 0.1| / 0.1 + |0.05 + 0.1| / 0.1 = 0.5 + 1.5
    assert m["accel"] == pytest.approx(4 * 2.0)


def test_nobody_pushing_means_no_cooperation_and_a_steady_swarm_no_acceleration():
    far = [[(0.9, 0.5, 0.3), (-0.9, -0.5, 2.0)]] * 5
    m = behaviour_metrics(*log_arrays(far, [[(0.13, 0.13), (-0.02, 0.07)]] * 5), G)
    assert m["push"] == 0 and m["loiter"] == 0 and m["coop"] == 0 and m["accel"] == 0
    assert m["energy"] == pytest.approx(0.26 + 0.09)


def test_the_frisbee_moving_moves_the_zones():
    poses, frisbee, wheels = log_arrays([[(0.5, 0.0, 0.0)]], [[(0.0, 0.0)]])
    frisbee[1] = (0.4, 0.0)  # the robot is 0.1 m from the frisbee's centre at the end of the tick
    m = behaviour_metrics(poses, frisbee, wheels, G)
    assert m["push"] == 1 and m["coop"] == 1 and math.isnan(m["accel"])  # one tick: no change of speed


def test_a_robot_moves_from_loitering_to_pushing_over_many_ticks():
    ticks = 40
    d = np.linspace(0.29, 0.11, ticks)  # straight in along x, facing the frisbee
    positions = [[(float(x), 0.0, math.pi)] for x in d]
    m = behaviour_metrics(*log_arrays(positions, [[(0.1, 0.1)]] * ticks), G)
    pushing = int((d <= 0.16).sum())
    assert m["push"] == pytest.approx(pushing / ticks)
    assert m["loiter"] == pytest.approx((ticks - pushing) / ticks)
    assert m["coop"] == pytest.approx(pushing / ticks)


def test_log_meta_sizes_are_validated():
    default = G
    assert Geometry.of_log({}, default) == default
    assert Geometry.of_log({"robot_radius": 0.05}, default).robot_radius == 0.05
    for bad in ("x", -1.0, float("nan"), True, None):
        with pytest.raises(BtlangError, match="robot_radius"):
            Geometry.of_log({"robot_radius": bad}, default)


def test_btc_metrics_of_a_simulated_log(tmp_path, capsys):
    from btlang.parser import parse
    from runtime import api
    from runtime.config import SimConfig

    world = SimConfig(robots=2, seconds=4)
    log = api.log_trajectory(parse("(sel avoiding (movcv vgoal 1 0))"), world, seed=1)
    path = tmp_path / "run.npz"
    log.save(str(path))
    assert log.meta["robot_radius"] == world.robot.radius
    out_json = tmp_path / "m.json"
    assert main(["metrics", str(path), "--json", str(out_json)]) == 0
    printed = capsys.readouterr().out
    assert "energy" in printed and str(path) in printed
    row = json.loads(out_json.read_text())["rows"][0]
    # every robot drives both wheels forward: energy is the sum of the logged wheel speeds
    speeds = np.abs(log.wheels.astype(np.float64)).sum(axis=(1, 2))
    assert row["energy"] == pytest.approx(float(speeds.mean()))
    assert 0 <= row["push"] <= 1 and 0 <= row["loiter"] <= 1 and 0 <= row["coop"] <= 1


def test_btc_metrics_refuses_what_is_not_a_log_or_a_run(tmp_path, capsys):
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    assert main(["metrics", str(text)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"btc metrics: error: {text}:") and "\n" not in err
    assert main(["metrics", str(tmp_path)]) == 1
    expected = f"btc metrics: error: {tmp_path}: not a run directory (no run.sqlite in it)"
    assert capsys.readouterr().err.strip() == expected
    assert main(["metrics", str(tmp_path / "missing.npz")]) == 1
    assert "no such file or directory" in capsys.readouterr().err


def test_btc_metrics_of_a_run_reads_every_segment_and_its_own_log(real_swarm_run, tmp_path, capsys):
    import shutil

    from btlang.analysis.segments import log_metrics
    from btlang.evolution.store import RunStore

    moved = tmp_path / "moved"  # a run folder that was copied reads its own logs, not the recorded paths
    shutil.copytree(real_swarm_run, moved)
    (moved / "logs" / "segment_01.npz").unlink()  # the original's is still there
    capsys.readouterr()
    out_json = tmp_path / "segments.json"
    assert main(["metrics", str(moved), "--json", str(out_json)]) == 0
    rows = json.loads(out_json.read_text())["rows"]
    with RunStore.open(moved) as store:
        segments = store.segments()
        store_ids = {store.first_id_of_tree(t) for s in segments for t in s["trees"]}
    assert len(segments) >= 2
    numbers = list(range(1, len(segments) + 1))
    assert [r["segment"] for r in rows] == [s["segment"] for s in segments] == numbers
    assert all(rows[0][m] is None for m in METRICS)  # its log is gone from this folder
    for row, seg in zip(rows[1:], segments[1:], strict=True):
        assert row["f"] == pytest.approx(seg["f_real"])
        expected = log_metrics(moved / "logs" / f"segment_{seg['segment']:02d}.npz")
        assert {k: row[k] for k in expected} == pytest.approx(expected)
        assert {int(i) for i in row["controllers"].split()} <= store_ids
