"""Perturbation and scaling studies (btlang.analysis.perturb, .scaling; btc perturb, btc scale)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from btlang.analysis.perturb import Starts, binned, draw_starts, simulate_starts, valid
from btlang.analysis.scaling import parse_sizes, superlinear_range
from btlang.cli.main import main
from btlang.errors import BtlangError
from btlang.parser import parse
from runtime.config import SimConfig

TWO = SimConfig(robots=2, seconds=2)


def test_overlaps_with_robots_frisbee_and_walls_are_refused():
    r, big_r = TWO.robot.radius, TWO.arena.frisbee_radius
    ok = [(0.5, 0.0, 0.0), (-0.5, 0.0, 1.0)]
    touching_frisbee = [(r + big_r - 1e-4, 0.0, 0.0), (-0.5, 0.0, 0.0)]
    touching_each_other = [(0.5, 0.0, 0.0), (0.5 + 2 * r - 1e-4, 0.0, 0.0)]
    through_a_wall = [(TWO.arena.half_x - r + 1e-4, 0.0, 0.0), (-0.5, 0.0, 0.0)]
    just_clear = [(r + big_r + 1e-4, 0.0, 0.0), (-(r + big_r + 1e-4), 0.0, 0.0)]
    got = valid(np.array([ok, touching_frisbee, touching_each_other, through_a_wall, just_clear]), TWO)
    assert got.tolist() == [True, False, False, False, True]


def test_starts_are_valid_reproducible_and_their_distances_are_means():
    a = draw_starts(TWO, 500, np.random.default_rng(4))
    b = draw_starts(TWO, 500, np.random.default_rng(4))
    assert np.array_equal(a.poses, b.poses) and a.poses.shape == (500, 2, 3)
    assert valid(a.poses, TWO).all() and a.drawn > 500  # with sigma 0.2 m some overlap the frisbee
    d = [np.mean([math.hypot(x, y) for x, y, _ in robots]) for robots in a.poses]
    np.testing.assert_allclose(a.distance, d)
    assert abs(a.poses[..., 2].std() - 1.5) < 0.15  # headings keep their spread of 1.5 rad


def test_a_study_with_no_room_is_a_clear_error():
    crowd = SimConfig(robots=16)
    with pytest.raises(BtlangError, match=r"only 0 of 10 starting configurations are valid"):
        draw_starts(crowd, 10, np.random.default_rng(0), sigma=(0.0, 0.0, 0.0))


def test_bins_summarise_each_distance_band():
    distance = np.array([0.1, 0.15, 0.2, 0.3, 0.4])
    fitness = np.array([1.0, 3.0, 2.0, -1.0, 5.0])
    rows = binned(distance, fitness, np.array([0.1, 0.25, 0.4]))
    assert [r["runs"] for r in rows] == [3, 2]
    assert (rows[0]["min"], rows[0]["median"], rows[0]["max"]) == (1.0, 2.0, 3.0)
    assert rows[1]["mean"] == 2.0 and rows[1]["to_m"] == 0.4  # the top edge belongs to the last bin
    empty = binned(distance, fitness, np.array([0.0, 0.05, 0.5]))[0]
    assert empty["runs"] == 0 and math.isnan(empty["median"])


def test_the_starts_are_the_ones_simulated():
    """A robot placed just behind the frisbee's +x side facing -x pushes it toward -x; the same
    robot facing +x does not; a robot that never moves scores exactly 0."""
    forward = parse("(sel avoiding (movcv vgoal 1 0))")
    still = parse("(sel avoiding (movcv vgoal 0 0))")
    one = SimConfig(robots=1, seconds=2)
    gap = one.robot.radius + one.arena.frisbee_radius + 0.01
    poses = np.array([[[gap, 0.0, math.pi]], [[gap, 0.0, 0.0]], [[0.6, 0.4, 1.0]]])
    starts = Starts(poses, np.full(3, gap), 3)
    f = simulate_starts(forward, one, starts, seed=0)
    assert f[0] > 0.2 and abs(f[1]) < 0.02
    assert np.array_equal(simulate_starts(still, one, starts, seed=0), np.zeros(3))


def test_btc_perturb_end_to_end(tmp_path, capsys):
    out = tmp_path / "p.json"
    fig = tmp_path / "p.svg"
    args = ["perturb", "examples/forward.bt", "examples/806768.bt", "--sims", "64", "--bins", "4",
            "--seconds", "2", "--seed", "3", "--json", str(out), "-o", str(fig)]
    assert main(args) == 0
    data = json.loads(out.read_text())
    by_tree = {}
    for r in data["rows"]:
        by_tree.setdefault(r["tree"], []).append(r)
    assert sorted(by_tree) == ["806768", "forward"]
    for rows in by_tree.values():
        assert sum(r["runs"] for r in rows) == 64 and [r["bin"] for r in rows] == [1, 2, 3, 4]
    # the same starts for both trees: the bins hold the same runs
    assert [r["runs"] for r in by_tree["forward"]] == [r["runs"] for r in by_tree["806768"]]
    assert fig.read_text().lstrip().startswith("<?xml") and "<svg" in fig.read_text()
    capsys.readouterr()
    assert main(args) == 0  # reproducible
    assert json.loads(out.read_text()) == data


def test_btc_perturb_refuses_bad_settings(tmp_path, capsys):
    assert main(["perturb", "examples/forward.bt", "--robots", "0"]) == 2
    assert main(["perturb", "examples/forward.bt", "-o", str(tmp_path / "p.pdf")]) == 2
    assert "a figure is written as .png or .svg" in capsys.readouterr().err
    assert main(["perturb", "examples/forward.bt", "--robots", "16", "--sigma", "0", "0", "0", "--sims", "5",
                 "--no-figure"]) == 1
    assert "only 0 of 5 starting configurations are valid" in capsys.readouterr().err


def test_sizes_parse_as_ranges_and_lists():
    assert parse_sizes("1-16") == list(range(1, 17))
    assert parse_sizes("4,1-3, 8") == [1, 2, 3, 4, 8]
    for bad in ("0-3", "3-1", "1-17", "x", ""):
        with pytest.raises(ValueError):
            parse_sizes(bad)


def rows(*means: float) -> list[dict]:
    f1 = means[0]
    return [{"robots": n, "superlinear": None if n == 1 else m > n * f1}
            for n, m in enumerate(means, start=1)]


def test_the_superlinear_range_starts_at_two_and_stops_at_the_first_gap():
    assert superlinear_range(rows(0.05, 0.15, 0.19, 0.19, 0.5)) == (2, 3)
    assert superlinear_range(rows(0.05, 0.09, 0.2)) is None  # 2 is not: no range, whatever follows
    assert superlinear_range(rows(0.01, 0.1, 0.2, 0.3)) == (2, 4)
    skipping = [{"robots": 1, "superlinear": None}, {"robots": 2, "superlinear": True},
                {"robots": 4, "superlinear": True}]
    assert superlinear_range(skipping) == (2, 2)


def test_btc_scale_end_to_end(tmp_path, capsys):
    from runtime import api

    out = tmp_path / "s.json"
    assert main(["scale", "examples/806768.bt", "--robots", "1,2", "--runs", "16", "--seconds", "3",
                 "--seed", "5", "--json", str(out), "--no-figure"]) == 0
    data = json.loads(out.read_text())
    tree = parse(open("examples/806768.bt").read())
    means = [float(np.mean(api.simulate(tree, SimConfig(robots=n, seconds=3), sims=16, seed=5).f_raw))
             for n in (1, 2)]
    assert [r["mean"] for r in data["rows"]] == pytest.approx(means)
    assert data["rows"][1]["linear"] == pytest.approx(2 * means[0])
    assert data["rows"][1]["superlinear"] == (means[1] > 2 * means[0])
    assert main(["scale", "examples/806768.bt", "--robots", "0-3"]) == 2
    assert "--robots 0-3: sizes must lie in 1..16" in capsys.readouterr().err


def test_btc_scale_refuses_an_address_without_ray_and_one_that_does_not_answer(tmp_path, capsys):
    out = tmp_path / "s.json"
    flags = ["scale", "examples/806768.bt", "--robots", "1,2", "--runs", "4", "--json", str(out),
             "--no-figure"]
    assert main([*flags, "--address", "127.0.0.1:6379"]) == 2
    assert capsys.readouterr().err == "btc scale: error: --address needs --engine ray\n"
    assert main([*flags, "--engine", "ray", "--address", "127.0.0.1:1"]) == 1
    assert capsys.readouterr().err == ("btc scale: error: cannot reach the Ray cluster at 127.0.0.1:1: "
                                       "Connection refused (is `ray start --head` running there?)\n")
    assert list(tmp_path.iterdir()) == []
