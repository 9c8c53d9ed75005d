"""No command writes over its own input or a run's history (the hardening issue's data-loss
attacks); what is refused is bad usage (exit 2), and the files are left exactly as they were."""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path

import pytest

from btlang.cli.main import main
from btlang.errors import BtlangError, UsageError
from btlang.outputs import guard_output, write_text_atomic

TREE = "(seq bfront (invert failure))\n"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_folder(tmp_path: Path) -> Path:
    folder = tmp_path / "run"
    folder.mkdir()
    with sqlite3.connect(folder / "run.sqlite") as db:
        db.execute("create table t (x)")
    (folder / "checkpoint.json").write_text("{}")
    return folder


def test_reduce_refuses_to_write_over_its_input(tmp_path, capsys):
    src = tmp_path / "tree.bt"
    src.write_text(TREE)
    code, out, err = run(capsys, "reduce", str(src), "-o", str(src))
    assert (code, out) == (2, "")
    assert err == f"btc reduce: error: {src}: is an input of this command; refusing to write over it\n"
    assert src.read_text() == TREE
    link = tmp_path / "link.bt"  # the same file under another name
    link.symlink_to(src)
    assert run(capsys, "reduce", str(src), "-o", str(link))[0] == 2
    assert src.read_text() == TREE
    assert run(capsys, "reduce", str(src), "-o", str(tmp_path / "out.bt"))[0] == 0
    assert (tmp_path / "out.bt").read_text() == "bfront\n"


def test_export_refuses_a_run_store_and_a_run_folders_files(tmp_path, capsys):
    folder = run_folder(tmp_path)
    store = (folder / "run.sqlite").read_bytes()
    for target in ("run.sqlite", "checkpoint.json", "run.sqlite-wal"):
        code, out, err = run(capsys, "runs", "export", str(folder), "--csv", "-o", str(folder / target))
        assert (code, out) == (2, "")
        assert "is part of a run folder; refusing to write over it" in err
    assert (folder / "run.sqlite").read_bytes() == store
    assert (folder / "checkpoint.json").read_text() == "{}"


def test_render_refuses_to_write_over_its_log(tmp_path, capsys):
    log = tmp_path / "segment.npz"
    log.write_bytes(b"not really a log")
    code, _, err = run(capsys, "render", str(log), "-o", str(log))
    assert code == 2 and "is an input of this command" in err
    assert log.read_bytes() == b"not really a log"


def test_compile_refuses_to_write_over_the_tree_or_the_model(tmp_path, capsys):
    src = tmp_path / "tree.bt"
    src.write_text(TREE)
    model = tmp_path / "model.json"
    model.write_text("{}")
    assert run(capsys, "compile", str(src), "-o", str(src))[0] == 2
    assert run(capsys, "compile", str(src), "--model", str(model), "-o", str(model))[0] == 2
    assert src.read_text() == TREE and model.read_text() == "{}"


def test_any_sqlite_database_is_refused_and_a_fresh_path_is_fine(tmp_path):
    db = tmp_path / "elsewhere.db"
    with sqlite3.connect(db) as conn:
        conn.execute("create table t (x)")
    with pytest.raises(UsageError, match="is an SQLite database"):
        guard_output(str(db))
    guard_output(str(tmp_path / "new.csv"), [str(db)])
    guard_output(str(tmp_path / "checkpoint.json"))  # no run.sqlite beside it: an ordinary name


def test_reduce_step_limit_must_not_be_negative(tmp_path, capsys):
    src = tmp_path / "tree.bt"
    src.write_text(TREE)
    assert run(capsys, "reduce", str(src), "--step-limit", "-1") == (
        2, "", "btc reduce: error: --step-limit must be 0 or more, found -1\n")


def test_an_atomic_write_leaves_no_temporary_and_a_failed_one_says_why(tmp_path):
    target = tmp_path / "out.bt"
    target.write_text("old\n")
    with pytest.raises(BtlangError, match="cannot write"):
        write_text_atomic(str(tmp_path / "missing" / "out.bt"), "new\n")
    write_text_atomic(str(target), "new\n")
    assert target.read_text() == "new\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bt"]  # no temporary left behind


def test_a_run_folders_results_and_logs_are_not_overwritten(tmp_path, capsys):
    folder = run_folder(tmp_path)
    (folder / "best.bt").write_text("(sel avoiding bfront)\n")
    (folder / "logs").mkdir()
    (folder / "logs" / "segment_01.npz").write_bytes(b"LOG")
    src = tmp_path / "tree.bt"
    src.write_text(TREE)
    for target in (folder / "best.bt", folder / "logs" / "segment_01.npz"):
        code, _, err = run(capsys, "reduce", str(src), "-o", str(target))
        assert code == 2 and "is a file of a run folder; refusing to write over it" in err
    assert (folder / "best.bt").read_text() == "(sel avoiding bfront)\n"
    assert (folder / "logs" / "segment_01.npz").read_bytes() == b"LOG"
    assert run(capsys, "reduce", str(src), "-o", str(folder / "mine.bt"))[0] == 0  # a new file is fine


def test_sim_refuses_to_log_over_its_tree_or_a_run_and_says_so_before_simulating(tmp_path, capsys):
    src = tmp_path / "tree.bt"
    src.write_text(TREE)
    folder = run_folder(tmp_path)
    store = (folder / "run.sqlite").read_bytes()
    (folder / "best.bt").write_text(TREE)
    small = ["--sims", "1", "--seconds", "0.5", "--robots", "1"]
    for target, says in ((src, "is an input of this command"),
                         (folder / "run.sqlite", "is part of a run folder"),
                         (folder / "best.bt", "is a file of a run folder")):
        code, out, err = run(capsys, "sim", str(src), *small, "--log", str(target))
        assert (code, out) == (2, "")
        assert err == f"btc sim: error: {target}: {says}; refusing to write over it\n"
    assert src.read_text() == TREE and (folder / "best.bt").read_text() == TREE
    assert (folder / "run.sqlite").read_bytes() == store
    code, out, err = run(capsys, "sim", str(src), *small, "--log", str(tmp_path / "nowhere" / "x.npz"))
    assert (code, out, err) == (1, "", f"btc sim: error: {tmp_path / 'nowhere' / 'x.npz'}: cannot write: "
                                       f"no folder {tmp_path / 'nowhere'}\n")


def btc_shell(command: str, tmp_path: Path) -> tuple[int, str]:
    """``command`` (a shell line; its ``btc`` is this checkout's) run in a shell: exit code, stderr."""
    import subprocess
    import sys

    done = subprocess.run(["bash", "-c", command.replace("btc ", f"{sys.executable} -m btlang.cli.main ", 1)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])})
    return done.returncode, done.stderr


def test_a_full_device_or_a_closed_stream_is_one_line_not_a_traceback(tmp_path):
    (tmp_path / "t.bt").write_text(TREE)
    assert btc_shell("btc show t.bt > /dev/full", tmp_path) == (
        1, "btc show: error: cannot write: No space left on device\n")
    assert btc_shell("btc show t.bt >&-", tmp_path) == (2, "btc show: error: standard output is closed\n")
    assert btc_shell("btc check - <&-", tmp_path) == (
        1, "<stdin>: error: cannot read standard input: it is closed\n")
    assert btc_shell("btc check - < t.bt", tmp_path)[0] == 0


def test_an_empty_output_path_is_bad_usage_not_standard_output(tmp_path, capsys):
    src = tmp_path / "tree.bt"
    src.write_text(TREE)
    for argv, flag in ((["reduce", str(src), "-o", ""], "--output"),
                       (["sim", str(src), "--log", "", "--sims", "1"], "--log")):
        code, out, err = run(capsys, *argv)
        assert (code, out) == (2, "")
        assert err == f"btc {argv[0]}: error: {flag} needs a path, not an empty one\n"
