"""`btc som`: standardising segment metrics, clustering them on a self-organising map, the
per-cell summaries, the Figure 2a drawing and the command's output and errors."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from btlang.analysis import som
from btlang.analysis.metrics import METRICS
from btlang.analysis.segments import SegmentRecord
from btlang.cli.main import main
from btlang.evolution.store import RunStore


def record(f: float | None, metrics: list[float] | None, segment: int = 1) -> SegmentRecord:
    values = None if metrics is None else dict(zip(METRICS, metrics, strict=True))
    return SegmentRecord("r", segment, 0.0, 1.0, f, ("(success)",), (1,), values)


# -- the library, on data with known answers -------------------------------------------------

def test_standardise_known_matrix():
    x = np.array([[1.0, 5.0, 0.0], [3.0, 5.0, 4.0], [5.0, 5.0, 8.0]])
    z, mean, std = som.standardise(x)
    assert mean.tolist() == [3.0, 5.0, 4.0]
    # population std: sqrt(((1-3)^2 + 0 + (5-3)^2) / 3) = sqrt(8/3); the constant column has 0
    assert std == pytest.approx([math.sqrt(8 / 3), 0.0, math.sqrt(32 / 3)])
    s = math.sqrt(3 / 2)  # 2 / sqrt(8/3)
    assert z == pytest.approx(np.array([[-s, 0.0, -s], [0.0, 0.0, 0.0], [s, 0.0, s]]))
    assert z.mean(axis=0) == pytest.approx([0, 0, 0]) and z[:, [0, 2]].std(axis=0) == pytest.approx([1, 1])


def test_standardise_single_row_is_zero():
    z, _, std = som.standardise(np.array([[2.0, -1.0]]))
    assert z.tolist() == [[0.0, 0.0]] and std.tolist() == [0.0, 0.0]


def test_default_grid_is_about_five_root_n_cells():
    for n in (1, 4, 12, 33, 100):
        rows, cols = som.default_grid(n)
        assert rows <= cols and rows >= 2
        assert abs(rows * cols - 5 * math.sqrt(n)) <= cols  # within one row of the rule of thumb
    assert som.default_grid(33) == (5, 6)


def test_separated_groups_fall_in_different_cells_and_identical_vectors_together():
    rng = np.random.default_rng(1)
    a = [[3.0 + rng.normal(0, 0.05) for _ in METRICS] for _ in range(8)]
    b = [[-3.0 + rng.normal(0, 0.05) for _ in METRICS] for _ in range(8)]
    twin = [0.5, -0.5, 0.5, -0.5, 0.5]
    segments = [record(0.5, v, k) for k, v in enumerate(a + b + [twin, twin, twin], 1)]
    trained = som.cluster(segments, 3, 3, 2000, seed=0)
    cells_a, cells_b = set(trained.cell_of[:8]), set(trained.cell_of[8:16])
    assert cells_a.isdisjoint(cells_b)
    assert len(set(trained.cell_of[16:])) == 1
    # every segment's cell is its nearest unit (checked here by brute force)
    flat = trained.weights.reshape(9, 5)
    for i, c in enumerate(trained.cell_of):
        d = [float(np.sum((trained.z[i] - w) ** 2)) for w in flat]
        assert d[c - 1] == min(d)
    # the same seed gives the same map
    again = som.cluster(segments, 3, 3, 2000, seed=0)
    assert again.cell_of == trained.cell_of and np.array_equal(again.weights, trained.weights)


def test_cell_summaries_by_hand():
    raw = np.array([[1.0, 2, 3, 4, 5], [3.0, 2, 1, 0, 1], [10.0, 10, 10, 10, 10]])
    z = raw / 10
    cells = som.cell_summaries([1, 1, 4], [0.2, 0.4, 0.9], raw, z, rows=2, cols=2)
    assert [(c.number, c.row, c.col, c.members) for c in cells] == \
        [(1, 0, 0, (0, 1)), (2, 0, 1, ()), (3, 1, 0, ()), (4, 1, 1, (2,))]
    assert cells[0].mean_f == pytest.approx(0.3) and cells[3].mean_f == pytest.approx(0.9)
    assert cells[0].mean_metrics == pytest.approx(dict(zip(METRICS, [2.0, 2, 2, 2, 3], strict=True)))
    assert cells[0].mean_z == pytest.approx(dict(zip(METRICS, [0.2, 0.2, 0.2, 0.2, 0.3], strict=True)))
    assert cells[1].mean_f is None and cells[1].mean_metrics is None


def test_wedge_radii_span_the_selected_data():
    z = np.array([[0.0, 1, 5, 2, 2], [2.0, 3, 5, 2, 6]])
    radii = som.wedge_radii(dict(zip(METRICS, [1.0, 3, 5, 2, 3], strict=True)), z)
    assert radii == pytest.approx(dict(zip(METRICS, [0.5, 1.0, 0.0, 0.0, 0.25], strict=True)))


def test_select_keeps_f_above_threshold_with_logs():
    ok, low, none_f, no_log = (record(0.3, [1] * 5), record(0.1, [1] * 5), record(None, [1] * 5),
                               record(0.5, None))
    nan = record(0.4, [1, 1, 1, 1, float("nan")])
    chosen = som.select([ok, low, none_f, no_log, nan], 0.1)
    assert chosen.chosen == (ok,) and chosen.without_log == (no_log,) and chosen.not_finite == (nan,)
    assert chosen.considered == 5


def test_draw_writes_png_and_svg(tmp_path):
    segments = [record(0.1 * k, [k, k % 2, 0, 1, 2 * k], k) for k in range(1, 6)]
    trained = som.cluster(segments, 2, 2, 200)
    som.draw(trained, str(tmp_path / "m.png"))
    som.draw(trained, str(tmp_path / "m.svg"))
    assert (tmp_path / "m.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<svg" in (tmp_path / "m.svg").read_text()[:500]


# -- the command, on one small real run --------------------------------------------------------

@pytest.fixture(scope="module")
def run_dir(real_swarm_run):
    return real_swarm_run  # tests/conftest.py: one small run with the real swarm, shared


def stored_segments(run) -> list[dict]:
    store = RunStore.open(run)
    try:
        return store.segments()
    finally:
        store.close(status=None)


def test_cli_table_figure_and_json(run_dir, tmp_path, capsys):
    segs = stored_segments(run_dir)
    assert len(segs) >= 2
    capsys.readouterr()
    fig, js = tmp_path / "som.png", tmp_path / "som.json"
    rc = main(["som", str(run_dir), "--min-fitness", "-100", "--grid", "2x3", "-o", str(fig),
               "--json", str(js)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "segments by cell" in out and "quantization error" in out
    assert f"wrote {fig}" in out and f"wrote {js}" in out
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads(js.read_text())
    assert data["columns"] == ["cell", "row", "col", "n", "f", *METRICS]
    assert [r["cell"] for r in data["rows"]] == [1, 2, 3, 4, 5, 6]
    assert [(r["row"], r["col"]) for r in data["rows"]] == [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]
    members = data["members"]
    assert sorted(m["segment"] for m in members) == [s["segment"] for s in segs]
    assert sum(r["n"] for r in data["rows"]) == len(segs)
    f_of = {s["segment"]: s["f_real"] for s in segs}
    for r in data["rows"]:
        mine = [f_of[m["segment"]] for m in members if m["cell"] == r["cell"]]
        assert r["n"] == len(mine)
        if mine:
            assert r["f"] == pytest.approx(sum(mine) / len(mine))
        else:
            assert r["f"] is None and r["energy"] is None
    for m in members:  # every member names its run and the smallest ids of its robots' trees
        assert m["run"] == str(run_dir) and m["controllers"] == sorted(m["controllers"])
    assert data["map"]["rows"] == 2 and data["map"]["cols"] == 3 and data["map"]["seed"] == 0
    assert data["map"]["iterations"] == 3000  # 500 per cell
    assert set(data["standardisation"]["mean"]) == set(METRICS)
    # a member line of the printed listing: cell, run, segment
    first = members[0]
    assert any(line.split()[:3] == [str(first["cell"]), str(run_dir), str(first["segment"])]
               for line in out.splitlines())
    # the same seed, the same clustering; written as SVG this time
    svg = tmp_path / "som.svg"
    assert main(["som", str(run_dir), "--min-fitness", "-100", "--grid", "2x3", "-o", str(svg),
                 "--json", str(tmp_path / "again.json")]) == 0
    assert json.loads((tmp_path / "again.json").read_text())["members"] == members
    assert "<svg" in svg.read_text()[:500]


def test_cli_errors(run_dir, tmp_path, capsys):
    capsys.readouterr()
    assert main(["som", str(tmp_path), "--no-figure"]) == 1
    assert capsys.readouterr().err == \
        f"btc som: error: {tmp_path}: not a run directory (no run.sqlite in it)\n"
    n = len(stored_segments(run_dir))
    assert main(["som", str(run_dir), "--min-fitness", "1000", "--no-figure"]) == 1
    assert capsys.readouterr().err == (f"btc som: error: no segment has f > 1000 (of {n} segment(s) in 1 "
                                       "run(s))\n")
    assert main(["som", str(tmp_path / "missing"), "--no-figure"]) == 1
    assert capsys.readouterr().err == f"btc som: error: {tmp_path / 'missing'}: no such file or directory\n"
    for bad in (["--grid", "3y4"], ["--grid", "0x4"], ["--iterations", "0"], ["--min-fitness", "nan"]):
        with pytest.raises(SystemExit) as e:
            main(["som", str(run_dir), *bad])
        assert e.value.code == 2
    assert main(["som", str(run_dir), "-o", str(tmp_path / "som.txt")]) == 2
    assert main(["som", str(run_dir), str(run_dir), "--no-figure"]) == 2
    capsys.readouterr()


def test_cli_skips_segments_without_logs(run_dir, tmp_path, capsys):
    copy = tmp_path / "nolog"
    shutil.copytree(run_dir, copy)
    shutil.rmtree(copy / "logs")
    n = len(stored_segments(copy))
    capsys.readouterr()
    assert main(["som", str(copy), "--min-fitness", "-100", "--no-figure"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(f"btc som: note: skipped {n} segment(s) with f > -100 whose run kept no log: "
                             f"{copy} 1, ")
    assert err[1] == (f"btc som: error: none of the {n} segment(s) with f > -100 has measurable metrics "
                      "(a trajectory log logs/segment_NN.npz of 2+ ticks)")
    # pooled with the run that kept its logs: the logged segments are clustered, the others noted
    js = tmp_path / "pooled.json"
    assert main(["som", str(run_dir), str(copy), "--min-fitness", "-100", "--no-figure",
                 "--json", str(js)]) == 0
    assert "note: skipped" in capsys.readouterr().err
    assert {m["run"] for m in json.loads(js.read_text())["members"]} == {str(run_dir)}


def test_cli_interrupted_writes_nothing(run_dir, tmp_path, capsys, monkeypatch):
    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(som, "train", stop)
    js = tmp_path / "x.json"
    assert main(["som", str(run_dir), "--min-fitness", "-100", "-o", str(tmp_path / "x.png"),
                 "--json", str(js)]) == 130
    assert capsys.readouterr().err == "btc som: interrupted\n"
    assert not js.exists() and not (tmp_path / "x.png").exists()
