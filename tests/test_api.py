"""The public Python API (``btlang.__all__``, docs/api.md): what is public is exactly what the page
documents, every name has a docstring and typed parameters, ``import btlang`` stays light, the
API gives the CLI's figures for the same inputs, bad input is a ``BtlangError`` with the CLI's
message, and the page's ten-line script runs (at a tiny size).

Every simulation here is nine robots in a 32-slot batch (the EA runs two islands of 16), so the
whole file compiles one simulator module."""

import ast
import csv
import inspect
import json
import math
import pydoc
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import btlang
from btlang.cli.main import main
from btlang.reducer import RULES

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "api.md"
PAPER_TREE = ROOT / "examples" / "806768.bt"
BIG_TREE = ROOT / "examples" / "evolved130.bt"
WORLD = btlang.SimConfig(seconds=3)
TINY_EA = dict(islands=2, pop=16, elite=4, migrants=8, generations=2, seconds=3, real_swarm=False)
TINY_EA_FLAGS = ["--islands", "2", "--pop", "16", "--generations", "2", "--seconds", "3", "--no-real-swarm",
                 "--quiet"]


def documented() -> dict[str, str]:
    """Each ``### `name``` section of docs/api.md: its text, up to the next heading."""
    parts = re.split(r"^(#{2,3} .*)$", DOC.read_text(encoding="utf-8"), flags=re.M)
    out = {}
    for heading, body in zip(parts[1::2], parts[2::2], strict=True):
        m = re.fullmatch(r"### `(\w+)`", heading.strip())
        if m:
            out[m.group(1)] = body.strip()
    return out


def documented_signature(name: str, section: str) -> list[tuple]:
    """(parameter, keyword-only, default) of the ``name(...)`` the section opens with; ``*args``
    named with its star."""
    m = re.match(rf"`({name}\(.*?\))(?: -> [^`]*)?`", section, re.S)
    assert m, f"docs/api.md's {name} does not open with its signature"
    args = ast.parse(f"def {' '.join(m.group(1).split())}: pass").body[0].args
    empty = inspect.Parameter.empty
    plain = [(a.arg, False) for a in args.args]
    defaults = [empty] * (len(plain) - len(args.defaults)) + [ast.literal_eval(d) for d in args.defaults]
    keyword = [(a.arg, True) for a in args.kwonlyargs]
    kw_defaults = [empty if d is None else ast.literal_eval(d) for d in args.kw_defaults]
    star = [(f"*{args.vararg.arg}", False)] if args.vararg else []
    names, values = plain + star + keyword, defaults + [empty] * len(star) + kw_defaults
    return [(n, k, d) for (n, k), d in zip(names, values, strict=True)]


def cli_json(capsys, argv: list[str]) -> dict:
    capsys.readouterr()
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


# --- what is public --------------------------------------------------------------------------

def test_all_is_exactly_the_documented_set_in_the_documented_order():
    assert list(documented()) == btlang.__all__
    assert len(set(btlang.__all__)) == len(btlang.__all__)
    assert set(btlang._PROVIDERS) == set(btlang.__all__)  # each public name has its lazy import
    namespace: dict = {}
    exec("from btlang import *", namespace)
    assert set(btlang.__all__) <= set(namespace)


def test_every_public_name_imports_has_its_own_docstring_and_typed_parameters():
    sections = documented()
    for name in btlang.__all__:
        namespace: dict = {}
        exec(f"from btlang import {name}", namespace)
        obj = namespace[name]
        assert obj is getattr(btlang, name)
        doc = inspect.getdoc(obj) or ""
        assert doc and not doc.startswith(f"{name}("), f"{name} has no docstring of its own"
        assert doc.splitlines()[0] in pydoc.render_doc(obj, renderer=pydoc.plaintext), name
        assert sections[name], f"docs/api.md says nothing about {name}"
        if inspect.isfunction(obj):
            sig = inspect.signature(obj)
            assert sig.return_annotation is not inspect.Signature.empty, name
            for p in sig.parameters.values():
                assert p.annotation is not inspect.Parameter.empty, f"{name}({p.name}) is untyped"
            assert documented_signature(name, sections[name]) == [
                ("*" * (p.kind == p.VAR_POSITIONAL) + p.name, p.kind == p.KEYWORD_ONLY, p.default)
                for p in sig.parameters.values()], name
    assert issubclass(btlang.ParseError, btlang.BtlangError)
    assert issubclass(btlang.UsageError, btlang.BtlangError)
    with pytest.raises(AttributeError):
        btlang.no_such_name  # noqa: B018
    assert set(btlang.__all__) <= set(dir(btlang))


def test_import_btlang_loads_no_stage_above_the_front_end_and_btc_check_no_taichi():
    probe = (
        "import sys, btlang\n"
        "heavy = lambda: sorted(m for m in sys.modules if m.split('.')[0] in ('numpy', 'taichi', 'runtime')"
        " or m.startswith(('btlang.api', 'btlang.evolution', 'btlang.analysis', 'btlang.cli')))\n"
        "print(heavy())\n"
        "btlang.parse('(seq bfront (movcv vgoal 1 0))')\n"
        "print('taichi' in sys.modules, 'numpy' in sys.modules)\n"
        "btlang.simulate, btlang.evolve, btlang.tune\n"
        "print('taichi' in sys.modules)\n"
        "from btlang.cli.main import main\n"
        f"main(['check', {str(PAPER_TREE)!r}])\n"
        "print('taichi' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120,
                          cwd=ROOT)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "[]"  # import btlang alone: nothing of numpy, Taichi or the upper stages
    assert lines[1] == "False False"  # the front end needs neither
    assert lines[2] == "False"  # naming the simulator does not start it
    assert lines[-1] == "False"  # btc check still never loads Taichi
    importtime = subprocess.run([sys.executable, "-X", "importtime", "-c", "import btlang"],
                                capture_output=True, text=True, timeout=60, cwd=ROOT)
    modules = [ln.split("|")[-1].strip() for ln in importtime.stderr.splitlines() if "|" in ln]
    assert "btlang" in modules and not any(m.startswith(("numpy", "taichi")) for m in modules)


def test_the_function_explain_is_not_shadowed_by_a_stage_module():
    import btlang.explainer.law  # noqa: F401  (importing a submodule sets an attribute of btlang)

    assert callable(btlang.explain) and btlang.explain.__module__ == "btlang.api.trees"


# --- trees -----------------------------------------------------------------------------------

def test_parse_load_and_to_text_round_trip_and_bad_text_says_file_line_column(tmp_path, capsys):
    tree = btlang.load(PAPER_TREE)
    assert btlang.parse(btlang.to_text(tree)) == tree == btlang.load(str(PAPER_TREE))
    capsys.readouterr()
    assert main(["fmt", str(PAPER_TREE)]) == 0
    formatted = capsys.readouterr().out.splitlines()
    assert "\n".join(ln for ln in formatted if not ln.startswith(";")) == btlang.to_text(tree)
    text = "(sel avoiding\n  (seq bfront (frobnicate vgoal)))\n"
    bad = tmp_path / "bad.bt"
    bad.write_text(text)
    line, col = 2, text.splitlines()[1].index("frobnicate") + 1  # where the unknown kind starts
    with pytest.raises(btlang.ParseError) as e:
        btlang.load(bad)
    assert str(e.value).startswith(f"{bad}:{line}:{col}: error: ")
    assert (e.value.line, e.value.column) == (line, col)
    assert main(["check", str(bad)]) == 1
    assert capsys.readouterr().err.strip() == str(e.value)  # the CLI's message, word for word
    with pytest.raises(btlang.ParseError, match=rf"^<input>:{line}:{col}: error: "):
        btlang.parse(text)
    with pytest.raises(btlang.BtlangError, match="cannot read file"):
        btlang.load(tmp_path / "missing.bt")
    with pytest.raises(btlang.BtlangError, match="is a directory"):
        btlang.load(tmp_path)
    for call in (lambda: btlang.parse(42), lambda: btlang.load(42), lambda: btlang.to_text("(seq)")):
        with pytest.raises(btlang.UsageError):
            call()


def test_reduce_gives_btc_reduce_tree_and_laws(tmp_path, capsys):
    capsys.readouterr()
    assert main(["reduce", str(BIG_TREE), "--explain"]) == 0
    printed = capsys.readouterr().out.splitlines()
    r = btlang.reduce(btlang.load(BIG_TREE))
    assert btlang.parse("\n".join(ln for ln in printed if not ln.startswith(";"))) == r.tree
    assert [ln for ln in printed if ln.startswith(";")] == list(r.explanation)
    assert sum(n for _, n in r.laws) == r.steps > 0
    assert {name for name, _ in r.laws} <= {rule.name for rule in RULES}
    counts = re.match(r"; reduced (\d+) -> (\d+) nodes", printed[0])
    assert (r.nodes_before, r.nodes_after) == tuple(map(int, counts.groups()))
    assert btlang.reduce(r.tree).laws == ()  # a fixed point
    evolved = tmp_path / "evolved.bt"
    evolved.write_text("(seq (successd bfront) (movcv vgoal 1 0))\n")
    assert main(["reduce", "--evolved", str(evolved)]) == 0
    assert btlang.parse(capsys.readouterr().out) == btlang.reduce(btlang.load(evolved), evolved=True).tree
    with pytest.raises(btlang.UsageError, match="step_limit"):
        btlang.reduce(r.tree, step_limit=-1)


def test_explain_gives_btc_explain_text_and_its_check(capsys):
    capsys.readouterr()
    assert main(["explain", str(PAPER_TREE)]) == 0
    e = btlang.explain(PAPER_TREE)
    assert e.text == capsys.readouterr().out.rstrip("\n")
    assert "A = 6.55" in e.text  # named from the file's comments
    assert e.data == cli_json(capsys, ["explain", str(PAPER_TREE), "--json"])
    assert e.check(histories=5, ticks=10) is None
    assert [b.name for b in btlang.explain(btlang.load(PAPER_TREE)).law.behaviours] == \
        [b.name for b in e.law.behaviours]


# --- simulation ------------------------------------------------------------------------------

def test_simulate_gives_btc_sim_figures_and_logs_that_account_for_them(tmp_path, capsys):
    tree = btlang.load(PAPER_TREE)
    sim = btlang.simulate(tree, WORLD, sims=4, seed=7, logs=2)
    cli = cli_json(capsys, ["sim", str(PAPER_TREE), "--sims", "4", "--seconds", "3", "--seed", "7", "--json"])
    assert sim.fitness.tolist() == cli["fitness"] and sim.sum_dx.tolist() == pytest.approx(cli["sum_dx"])
    assert (sim.mean, sim.std, sim.median, sim.ci95) == (cli["fitness_mean"], cli["fitness_std"],
                                                         cli["fitness_median"], cli["fitness_ci95"])
    assert not sim.fitness.flags.writeable
    v_max = WORLD.controller.v_max
    for k, log in enumerate(sim.logs):  # each log's frisbee path gives that scenario's fitness
        assert log.meta["scenario"] == k and log.ticks == round(WORLD.seconds / WORLD.dt)
        steps = np.diff(log.frisbee[:, 0].astype(np.float64))[~log.relocated]
        assert -steps.sum() / (WORLD.seconds * v_max) == pytest.approx(sim.fitness[k], abs=1e-5)
    both = btlang.simulate([tree, btlang.parse("(sel avoiding (movcv vgoal 1 0))")], WORLD, sims=4, seed=7)
    assert both[0].fitness.tolist() == sim.fitness.tolist() and len(both) == 2
    path = tmp_path / "log.npz"
    sim.logs[0].save(path)
    out = tmp_path / "metrics.json"
    assert main(["metrics", str(path), "--json", str(out)]) == 0
    row = json.loads(out.read_text())["rows"][0]
    assert btlang.metrics(sim.logs[0]) == btlang.metrics(path) == pytest.approx(
        {m: row[m] for m in ("energy", "push", "loiter", "coop", "accel")})
    assert btlang.draw_trails(sim.logs[0]).get_title()


def test_simulate_refuses_bad_arguments_with_usage_errors(tmp_path):
    tree = btlang.load(PAPER_TREE)
    for kwargs, what in [({"sims": 0}, "sims"), ({"seed": -1}, "seed"), ({"logs": 5, "sims": 2}, "logs"),
                         ({"sims": 1.5}, "sims")]:
        with pytest.raises(btlang.UsageError, match=what):
            btlang.simulate(tree, WORLD, **kwargs)
    for trees in ("(seq)", [], [tree, "x"], None):
        with pytest.raises(btlang.UsageError, match="tree"):
            btlang.simulate(trees, WORLD)
    with pytest.raises(btlang.UsageError, match="config"):
        btlang.simulate(tree, {"robots": 3})
    with pytest.raises(btlang.BtlangError, match="swarm size"):
        btlang.SimConfig(robots=99)
    with pytest.raises(btlang.BtlangError, match="backend"):
        btlang.simulate(tree, WORLD, backend="abacus")
    with pytest.raises(btlang.BtlangError, match="not a btlang trajectory log"):
        (tmp_path / "junk.npz").write_text("junk")
        btlang.metrics(tmp_path / "junk.npz")


def test_equivalent_agrees_with_btc_equiv(tmp_path, capsys):
    tree = btlang.load(BIG_TREE)
    reduced = btlang.reduce(tree).tree
    same = btlang.equivalent(tree, reduced, WORLD, seeds=2)
    assert same and same.seeds == (0, 1) and str(same) == "equivalent over 2 seeds"
    other = btlang.parse("(sel avoiding (movcv vgoal 1 0))")
    differ = btlang.equivalent(reduced, other, WORLD, seeds=[3])
    assert not differ and differ.divergence.startswith("diverged: seed 3, tick ")
    paths = []
    for name, t in (("a.bt", reduced), ("b.bt", other)):
        paths.append(str(tmp_path / name))
        Path(paths[-1]).write_text(btlang.to_text(t) + "\n")
    capsys.readouterr()
    assert main(["equiv", *paths, "--seconds", "3", "--seeds", "1", "--first-seed", "3"]) == 1
    assert capsys.readouterr().out.strip() == str(differ)
    with pytest.raises(btlang.UsageError, match="seeds"):
        btlang.equivalent(tree, reduced, WORLD, seeds=0)


# --- evolution -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same tiny run made twice, through the API (with its progress calls) and by btc evolve."""
    base = tmp_path_factory.mktemp("runs")
    seen: list = []
    config = btlang.EAConfig.preset("default", **TINY_EA)
    api_run = btlang.evolve(config, base / "api", progress=seen.append, fresh=8)
    assert main(["evolve", *TINY_EA_FLAGS, "--fresh", "8", "--out", str(base / "cli")]) == 0
    return api_run, btlang.open_run(base / "cli"), seen


def test_evolve_runs_btc_evolve_engine_and_reports_every_generation(runs):
    api_run, cli_run, seen = runs
    assert api_run.config == cli_run.config and api_run.status == cli_run.status == "finished"
    assert (api_run.directory / "best.bt").read_text() == (cli_run.directory / "best.bt").read_text()
    assert api_run.champion == cli_run.champion == btlang.load(api_run.directory / "best.bt")
    assert [g.ea_fitness for g in api_run.history] == [g.ea_fitness for g in cli_run.history]
    assert [g.best for g in api_run.history] == [g.best for g in cli_run.history]
    assert tuple(seen) == api_run.history  # the progress calls saw what the store recorded
    assert [g.generation for g in seen] == [0, 1] and len(seen[0].best) == 2
    assert seen[1].experiment_time == 2 * api_run.config.seconds_per_generation
    assert [(r.id, r.mean) for r in api_run.fresh] == [(r.id, r.mean) for r in cli_run.fresh]
    assert btlang.open_run(api_run.directory / "run.sqlite").history == api_run.history


def test_a_run_champion_measured_fresh_reproduces_the_runs_fresh_fitness(runs):
    api_run, _, _ = runs
    best = api_run.fresh[0]
    world = btlang.SimConfig(robots=best.robots, seconds=best.seconds, profile=best.profile, start=best.start)
    again = btlang.simulate(api_run.champion, world, sims=best.n, seed=best.seed)
    assert again.mean == pytest.approx(best.mean, abs=1e-12)
    assert btlang.to_text(api_run.champion).endswith(best.tree + ")")


def test_open_run_frames_match_the_history_and_btc_runs_export(runs, tmp_path, monkeypatch):
    api_run, _, _ = runs
    frame = api_run.history_frame()
    assert frame["ea_fitness"].tolist() == [g.ea_fitness for g in api_run.history]
    assert frame["best"].tolist() == [max(g.best) for g in api_run.history]
    population = api_run.to_dataframe()
    out = tmp_path / "population.csv"
    assert main(["runs", "export", str(api_run.directory), "--csv", "--table", "population",
                 "-o", str(out)]) == 0
    with out.open() as f:
        exported = list(csv.DictReader(f))
    assert len(population) == len(exported) == 2 * 16 * 2
    assert population["individual_id"].tolist() == [int(r["individual_id"]) for r in exported]
    means = [float(r["mean"]) if r["mean"] else math.nan for r in exported]
    assert np.allclose(population["mean"].to_numpy(float), means, equal_nan=True)
    assert len(api_run.to_dataframe("fresh")) == len(api_run.fresh)
    with pytest.raises(btlang.UsageError, match="table"):
        api_run.to_dataframe("nonsense")
    monkeypatch.setitem(sys.modules, "pandas", None)  # as if pandas were not installed
    with pytest.raises(ImportError, match="needs pandas.*pip install pandas"):
        api_run.history_frame()


def test_evolve_stops_when_progress_says_so_and_refuses_bad_input(runs, tmp_path):
    api_run, _, _ = runs
    config = btlang.EAConfig.preset("default", **dict(TINY_EA, generations=5))
    stopped = btlang.evolve(config, tmp_path / "stopped", progress=lambda g: False, fresh=0)
    assert stopped.status == "interrupted" and stopped.generations == 1
    assert stopped.champion == btlang.load(tmp_path / "stopped" / "best.bt")
    with pytest.raises(btlang.BtlangError, match="already holds a run"):
        btlang.evolve(config, api_run.directory)
    with pytest.raises(btlang.BtlangError, match="no run store here"):
        btlang.open_run(tmp_path)
    with pytest.raises(btlang.BtlangError, match="elite must be"):
        btlang.EAConfig.preset("default", pop=8, elite=9)
    with pytest.raises(btlang.BtlangError, match="elite must be"):
        btlang.EAConfig.preset("default").with_overrides(pop=8)  # only preset scales the elite
    with pytest.raises(btlang.UsageError, match="config"):
        btlang.evolve(TINY_EA, tmp_path / "x")  # type: ignore[arg-type]
    with pytest.raises(btlang.UsageError, match="fresh"):
        btlang.evolve(config, tmp_path / "y", fresh=-1)
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_the_ten_line_script_of_the_page_runs_at_a_tiny_size(tmp_path, monkeypatch):
    text = DOC.read_text(encoding="utf-8").split("## A ten-line script", 1)[1]
    script = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    used = {n.attr for n in ast.walk(ast.parse(script))
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "btlang"}
    assert used and used <= set(btlang.__all__)
    imported = {a.name for n in ast.walk(ast.parse(script)) if isinstance(n, (ast.Import, ast.ImportFrom))
                for a in n.names}
    assert imported <= {"btlang", "matplotlib.pyplot", "numpy"}
    assert len([ln for ln in script.splitlines() if ln.strip()]) <= 15
    for big, tiny, count in [("generations=20", "generations=2", 1), ("seconds=30", "seconds=3", 2),
                             ("sims=200", "sims=8", 1), ("fresh=64", "fresh=8", 1)]:
        assert script.count(big) == count, big
        script = script.replace(big, tiny)
    monkeypatch.chdir(tmp_path)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        exec(compile(script, "docs/api.md", "exec"), {})
    finally:
        plt.close("all")
    assert (tmp_path / "champion.png").read_bytes()[:4] == b"\x89PNG"
    run = btlang.open_run(tmp_path / "runs" / "api-demo")
    assert run.status == "finished" and run.generations == 2


# --- tuning ----------------------------------------------------------------------------------

def test_tune_gives_btc_tune_result_and_its_defaults(tmp_path, capsys):
    import argparse

    from btlang.cli import cmd_tune

    parser = argparse.ArgumentParser()
    cmd_tune.add_arguments(parser)
    flags = vars(parser.parse_args(["tree.bt", "-o", "tuned.bt"]))
    defaults = {n: p.default for n, p in inspect.signature(btlang.tune).parameters.items()
                if p.default is not inspect.Parameter.empty and n not in ("config", "progress")}
    assert defaults == {n: flags[n] for n in defaults}  # btc tune's defaults, each
    assert (flags["robots"], flags["seconds"]) == (btlang.SimConfig().robots, btlang.SimConfig().seconds)
    tree = btlang.load(PAPER_TREE)
    world = btlang.SimConfig(seconds=2)
    seen: list = []
    tuned = btlang.tune(tree, world, evals=32, sims=1, popsize=32, compare_runs=16, progress=seen.append)
    out, report = tmp_path / "tuned.bt", tmp_path / "tune.json"
    assert main(["tune", str(PAPER_TREE), "-o", str(out), "--evals", "32", "--sims", "1", "--popsize", "32",
                 "--seconds", "2", "--compare-runs", "16", "--no-figure", "--json", str(report)]) == 0
    cli = json.loads(report.read_text())
    assert btlang.load(out) == tuned.tree and tuned.popsize == 32 and tuned.evals == cli["evals"]
    assert [(c[0], c[2], c[3]) for c in tuned.constants] == \
        [(c["name"], c["original"], c["tuned"]) for c in cli["constants"]]
    assert tuned.before.tolist() == cli["fitness_before"] and tuned.after.tolist() == cli["fitness_after"]
    assert tuned.p == pytest.approx(cli["comparison"]["p"], nan_ok=True)
    assert tuple(seen) == tuned.history and len(seen) == 1
    fresh = btlang.simulate(tree, world, sims=16, seed=defaults["compare_seed"])  # the fresh scenarios
    assert tuned.before.tolist() == fresh.fitness.tolist()
    with pytest.raises(btlang.UsageError, match="differ"):
        btlang.tune(tree, world, seed=5, compare_seed=5)
    with pytest.raises(btlang.BtlangError, match="no constants"):
        btlang.tune(btlang.parse("(sel avoiding bfront)"), world)
    with pytest.raises(btlang.UsageError, match=r"^popsize must be at least 2, got 1$"):  # btc tune's checks,
        btlang.tune(tree, world, popsize=1)  # each naming the argument rather than the flag
    with pytest.raises(btlang.UsageError, match=r"^popsize \* sims \(8 \* 4096\) must be at most 16384 "):
        btlang.tune(tree, world, popsize=8, sims=4096)


def test_tune_refuses_a_bad_engine_or_address_before_it_simulates():
    tree, world = btlang.load(PAPER_TREE), btlang.SimConfig(seconds=2)
    for kwargs, error, message in [
            ({"engine": "spark"}, btlang.UsageError, "engine must be one of 'local', 'ray', got 'spark'"),
            ({"address": "10.0.0.1:6379"}, btlang.UsageError, "address needs engine='ray'"),
            ({"engine": "ray", "address": 6379}, btlang.UsageError,
             "address must be a str (HOST:PORT), got int"),
            ({"engine": "ray", "address": "127.0.0.1:1"}, btlang.BtlangError,
             "cannot reach the Ray cluster at 127.0.0.1:1: Connection refused")]:
        with pytest.raises(error) as e:
            btlang.tune(tree, world, **kwargs)
        assert str(e.value).startswith(message)
