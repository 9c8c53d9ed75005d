"""The driver scripts in ``examples/drivers/`` as a user runs them (``python SCRIPT ...``): each
takes ``--help``, runs at its tiny size, and writes what the API computes for the same inputs."""

import ast
import csv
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
