"""``btc reduce``: canonical output, --explain, -o (atomic), errors without tracebacks."""

from __future__ import annotations

from btlang.cli.main import main
from btlang.parser import parse

SOURCE = """; an evolved-looking tree
(sel avoiding
  (seq (movv vscr vblue) (invert (invert (successd (movcv vgoal 1 0)))) bfront (sel failure bleft)))
"""
REDUCED = "(sel avoiding (seq (movcv vgoal 1 0) bfront bleft))\n"


def test_reduce_prints_canonical_tree(tmp_path, capsys):
    f = tmp_path / "t.bt"
    f.write_text(SOURCE)
    assert main(["reduce", str(f)]) == 0
    assert capsys.readouterr().out == REDUCED


def test_reduce_explain_lists_laws_and_counts(tmp_path, capsys):
    f = tmp_path / "t.bt"
    f.write_text(SOURCE)
    assert main(["reduce", str(f), "--explain"]) == 0
    out = capsys.readouterr().out
    assert "; reduced 12 -> 6 nodes" in out
    assert "invert-invert" in out and "write-to-dead-register" in out
    assert parse(out) == parse(REDUCED)  # the explanation is comments: the output stays a .bt file


def test_reduce_output_file(tmp_path, capsys):
    f, out = tmp_path / "t.bt", tmp_path / "r.bt"
    f.write_text(SOURCE)
    assert main(["reduce", str(f), "-o", str(out)]) == 0
    assert out.read_text() == REDUCED
    assert capsys.readouterr().out == ""
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".tmp")] == []


def test_reduce_evolved_part(tmp_path, capsys):
    f = tmp_path / "e.bt"
    f.write_text("(seq (movcv vgoal 1 0) (seq success bfront))")
    assert main(["reduce", "--evolved", str(f)]) == 0
    assert capsys.readouterr().out == "(seq (movcv vgoal 1 0) bfront)\n"


def test_reduce_bad_input_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.bt"
    bad.write_text("(seq bfront")
    assert main(["reduce", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "bad.bt:1:" in err and "Traceback" not in err
    assert main(["reduce", str(tmp_path / "missing.bt")]) == 1
    assert "cannot read" in capsys.readouterr().err
