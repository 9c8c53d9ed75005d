"""`btc runs group DIR [--segment K]`: the controllers of a real-swarm segment sorted into
functionally identical groups by simulation (the paper: tree 807914 is functionally 806768)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from btlang.analysis import group
from btlang.cli.main import main
from btlang.evolution.config import EAConfig
from btlang.evolution.individual import Individual, make_id, tree_text
from btlang.evolution.store import RunStore
from btlang.parser import parse

# A and A2 differ in text but not in behaviour (docs/reducer.md: `repeat 1 X` is X, and
# `(invert (invert X))` is X); B steers to the other side, C only when the front camera sees blue.
# A segment's robots: segment 1 runs A on all four, segment 2 one robot each of A, B, C, A2.
A = "(movcv vgoal 1 30)"
A2 = "(repeat 1 (invert (invert (movcv vgoal 1 30))))"
B = "(movcv vgoal 1 -30)"
C = "(seq bfront (movcv vgoal 1 0))"
IDS = {A: make_id(0, 3), A2: make_id(0, 1), B: make_id(1, 0)}  # C: no individual has it


def write_hand_run(d: Path) -> Path:
    """A run store in ``d`` of two islands holding A, A2 and B, with segments 1 (A on all four
    robots) and 2 (A, B, C, A2), each 5 s (tests/test_api_runs_tools.py reads it too)."""
    store = RunStore.create(d, EAConfig.preset("default", robots=4, swap_every=5.0).to_dict())
    for island in (0, 1):
        store.add_island(island, "here")
        members = [Individual(i, (), "init", parse(t), 1, 0.1, 0.0, born=0) for t, i in IDS.items()
                   if i // make_id(1, 0) == island]
        store.record_generation(island, 0, members, members[0].id)
    store.record_segment(1, 0.0, 5.0, 0.25, [tree_text(parse(A))] * 4)
    store.record_segment(2, 5.0, 10.0, 0.125, [A, B, C, A2])
    store.close()
    return d


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return write_hand_run(tmp_path_factory.mktemp("group") / "run")


def btc(capsys, *args: str) -> tuple[int, str, str]:
    rc = main(["runs", "group", *args])
    out, err = capsys.readouterr()
    return rc, out, err


def test_read_segment_counts_distinct_controllers(run_dir):
    seg = group.read_segment(str(run_dir))
    assert seg.segment == 2 and seg.f_real == 0.125
    assert [(c.id, c.tree, c.robots) for c in seg.controllers] == \
        [(IDS[A2], A2, 1), (IDS[A], A, 1), (IDS[B], B, 1), (None, C, 1)]
    assert seg.world.robots == 4 and seg.world.seconds == 5.0 and seg.world.profile == "reality"
    assert group.read_segment(str(run_dir), 1).controllers == (group.Controller(IDS[A], A, 4),)


def test_identical_controllers_share_a_group(run_dir, tmp_path, capsys):
    before = RunStore.open(run_dir)
    info = before.info()
    before.close(status=None)
    js = tmp_path / "g.json"
    rc, out, _ = btc(capsys, str(run_dir), "--seeds", "2", "--json", str(js))
    assert rc == 0
    lines = out.splitlines()
    assert lines[0] == (f"segment 2 of {run_dir} (f 0.1250): 4 distinct controller(s) on 4 robots, "
                        "3 functional group(s) over 2 seeds (4 robots, 5 s, reality profile, left start)")
    assert lines[1].split() == ["group", "id", "robots"]
    assert [line.split() for line in lines[2:]] == [["1", str(IDS[A2]), "1"], ["1", str(IDS[A]), "1"],
                                                    ["2", str(IDS[B]), "1"], ["3", "-", "1"],
                                                    ["wrote", str(js)]]
    data = json.loads(js.read_text())
    assert data["segment"] == 2 and data["seeds"] == [0, 1] and data["run"] == str(run_dir)
    assert [[(c["id"], c["tree"], c["robots"]) for c in g["controllers"]] for g in data["groups"]] == \
        [[(IDS[A2], A2, 1), (IDS[A], A, 1)], [(IDS[B], B, 1)], [(None, C, 1)]]
    assert [g["robots"] for g in data["groups"]] == [2, 1, 1]
    assert data["world"] == {"robots": 4, "seconds": 5.0, "profile": "reality", "start": "left",
                             "backend": "bytecode", "status": False}
    after = RunStore.open(run_dir)  # analysis never changes a run
    assert after.info() == info
    after.close(status=None)


def test_segment_choice_and_errors(run_dir, tmp_path, capsys):
    rc, out, _ = btc(capsys, str(run_dir), "--segment", "1", "--seeds", "1", "--first-seed", "7")
    assert rc == 0
    assert "1 distinct controller(s) on 4 robots, 1 functional group(s) over 1 seeds (4 robots, 5 s" in out
    assert out.splitlines()[2].split() == ["1", str(IDS[A]), "4"]
    rc, _, err = btc(capsys, str(run_dir), "--segment", "3")
    assert rc == 1 and err == f"btc runs: error: {run_dir}: no segment 3 (segments 1..2)\n"
    rc, _, err = btc(capsys, str(tmp_path))
    assert rc == 1 and err == f"btc runs: error: {tmp_path}: not a run directory (no run.sqlite in it)\n"
    empty = tmp_path / "empty"
    RunStore.create(empty, {"seed": 1}).close()
    rc, _, err = btc(capsys, str(empty))
    assert rc == 1 and err == (f"btc runs: error: {empty}: the run has no real-swarm segments (run with the "
                               "real swarm on)\n")
    rc, _, err = btc(capsys, str(run_dir), "--seeds", "0")
    assert rc == 2 and "--seeds" in err
    with pytest.raises(SystemExit) as e:
        main(["runs", "group", str(run_dir), "--segment", "x"])
    assert e.value.code == 2
    rc, _, _ = btc(capsys, str(run_dir), "--json", str(run_dir / "run.sqlite"))
    assert rc == 2  # never over the run's own files
