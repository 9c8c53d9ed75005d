"""``btlang.experiment`` and ``open_experiment`` (docs/api.md) at a tiny size, against ``btc
experiment`` with the same settings: the same Table 2 (``table2.json``'s rows) and runs, each
folder readable and continuable by the other, progress after every generation, an experiment
stopped by its progress callback continued to the same results (on the Ray engine's path, with
Ray's task runner replaced by an in-process one), and bad input a one-line error with nothing
made. Every simulation is four robots, so the file compiles one simulator module per world."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

import btlang
from btlang.cli.main import main

CONFIG = btlang.EAConfig.preset("default", islands=2, pop=16, elite=4, migrants=8, generations=3, robots=4,
                                seconds=5, swap_every=12)
FLAGS = ["--runs", "2", "--islands", "2", "--pop", "16", "--generations", "3", "--robots", "4", "--seconds",
         "5", "--swap-every", "12", "--fresh", "8", "--quiet"]


def plain(rows: list[dict]) -> list[dict]:
    """Rows as table2.json holds them (NaN as null)."""
    return [{k: None if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()} for r in rows]


def figures(history) -> list[tuple]:
    """A run's history without its wall times."""
    return [(g.generation, g.best, g.mean, g.experiment_time) for g in history]


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> tuple[btlang.Experiment, Path, list]:
    """The same tiny experiment twice: through the API (with its progress calls) and by btc experiment."""
    base = tmp_path_factory.mktemp("experiments")
    seen: list = []
    exp = btlang.experiment(CONFIG, 2, base / "api", fresh=8, progress=lambda k, g: seen.append((k, g)))
    assert main(["experiment", *FLAGS, "--out", str(base / "cli")]) == 0
    return exp, base / "cli", seen


def test_table2_and_the_runs_are_btc_experiments(made):
    exp, cli, seen = made
    columns, rows = exp.table2()
    written = json.loads((cli / "table2.json").read_text())
    assert columns == written["columns"] and plain(rows) == written["rows"]
    assert [r["run"] for r in rows] == ["1", "2", "mean", "σ"] and "f_real1" in columns
    assert exp.finished and exp.seeds == (0, 1) and (exp.config, exp.fresh) == (CONFIG, 8)
    theirs = btlang.open_experiment(cli)
    assert theirs.config == exp.config and theirs.table2() == (columns, rows)
    for k, (mine, other) in enumerate(zip(exp.runs, theirs.runs, strict=True), start=1):
        assert mine.directory == exp.directory / f"run-0{k}" and mine.config.seed == k - 1
        assert (mine.config, mine.champion) == (other.config, other.champion)
        assert figures(mine.history) == figures(other.history)
        assert tuple(g for j, g in seen if j == k) == mine.history  # progress saw what the store holds
    assert [(k, g.generation) for k, g in seen] == [(1, 0), (1, 1), (1, 2), (2, 0), (2, 1), (2, 2)]
    assert main(["experiment", "--resume", str(exp.directory), "--quiet"]) == 0  # the CLI reads its plan
    assert json.loads((exp.directory / "table2.json").read_text())["rows"] == written["rows"]


def test_table2_frame_and_figure2(made, tmp_path, monkeypatch):
    exp, _, _ = made
    columns, rows = exp.table2()
    frame = exp.table2_frame()
    assert list(frame.columns) == columns and frame["run"].tolist() == ["1", "2", "mean", "σ"]
    assert frame["f_EA"].tolist() == pytest.approx([r["f_EA"] for r in rows])
    assert frame["seed"].tolist()[:2] == [0, 1]
    assert frame["seed"].isna().tolist() == [False, False, True, True]
    exp.figure2(tmp_path / "figure2.png")
    assert (tmp_path / "figure2.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(btlang.UsageError, match="png or .svg"):
        exp.figure2(tmp_path / "figure2.pdf")
    kept = exp.directory / "run-01" / "trails.png"  # a file of a run folder: never written over
    kept.write_bytes(b"the run's own figure")
    disguised = tmp_path / "store.svg"  # an SQLite database (a run store?) under a figure's name
    disguised.write_bytes(b"SQLite format 3\x00 and the rest of a store")
    for target, message in [(kept, "is a file of a run folder; refusing to write over it"),
                            (disguised, "is an SQLite database")]:
        before = target.read_bytes()
        with pytest.raises(btlang.UsageError, match=message):
            exp.figure2(target)
        assert target.read_bytes() == before
    monkeypatch.setitem(sys.modules, "pandas", None)  # as if pandas were not installed
    with pytest.raises(ImportError, match="needs pandas"):
        exp.table2_frame()


def test_a_stopped_experiment_continues_to_the_same_results_and_another_plan_is_refused(made, tmp_path,
                                                                                       monkeypatch):
    from btlang.api import experiments
    from btlang.evolution import ray_engine
    from btlang.evolution.experiment import run_directory, run_one

    exp, _, _ = made
    out = tmp_path / "stopped"
    stopped = btlang.experiment(CONFIG, 2, out, fresh=8, progress=lambda k, g: g.generation != 1)
    assert not stopped.finished and stopped.runs[1] is None
    assert (stopped.runs[0].status, stopped.runs[0].generations) == ("interrupted", 2)
    assert btlang.open_experiment(out).runs[0].history == stopped.runs[0].history

    def in_process(plan, where, runs, address, tick, fitness):  # ray_engine.run_all without Ray
        for k in runs:
            assert run_one(plan.run_config(k), run_directory(where, k), plan.fresh, progress=lambda s: tick(),
                           fitness=fitness)
        return {}

    monkeypatch.setattr(ray_engine, "run_all", in_process)
    monkeypatch.setattr(experiments, "POLL_S", 0.0)
    seen: list = []
    again = btlang.experiment(CONFIG, 2, out, fresh=8, engine="ray",
                              progress=lambda k, g: seen.append((k, g)))
    assert again.finished and plain(again.table2()[1]) == plain(exp.table2()[1])
    assert [(k, g.generation) for k, g in seen] == [(1, 2), (2, 0), (2, 1), (2, 2)]  # only the new ones
    assert [figures(r.history) for r in again.runs] == [figures(r.history) for r in exp.runs]
    with pytest.raises(btlang.BtlangError, match=r"holds another experiment \(seed 0 there, 7 asked\)"):
        btlang.experiment(CONFIG.with_overrides(seed=7), 2, out, fresh=8)
    with pytest.raises(btlang.BtlangError, match=r"\(runs 2 there, 3 asked, fresh 8 there, 0 asked\)"):
        btlang.experiment(CONFIG, 3, out, fresh=0)


def test_bad_input_is_a_one_line_error_and_makes_nothing(tmp_path):
    good = {"config": CONFIG, "runs": 2, "directory": tmp_path / "x"}
    usage, bad = btlang.UsageError, btlang.BtlangError
    for change, error, what in [
            ({"runs": 0}, usage, "runs must be 1..1000"), ({"runs": 2.0}, usage, "runs"),
            ({"fresh": -1}, usage, "fresh"), ({"engine": "spark"}, usage, "engine"),
            ({"address": "10.0.0.1:6379"}, usage, "address needs engine='ray'"),
            ({"config": {"islands": 2}}, usage, "config"),
            ({"progress": 3}, usage, "progress"), ({"directory": 42}, usage, "directory"),
            ({"config": CONFIG.with_overrides(seed=2**32 - 1)}, bad, "seeds"),
            ({"engine": "ray", "address": "127.0.0.1:1"}, bad, "cannot reach the Ray cluster")]:
        with pytest.raises(error, match=what) as e:
            btlang.experiment(**{**good, **change})
        assert "\n" not in str(e.value)
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    with pytest.raises(btlang.BtlangError, match="is not empty"):
        btlang.experiment(CONFIG, 2, tmp_path / "full")
    with pytest.raises(btlang.BtlangError, match="not an experiment folder"):
        btlang.open_experiment(tmp_path / "full")
    with pytest.raises(btlang.UsageError, match="directory"):
        btlang.open_experiment(None)  # type: ignore[arg-type]
