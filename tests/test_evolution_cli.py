"""``btc evolve`` end to end with the real simulator, at tiny settings: outputs on disk,
the run store, the real swarm's segments, and resume reproducing the uninterrupted run."""

from __future__ import annotations

import json

import pytest

from btlang.ast import strip_prefix
from btlang.cli.main import main
from btlang.evolution.store import RunStore
from btlang.parser import parse, parse_file

TINY = ["--islands", "2", "--pop", "16", "--seconds", "10", "--robots", "4", "--seed", "5",
        "--swap-every", "10", "--fresh", "16"]


def evolve(*argv: str) -> int:
    return main(["evolve", *argv])


def checkpoint(run) -> dict:
    state = json.loads((run / "checkpoint.json").read_text())
    for h in state["history"]:
        h.pop("wall_seconds")
        h.pop("eval_seconds")
    return state


def test_tiny_run_writes_everything(tmp_path, capsys):
    out = tmp_path / "run"
    assert evolve(*TINY, "--generations", "3", "--out", str(out)) == 0
    text = capsys.readouterr().out
    assert "gen   3/3" in text and "sims/s" in text and str(out / "best.bt") in text
    assert "EA fitness" in text and "fresh fitness over 16 held-out runs" in text
    best, reduced = parse_file(str(out / "best.bt")), parse_file(str(out / "best.reduced.bt"))
    assert best.root.op == "sel" and reduced.root is not None
    header = (out / "best.bt").read_text().splitlines()[:2]
    assert "over 16 held-out runs" in header[0] and "EA fitness" in header[1]
    store = RunStore.open(out)
    try:
        fresh = store.fresh()  # best fresh mean first
        assert fresh and all(r["n"] == 16 for r in fresh)
        assert max(r["mean"] for r in fresh) == fresh[0]["mean"]
        assert strip_prefix(best.root) == parse(fresh[0]["tree"])  # best.bt is the fresh-best
        gens = store.generations()
        recorded = sorted((g["island"], g["generation"]) for g in gens)
        assert recorded == [(i, g) for i in (0, 1) for g in (0, 1, 2)]
        assert len(store.population(0, 2)) == 16
        segments = store.segments()
        assert [s["segment"] for s in segments] == [1, 2, 3]  # swaps at 10, 20, 30 s of 36.6 s
        assert all((out / s["log_path"]).is_file() for s in segments)
    finally:
        store.close(None)


def test_the_final_race_is_announced_and_races_the_elite(tmp_path, capsys):
    out = tmp_path / "race"
    assert evolve(*TINY, "--generations", "4", "--final-race", "0.5", "--no-real-swarm", "--fresh", "0",
                  "--out", str(out)) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("gen ")]
    assert [("final race (the elite only; population mean: the elite's)" in line) for line in lines] == [
        False, False, True, True]
    store = RunStore.open(out)
    try:  # the elite (pop/4 = 4 of 16) took every simulation of the two race generations, 4 each
        last = sorted(store.population(0, 3), key=lambda r: -r["n_evals"])
        assert store.config["final_race"] == 0.5
        assert sum(r["n_evals"] for r in last) >= 2 * 16 and last[0]["n_evals"] >= 8
    finally:
        store.close(None)


def test_resume_reproduces_the_uninterrupted_run(tmp_path):
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert evolve(*TINY, "--generations", "4", "--out", str(whole), "--quiet") == 0
    assert evolve(*TINY, "--generations", "2", "--out", str(part), "--quiet") == 0
    assert evolve("--resume", str(part), "--generations", "4", "--quiet", "--fresh", "16") == 0
    a, b = checkpoint(whole), checkpoint(part)
    assert a["generation"] == b["generation"] == 4
    assert a["islands"] == b["islands"]  # populations, statistics, heritage, RNG states
    means = {ind["mean"] for isl in a["islands"] for ind in isl["population"]}
    assert len(means) > 3  # a non-trivial run: the fitness differs between individuals
    assert a["history"] == b["history"] and a["segments"] != [] and [
        (s["segment"], s["f_real"], s["trees"]) for s in a["segments"]] == [
        (s["segment"], s["f_real"], s["trees"]) for s in b["segments"]]
    assert (whole / "best.bt").read_text() == (part / "best.bt").read_text()


def test_bad_settings_are_clear_errors(tmp_path, capsys):
    """A bad flag value is bad usage (exit 2); a bad file is bad input (exit 1); nothing is
    written either way."""
    assert evolve("--pop", "1", "--out", str(tmp_path / "x")) == 2
    assert "pop must be in 2..100000" in capsys.readouterr().err and not (tmp_path / "x").exists()
    assert evolve("--profile", "moon", "--out", str(tmp_path / "y")) == 2
    assert "unknown physics profile" in capsys.readouterr().err and not (tmp_path / "y").exists()
    model = tmp_path / "model.json"
    model.write_text('{"robot": {"rab_min": 0.6, "rab_max": 0.5}}')
    assert evolve("--model", str(model), "--out", str(tmp_path / "z")) == 1
    assert "rab_min (0.6) must be below" in capsys.readouterr().err and not (tmp_path / "z").exists()
    # The real swarm's segment is a world of its own: shorter than one control step is bad usage.
    assert evolve("--swap-every", "0.05", "--out", str(tmp_path / "s")) == 2
    assert "at least one control step" in capsys.readouterr().err and not (tmp_path / "s").exists()
    assert evolve("--resume", str(tmp_path / "missing")) == 1
    assert "no run store" in capsys.readouterr().err
    assert evolve("--resume", str(tmp_path), "--pop", "8") == 2
    for flag, value, words in (("--minutes", "inf", "expected a positive, finite number, got inf"),
                               ("--seconds", "inf", "expected a positive, finite number, got inf"),
                               ("--seconds", "nan", "expected a positive, finite number, got nan"),
                               ("--seconds", "0.01", "expected at least one control step (0.1 s)")):
        out = tmp_path / f"bad{flag}{value}"
        with pytest.raises(SystemExit) as usage:
            evolve(flag, value, "--out", str(out))
        err = capsys.readouterr().err
        assert usage.value.code == 2 and f"argument {flag}: {words}" in err
        assert not out.exists()


def test_the_ea_is_chosen_by_name_and_kept_by_the_run(tmp_path, capsys):
    from btlang.evolution.config import EA_PRESETS

    paper, default = tmp_path / "paper", tmp_path / "default"
    assert evolve(*TINY, "--generations", "1", "--ea", "paper", "--out", str(paper), "--quiet",
                  "--fresh", "0") == 0
    assert evolve(*TINY, "--generations", "1", "--out", str(default), "--quiet", "--fresh", "0",
                  "--evaluations", "2") == 0
    saved = {run.name: checkpoint(run)["config"] for run in (paper, default)}
    assert saved["paper"]["ea"] == "paper" and saved["paper"]["p_replace"] == 0.25
    assert saved["paper"]["evaluations"] == 1 and saved["paper"]["p_mutant"] == 0.0
    assert saved["default"]["ea"] == "default" and saved["default"]["evaluations"] == 2  # the flag wins
    for name, value in EA_PRESETS["default"].items():
        if name != "evaluations":
            assert saved["default"][name] == value
    store = RunStore.open(default)
    try:
        assert all(row["n_evals"] == 2 for row in store.population(0, 0))  # 2 evaluations each
    finally:
        store.close(None)
    capsys.readouterr()
    for flag in (["--ea", "paper"], ["--evaluations", "3"], ["--crn"], ["--start", "left"],
                 ["--p-mutant", "0.1"], ["--fittest-min-evals", "2"]):
        assert evolve("--resume", str(default), *flag) == 2
        assert f"cannot change {flag[0]}" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        evolve(*TINY, "--ea", "mine", "--out", str(tmp_path / "z"))
    assert stop.value.code == 2 and "invalid choice: 'mine'" in capsys.readouterr().err
    assert evolve(*TINY, "--p-crossover", "0.8", "--p-mutant", "0.5", "--out", str(tmp_path / "w")) == 2
    assert "p_crossover + p_mutant must be at most 1" in capsys.readouterr().err
    assert not (tmp_path / "w").exists()


def test_sigterm_stops_btc_evolve_after_the_generation_and_resume_finishes(tmp_path):
    """SIGTERM (a batch system's stop) is a first Ctrl-C: the run stops after the generation in
    progress, its store says interrupted, not running, and --resume finishes it."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    total = 40  # 8 s at the pace: far more than the signal needs to arrive after generation 3
    cmd = [sys.executable, "-m", "btlang.cli.main", "evolve", "--islands", "1", "--pop", "6",
           "--seconds", "1", "--robots", "2", "--generations", str(total), "--no-real-swarm", "--fresh", "0",
           "--quiet",
           "--bind", "tcp://127.0.0.1:0", "--pace", "0.2", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120

    def recorded() -> int:
        if not (out / "checkpoint.json").exists():
            return 0
        try:
            return int(json.loads((out / "checkpoint.json").read_text())["generation"])
        except (ValueError, KeyError):
            return 0  # caught between two writes: the rename is atomic, but be safe

    while recorded() < 3:
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=120) == 130
    err = proc.stderr.read().decode() if proc.stderr else ""
    assert "Traceback" not in err
    store = RunStore.open(out)
    stopped_at = len(store.generations())
    assert store.info()["status"] == "interrupted"
    store.close(status=None)
    assert 3 <= stopped_at < total
    assert evolve("--resume", str(out), "--quiet") == 0
    store = RunStore.open(out)
    assert [g["generation"] for g in store.generations()] == list(range(total))
    assert store.info()["status"] == "finished"
    store.close(status=None)


def test_a_run_whose_start_failed_starts_again_in_place(tmp_path, capsys):
    """The store is created before the simulator compiles; a start that fails there (or is
    killed) leaves a store without a checkpoint, which a retry reuses instead of refusing."""
    from btlang.evolution.config import EAConfig

    out = tmp_path / "run"
    RunStore.create(out, EAConfig().to_dict()).close("failed")
    assert evolve("--resume", str(out)) == 1
    assert "starts it again in place" in capsys.readouterr().err
    small = ["--islands", "1", "--pop", "6", "--seconds", "1", "--robots", "2", "--generations", "1",
             "--no-real-swarm", "--fresh", "0"]
    assert evolve(*small, "--out", str(out)) == 0
    assert "a run that never began" in capsys.readouterr().out
    store = RunStore.open(out)
    assert len(store.generations()) == 1 and store.info()["status"] == "finished"
    store.close(status=None)
    (out / "checkpoint.json").unlink()  # a run that did begin is never started over
    assert evolve(*small, "--out", str(out)) == 1
    assert "already holds a run" in capsys.readouterr().err
