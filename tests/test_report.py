"""``btc report RUN -o report.html``: one self-contained HTML page about a run."""

import base64
import hashlib
import io
import json
import shutil
import sqlite3
from html.parser import HTMLParser

import pytest

from btlang.analysis.report import SECTIONS
from btlang.cli.main import main
from btlang.evolution.store import RunStore

PNG = b"\x89PNG\r\n\x1a\n"


class Page(HTMLParser):
    """What the tests look at: headings, tables (rows of cell texts) by class, images, every
    tag's attributes."""

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.tags = []  # (tag, attrs)
        self.h2 = []
        self.sections = {}  # id -> its h2 text
        self.tables = {}  # class -> [[cell text]]
        self.images = []  # (class, src)
        self._heading = None
        self._section = None
        self._table = None
        self._cell = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "section":
            self._section = a.get("id")
        elif tag == "h2":
            self._heading = ""
        elif tag == "table":
            self._table = self.tables.setdefault(a.get("class", ""), [])
        elif tag == "tr" and self._table is not None:
            self._table.append([])
        elif tag in ("td", "th") and self._table is not None:
            self._cell = ""
        elif tag == "img":
            self.images.append((a.get("class", ""), a.get("src", "")))

    def handle_endtag(self, tag):
        if tag == "h2" and self._heading is not None:
            self.h2.append(self._heading)
            if self._section:
                self.sections[self._section] = self._heading
            self._heading = None
        elif tag in ("td", "th") and self._cell is not None:
            self._table[-1].append(self._cell)
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._heading is not None:
            self._heading += data
        if self._cell is not None:
            self._cell += data


def store_tables(run):
    conn = sqlite3.connect(f"file:{run / 'run.sqlite'}?mode=ro", uri=True)
    try:
        names = [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")]
        return {n: sorted(map(repr, conn.execute(f"SELECT * FROM {n}"))) for n in names}
    finally:
        conn.close()


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def report(real_swarm_run, tmp_path_factory):
    """The report of the shared run (with the champion simulated), and the run before it."""
    before = (digest(real_swarm_run / "run.sqlite"), store_tables(real_swarm_run),
              sorted(p.name for p in real_swarm_run.iterdir()))
    out = tmp_path_factory.mktemp("report") / "report.html"
    assert main(["report", str(real_swarm_run), "-o", str(out)]) == 0
    return out, before


def decoded_png(src):
    assert src.startswith("data:image/png;base64,")
    data = base64.b64decode(src.split(",", 1)[1], validate=True)
    assert data.startswith(PNG)
    return data


def test_every_section_is_there_in_order(report):
    out, _ = report
    page = Page(out.read_text(encoding="utf-8"))
    assert page.h2 == [h for _, h in SECTIONS]
    assert page.sections == dict(SECTIONS)
    text = out.read_text(encoding="utf-8")
    assert "EA fitness (the EA&#x27;s own figure, not a controller&#x27;s fitness)" in text
    assert "btc runs best" in text  # the fixture run has no fresh evaluation: the page says how to make one


def test_table_2_rows_are_the_store_segments(report, real_swarm_run):
    page = Page(report[0].read_text(encoding="utf-8"))
    store = RunStore.open(real_swarm_run)
    try:
        segments = store.segments()
        ids = [sorted({store.first_id_of_tree(t) for t in s["trees"]}) for s in segments]
    finally:
        store.close(status=None)
    header, *rows = page.tables["table2"]
    assert header[:3] == ["segment", "time (s)", "f"]
    assert len(rows) == len(segments) > 0
    for row, s, want in zip(rows, segments, ids, strict=True):
        assert row[0] == str(s["segment"])
        assert row[1] == f"{s['t_start']:g}–{s['t_end']:g}"
        assert row[2] == ("-" if s["f_real"] is None else f"{s['f_real']:.4f}")
        assert sorted(int(c.split(" ×")[0]) for c in row[3].split(", ")) == want
    metrics = page.tables["metrics"]
    assert metrics[0][:3] == ["segment", "f", "energy (m/s)"] and len(metrics) - 1 == len(segments)


def test_figures_are_inline_pngs_and_nothing_is_fetched(report):
    text = report[0].read_text(encoding="utf-8")
    page = Page(text)
    kinds = {cls: src for cls, src in page.images}
    for cls in ("fitness", "trails sim", "trails segment"):
        decoded_png(kinds[cls])
    for tag, attrs in page.tags:
        for name in ("src", "href", "data", "srcset", "poster"):
            value = attrs.get(name)
            if value is not None:
                assert value.startswith(("data:", "#")), (tag, name, value[:60])
        assert tag not in ("script", "link", "iframe", "object", "embed")
    assert 'src="http' not in text and "<link" not in text and "<script" not in text
    assert "url(" not in text


def test_the_champion_outline_and_its_explanation(report, real_swarm_run):
    text = report[0].read_text(encoding="utf-8")
    assert '<pre class="outline">' in text
    assert 'class="beh avoid">B0</span>' in text  # the fixed prefix's avoiding acts through B0
    assert 'class="beh">B1</span>' in text
    assert 'class="law"' in text and "behaviour" in text
    # the reduced champion as a diagram: one box per node of best.reduced.bt, behaviours marked
    from btlang.ast import node_count
    from btlang.parser import parse_file

    reduced = node_count(parse_file(str(real_swarm_run / "best.reduced.bt")).root)
    svg = text[text.index('<svg xmlns="http://www.w3.org/2000/svg" class="tree-diagram"'):]
    svg = svg[:svg.index("</svg>")]
    assert svg.count('<g class="node" data-index=') == reduced
    assert '<text class="dbeh"' in svg and ">B1</text>" in svg


def test_a_report_leaves_the_run_as_it_was(report, real_swarm_run):
    _, (sha, tables, names) = report
    assert store_tables(real_swarm_run) == tables
    assert digest(real_swarm_run / "run.sqlite") == sha
    assert sorted(p.name for p in real_swarm_run.iterdir()) == names


def test_text_from_the_run_is_escaped_and_studies_are_included(real_swarm_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(real_swarm_run, run)
    evil = "<script>alert(1)</script>"
    best = (run / "best.bt").read_text(encoding="utf-8")
    (run / "best.bt").write_text(f"; {evil}\n{best}", encoding="utf-8")
    conn = sqlite3.connect(run / "run.sqlite")
    config = json.loads(conn.execute("SELECT config FROM runs").fetchone()[0])
    config["note"] = evil
    conn.execute("UPDATE runs SET config = ?", (json.dumps(config),))
    conn.commit()
    conn.close()
    analysis = run / "analysis"
    analysis.mkdir()
    (analysis / "scale.json").write_text(json.dumps({
        "columns": ["robots", "mean", "std", "ci95", "linear", "superlinear"],
        "rows": [{"robots": 1, "mean": 0.1, "std": 0.01, "ci95": 0.02, "linear": 0.1, "superlinear": None},
                 {"robots": 2, "mean": 0.3, "std": 0.01, "ci95": 0.02, "linear": 0.2, "superlinear": True}],
        "file": evil}))
    (analysis / "perturb.json").write_text(json.dumps({
        "columns": ["tree", "bin", "from_m", "to_m", "runs", "min", "median", "mean", "max"],
        "rows": [{"tree": evil, "bin": b, "from_m": b / 10, "to_m": (b + 1) / 10, "runs": 5, "min": -0.1,
                  "median": 0.1 * b, "mean": 0.1, "max": 0.5} for b in range(3)]}))
    (analysis / "broken.json").write_text("{")
    (analysis / "picture.svg").write_text(f'<svg xmlns="http://www.w3.org/2000/svg">{evil}</svg>')
    from btlang.analysis.figures import new_figure

    with new_figure() as (fig, ax):
        ax.plot([0, 1])
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
    (analysis / "picture.png").write_bytes(buf.getvalue())
    out = tmp_path / "report.html"
    assert main(["report", str(run), "-o", str(out), "--no-sim"]) == 0
    text = out.read_text(encoding="utf-8")
    assert "<script" not in text.lower()
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in text
    page = Page(text)
    kinds = [cls for cls, _ in page.images]
    assert "study scale" in kinds and "study perturb" in kinds and kinds.count("study figure") == 2
    for _, src in page.images:
        if src.startswith("data:image/png"):
            decoded_png(src)
        else:
            assert src.startswith("data:image/svg+xml;base64,")
    assert "broken.json" in text and "not a table of the analysis commands" in text
    assert "the champion was not simulated" in text


def test_not_a_run_and_unwritable_outputs_fail_with_one_line(real_swarm_run, tmp_path, capsys):
    out = tmp_path / "report.html"
    assert main(["report", str(tmp_path), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert err == f"btc report: error: {tmp_path}: not a run directory (no run.sqlite in it)\n"
    assert main(["report", str(tmp_path / "nowhere"), "-o", str(out)]) == 1
    nowhere = tmp_path / "nowhere"
    assert capsys.readouterr().err == f"btc report: error: {nowhere}: no such file or directory\n"
    missing = tmp_path / "missing" / "report.html"
    assert main(["report", str(real_swarm_run), "-o", str(missing)]) == 1
    assert capsys.readouterr().err == (f"btc report: error: {missing}: cannot write: no folder "
                                       f"{tmp_path / 'missing'}\n")
    assert main(["report", str(real_swarm_run), "-o", str(tmp_path)]) == 1
    assert capsys.readouterr().err == f"btc report: error: {tmp_path}: cannot write: it is a folder\n"
    assert not out.exists() and not missing.parent.exists()
    assert [p.name for p in tmp_path.iterdir()] == []  # no temporary file left either
    # over the run's own store: refused as bad usage
    assert main(["report", str(real_swarm_run), "-o", str(real_swarm_run / "run.sqlite")]) == 2
    assert "refusing to write over it" in capsys.readouterr().err


def test_the_stored_fresh_evaluation_is_the_champions_fresh_fitness(real_swarm_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(real_swarm_run, run)
    store = RunStore.open(run)
    try:
        best = store.best()
        store.record_fresh([{"individual_id": best["id"], "tree": best["tree"], "source": "elite island 0",
                             "ea_fitness": 0.5, "ea_n_evals": 3, "n": 64, "mean": 0.1234, "std": 0.2,
                             "ci95": 0.05, "seed": 7, "start": "random", "robots": 4, "seconds": 10.0,
                             "profile": "fast"}])
    finally:
        store.close(status=None)
    out = tmp_path / "report.html"
    assert main(["report", str(run), "-o", str(out), "--no-sim"]) == 0
    page = Page(out.read_text(encoding="utf-8"))
    header, row = page.tables["fresh"]
    assert header[:3] == ["id", "candidate", "fresh mean"]
    assert row[:4] == [str(best["id"]), "elite island 0", "0.1234", "0.0500"]
    text = out.read_text(encoding="utf-8")
    assert "fresh fitness <b>0.1234</b> ± 0.0500 (95%) over 64 held-out runs" in text
    # the page may be written beside the run's files, but never over them
    assert main(["report", str(run), "-o", str(run / "best.bt"), "--no-sim"]) == 2


def test_btlang_report_writes_btc_reports_page(real_swarm_run, tmp_path):
    import btlang
    from btlang.cli.main import main

    assert main(["report", str(real_swarm_run), "--no-sim", "-o", str(tmp_path / "cli.html")]) == 0
    cli = (tmp_path / "cli.html").read_text(encoding="utf-8")
    for source in (real_swarm_run, btlang.open_run(real_swarm_run)):
        written = btlang.report(source, tmp_path / "api.html", simulate=False)
        assert written == tmp_path / "api.html" and written.read_text(encoding="utf-8") == cli
    with pytest.raises(btlang.BtlangError) as raised:
        btlang.report(tmp_path, tmp_path / "x.html")
    assert str(raised.value) == f"{tmp_path}: not a run directory (no run.sqlite in it)"
    with pytest.raises(btlang.UsageError) as bad:
        btlang.report(real_swarm_run, tmp_path / "x.html", simulate="no")
    assert str(bad.value) == "simulate must be True or False, got 'no'"
    assert not (tmp_path / "x.html").exists()
