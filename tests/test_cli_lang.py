"""``btc fmt``, ``check``, ``show`` and ``tick`` through ``btlang.cli.main.main``:
exact outputs and exit codes (0 ok, 1 bad input, 2 bad usage)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from btlang.cli.main import main

FORWARD = "(sel avoiding (movcv vgoal 1 0))\n"
BAD = "(sel avoiding\n  (movcv vgoal 1 270))\n"
BAD_MESSAGE = "argument 3 of 'movcv' must be an angle in degrees in [-180, 180], found 270"
LIBRARY = "; lib\n(define go (movcv vgoal 1 0))\n\n(sel   avoiding (seq bfront go)) ; root\n"
EXAMPLES = Path(__file__).parent.parent / "examples"
TEACHING_EXAMPLES = ("forward.bt", "circle_and_push.bt", "wander.bt")


def write(tmp_path: Path, name: str, text: str | bytes) -> str:
    p = tmp_path / name
    p.write_bytes(text.encode() if isinstance(text, str) else text)
    return str(p)


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# -- check --------------------------------------------------------------------
def test_check_reports_counts_and_depths(tmp_path, capsys):
    a = write(tmp_path, "a.bt", FORWARD)
    b = write(tmp_path, "b.bt", LIBRARY)
    assert run(capsys, "check", a, b) == (0, f"{a}: ok, 3 nodes, depth 2\n{b}: ok, 5 nodes, depth 3\n", "")


def test_check_goes_on_after_a_bad_file_and_exits_1(tmp_path, capsys):
    bad = write(tmp_path, "bad.bt", BAD)
    good = write(tmp_path, "good.bt", FORWARD)
    assert run(capsys, "check", bad, good) == (
        1,
        f"{good}: ok, 3 nodes, depth 2\n",
        f"{bad}:2:18: error: {BAD_MESSAGE}\n",
    )


def test_check_missing_file_and_directory(tmp_path, capsys):
    missing = str(tmp_path / "nope.bt")
    code, out, err = run(capsys, "check", missing, str(tmp_path))
    assert (code, out) == (1, "")
    assert err == (
        f"{missing}: error: cannot read file: No such file or directory\n"
        f"{tmp_path}: error: is a directory, expected a .bt file\n"
    )


def test_check_non_utf8(tmp_path, capsys):
    p = write(tmp_path, "latin1.bt", b"; caf\xe9\nsuccess\n")
    assert run(capsys, "check", p) == (1, "", f"{p}:1:6: error: file is not valid UTF-8: invalid byte 0xe9\n")


def test_check_refuses_an_endless_device_and_an_oversized_file(tmp_path, capsys):
    huge = tmp_path / "huge.bt"
    huge.write_bytes(b"; " + b"x" * (8 * 1024 * 1024) + b"\nsuccess\n")
    limit = "error: file is larger than 8 MiB, the most a btlang file may hold\n"
    expected = f"/dev/zero:1:1: {limit}{huge}:1:1: {limit}"
    assert run(capsys, "check", "/dev/zero", str(huge)) == (1, "", expected)


def test_reduce_reads_stdin(monkeypatch, capsys):
    import io
    import sys

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"(seq bfront (invert failure))")))
    assert run(capsys, "reduce", "-") == (0, "bfront\n", "")


def test_check_reads_stdin(monkeypatch, capsys):
    import io
    import sys

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(FORWARD.encode())))
    assert run(capsys, "check", "-") == (0, "<stdin>: ok, 3 nodes, depth 2\n", "")


def test_no_files_is_bad_usage(capsys):
    with pytest.raises(SystemExit) as e:
        main(["check"])
    assert e.value.code == 2
    assert "the following arguments are required: FILE" in capsys.readouterr().err


# -- fmt ----------------------------------------------------------------------
def test_fmt_prints_canonical_form(tmp_path, capsys):
    p = write(tmp_path, "f.bt", "(sel (avoiding)\n   (movcv vgoal 1.0 +0e0))")
    assert run(capsys, "fmt", p) == (0, FORWARD, "")


def test_fmt_expands_defines_unless_asked_to_keep_them(tmp_path, capsys):
    p = write(tmp_path, "lib.bt", LIBRARY)
    # the define's own comment goes with the expanded define
    assert run(capsys, "fmt", p) == (0, "(sel avoiding (seq bfront (movcv vgoal 1 0)))  ; root\n", "")
    kept = "; lib\n(define go (movcv vgoal 1 0))\n\n(sel avoiding (seq bfront go))  ; root\n"
    assert run(capsys, "fmt", "--keep-defines", p) == (0, kept, "")


def test_fmt_in_place_rewrites_atomically_and_keeps_defines(tmp_path, capsys):
    p = write(tmp_path, "lib.bt", LIBRARY)
    os.chmod(p, 0o640)
    assert run(capsys, "fmt", "-i", p) == (0, f"{p}: reformatted\n", "")
    assert (
        Path(p).read_text()
        == "; lib\n(define go (movcv vgoal 1 0))\n\n(sel avoiding (seq bfront go))  ; root\n"
    )
    assert os.stat(p).st_mode & 0o777 == 0o640
    assert sorted(os.listdir(tmp_path)) == ["lib.bt"]  # no temporary file left behind
    mtime = os.stat(p).st_mtime_ns
    assert run(capsys, "fmt", "-i", p) == (0, "", "")  # already canonical: not written
    assert os.stat(p).st_mtime_ns == mtime


def test_fmt_in_place_never_writes_a_bad_file(tmp_path, capsys):
    bad = write(tmp_path, "bad.bt", BAD)
    good = write(tmp_path, "good.bt", "(sel avoiding\n(movcv vgoal 1 0))")
    assert run(capsys, "fmt", "-i", bad, good) == (
        1,
        f"{good}: reformatted\n",
        f"{bad}:2:18: error: {BAD_MESSAGE}\n",
    )
    assert Path(bad).read_text() == BAD
    assert Path(good).read_text() == FORWARD


def test_fmt_in_place_refuses_to_drop_inner_comments(tmp_path, capsys):
    text = "(sel avoiding ; keep me\n  (movcv vgoal 1 0))\n"
    p = write(tmp_path, "c.bt", text)
    assert run(capsys, "fmt", "-i", p) == (
        1,
        "",
        f"{p}:1:15: error: comment inside a tree would be lost; move it above the tree "
        "or pass --drop-comments (file left unchanged)\n",
    )
    assert Path(p).read_text() == text
    assert run(capsys, "fmt", "-i", "--drop-comments", p) == (0, f"{p}: reformatted\n", "")
    assert Path(p).read_text() == FORWARD


def test_fmt_warns_when_printing_drops_inner_comments(tmp_path, capsys):
    p = write(tmp_path, "c.bt", "(sel avoiding ; a\n ; b\n (movcv vgoal 1 0))")
    assert run(capsys, "fmt", p) == (
        0,
        FORWARD,
        f"{p}:1:15: warning: comment inside a tree (and 1 more) is not kept by the canonical form\n",
    )


def test_fmt_check_lists_files_that_would_change(tmp_path, capsys):
    ugly = write(tmp_path, "ugly.bt", "(sel avoiding (movcv vgoal 1 0.0))\n")
    fine = write(tmp_path, "fine.bt", FORWARD)
    assert run(capsys, "fmt", "--check", ugly, fine) == (1, f"{ugly}: not in canonical form\n", "")
    assert Path(ugly).read_text() == "(sel avoiding (movcv vgoal 1 0.0))\n"
    assert run(capsys, "fmt", "--check", fine) == (0, "", "")


def test_fmt_keeps_comment_paragraphs(tmp_path, capsys):
    text = (
        "; title\n\n; about go\n(define go (movcv vgoal 1 0))\n; about the root\n(sel avoiding go)\n\n; end\n"
    )
    p = write(tmp_path, "p.bt", text)
    expected = (
        "; title\n\n; about go\n(define go (movcv vgoal 1 0))\n\n"
        "; about the root\n(sel avoiding go)\n\n; end\n"
    )
    assert run(capsys, "fmt", "--keep-defines", p) == (0, expected, "")
    q = write(tmp_path, "q.bt", expected)
    assert run(capsys, "fmt", "--check", q) == (0, "", "")


def test_fmt_width(tmp_path, capsys):
    p = write(tmp_path, "w.bt", "(sel avoiding (seq bfront (movcv vgoal 1 0)) (movcv vgoal 1 39))")
    expected = "(sel avoiding\n  (seq bfront (movcv vgoal 1 0))\n  (movcv vgoal 1 39))\n"
    assert run(capsys, "fmt", "--width", "40", p) == (0, expected, "")


def test_fmt_bad_usage(tmp_path, capsys):
    p = write(tmp_path, "f.bt", FORWARD)
    assert run(capsys, "fmt", "-i", "-") == (
        2,
        "",
        "btc fmt: error: -i cannot rewrite standard input ('-')\n",
    )
    assert run(capsys, "fmt", "--width", "5", p) == (
        2,
        "",
        "btc fmt: error: --width must be at least 20, found 5\n",
    )
    with pytest.raises(SystemExit) as e:
        main(["fmt", "-i", "--check", p])
    assert e.value.code == 2
    capsys.readouterr()


# -- show ---------------------------------------------------------------------
SHOWN = (
    "(sel avoiding (sel (seq bfront (movcv vgoal 1 0)) (seq (movcv vgoal 1 39) (mulas vgoal vblue 12.3))))"
)


def test_show_outline_is_numbered_and_indented(tmp_path, capsys):
    p = write(tmp_path, "s.bt", SHOWN)
    assert run(capsys, "show", p) == (
        0,
        "1  sel\n"
        "2    avoiding\n"
        "3    sel\n"
        "4      seq\n"
        "5        bfront\n"
        "6        movcv vgoal 1 0\n"
        "7      seq\n"
        "8        movcv vgoal 1 39\n"
        "9        mulas vgoal vblue 12.3\n",
        "",
    )


def test_show_dot(tmp_path, capsys):
    p = write(tmp_path, "s.bt", "(seq bfront (prob 0.5))")
    code, out, err = run(capsys, "show", p, "--format", "dot")
    assert (code, err) == (0, "")
    assert out == (
        'digraph "tree" {\n'
        '  node [fontname="Helvetica"];\n'
        "  edge [arrowhead=none];\n"
        '  n0 [label="seq", shape=box, style="rounded,filled", fillcolor="#dde7f5"];\n'
        '  n1 [label="bfront", shape=ellipse, style=filled, fillcolor="#fbf0d0"];\n'
        '  n2 [label="prob 0.5 :key 1", shape=ellipse, style=filled, fillcolor="#fbf0d0"];\n'
        "  n0 -> n1;\n"
        "  n0 -> n2;\n"
        "}\n"
    )


def test_show_bad_file_and_bad_format(tmp_path, capsys):
    bad = write(tmp_path, "bad.bt", BAD)
    assert run(capsys, "show", bad) == (1, "", f"{bad}:2:18: error: {BAD_MESSAGE}\n")
    with pytest.raises(SystemExit) as e:
        main(["show", bad, "--format", "svg"])
    assert e.value.code == 2
    assert "invalid choice: 'svg'" in capsys.readouterr().err


# -- tick ---------------------------------------------------------------------
def test_tick_prints_status_wheels_registers_and_acting_node(tmp_path, capsys):
    p = write(tmp_path, "t.bt", "(sel avoiding (seq (mulas vscr vup 0.5) (movv vgoal vscr)))")
    sensors = json.dumps([{"prox": [0.5, 0, 0, 0, 0, 0, 0, 0], "vprox": [0.5, 0]}, {"vup": [0, 1]}])
    assert run(capsys, "tick", p, "--sensors", sensors, "--ticks", "3") == (
        0,
        "tick 0  status R  left -0.13  right 0.13  vgoal (-0.5, -0)  vscr (0, 0)  acting 2:avoiding\n"
        "tick 1  status S  left -0.13  right 0.13  vgoal (0, 0.5)  vscr (0, 0.5)  acting 5:movv\n"
        "tick 2  status S  left -0.13  right 0.13  vgoal (0, 1)  vscr (0, 1)  acting 5:movv\n",
        "",
    )


def test_tick_shows_the_memory_of_seqm_and_repeat(tmp_path, capsys):
    p = write(tmp_path, "t.bt", "(seqm (repeat 2 (movcv vgoal 1 0)) running)")
    code, out, _ = run(capsys, "tick", p, "--ticks", "3")
    assert code == 0
    memory = [line.split("  memory ")[1] for line in out.splitlines()]
    # tick 0: repeat has counted 1 of 2 (R), seqm waits at child 1; tick 1: repeat done and
    # reset, seqm resumes at its running child 2 from then on.
    assert memory == ["1:seqm@1 2:repeat 1/2", "1:seqm@2 2:repeat 0/2", "1:seqm@2 2:repeat 0/2"]
    code, out, _ = run(capsys, "tick", p, "--ticks", "2", "--json")
    assert [json.loads(line)["memory"] for line in out.splitlines()] == [{"0": 0, "1": 1}, {"0": 1, "1": 0}]


def test_tick_derives_vprox_and_vblue_from_raw_sensors(tmp_path, capsys):
    p = write(tmp_path, "t.bt", "(seq (movv vgoal vprox) (movv vscr vblue))")
    code, out, _ = run(
        capsys, "tick", p, "--sensors", '{"prox": [0, 0, 1, 0, 0, 0, 0, 0], "blue": [0, 1, 0]}'
    )
    assert code == 0 and "vgoal (0, 1)  vscr (1, 0)" in out


def test_tick_json_output_and_sensor_file(tmp_path, capsys):
    p = write(tmp_path, "t.bt", "(movcv vgoal 1 90)")
    s = write(tmp_path, "s.json", '{"vattr": [1, 2]}')
    code, out, err = run(capsys, "tick", p, "--sensors", s, "--json", "--ticks", "2")
    assert (code, err) == (0, "")
    lines = [json.loads(line) for line in out.splitlines()]
    assert lines[1] == {
        "tick": 1,
        "status": "S",
        "left": -0.13,
        "right": 0.13,
        "vgoal": [0.0, 1.0],
        "vscr": [0.0, 0.0],
        "acting": 0,
    }


def test_tick_prob_depends_on_seed_and_tick(tmp_path, capsys):
    p = write(tmp_path, "t.bt", "(prob 0.5)")
    _, a, _ = run(capsys, "tick", p, "--ticks", "40", "--seed", "1")
    _, b, _ = run(capsys, "tick", p, "--ticks", "40", "--seed", "1")
    _, c, _ = run(capsys, "tick", p, "--ticks", "40", "--seed", "2")
    assert a == b and a != c
    assert {"status S", "status F"} <= {line.split("  ")[1] for line in a.splitlines()}


NOT_SENSORS = "--sensors: expected a JSON object or list, or a .json file"


@pytest.mark.parametrize(
    ("sensors", "message"),
    [
        (
            "{",
            "--sensors: invalid JSON at line 1 column 2: Expecting property name enclosed in double quotes",
        ),
        (
            '{"vblu": [1, 0]}',
            "--sensors: unknown sensor 'vblu' (expected vblue, vup, vattr, vprox, prox, blue)",
        ),
        ('{"vup": [1]}', "--sensors: 'vup' must be a list of 2 numbers within +-1e+06, found [1]"),
        (
            '[{}, {"prox": [2, 0, 0, 0, 0, 0, 0, 0]}]',
            "--sensors entry 1: 'prox' readings must be in [0, 1], found [2, 0, 0, 0, 0, 0, 0, 0]",
        ),
        ('{"blue": [1, 0]}', "--sensors: 'blue' must be a list of 3 flags (true/false or 1/0), found [1, 0]"),
        ("[]", "--sensors: the list of ticks is empty"),
        ("[3]", "--sensors entry 0: expected a JSON object of sensor values, found 3"),
        ("nofile.json", f"{NOT_SENSORS}; no such file 'nofile.json'"),
        ("sensors", f"{NOT_SENSORS}; found 'sensors'"),
    ],
)
def test_tick_bad_sensors_exit_1(tmp_path, capsys, sensors, message):
    p = write(tmp_path, "t.bt", FORWARD)
    assert run(capsys, "tick", p, "--sensors", sensors) == (1, "", f"btc tick: error: {message}\n")


def test_tick_sensors_directory_exit_1(tmp_path, capsys):
    p = write(tmp_path, "t.bt", FORWARD)
    d = tmp_path / "readings.json"
    d.mkdir()
    assert run(capsys, "tick", p, "--sensors", str(d)) == (
        1, "", f"btc tick: error: {NOT_SENSORS}; '{d}' is a directory\n")


def test_tick_bad_usage(tmp_path, capsys):
    p = write(tmp_path, "t.bt", FORWARD)
    assert run(capsys, "tick", p, "--ticks", "0") == (
        2,
        "",
        "btc tick: error: --ticks must be at least 1, found 0\n",
    )
    with pytest.raises(SystemExit) as e:
        main(["tick", p, "--ticks", "many"])
    assert e.value.code == 2
    capsys.readouterr()


# -- the shipped examples -----------------------------------------------------
@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.bt")), ids=lambda p: p.name)
def test_examples_check(path, capsys):
    code, out, err = run(capsys, "check", str(path))
    assert (code, err) == (0, "") and out.startswith(f"{path}: ok, ")


@pytest.mark.parametrize("name", TEACHING_EXAMPLES)
def test_teaching_examples_are_canonical(name, capsys):
    assert run(capsys, "fmt", "--check", str(EXAMPLES / name)) == (0, "", "")


def test_control_characters_in_a_message_are_escaped(tmp_path, capsys):
    p = write(tmp_path, "esc.bt", b"(seq bfr\x1b[31mont b\x00x success)")
    code, out, err = run(capsys, "check", p)
    assert (code, out) == (1, "")
    assert err == f"{p}:1:6: error: malformed token 'bfr\\x1b[31mont'\n"


def test_a_parse_error_in_a_file_whose_name_holds_a_newline_is_one_line(tmp_path, capsys):
    p = write(tmp_path, "two\nlines.bt", b"(seq bfront")
    code, out, err = run(capsys, "check", p)
    assert (code, out) == (1, "")
    assert err == (f"{tmp_path}/two\\nlines.bt:1:12: error: expected ')' to close '(' at 1:1, "
                   "found end of file\n")


@pytest.mark.parametrize("newline", ["\r\n", "\r"])
def test_crlf_and_cr_only_files_read_as_lf_ones(tmp_path, capsys, newline):
    text = "; a comment\n(seq bfront\n  succes)\n".replace("\n", newline)
    p = write(tmp_path, "t.bt", text.encode())
    assert run(capsys, "check", p) == (1, "", f"{p}:3:3: error: unknown node or define 'succes' "
                                              "(did you mean 'success'?)\n")
    good = write(tmp_path, "g.bt", text.replace("succes", "success").encode())
    assert run(capsys, "check", good) == (0, f"{good}: ok, 3 nodes, depth 2\n", "")
    assert run(capsys, "fmt", good) == (0, "; a comment\n(seq bfront success)\n", "")


def test_fmt_in_place_goes_on_after_a_file_it_cannot_rewrite(tmp_path, capsys, monkeypatch):
    import os

    from btlang.cli import cmd_fmt

    stuck = write(tmp_path, "stuck.bt", "(seq   bfront success)\n")
    other = write(tmp_path, "other.bt", "(seq   bfront success)\n")
    real_replace = os.replace

    def replace(src, dst):  # the file system refuses this one target (read-only mount, immutable)
        if os.path.basename(dst) == "stuck.bt":
            raise PermissionError(1, "Operation not permitted")
        return real_replace(src, dst)

    monkeypatch.setattr(cmd_fmt.os, "replace", replace)
    code, out, err = run(capsys, "fmt", "-i", stuck, other)
    assert code == 1
    assert err == f"{stuck}: error: cannot rewrite file: Operation not permitted (file left unchanged)\n"
    assert Path(stuck).read_text() == "(seq   bfront success)\n"
    assert Path(other).read_text() == "(seq bfront success)\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.bt", "stuck.bt"]  # no temporary left


def test_control_characters_in_a_usage_error_are_escaped(capsys):
    with pytest.raises(SystemExit):
        main(["check", "x.bt", "--x\x1b[31mZ"])
    err = capsys.readouterr().err
    assert "\x1b" not in err and "--x\\x1b[31mZ" in err
