"""``btlang.outline``, ``to_dot``, ``tree_stats``, ``tick``, ``coverage``, ``generated_code`` and
``som`` against the ``btc`` commands they mirror (``show``, ``check``, ``tick``, ``coverage``,
``compile``, ``som``) on the same inputs, and bad input raising the documented exception with the
command's message.

The coverage runs are three robots for 3 s in a 32-slot batch, the world of tests/test_equiv_sim.py's
coverage test, so the file compiles no simulator module of its own; ``som`` reads the shared small
real-swarm run of tests/conftest.py."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import btlang
from btlang.cli.main import main
from runtime.config import load_model

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
MODEL = EXAMPLES / "model.json"
MEMORY = "(seqm (repeat 2 (movcv vgoal 1 0)) (sel (prob 0.5) (seqm running (movcv vgoal 1 90))))"
DEAD = "(sel avoiding (seq (iflenlt vup 0.5) (movcv vgoal 1 90)) (movcv vgoal 1 0))"  # |vup| is 1
COVERAGE_WORLD = ["--sims", "2", "--robots", "3", "--seconds", "3"]


def btc(capsys, *argv: str) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def error_of(capsys, command: str, *argv: str) -> str:
    """The message of ``btc COMMAND ...``'s one-line error (exit 1)."""
    code, out, err = btc(capsys, command, *argv)
    prefix = f"btc {command}: error: "
    assert code == 1 and err.startswith(prefix) and err.endswith("\n"), (code, out, err)
    return err[len(prefix):-1]


def trees(tmp_path) -> list[Path]:
    memory = tmp_path / "memory.bt"
    memory.write_text(MEMORY + "\n")
    return [*sorted(EXAMPLES.glob("*.bt")), memory]


# -- btc show, btc check ----------------------------------------------------------------------

def test_outline_and_to_dot_are_what_btc_show_prints(tmp_path, capsys):
    for path in trees(tmp_path):
        tree = btlang.load(path)
        assert btc(capsys, "show", path) == (0, btlang.outline(tree) + "\n", ""), path
        assert btc(capsys, "show", path, "--format", "dot") == (0, btlang.to_dot(tree) + "\n", ""), path
    lines = btlang.outline(btlang.parse(MEMORY)).splitlines()
    assert lines[:2] == ["1  seqm", "2    repeat 2"] and len(lines) == 8
    assert btlang.to_dot(btlang.parse("(seq bfront (prob 0.5))")).splitlines()[-3:] == \
        ["  n0 -> n1;", "  n0 -> n2;", "}"]


def test_tree_stats_are_btc_checks_figures(tmp_path, capsys):
    paths = trees(tmp_path)
    code, out, _ = btc(capsys, "check", *paths)
    assert code == 0
    assert out.splitlines() == [f"{p}: ok, {btlang.tree_stats(btlang.load(p))}" for p in paths]
    stats = btlang.tree_stats(btlang.parse("(sel avoiding (seq bfront (movcv vgoal 1 0)))"))
    assert (stats.nodes, stats.depth) == (5, 3) and stats == btlang.TreeStats(5, 3)
    assert btlang.tree_stats(btlang.parse("success")) == btlang.TreeStats(1, 1)


@pytest.mark.parametrize("function", [btlang.outline, btlang.to_dot, btlang.tree_stats])
def test_the_tree_functions_refuse_what_is_not_a_tree(function):
    with pytest.raises(btlang.UsageError, match=r"^tree must be a tree \(from btlang.parse or btlang.load\), "
                                                 r"got str$"):
        function("(seq bfront (movcv vgoal 1 0))")


# -- btc tick ---------------------------------------------------------------------------------

TICK_CASES = [
    ("examples/forward.bt", '[{"prox": [0.5, 0, 0, 0, 0, 0, 0, 0]}, {}]', None, 0),
    ("examples/806768.bt", '[{"blue": [1, 0, 1], "vup": [0, 1]}, {"vblue": [1, 0], "vup": [-1, 0]}]', 5, 0),
    ("examples/806768.bt", '{"prox": [0, 0, 1, 0, 0, 0, 0, 0], "blue": [0, 1, 0], "vattr": [0.25, -3]}', 3,
     0),
    ("memory.bt", "{}", 12, 7),
]


@pytest.mark.parametrize(("name", "sensors", "ticks", "seed"), TICK_CASES)
def test_tick_gives_btc_ticks_lines_and_json(tmp_path, capsys, name, sensors, ticks, seed):
    path = {p.name: p for p in trees(tmp_path)}[Path(name).name]
    flags = ["--sensors", sensors, "--seed", str(seed), *(["--ticks", str(ticks)] if ticks else [])]
    code, text, _ = btc(capsys, "tick", path, *flags)
    assert code == 0
    code, as_json, _ = btc(capsys, "tick", path, *flags, "--json")
    assert code == 0
    got = btlang.tick(btlang.load(path), json.loads(sensors), ticks=ticks, seed=seed)
    assert [str(t) for t in got] == text.splitlines()
    assert [t.data() for t in got] == [json.loads(line) for line in as_json.splitlines()]
    assert [t.tick for t in got] == list(range(len(got)))
    for t in got:  # the fields are the JSON's, as Python values
        d = t.data()
        assert (t.status, t.left, t.right, list(t.vgoal), list(t.vscr), t.acting) == \
            (d["status"], d["left"], d["right"], d["vgoal"], d["vscr"], d["acting"])
        assert {str(k): v for k, v in t.memory.items()} == d.get("memory", {})


def test_tick_memory_seed_and_tuples():
    # tick 0: the repeat has counted 1 of 2 and the seqm waits at its first child; tick 1: the
    # repeat is done and reset, the seqm moves on to the sel, whose inner seqm keeps child 0
    memory = [t.memory for t in btlang.tick(btlang.parse(MEMORY), {}, ticks=2, seed=7)]
    assert memory == [{0: 0, 1: 1}, {0: 1, 1: 0, 5: 0}]
    prob = btlang.parse("(prob 0.5)")
    a, b = btlang.tick(prob, {}, ticks=40, seed=1), btlang.tick(prob, {}, ticks=40, seed=2)
    assert a == btlang.tick(prob, {}, ticks=40, seed=1) and a != b
    assert {t.status for t in a} == {"S", "F"}
    forward = btlang.load(EXAMPLES / "forward.bt")
    as_lists = btlang.tick(forward, {"vup": [0, 1], "blue": [1, 0, 0], "prox": [0.5] + [0] * 7})
    as_tuples = btlang.tick(forward, {"vup": (0, 1), "blue": (True, False, False), "prox": (0.5,) + (0,) * 7})
    assert as_tuples == as_lists
    assert len(btlang.tick(forward, [{}, {}, {}])) == 3 and len(btlang.tick(forward, [{}], ticks=4)) == 4
    held = btlang.tick(forward, [{}, {"prox": [1] + [0] * 7}], ticks=4)
    # the last entry is held: the ticks after it see the same sensors (this tree keeps no memory)
    same = [t.data() | {"tick": 0} for t in held]
    assert same[1:] == [same[1]] * 3 and same[0] != same[1]


@pytest.mark.parametrize("sensors", [
    '{"vblu": [1, 0]}',
    '{"vup": [1]}',
    '{"vattr": [1, "2"]}',
    '{"vprox": [1, 2000000]}',
    '[{}, {"prox": [2, 0, 0, 0, 0, 0, 0, 0]}]',
    '{"prox": [0, 0, 0]}',
    '{"blue": [1, 0]}',
    '[{}, {}, {"blue": [2, 0, 0]}]',
    "[]",
    "[3]",
    '[{}, "vup"]',
])
def test_tick_refuses_bad_sensor_values_with_btc_ticks_message(capsys, sensors):
    path = EXAMPLES / "forward.bt"
    message = error_of(capsys, "tick", path, "--sensors", sensors)
    assert message.startswith("--sensors")
    with pytest.raises(btlang.BtlangError) as e:
        btlang.tick(btlang.load(path), json.loads(sensors))
    assert type(e.value) is btlang.BtlangError
    assert str(e.value) == message.replace("--sensors", "sensors", 1)


def test_tick_refuses_bad_arguments():
    tree = btlang.load(EXAMPLES / "forward.bt")
    for call, message in [
        (lambda: btlang.tick(tree, '{"vup": [0, 1]}'), "sensors must be a dict of sensor values or a list of "
                                                       "them, got str"),
        (lambda: btlang.tick(tree, {}, ticks=0), "ticks must be 1 or more, got 0"),
        (lambda: btlang.tick(tree, {}, ticks=True), "ticks must be a whole number, got True"),
        (lambda: btlang.tick(tree, {}, seed=-1), "seed must be 0..4294967295, got -1"),
        (lambda: btlang.tick("(success)", {}),
         "tree must be a tree (from btlang.parse or btlang.load), got str"),
    ]:
        with pytest.raises(btlang.UsageError) as e:
            call()
        assert str(e.value) == message


# -- btc coverage -----------------------------------------------------------------------------

def test_coverage_is_what_btc_coverage_reports(tmp_path, capsys):
    path = tmp_path / "dead.bt"
    path.write_text(DEAD + "\n")
    code, out, _ = btc(capsys, "coverage", path, *COVERAGE_WORLD)
    assert code == 0
    got = btlang.coverage(btlang.load(path), sims=2, robots=3, seconds=3)
    assert str(got) + "\n" == out
    assert got.never_ticked == ((4, btlang.parse("(movcv vgoal 1 90)")),)
    assert (got.dead_nodes, got.nodes, got.sims, got.seed) == (1, 6, 2, 0)
    assert got.config == btlang.SimConfig(robots=3, seconds=3.0)
    assert got.counts.shape == (6,) and got.counts[4] == 0 and (got.counts[:4] > 0).all()
    assert not got.counts.flags.writeable
    # the same world given as a config: the same counts
    same = btlang.coverage(btlang.load(path), sims=2, config=btlang.SimConfig(robots=3, seconds=3))
    assert (same.counts == got.counts).all() and same.text == got.text


def test_coverage_of_an_evolved_part_runs_it_under_the_prefix(tmp_path, capsys):
    path = tmp_path / "part.bt"
    path.write_text("(seq (iflenlt vup 0.5) (movcv vgoal 1 90))\n")
    code, out, _ = btc(capsys, "coverage", path, *COVERAGE_WORLD, "--seed", "3", "--evolved")
    assert code == 0
    got = btlang.coverage(btlang.load(path), sims=2, robots=3, seconds=3, seed=3, evolved=True)
    assert str(got) + "\n" == out
    assert got.tree == btlang.parse("(sel avoiding (seq (iflenlt vup 0.5) (movcv vgoal 1 90)))")
    assert [i for i, _ in got.never_ticked] == [4]


def test_coverage_refuses_bad_arguments():
    tree = btlang.parse(DEAD)
    for settings, message in [
        ({"sims": 0}, "sims must be 1 or more, got 0"),
        ({"robots": 17}, "robots must be 1..16, got 17"),
        ({"seconds": "3"}, "seconds must be a number in [0, 1e+07], got '3'"),
        ({"seed": 2**32}, "seed must be 0..4294967295, got 4294967296"),
        ({"evolved": 1}, "evolved must be True or False, got 1"),
        ({"config": {"robots": 3}}, "config must be a SimConfig (btlang.SimConfig(...)), got dict"),
    ]:
        with pytest.raises(btlang.UsageError) as e:
            btlang.coverage(tree, **settings)
        assert str(e.value) == message
    with pytest.raises(btlang.BtlangError, match="at least one control step"):
        btlang.coverage(tree, seconds=0.05)  # a world the simulator refuses, before it runs


# -- btc compile ------------------------------------------------------------------------------

def test_generated_code_is_what_btc_compile_writes(capsys):
    path = EXAMPLES / "pusher.bt"
    code, out, _ = btc(capsys, "compile", path)
    assert code == 0
    src = btlang.generated_code(btlang.load(path))
    assert src == out.replace(f"from {path}.", "from <tree>.", 1)
    compile(src, "<tree>", "exec")  # valid Python
    path = EXAMPLES / "806768.bt"
    flags = ["--robots", "3", "--profile", "reality", "--sims", "64"]
    code, out, _ = btc(capsys, "compile", path, *flags)
    assert code == 0
    src = btlang.generated_code(btlang.load(path), robots=3, profile="reality", sims=64)
    assert src == out.replace(f"from {path}.", "from <tree>.", 1)
    assert "# Configuration: 3 robots, profile 'reality', 64 simulation slots." in src
    code, out, _ = btc(capsys, "compile", path, *flags, "--model", MODEL)
    assert code == 0
    config = btlang.SimConfig(profile="reality").with_model(load_model(MODEL))
    with_model = btlang.generated_code(btlang.load(path), robots=3, sims=64, config=config)
    assert with_model == out.replace(f"from {path}.", "from <tree>.", 1).replace(f", model {MODEL}.", ".", 1)
    assert with_model != src


def test_generated_code_refuses_bad_arguments():
    tree = btlang.load(EXAMPLES / "forward.bt")
    for settings, message in [
        ({"profile": "slow"}, "profile must be one of 'fast', 'reality', got 'slow'"),
        ({"robots": 0}, "robots must be 1..16, got 0"),
        ({"sims": 0}, "sims must be 1 or more, got 0"),
        ({"config": "fast"}, "config must be a SimConfig (btlang.SimConfig(...)), got str"),
        ({"profile": "reality", "config": btlang.SimConfig().with_model(load_model(MODEL))},
         "profile cannot replace the profile of a config whose physics a model overrides: give the profile "
         "first, SimConfig(profile=...).with_model(model)"),
    ]:
        with pytest.raises(btlang.UsageError) as e:
            btlang.generated_code(tree, **settings)
        assert str(e.value) == message


# -- btc som ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def run_dir(real_swarm_run):
    return real_swarm_run  # tests/conftest.py: one small run with the real swarm, shared


def test_som_gives_btc_soms_cells_members_and_figure(run_dir, tmp_path, capsys):
    js, csv, svg = tmp_path / "som.json", tmp_path / "som.csv", tmp_path / "som.svg"
    code, out, err = btc(capsys, "som", run_dir, "--min-fitness", "-100", "--grid", "2x3", "--seed", "3",
                         "-o", svg, "--json", js, "--csv", csv)
    assert (code, err) == (0, "")
    cli = json.loads(js.read_text())
    got = btlang.som(run_dir, min_fitness=-100, grid=(2, 3), seed=3)
    assert got.table() == cli["rows"]
    assert got.members() == cli["members"]
    assert got.quantization_error == cli["map"]["quantization_error"]
    assert {"rows": got.rows, "cols": got.cols, "iterations": got.iterations, "seed": got.seed,
            "sigma": got.sigma, "learning_rate": got.learning_rate, "min_fitness": got.min_fitness,
            "quantization_error": got.quantization_error} == cli["map"]
    assert {"mean": got.mean, "std": got.std} == cli["standardisation"]
    assert f"quantization error {got.quantization_error:.4f}" in out and got.notes == ()
    # each segment's cell, and the cells' members, say what the member rows say
    cell_of = {(s.run, s.segment): c for s, c in zip(got.segments, got.cell_of, strict=True)}
    assert cell_of == {(m["run"], m["segment"]): m["cell"] for m in got.members()}
    assert all(got.cell_of[i] == c.number for c in got.cells for i in c.members)
    assert [len(c.members) for c in got.cells] == [r["n"] for r in got.table()]
    assert len(got.cells) == 6 and sum(r["n"] for r in got.table()) == len(got.segments) == len(got.members())
    mine = tmp_path / "mine.svg"
    got.figure(mine)
    assert mine.read_bytes() == svg.read_bytes()
    # a Run, or a list holding it, is the same run; the defaults are btc som's
    again = btlang.som([btlang.open_run(run_dir)], min_fitness=-100, grid=(2, 3), seed=3)
    assert again.members() == got.members() and again.table() == got.table()
    code, _, _ = btc(capsys, "som", run_dir, "--min-fitness", "-100", "--no-figure", "--json", js)
    assert code == 0
    cli = json.loads(js.read_text())
    default = btlang.som(run_dir, min_fitness=-100)
    assert default.members() == cli["members"] and (default.rows, default.cols) == (cli["map"]["rows"],
                                                                                    cli["map"]["cols"])


def test_som_notes_the_segments_it_leaves_out_as_btc_som_does(run_dir, tmp_path, capsys):
    copy = tmp_path / "nolog"
    shutil.copytree(run_dir, copy)
    shutil.rmtree(copy / "logs")
    js = tmp_path / "pooled.json"
    code, _, err = btc(capsys, "som", run_dir, copy, "--min-fitness", "-100", "--no-figure", "--json", js)
    assert code == 0
    got = btlang.som([run_dir, copy], min_fitness=-100)
    assert [f"btc som: note: {n}" for n in got.notes] == err.splitlines()
    assert got.notes[0].startswith(f"skipped {len(got.segments)} segment(s) with f > -100 whose run kept "
                                   "no log: ")
    assert got.members() == json.loads(js.read_text())["members"]
    code, _, err = btc(capsys, "som", copy, "--min-fitness", "-100", "--no-figure")
    assert code == 1 and err.splitlines()[0] == f"btc som: note: {got.notes[0]}"
    with pytest.raises(btlang.BtlangError) as e:
        btlang.som(copy, min_fitness=-100)
    assert f"btc som: error: {e.value}" == err.splitlines()[1]
    assert str(e.value).startswith("none of the ")


def test_som_refuses_what_btc_som_refuses_with_its_message(run_dir, tmp_path, capsys):
    for runs, flags, settings in [
        (tmp_path, [], {}),
        (tmp_path / "missing", [], {}),
        (run_dir, ["--min-fitness", "1000"], {"min_fitness": 1000}),
    ]:
        message = error_of(capsys, "som", runs, *flags, "--no-figure")
        with pytest.raises(btlang.BtlangError) as e:
            btlang.som(runs, **settings)
        assert type(e.value) is btlang.BtlangError and str(e.value) == message
    for runs, settings, message in [
        ([run_dir, str(run_dir)], {}, "a run is given more than once"),
        ([], {}, "runs must be a run (a Run or its directory) or a non-empty list of them, got list"),
        ([run_dir, 3], {}, "each run must be a path (str or pathlib.Path), got int"),
        (run_dir, {"grid": (1, 1)}, "grid: a map needs at least 1 row, 1 column and 2 cells, got (1, 1)"),
        (run_dir, {"grid": (200, 200)}, "grid: a map of at most 10000 cells, got (200, 200)"),
        (run_dir, {"grid": "3x4"}, "grid must be (rows, cols), two whole numbers, got '3x4'"),
        (run_dir, {"iterations": 0}, "iterations must be 1 or more, got 0"),
        (run_dir, {"sigma": 0}, "sigma must be a positive number, got 0"),
        (run_dir, {"learning_rate": -0.5}, "learning_rate must be a positive number, got -0.5"),
        (run_dir, {"min_fitness": float("nan")}, "min_fitness must be a finite number, got nan"),
        (run_dir, {"seed": -1}, "seed must be 0..4294967295, got -1"),
    ]:
        with pytest.raises(btlang.UsageError) as e:
            btlang.som(runs, **settings)
        assert str(e.value) == message
