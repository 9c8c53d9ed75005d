"""The driver scripts in ``examples/drivers/`` as a user runs them (``python SCRIPT ...``): each
takes ``--help``, runs at its tiny size, and writes what the API computes for the same inputs."""

import ast
import csv
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

import btlang

ROOT = Path(__file__).resolve().parents[1]
DRIVERS = ROOT / "examples" / "drivers"
SCRIPTS = sorted(DRIVERS.glob("*.py"))


def run(script: str, *argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(DRIVERS / script), *argv], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_driver_explains_itself_and_offers_a_tiny_size(script):
    done = run(script.name, "--help")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: ") and "--tiny" in done.stdout
    tree = ast.parse(script.read_text())
    modules = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    modules |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert "btlang" in modules and not {m for m in modules if m.startswith("btlang.")}
    used = {n.attr for n in ast.walk(tree)
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "btlang"}
    assert used <= set(btlang.__all__)  # nothing but the public API


def test_evaluate_dir_writes_each_trees_fresh_fitness_and_reports_bad_files(tmp_path):
    trees = {"806768.bt": (ROOT / "examples" / "806768.bt").read_text(),
             "pusher.bt": (ROOT / "examples" / "pusher.bt").read_text(),
             "bad.bt": "(sel avoiding\n  (seq bfront (frobnicate vgoal)))\n"}
    for name, text in trees.items():
        (tmp_path / name).write_text(text)
    out = tmp_path / "results.csv"
    done = run("evaluate_dir.py", str(tmp_path), "--tiny", "--seed", "77", "-o", str(out))
    assert done.returncode == 1  # one file was bad: reported, skipped, and the exit code says so
    bad = tmp_path / "bad.bt"
    assert f"{bad}:2:16: error: unknown node or define 'frobnicate'" in done.stderr
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert [r["file"] for r in rows] == ["806768.bt", "pusher.bt"]
    for r in rows:
        sim = btlang.simulate(btlang.load(tmp_path / r["file"]), btlang.SimConfig(seconds=3), sims=8, seed=77)
        assert float(r["mean"]) == pytest.approx(sim.mean, abs=1e-12)
        assert float(r["ci_low"]) == pytest.approx(sim.mean - sim.ci95)
        assert float(r["ci_high"]) == pytest.approx(sim.mean + sim.ci95)
        assert int(r["sims"]) == 8 and int(r["nodes"]) == len(list(_preorder(sim.tree)))
    assert run("evaluate_dir.py", str(tmp_path / "missing"), "--tiny").returncode == 1


def _preorder(tree: btlang.Node):
    yield tree
    for child in tree.children:
        yield from _preorder(child)


def test_sweep_runs_each_setting_and_reports_its_champions_fresh_fitness(tmp_path):
    done = run("sweep.py", "--tiny", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    rows = json.loads((tmp_path / "sweep.json").read_text())["runs"]
    assert [(r["pop"], r["evaluations"]) for r in rows] == [(16, 1), (16, 2)]
    assert (tmp_path / "sweep.png").read_bytes()[:4] == b"\x89PNG"
    for r in rows:
        opened = btlang.open_run(r["directory"])
        assert (opened.config.pop, opened.config.evaluations, opened.generations) == \
            (r["pop"], r["evaluations"], r["generations"])
        assert opened.fresh[0].mean == r["fresh_mean"] and opened.fresh[0].n == r["fresh_n"] == 8
        assert btlang.parse(r["champion"]) == opened.champion
        assert r["ea_fitness"] == opened.history[-1].ea_fitness


def test_paper_experiment_prints_table2_beside_the_papers_and_saves_figure2(tmp_path):
    out = tmp_path / "experiment"
    done = run("paper_experiment.py", "--tiny", "--out", str(out))
    assert done.returncode == 0, done.stderr
    exp = btlang.open_experiment(out)
    c = exp.config
    assert exp.finished and len(exp.runs) == 2 and exp.fresh == 8
    assert (c.ea, c.islands, c.pop, c.total_generations, c.robots, c.seconds) == ("default", 2, 16, 3, 4, 5.0)
    columns, rows = exp.table2()
    lines = [ln.split() for ln in done.stdout.splitlines()]
    header = next(ln for ln in lines if ln[:2] == ["run", "seed"])
    assert header[:len(columns) - 1] == columns[:-1] and header[-1] == "fresh" and "f_real7" in header
    printed = {ln[0] if ln[0] != "paper" else " ".join(ln[:2]): ln[-len(header):] for ln in lines
               if ln and ln[0] in ("1", "2", "mean", "σ", "paper")}
    for row in rows:  # the experiment's Table 2 as the API reads it back
        for column in ("f_EA", "f_real1", "fresh"):
            assert printed[row["run"]][header.index(column)] == f"{row[column]:.3f}"
    paper = {k: [printed[f"paper {k}"][header.index(f"f_real{j}")] for j in range(1, 8)]
             for k in ("mean", "σ")}
    assert paper == {"mean": ["0.004", "0.003", "0.046", "0.060", "0.061", "0.033", "0.085"],
                     "σ": ["0.053", "0.062", "0.084", "0.066", "0.054", "0.076", "0.113"]}
    assert [printed[f"paper {k}"][header.index("f_EA")] for k in ("mean", "σ")] == ["0.205", "0.037"]
    assert (out / "figure2.png").read_bytes()[:4] == b"\x89PNG"
    other = run("paper_experiment.py", "--tiny", "--out", str(out), "--seed", "7")  # not the folder's plan
    assert other.returncode == 1
    assert other.stderr.splitlines()[-1].startswith(
        f"paper_experiment: error: {out}: holds another experiment (seed 0 there, 7 asked)")


def script_module(name: str):
    spec = importlib.util.spec_from_file_location(name, DRIVERS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_paper_experiment_runs_minutes_by_default_and_the_papers_size_on_request():
    driver = script_module("paper_experiment")
    settings = {"small": (3, 64, 2, 32), "paper": (20, 256, 9, 256)}  # runs, fresh, islands, pop
    for argv, size in (([], "small"), (["--size", "paper"], "paper"), (["--size", "small"], "small")):
        args = driver.arguments(argv)
        c = driver.config(args)
        assert (args.runs, args.fresh, c.islands, c.pop) == settings[size]
        # every other setting is the paper's: nine robots, 60-s evaluations, 79 generations, 7 segments
        paper = (c.robots, c.seconds, c.total_generations, c.swap_every, c.real_swarm)
        assert paper == (9, 60.0, 79, 120.0, True)
    args = driver.arguments(["--size", "paper", "--runs", "5", "--fresh", "32"])
    assert (args.runs, args.fresh, driver.config(args).islands) == (5, 32, 9)


def test_custom_fitness_evolves_for_its_cooperative_objective_and_reports_the_champion(tmp_path):
    done = run("custom_fitness.py", "--tiny", "--weight", "2", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    figures = json.loads((tmp_path / "custom_fitness.json").read_text())
    opened = btlang.open_run(figures["directory"])
    assert opened.fitness == figures["fitness"] == "custom: __main__.cooperative.<locals>.cooperative_fitness"
    c = opened.config
    assert (c.islands, c.pop, opened.generations, c.robots, c.seconds) == (2, 16, 2, 9, 3.0)
    assert not c.real_swarm
    assert btlang.parse(figures["champion"]) == opened.champion
    best = opened.fresh[0]
    assert figures["fresh"]["mean"] == best.mean and figures["fresh"]["n"] == best.n == 8
    # the objective recomputed from the champion's logged fresh runs: f_raw + 2 * push * coop
    world = btlang.SimConfig(seconds=3.0)
    sim = btlang.simulate(opened.champion, world, sims=8, seed=best.seed, logs=8)
    objective = [f + 2 * btlang.metrics(log)["push"] * btlang.metrics(log)["coop"]
                 for f, log in zip(sim.fitness, sim.logs, strict=True)]
    assert best.mean == pytest.approx(sum(objective) / 8, abs=1e-12)
    assert figures["f_raw"]["mean"] == sim.mean
    assert figures["metrics_scenario_0"] == btlang.metrics(sim.logs[0])
    assert f"{best.mean:+.4f} ± {best.ci95:.4f} (95%)" in done.stdout
