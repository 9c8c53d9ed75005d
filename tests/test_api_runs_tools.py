"""``btlang.find_runs`` and ``group_controllers`` against ``btc runs list`` and ``btc runs group`` on
the same inputs (what each prints, warns and writes), and bad input raising the documented
exception with the command's message.

Most tests read a folder of small stores written here (a run with two real-swarm segments of
four robots for 5 s, as tests/test_runs_group.py's, an empty store, per-island stores, damaged
ones); one reads the shared small real-swarm run of tests/conftest.py."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from test_runs_group import A2, IDS, A, B, C, write_hand_run  # the hand-made run both files read

import btlang
from btlang.cli.main import main
from btlang.evolution.store import RunStore


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    """``runs/``: ``hand`` (two islands, segments 1 and 2), ``b-damaged`` (not a database),
    ``empty`` (a store without generations), ``islands/island-0`` and ``-1``, ``deep/er/x`` (an
    empty file), ``.hidden`` (never listed); ``nothing/``: an empty folder."""
    top = tmp_path_factory.mktemp("runs_tools")
    runs = top / "runs"
    write_hand_run(runs / "hand")
    RunStore.create(runs / "empty", {"seed": 1}).close()
    for i in (0, 1):
        s = RunStore.create(runs / "islands" / f"island-{i}", {"seed": 2})
        s.add_island(i, "there")
        s.close()
    (runs / "b-damaged").mkdir()
    (runs / "b-damaged" / "run.sqlite").write_bytes(b"not a database " * 64)
    (runs / "deep" / "er" / "x").mkdir(parents=True)
    (runs / "deep" / "er" / "x" / "run.sqlite").write_bytes(b"")
    RunStore.create(runs / ".hidden", {"seed": 3}).close()
    (top / "nothing").mkdir()
    return top


def btc(capsys, *argv: object) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def error_of(capsys, *argv: object) -> str:
    """The message of ``btc runs ...``'s one-line error (exit 1)."""
    code, out, err = btc(capsys, "runs", *argv)
    prefix = "btc runs: error: "
    assert code == 1 and out == "" and err.startswith(prefix) and err.count("\n") == 1, (code, out, err)
    return err[len(prefix):-1]


def printed(row: dict) -> list[str]:
    """A ``find_runs`` table row as ``btc runs list`` prints its cells (split on spaces)."""
    if row["status"] == "damaged":
        return [row["run"], "damaged"]
    return [row["run"], row["status"], row["started"], str(row["islands"]),
            "-" if row["last gen"] is None else str(row["last gen"]),
            "-" if row["best"] is None else f"{row['best']:.4f}", str(row["individuals"])]


# -- btc runs list ----------------------------------------------------------------------------

def test_find_runs_lists_what_btc_runs_list_prints_and_keeps_its_warnings(root, capsys):
    runs = root / "runs"
    code, out, err = btc(capsys, "runs", "list", runs)
    assert code == 0
    listing = btlang.find_runs(runs)
    assert str(listing) + "\n" == out
    assert err.splitlines() == [f"btc runs: warning: {w}" for w in listing.warnings]
    assert [r.directory for r in listing] == [runs / n for n in ("b-damaged", "deep/er/x", "empty", "hand",
                                                                 "islands/island-0", "islands/island-1")]
    assert len(listing) == 6 and listing.folders == (str(runs),)
    damaged = [r for r in listing if r.damaged]
    assert [r.directory.name for r in damaged] == ["b-damaged", "x"]
    assert listing.warnings == tuple(r.problem for r in damaged)
    assert all(w.startswith(f"{r.directory / 'run.sqlite'}: not a readable run store: ")
               for r, w in zip(damaged, listing.warnings, strict=True))
    assert all((r.started, r.islands, r.best, r.individuals) == (None,) * 4 for r in damaged)
    hand = next(r for r in listing if r.directory.name == "hand")
    assert (hand.status, hand.islands, hand.last_generation, hand.individuals, hand.problem) == \
        ("finished", 2, 0, 3, None)
    assert math.isclose(hand.best, 0.1)
    empty = next(r for r in listing if r.directory.name == "empty")
    assert (empty.islands, empty.last_generation, empty.best, empty.individuals) == (0, None, None, 0)
    table = listing.table()
    assert list(table[0]) == ["run", "status", "started", "islands", "last gen", "best", "individuals"]
    assert [printed(row) for row in table] == [line.split() for line in out.splitlines()[1:]]


def test_find_runs_defaults_to_runs_and_takes_several_folders_in_turn(root, capsys, monkeypatch):
    monkeypatch.chdir(root)
    code, out, _ = btc(capsys, "runs", "list")
    assert code == 0
    default = btlang.find_runs()
    assert default.folders == ("runs",) and str(default) + "\n" == out
    assert [r.directory for r in default] == [r.directory for r in btlang.find_runs("runs")]
    assert default.runs[0].directory == Path("runs/b-damaged")  # as given: relative
    folders = [root / "runs" / "islands", root / "nothing", str(root / "runs" / "hand")]
    code, out, err = btc(capsys, "runs", "list", *folders)
    several = btlang.find_runs(*folders)
    assert (code, out, err) == (0, str(several) + "\n", "")
    assert [r.directory.name for r in several] == ["island-0", "island-1", "hand"]
    assert several.warnings == () and "damaged" not in repr(several)


def test_find_runs_with_nothing_found_and_a_missing_folder(root, capsys):
    nothing = root / "nothing"
    code, out, err = btc(capsys, "runs", "list", nothing, nothing)
    listing = btlang.find_runs(nothing, nothing)
    assert (code, out) == (0, "") and len(listing) == 0 and listing.warnings == ()
    assert err == str(listing) + "\n" == f"no runs under {nothing}, {nothing}\n"
    for folders in ([root / "gone"], [root / "runs" / "hand" / "run.sqlite"], [nothing, root / "gone"]):
        message = error_of(capsys, "list", *folders)
        assert message.endswith(": no such folder")
        with pytest.raises(btlang.BtlangError) as e:
            btlang.find_runs(*folders)
        assert type(e.value) is btlang.BtlangError and str(e.value) == message
    with pytest.raises(btlang.UsageError, match=r"^each folder must be a path \(str or pathlib.Path\), "
                                                 r"got int$"):
        btlang.find_runs(root, 3)


# -- btc runs group ---------------------------------------------------------------------------

def test_group_controllers_gives_what_btc_runs_group_prints_and_writes(root, tmp_path, capsys):
    hand = root / "runs" / "hand"
    js, cs = tmp_path / "groups.json", tmp_path / "groups.csv"
    code, out, _ = btc(capsys, "runs", "group", hand, "--seeds", "2", "--json", js, "--csv", cs)
    assert code == 0
    got = btlang.group_controllers(hand, seeds=2)
    assert out == f"{got}\nwrote {js}\nwrote {cs}\n"
    assert got.data() == json.loads(js.read_text())
    with cs.open(newline="") as f:
        assert list(csv.DictReader(f)) == [{k: "" if v is None else str(v) for k, v in row.items()}
                                           for row in got.table()]
    assert got.ids == ((IDS[A2], IDS[A]), (IDS[B],), (None,))
    assert [(c.id, c.tree, c.robots) for c in got.controllers] == \
        [(IDS[A2], A2, 1), (IDS[A], A, 1), (IDS[B], B, 1), (None, C, 1)]
    assert (got.run, got.segment, got.f_real, got.seeds) == (str(hand), 2, 0.125, (0, 1))
    assert (got.world.robots, got.world.seconds, got.world.profile, got.backend, got.status) == \
        (4, 5.0, "reality", "bytecode", False)
    assert got.table()[0] == {"group": 1, "id": IDS[A2], "robots": 1}
    assert repr(got) == \
        f"ControllerGroups(segment 2 of {str(hand)!r}: 4 controllers in 3 groups over 2 seeds)"
    again = btlang.group_controllers(btlang.open_run(hand), seeds=2)  # a Run is its directory
    assert again.data() == got.data()


def test_group_controllers_takes_btc_runs_groups_settings(root, capsys):
    hand = root / "runs" / "hand" / "run.sqlite"  # the store itself names the run too
    flags = ["--segment", "1", "--seeds", "1", "--first-seed", "7", "--seconds", "2.5", "--robots", "2",
             "--status"]
    code, out, _ = btc(capsys, "runs", "group", hand, *flags)
    got = btlang.group_controllers(hand, segment=1, seeds=1, first_seed=7, seconds=2.5, robots=2, status=True)
    assert (code, out) == (0, f"{got}\n")
    assert (got.segment, got.seeds, got.world.seconds, got.world.robots, got.status) == \
        (1, (7,), 2.5, 2, True)
    assert got.ids == ((IDS[A],),) and got.controllers[0].robots == 4


def test_group_controllers_reads_a_real_swarm_run(real_swarm_run, tmp_path, capsys):
    js = tmp_path / "real.json"
    code, out, _ = btc(capsys, "runs", "group", real_swarm_run, "--seeds", "1", "--seconds", "2",
                       "--json", js)
    assert code == 0
    got = btlang.group_controllers(real_swarm_run, seeds=1, seconds=2)
    assert out == f"{got}\nwrote {js}\n" and got.data() == json.loads(js.read_text())
    segments = btlang.open_run(real_swarm_run).segments()
    assert got.segment == segments[-1].segment
    assert sum(c.robots for c in got.controllers) == 4  # the run's swarm
    grouped = [c for g in got.groups for c in g]
    assert len(grouped) == len(got.controllers) and set(grouped) == set(got.controllers)
    code, out, _ = btc(capsys, "runs", "list", real_swarm_run.parent)
    assert (code, out) == (0, f"{btlang.find_runs(real_swarm_run.parent)}\n")


@pytest.mark.parametrize(("where", "flags", "settings"), [
    ("runs/hand", ["--segment", "3"], {"segment": 3}),
    ("nothing", [], {}),
    ("runs/islands", [], {}),
    ("runs/empty", [], {}),
    ("runs/islands", [], {}),
    ("runs/b-damaged", [], {}),
    ("gone", [], {}),
    ("runs/hand", ["--seeds", "1", "--robots", "17"], {"seeds": 1, "robots": 17}),
    ("runs/hand", ["--seeds", "1", "--backend", "nope"], {"seeds": 1, "backend": "nope"}),
])
def test_group_controllers_refuses_what_btc_runs_group_refuses_with_its_message(root, capsys, where, flags,
                                                                                 settings):
    message = error_of(capsys, "group", root / where, *flags)
    with pytest.raises(btlang.BtlangError) as e:
        btlang.group_controllers(root / where, **settings)
    assert type(e.value) is not btlang.UsageError and str(e.value) == message


@pytest.mark.parametrize(("settings", "message"), [
    ({"seeds": 0}, "seeds must be 1 or more, got 0"),
    ({"seeds": 2.0}, "seeds must be a whole number, got 2.0"),
    ({"robots": 0}, "robots must be 1 or more, got 0"),
    ({"segment": 0}, "segment must be 1 or more, got 0"),
    ({"segment": "2"}, "segment must be a whole number, got '2'"),
    ({"first_seed": -1}, "first_seed must be 0..4294967295, got -1"),
    ({"seconds": 0}, "seconds must be a number in [0.1, 1e+07], got 0"),
    ({"seconds": math.nan}, "seconds must be a number in [0.1, 1e+07], got nan"),
    ({"status": 1}, "status must be True or False, got 1"),
    ({"backend": None}, "backend must be a str ('bytecode' or 'specialised'), got NoneType"),
])
def test_group_controllers_refuses_bad_arguments_before_reading_the_run(root, settings, message):
    with pytest.raises(btlang.UsageError) as e:
        btlang.group_controllers(root / "gone", **settings)  # the argument is refused first
    assert str(e.value) == message
    with pytest.raises(btlang.UsageError, match=r"^run must be a Run or its directory, got int$"):
        btlang.group_controllers(3)


def test_a_folder_of_island_stores_has_no_segments_to_group_and_says_so(root, capsys):
    where = root / "runs" / "islands"
    assert error_of(capsys, "group", where) == (
        f"{where}: holds the stores of islands (btc island), which run no real swarm: "
        "there are no segments to group")


def test_runs_list_shows_control_characters_of_folder_names_and_store_texts_escaped(tmp_path, capsys):
    odd = tmp_path / "run\x1b[31mred\r"
    store = RunStore.create(odd, {"seed": 4})
    store.set_status("done\x1b]0;owned\x07")
    store.close(None)
    code, out, err = btc(capsys, "runs", "list", tmp_path)
    assert (code, err) == (0, "") and "\x1b" not in out and "\r" not in out and "\x07" not in out
    row = out.splitlines()[1]
    assert row.split()[:2] == [f"{tmp_path}/run\\x1b[31mred\\x0d", "done\\x1b]0;owned\\x07"]
    assert btlang.find_runs(tmp_path).runs[0].status == "done\x1b]0;owned\x07"  # the API keeps the text
    code, out, err = btc(capsys, "runs", "list", odd / "gone\x1b")
    assert code == 1 and "\x1b" not in err
