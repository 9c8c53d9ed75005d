"""``btc view``: the replay page embeds the log exactly, names each robot's tree, is
self-contained, refuses bad input with nothing written, and works in a real browser (the system
Chromium, driven by Playwright): stepping, scrubbing, playing, robot selection and the lit node
show what the log holds."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from btlang.analysis.replay import DATA_MARK
from btlang.ast import node_count, with_prefix
from btlang.cli.main import main
from btlang.evolution.store import LOGS_DIR, RunStore
from btlang.parser import parse, parse_file
from runtime.trajlog import TrajectoryLog

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory) -> Path:
    """A 6-s log of the paper's tree 806768 (9 robots, seed 3), written by ``btc sim --log``."""
    path = tmp_path_factory.mktemp("view") / "sim.npz"
    assert main(["sim", str(EXAMPLES / "806768.bt"), "--seconds", "6", "--seed", "3",
                 "--log", str(path)]) == 0
    return path


def page_data(html: str) -> dict:
    m = re.search(r'<script type="application/json" id="replay-data">(.*?)</script>', html, re.S)
    assert m, "the page holds no replay data"
    return json.loads(m.group(1))


def decoded(data: dict, name: str, dtype: str, shape: tuple[int, ...]) -> np.ndarray:
    return np.frombuffer(base64.b64decode(data[name]), dtype=dtype).reshape(shape)


def write_page(args: list[str], out: Path) -> str:
    assert main(["view", *args, "-o", str(out)]) == 0
    return out.read_text(encoding="utf-8")


# -- the page, without a browser ----------------------------------------------------------


def test_the_page_embeds_the_log_exactly_and_names_its_tree(sim_log, tmp_path):
    log = TrajectoryLog.load(str(sim_log))
    data = page_data(write_page([str(sim_log)], tmp_path / "r.html"))
    T, R = log.ticks, log.robots
    assert (data["ticks"], data["robots"]) == (T, R) == (60, 9)
    assert np.array_equal(decoded(data, "poses", "<f4", (T + 1, R, 3)), log.poses)
    assert np.array_equal(decoded(data, "frisbee", "<f4", (T + 1, 2)), log.frisbee)
    assert np.array_equal(decoded(data, "wheels", "<f4", (T, R, 2)), log.wheels)
    assert np.array_equal(decoded(data, "acting", "<i2", (T, R)), log.acting)
    assert np.array_equal(decoded(data, "status", "i1", (T, R)), log.status)
    assert np.array_equal(decoded(data, "relocated", "u1", (T,)), log.relocated)
    tree = parse_file(str(EXAMPLES / "806768.bt")).root
    assert data["robot_tree"] == [0] * 9 and data["trees"][0]["nodes"] == node_count(tree) == 9
    rows = data["trees"][0]["rows"]
    assert rows[0] == [0, "sel"] and rows[1] == [1, "avoiding"] and rows[-1] == [2, "mulas vgoal vblue 12.3"]
    # the law of 806768 (docs/explain.md): B0 is the prefix's avoiding, B1 acts through the last node
    # of the bfront sequence, B2 through the unguarded one's last
    assert data["trees"][0]["behaviours"] == {"1": "B0", "5": "B1", "8": "B2"}


def test_the_page_is_self_contained_and_a_hostile_meta_cannot_inject_markup(sim_log, tmp_path):
    log = TrajectoryLog.load(str(sim_log))
    log.meta["tree"] = '(sel avoiding) </script><script>alert(1)</script>'
    # (a meta dt that is not a positive number is refused on loading: tests/test_trajlog_damage.py)
    hostile = tmp_path / "hostile.npz"
    log.save(hostile)
    html = write_page([str(hostile)], tmp_path / "r.html")
    assert DATA_MARK not in html
    assert html.count("</script>") == 2  # the data element and the page's own script, nothing injected
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//)""", html) and "url(" not in html
    assert "default-src 'none'" in html  # the browser refuses any fetch the page might attempt
    data = page_data(html)
    assert data["dt"] == 0.1 and data["robot_tree"] == [-1] * 9 and data["trees"] == []


def test_names_that_look_like_markup_stay_data(sim_log, tmp_path):
    odd = tmp_path / "a<!--<script>&.npz"
    odd.write_bytes(sim_log.read_bytes())
    html = write_page([str(odd)], tmp_path / "r.html")
    assert html.count("<script") == 2 and html.count("</script>") == 2 and "<!--<script>" not in html
    assert page_data(html)["source"] == str(odd)


def test_a_tree_given_for_a_log_must_fit_it(sim_log, tmp_path, capsys):
    out = tmp_path / "r.html"
    small = tmp_path / "small.bt"
    small.write_text("(sel avoiding (movcv vgoal 1 0))\n")  # 3 nodes; the log names node 8
    assert main(["view", str(sim_log), "--tree", str(small), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"{small}: does not fit {sim_log}: the log's acting array names node 8, but the tree has " \
           "3 nodes (0..2)" in err
    assert not out.exists()
    data = page_data(write_page([str(sim_log), "--tree", str(EXAMPLES / "806768.bt")], out))
    assert data["trees"][0]["nodes"] == 9


@pytest.mark.parametrize("case", ["missing", "no arrays", "tree error", "folder", "no out folder",
                                  "out is dir"])
def test_bad_input_is_one_line_exit_1_and_nothing_is_written(case, sim_log, tmp_path, capsys):
    out = tmp_path / "r.html"
    args = [str(sim_log)]
    want = ""
    if case == "missing":
        args, want = [str(tmp_path / "nope.npz")], f"{tmp_path / 'nope.npz'}: no such file or directory"
    elif case == "no arrays":
        bad = tmp_path / "bad.npz"
        np.savez(bad, poses=np.zeros((3, 2, 3), np.float32))
        args = [str(bad)]
        want = f"{bad}: not a btlang trajectory log (.npz from `btc sim --log`): no array 'frisbee'"
    elif case == "tree error":
        tree = tmp_path / "t.bt"
        tree.write_text("(sel avoiding\n  (movcv vgoal 1))\n")
        args, want = [str(sim_log), "--tree", str(tree)], f"{tree}:2:"
    elif case == "folder":
        args, want = [str(tmp_path)], f"{tmp_path}: not a run directory (no run.sqlite in it)"
    elif case == "no out folder":
        out = tmp_path / "nowhere" / "r.html"
        want = f"{out}: cannot write: no folder {out.parent}"
    elif case == "out is dir":
        out = tmp_path / "d"
        out.mkdir()
        want = f"{out}: cannot write: it is a folder"
    assert main(["view", *args, "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert want in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.is_file() and not list(tmp_path.glob("*.tmp*"))


def test_options_for_the_other_kind_of_source_are_bad_usage(sim_log, real_swarm_run, tmp_path, capsys):
    out = tmp_path / "r.html"
    assert main(["view", str(sim_log), "--segment", "2", "-o", str(out)]) == 2
    assert "--segment is for a RUN directory" in capsys.readouterr().err
    assert main(["view", str(real_swarm_run), "--tree", str(EXAMPLES / "806768.bt"), "-o", str(out)]) == 2
    assert "--tree is for a LOG" in capsys.readouterr().err
    assert not out.exists()


def _segments_with_logs(run: Path) -> list[dict]:
    store = RunStore.open(run)
    try:
        rows = store.segments()
    finally:
        store.close(status=None)
    return [r for r in rows if (run / LOGS_DIR / f"segment_{int(r['segment']):02d}.npz").is_file()]


def test_a_run_shows_a_segment_with_each_robots_own_tree(real_swarm_run, tmp_path, capsys):
    rows = _segments_with_logs(real_swarm_run)
    assert len(rows) >= 2
    for row, args in ((rows[-1], []), (rows[0], ["--segment", str(rows[0]["segment"])])):
        data = page_data(write_page([str(real_swarm_run), *args], tmp_path / "r.html"))
        seg = int(row["segment"])
        log = TrajectoryLog.load(str(real_swarm_run / LOGS_DIR / f"segment_{seg:02d}.npz"))
        assert np.array_equal(decoded(data, "acting", "<i2", (log.ticks, log.robots)), log.acting)
        assert f"real-swarm segment {seg} " in data["title"]
        for r, text in enumerate(row["trees"]):
            tree = with_prefix(parse(str(text)))
            shown = data["trees"][data["robot_tree"][r]]
            assert shown["nodes"] == node_count(tree)
            assert [label for _, label in shown["rows"]][:2] == ["sel", "avoiding"]
    assert main(["view", str(real_swarm_run), "--segment", "999", "-o", str(tmp_path / "x.html")]) == 1
    assert "no log of segment 999 (segments with a log: " in capsys.readouterr().err


def test_a_run_without_segment_logs_says_what_to_do(real_swarm_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(real_swarm_run, run)
    shutil.rmtree(run / LOGS_DIR)
    assert main(["view", str(run), "-o", str(tmp_path / "x.html")]) == 1
    assert "the run kept no real-swarm segment log" in capsys.readouterr().err


# -- the page in a real browser -----------------------------------------------------------


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium (the distribution's package), driven by Playwright. Missing: the tests
    skip, unless BTLANG_REQUIRE_CHROMIUM is set (as .ci/run does after installing it)."""
    exe = _chromium()
    if exe is None:
        if os.environ.get("BTLANG_REQUIRE_CHROMIUM"):
            pytest.fail("BTLANG_REQUIRE_CHROMIUM is set but no chromium is installed")
        pytest.skip("no chromium on this machine (Debian: apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=[
            "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--no-first-run", "--disable-quic"])
        yield b
        b.close()


@pytest.fixture
def open_page(browser):
    """Open a page file; yields (page, problems): page errors, console errors and any request
    the page made beyond its own file."""
    pages = []

    def opener(path: Path, ready: str = "body[data-ready='1']"):
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        problems: list[str] = []
        page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
        page.on("console", lambda m: problems.append(f"console: {m.text}") if m.type == "error" else None)
        page.on("request", lambda r: problems.append(f"request: {r.url}") if r.url != path.as_uri() else None)
        page.goto(path.as_uri())
        page.wait_for_selector(ready)
        pages.append(page)
        return page, problems

    yield opener
    for p in pages:
        p.close()


def fixed(v: float, digits: int) -> str:
    """``v`` as JavaScript's ``toFixed`` writes it (which drops the sign of -0)."""
    text = f"{float(v):.{digits}f}"
    return text.lstrip("-") if v == 0 else text


def _expect(page, log: TrajectoryLog, frame: int, robot: int) -> None:
    """What the page shows for ``frame`` and ``robot``, computed from the log's own arrays."""
    x, y, th = log.poses[frame, robot]
    assert page.inner_text("#frame") == f"tick {frame} / {log.ticks}"
    assert page.inner_text("#pose") == \
        f"robot {robot}: x {fixed(x, 3)} m, y {fixed(y, 3)} m, heading {fixed(np.degrees(float(th)), 1)}°"
    fx, fy = log.frisbee[frame]
    assert page.inner_text("#frisbee") == f"frisbee: x {fixed(fx, 3)} m, y {fixed(fy, 3)} m"
    lit = page.query_selector_all("#tree .node.lit")
    if frame < log.ticks and log.acting[frame, robot] >= 0:
        k = int(log.acting[frame, robot])
        assert [e.get_attribute("data-index") for e in lit] == [str(k)]
        assert page.inner_text("#acting").startswith(f"acting: [{k}] ")
        left, right = log.wheels[frame, robot]
        assert page.inner_text("#wheels") == f"wheels: left {fixed(left, 3)}, right {fixed(right, 3)} m/s"
    else:
        assert lit == []


def _canvas(page) -> str:
    return page.evaluate("document.getElementById('stage').toDataURL()")


def test_stepping_scrubbing_and_robot_selection_show_the_logged_state(sim_log, tmp_path, open_page):
    log = TrajectoryLog.load(str(sim_log))
    out = tmp_path / "r.html"
    write_page([str(sim_log)], out)
    page, problems = open_page(out)
    _expect(page, log, 0, 0)
    start = _canvas(page)
    for _ in range(7):
        page.keyboard.press("ArrowRight")
    _expect(page, log, 7, 0)
    page.keyboard.press("Shift+ArrowRight")
    _expect(page, log, 17, 0)
    page.keyboard.press("ArrowLeft")
    _expect(page, log, 16, 0)
    page.keyboard.press("4")
    _expect(page, log, 16, 4)
    page.keyboard.press("n")
    _expect(page, log, 16, 5)
    page.select_option("#robot", "2")
    _expect(page, log, 16, 2)
    # every tick the tree acted through a node other than the last: the lit row follows the log
    changes = [t for t in range(1, log.ticks) if log.acting[t, 2] != log.acting[t - 1, 2]]
    for t in changes[:3]:
        page.eval_on_selector("#scrub", f"(e) => {{ e.value = '{t}'; e.dispatchEvent(new Event('input')); }}")
        _expect(page, log, t, 2)
    page.keyboard.press("End")
    _expect(page, log, log.ticks, 2)
    assert page.inner_text("#acting") == "acting: (end of log)"
    assert _canvas(page) != start  # the robots moved on the arena
    page.keyboard.press("Home")
    _expect(page, log, 0, 2)
    page.keyboard.press("t")
    assert not page.is_checked("#trails")
    shot = page.screenshot(path=str(tmp_path / "replay.png"))
    assert shot[:8] == b"\x89PNG\r\n\x1a\n"
    assert problems == []


def test_playing_advances_and_pauses_and_keys_set_the_speed(sim_log, tmp_path, open_page):
    log = TrajectoryLog.load(str(sim_log))
    out = tmp_path / "r.html"
    write_page([str(sim_log)], out)
    page, problems = open_page(out)
    assert page.input_value("#speed") == "2"  # 1x, real time
    page.keyboard.press("]")
    page.keyboard.press("]")
    assert page.eval_on_selector("#speed", "e => e.options[e.selectedIndex].text") == "4×"
    page.keyboard.press(" ")
    assert page.inner_text("#play") == "pause"
    page.wait_for_function("() => parseInt(document.getElementById('frame').textContent.split(' ')[1]) >= 5")
    page.keyboard.press(" ")
    assert page.inner_text("#play") == "play"
    paused = page.inner_text("#frame")
    page.wait_for_timeout(300)
    assert page.inner_text("#frame") == paused  # paused: no further ticks
    frame = int(paused.split()[1])
    _expect(page, log, frame, 0)
    page.keyboard.press(" ")  # played to the end, it stops there
    end = f"tick {log.ticks} / {log.ticks}"
    page.wait_for_function(f"() => document.getElementById('frame').textContent === '{end}'")
    assert page.inner_text("#play") == "play"
    assert problems == []


def test_clicking_a_robot_selects_it_and_shows_its_own_tree(real_swarm_run, tmp_path, open_page):
    rows = _segments_with_logs(real_swarm_run)
    row = rows[-1]
    out = tmp_path / "run.html"
    write_page([str(real_swarm_run)], out)
    page, problems = open_page(out)
    log = TrajectoryLog.load(str(real_swarm_run / LOGS_DIR / f"segment_{int(row['segment']):02d}.npz"))
    for r in reversed(range(log.robots)):
        x, y, _ = (float(v) for v in log.poses[0, r])
        # where the page draws robot r: its own canvas transform, read from the canvas size
        box = page.eval_on_selector("#stage", "e => [e.width, e.height, e.getBoundingClientRect().left, "
                                               "e.getBoundingClientRect().top]")
        from runtime.config import SimConfig

        arena = SimConfig().arena
        scale = (box[0] - 28) / (2 * arena.half_x)
        page.mouse.click(box[2] + 14 + (x + arena.half_x) * scale, box[3] + 14 + (arena.half_y - y) * scale)
        assert page.input_value("#robot") == str(r)
        tree = with_prefix(parse(str(row["trees"][r])))
        assert page.inner_text("#tree-title").startswith(f"tree of robot {r} ({node_count(tree)} nodes;")
        _expect(page, log, 0, r)
    assert problems == []


def test_the_run_report_opens_in_the_browser_with_its_figures_and_no_request(real_swarm_run, tmp_path,
                                                                             open_page):
    out = tmp_path / "report.html"
    assert main(["report", str(real_swarm_run), "--no-sim", "-o", str(out)]) == 0
    page, problems = open_page(out, ready="section#reduced svg.tree-diagram")
    # every figure decoded and drawn (an <img> that failed to load has no natural size)
    sizes = page.eval_on_selector_all("img", "es => es.map(e => [e.complete, e.naturalWidth])")
    assert sizes and all(done and width > 0 for done, width in sizes)
    shown = page.eval_on_selector("svg.tree-diagram", "e => e.getBoundingClientRect().width")
    assert shown > 100
    page.screenshot(path=str(tmp_path / "report.png"), full_page=True)
    assert problems == []


# -- btlang.view, the page from Python ------------------------------------------------------


def test_btlang_view_writes_btc_views_page(sim_log, real_swarm_run, tmp_path):
    import btlang

    first = str(_segments_with_logs(real_swarm_run)[0]["segment"])
    for source, args in ((sim_log, []), (real_swarm_run, []), (real_swarm_run, ["--segment", first])):
        cli = write_page([str(source), *args], tmp_path / "cli.html")
        segment = int(args[1]) if args else None
        written = btlang.view(source, tmp_path / "api.html", segment=segment)
        assert written == tmp_path / "api.html" and written.read_text(encoding="utf-8") == cli
    run = btlang.open_run(real_swarm_run)
    assert btlang.view(run, tmp_path / "run.html").read_text(encoding="utf-8") == \
        write_page([str(real_swarm_run)], tmp_path / "cli.html")


def test_btlang_view_of_a_log_in_memory_embeds_it_and_its_tree(sim_log, tmp_path):
    import btlang

    log = TrajectoryLog.load(str(sim_log))
    data = page_data(btlang.view(log, tmp_path / "r.html").read_text(encoding="utf-8"))
    assert np.array_equal(decoded(data, "poses", "<f4", (log.ticks + 1, log.robots, 3)), log.poses)
    assert np.array_equal(decoded(data, "acting", "<i2", (log.ticks, log.robots)), log.acting)
    tree = parse(log.meta["tree"])
    assert data["trees"][0]["nodes"] == node_count(tree) and data["robot_tree"] == [0] * log.robots
    given = btlang.view(log, tmp_path / "t.html", tree=tree).read_text(encoding="utf-8")
    assert page_data(given)["trees"] == data["trees"]


def test_btlang_views_bad_arguments_say_what_is_wrong(sim_log, real_swarm_run, tmp_path):
    import btlang

    log = TrajectoryLog.load(str(sim_log))
    small = parse("(movcv vgoal 1 0)")
    out = tmp_path / "x.html"
    for call, kind, message in [
        (lambda: btlang.view(log, out, segment=1), btlang.UsageError, "segment is for a run"),
        (lambda: btlang.view(sim_log, out, segment=1), btlang.UsageError, "segment is for a run"),
        (lambda: btlang.view(real_swarm_run, tmp_path / "x.html", tree=small), btlang.UsageError,
         "tree is for a log; a run names each robot's tree itself"),
        (lambda: btlang.view(log, 42), btlang.UsageError,
         "path must be a path (str or pathlib.Path), got int"),
        (lambda: btlang.view(tmp_path / "none.npz", tmp_path / "x.html"), btlang.BtlangError,
         f"{tmp_path / 'none.npz'}: no such file or directory"),
        (lambda: btlang.view(tmp_path, tmp_path / "x.html"), btlang.BtlangError,
         f"{tmp_path}: not a run directory (no run.sqlite in it)"),
    ]:
        with pytest.raises(kind) as raised:
            call()
        assert str(raised.value) == message
    with pytest.raises(btlang.BtlangError, match=r"^the tree does not fit <log>: "):
        btlang.view(log, tmp_path / "x.html", tree=small)
    assert not (tmp_path / "x.html").exists()


def test_btlang_view_and_report_never_write_over_their_input_or_into_the_run(sim_log, real_swarm_run):
    import btlang

    store = Path(real_swarm_run) / "run.sqlite"
    logs = Path(real_swarm_run) / "logs"
    before = {p: p.read_bytes() for p in (store, Path(sim_log))}
    usage = btlang.UsageError
    in_run = f"{store}: is part of a run folder; refusing to write over it"
    in_logs = "is in the run's logs/ folder, which the {} reads; refusing to write there"
    for call, message in [
        (lambda: btlang.view(sim_log, sim_log),
         f"{sim_log}: is an input of this command; refusing to write over it"),
        (lambda: btlang.view(real_swarm_run, store), in_run),
        (lambda: btlang.view(TrajectoryLog.load(str(sim_log)), store), in_run),
        (lambda: btlang.view(real_swarm_run, logs / "page.html"),
         f"{logs / 'page.html'}: {in_logs.format('replay')}"),
        (lambda: btlang.report(real_swarm_run, store, simulate=False), in_run),
        (lambda: btlang.report(real_swarm_run, logs / "r.html", simulate=False),
         f"{logs / 'r.html'}: {in_logs.format('report')}"),
    ]:
        with pytest.raises(usage) as raised:
            call()
        assert str(raised.value) == message
    assert {p: p.read_bytes() for p in before} == before
    assert not (logs / "page.html").exists() and not (logs / "r.html").exists()
