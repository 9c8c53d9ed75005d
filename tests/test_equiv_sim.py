"""``btc equiv`` and ``btc coverage`` on the simulator (small swarms, short runs)."""

from __future__ import annotations

import numpy as np

from btlang.analysis.coverage import never_ticked, report
from btlang.cli.main import main
from btlang.parser import parse
from runtime import api
from runtime.config import SimConfig

TREE = ("(sel avoiding (seq (invert (invert bfront)) (movv vscr vblue) (movcv vgoal 1 0)) "
        "(seqm (prob 0.3 :key 1) (sel failure (movcv vgoal 1 60)) (repeat 3 (rotav vgoal vattr 0))))")
ARGS = ["--robots", "3", "--seconds", "3", "--seeds", "2"]


def test_equiv_of_a_tree_and_its_reduction(tmp_path, capsys):
    a, r = tmp_path / "a.bt", tmp_path / "r.bt"
    a.write_text(TREE)
    assert main(["reduce", str(a), "-o", str(r)]) == 0
    assert r.read_text() != a.read_text()
    assert main(["equiv", str(a), str(r), *ARGS]) == 0
    assert "equivalent over 2 seeds" in capsys.readouterr().out


def test_equiv_reports_the_first_divergence(tmp_path, capsys):
    a, b = tmp_path / "a.bt", tmp_path / "b.bt"
    a.write_text(TREE)
    b.write_text(TREE.replace("(rotav vgoal vattr 0)", "(movcv vgoal 1 -60)"))
    assert main(["equiv", str(a), str(b), *ARGS]) == 1
    out = capsys.readouterr().out
    assert out.startswith("diverged: seed 0, tick ") and "robot" in out


def test_equiv_group(tmp_path, capsys):
    files = []
    texts = [TREE, "(sel avoiding (movcv vgoal 1 30))", TREE.replace("(invert (invert bfront))", "bfront")]
    for i, text in enumerate(texts):
        f = tmp_path / f"t{i}.bt"
        f.write_text(text)
        files.append(str(f))
    assert main(["equiv", "--group", *files, *ARGS]) == 0
    out = capsys.readouterr().out
    assert "2 group(s)" in out
    assert f"group 1: {files[0]} {files[2]}" in out


def test_coverage_reports_never_ticked_code(tmp_path, capsys):
    # |vup| is 1, so the first branch's action never runs: empirical, not sound, dead code
    tree = parse("(sel avoiding (seq (iflenlt vup 0.5) (movcv vgoal 1 90)) (movcv vgoal 1 0))")
    counts = api.tick_counts(tree, SimConfig(robots=3, seconds=3), sims=2)
    dead = never_ticked(tree, counts)
    assert [i for i, _ in dead] == [4]
    lines = report(tree, counts, 2)
    assert "1 of 6 nodes never ticked" in lines[0]
    f = tmp_path / "c.bt"
    f.write_text("(sel avoiding (seq (iflenlt vup 0.5) (movcv vgoal 1 90)) (movcv vgoal 1 0))")
    assert main(["coverage", str(f), "--sims", "2", "--robots", "3", "--seconds", "3"]) == 0
    assert "node    4" in capsys.readouterr().out


def test_never_ticked_keeps_only_topmost_nodes():
    tree = parse("(sel bfront (seq bleft bright) (movcv vgoal 1 0))")
    counts = np.array([5, 5, 0, 0, 0, 2])
    assert [i for i, _ in never_ticked(tree, counts)] == [2]
