"""One self-contained HTML page about a run (``btc report RUN -o report.html``; docs/analysis.md).

The page holds, in order (``SECTIONS``): the run's settings; the EA fitness of every island by
generation (the EA's own figure); the real swarm's segments in the layout of the paper's Table 2
and their behaviour metrics; the champion's fresh fitness; the champion as evolved (``best.bt``)
and reduced (``best.reduced.bt``, an outline with the acting node of each behaviour marked B1,
B2, ... and the parameters A, B, ... highlighted); its explanation (``btc explain``); trails
coloured by the acting behaviour (Figure 3 style: one simulation of the champion in the run's
simulation world, and the last real-swarm segment's log); and the studies the user already ran,
found in ``RUN/analysis/`` (``perturb.json``, ``scale.json``, ``som.json`` and any other
``--json`` table of the analysis commands, redrawn; ``.png`` and ``.svg`` figures, embedded).
No heavy study runs here.

Everything is inline (CSS, images as ``data:`` URIs), so the file opens offline from ``file://``.
The run's contents are untrusted: every string from it is escaped. The run is only read (its
store is opened and closed without a status change).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from btlang import __version__
from btlang.analysis.figures import COLOURS, DPI, new_figure
from btlang.analysis.metrics import METRICS, UNITS, Geometry
from btlang.analysis.segments import SegmentRecord, log_metrics
from btlang.ast import iter_with_paths
from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from btlang.evolution.store import LOGS_DIR, RunStore

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from btlang.ast import Node
    from btlang.explainer.law import Law
    from runtime.trajlog import TrajectoryLog

# (anchor, heading) of every section, in page order
SECTIONS = (
    ("settings", "Settings"),
    ("fitness", "EA fitness per island by generation"),
    ("segments", "Real-swarm segments (Table 2)"),
    ("metrics", "Behaviour metrics per segment"),
    ("fresh", "Champion's fresh fitness"),
    ("evolved", "Champion as evolved"),
    ("reduced", "Champion reduced"),
    ("explanation", "Explanation"),
    ("trails", "Trails"),
    ("analysis", "Studies (RUN/analysis/)"),
)
ANALYSIS_DIR = "analysis"
MAX_TABLE_ROWS = 200  # of a study's table shown on the page
MAX_IMAGE_BYTES = 20 * 1024 * 1024  # a larger figure in analysis/ is listed, not embedded
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
EA_LABEL = "EA fitness (the EA's own figure, not a controller's fitness)"

CSS = """
body { font-family: system-ui, sans-serif; max-width: 72em; margin: 1em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; margin-top: 2em; }
h3 { font-size: 1em; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
th, td { border: 1px solid #ddd; padding: 0.15em 0.5em; text-align: right; vertical-align: top; }
th { background: #f3f3f3; } td.text, th.text { text-align: left; }
pre { background: #f7f7f7; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
pre.outline { line-height: 1.5; }
div.diagram { overflow-x: auto; border: 1px solid #ddd; border-radius: 4px; margin: 6px 0; }
.param { background: #fbe7a1; border-radius: 3px; padding: 0 2px; }
.param sub { color: #8a5a00; font-weight: bold; }
.beh { background: #2a6fb0; color: white; border-radius: 3px; padding: 0 4px; font-size: 0.85em;
       margin-left: 0.5em; }
.beh.avoid { background: #888; }
.note { color: #555; font-size: 0.9em; }
img { max-width: 100%; }
nav ol { columns: 2; }
"""


def esc(value: object) -> str:
    """Any value as escaped HTML text (quotes too)."""
    return html.escape(str(value), quote=True)


def _num(x: object, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}f}"
    return str(x)


def png_uri(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def figure_png(fig: Figure) -> bytes:
    """The figure as PNG bytes (in memory, the suite's resolution)."""
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def _img(data: bytes, alt: str, cls: str) -> str:
    return f'<img class="{esc(cls)}" alt="{esc(alt)}" src="{png_uri(data)}">'


def _table(header: Sequence[str], rows: Iterable[Sequence[str]], cls: str = "",
           text_cols: Sequence[int] = ()) -> str:
    """A table of already-escaped cells."""
    def cell(tag: str, i: int, v: str) -> str:
        return f'<{tag} class="text">{v}</{tag}>' if i in text_cols else f"<{tag}>{v}</{tag}>"

    out = [f'<table class="{esc(cls)}">' if cls else "<table>",
           "<tr>" + "".join(cell("th", i, h) for i, h in enumerate(header)) + "</tr>"]
    out += ["<tr>" + "".join(cell("td", i, v) for i, v in enumerate(r)) + "</tr>" for r in rows]
    out.append("</table>")
    return "\n".join(out)


def _note(text: str) -> str:
    return f'<p class="note">{text}</p>'


# -- reading the run -----------------------------------------------------------------------


@dataclass
class RunData:
    directory: Path
    info: dict[str, Any]
    config: EAConfig | None
    problems: list[str]  # what could not be read (shown as warnings)
    generations: list[dict[str, Any]]
    fresh: list[dict[str, Any]]
    segments: list[SegmentRecord]
    ea_best: dict[str, Any] | None


def read_run(directory: Path) -> RunData:
    """Everything the page shows from the store, read in one opening (closed without a status
    change), and the behaviour metrics of every segment's log."""
    store = RunStore.open(directory)
    try:
        info = store.info()
        generations = store.generations()
        fresh = store.fresh()
        ea_best = store.best()
        recorded = [(row, tuple(store.first_id_of_tree(str(t)) for t in row["trees"]))
                    for row in store.segments()]
    finally:
        store.close(status=None)
    problems: list[str] = []
    default: Geometry | None = None
    try:
        config: EAConfig | None = EAConfig.from_dict(info["config"])
        world = config.reality() if config is not None else None
        if world is not None:
            default = Geometry(world.robot.radius, world.arena.frisbee_radius, world.dt)
    except (BtlangError, TypeError, ValueError, KeyError) as e:
        config = None
        problems.append(f"the config does not read as this btlang's EA config: {str(e) or type(e).__name__}")
    segments = []
    for row, ids in recorded:
        log = directory / LOGS_DIR / Path(str(row["log_path"])).name if row["log_path"] else None
        metrics = None
        if log is not None and log.is_file():
            try:
                metrics = log_metrics(log, default)
            except (BtlangError, OSError, ValueError, KeyError) as e:
                why = str(e).splitlines()[0] if str(e) else type(e).__name__
                problems.append(f"{LOGS_DIR}/{log.name}: no metrics: {why}")
        f_real = None if row["f_real"] is None else float(row["f_real"])
        segments.append(SegmentRecord(str(directory), int(row["segment"]), float(row["t_start"]),
                                      float(row["t_end"]), f_real, tuple(str(t) for t in row["trees"]), ids,
                                      metrics))
    return RunData(directory, info, config, problems, generations, fresh, segments, ea_best)


# -- sections ------------------------------------------------------------------------------


def settings_section(data: RunData) -> str:
    info = data.info
    rows = [(esc(k), esc(v)) for k, v in (
        ("run", info["directory"]), ("status", info["status"]), ("started", info["started"]),
        ("updated", info["updated"]), ("seed", _num(info["seed"])), ("islands", info["islands"]),
        ("island-generations", info["generations"]), ("individuals", info["individuals"]),
        ("migrations", info["migrations"]), ("real-swarm segments", info["segments"]),
        ("fresh evaluations (rows)", info["fresh_evaluations"]))]
    out = [_table(["", ""], rows, "info", text_cols=(0, 1))]
    out.append("<h3>Config</h3>")
    out.append(_table(["key", "value"], [(esc(k), esc(json.dumps(v)))
                                         for k, v in sorted(info["config"].items())], "config", (0, 1)))
    return "\n".join(out)


def fitness_png(generations: list[dict[str, Any]]) -> bytes:
    """Best (solid) and mean (dotted) EA fitness of every island against generation."""
    islands = sorted({g["island"] for g in generations})
    with new_figure(width=8.0) as (fig, ax):
        for k, island in enumerate(islands):
            gens = [g for g in generations if g["island"] == island]
            x = [g["generation"] for g in gens]
            colour = COLOURS[k % len(COLOURS)]
            ax.plot(x, [math.nan if g["best_fitness"] is None else g["best_fitness"] for g in gens],
                    "-", color=colour, label=f"island {island} best")
            ax.plot(x, [math.nan if g["mean_fitness"] is None else g["mean_fitness"] for g in gens],
                    ":", color=colour, lw=0.8, label=f"island {island} mean")
        ax.set_xlabel("generation")
        ax.set_ylabel(EA_LABEL)
        ax.set_title("EA fitness per island (best: solid, population mean: dotted)")
        ax.legend(loc="lower right", ncol=2 if len(islands) > 4 else 1)
        return figure_png(fig)


def fitness_section(data: RunData) -> str:
    if not data.generations:
        return _note("no generation recorded yet")
    last = {}
    for g in data.generations:
        last[g["island"]] = g
    rows = [(str(i), str(g["generation"]), _num(g["best_fitness"]), _num(g["mean_fitness"]),
             esc(g["best_id"])) for i, g in sorted(last.items())]
    return "\n".join([
        _img(fitness_png(data.generations), EA_LABEL, "fitness"),
        _note(f"{esc(EA_LABEL)}: each island's fittest mean over a few noisy evaluations; the "
              "controller's fitness is its fresh fitness (below)."),
        "<h3>Last generation of each island</h3>",
        _table(["island", "generation", "best EA fitness", "mean EA fitness", "best id"], rows, "last"),
    ])


def _controllers(ids: Sequence[int | None]) -> str:
    counts = Counter("?" if i is None else str(i) for i in ids)
    return ", ".join(f"{k} ×{n}" if n > 1 else k for k, n in sorted(counts.items(), key=lambda kv: (
        kv[0] == "?", int(kv[0]) if kv[0].isdigit() else 0)))


def segments_section(data: RunData) -> str:
    if not data.segments:
        return _note("no real-swarm segments (the run did not have the real swarm on)")
    rows = [(str(s.segment), f"{s.t_start:g}–{s.t_end:g}", _num(s.f_real), esc(_controllers(s.ids)))
            for s in data.segments]
    return "\n".join([
        _table(["segment", "time (s)", "f", "controllers (id ×robots)"], rows, "table2", text_cols=(3,)),
        _note("f: the real fitness of the segment; a controller is named by the smallest id of an "
              "individual with its tree (the paper's Table 2 layout)."),
    ])


def metrics_section(data: RunData) -> str:
    with_metrics = [s for s in data.segments if s.metrics is not None]
    if not with_metrics:
        return _note("no segment kept a trajectory log (logs/segment_NN.npz)")
    header = ["segment", "f", *(f"{m} ({UNITS[m]})" for m in METRICS)]
    rows = [(str(s.segment), _num(s.f_real), *(_num((s.metrics or {}).get(m)) for m in METRICS))
            for s in with_metrics]
    return _table(header, rows, "metrics") + _note("the five behaviour metrics of section 4.1 "
                                                   "(btc metrics RUN), from each segment's log")


def fresh_section(data: RunData, header: list[str]) -> str:
    out = []
    if header:
        out.append("<h3>best.bt says</h3>")
        out.append("<pre>" + esc("\n".join(header)) + "</pre>")
    if not data.fresh:
        out.append(_note("no fresh evaluation in the store (best.bt is the EA fittest): "
                         f"<code>btc runs best {esc(data.directory)} --fresh 256</code> computes one"))
        if data.ea_best is not None and not header:
            b = data.ea_best
            out.append(_note(f"EA fittest: island {esc(b['island'])} generation {esc(b['generation'])} "
                             f"id {esc(b['id'])}, {esc(EA_LABEL)} {esc(_num(b['best_fitness']))}"))
        return "\n".join(out)
    top = data.fresh[0]
    out.append(f'<p class="champion-fresh">id {esc(top["individual_id"])} ({esc(top["source"])}): fresh '
               f"fitness <b>{esc(_num(top['mean']))}</b> ± {esc(_num(top['ci95']))} (95%) over "
               f"{esc(top['n'])} held-out runs, seed {esc(top['seed'])}, start {esc(top['start'])}, "
               f"{esc(top['robots'])} robots × {esc(top['seconds'])} s, {esc(top['profile'])}</p>")
    rows = [(esc(r["individual_id"]), esc(r["source"]), _num(r["mean"]), _num(r["ci95"]), esc(r["n"]),
             _num(r["ea_fitness"])) for r in data.fresh[:10]]
    out.append(_table(["id", "candidate", "fresh mean", "± 95%", "runs", "EA fitness"], rows, "fresh",
                      text_cols=(1,)))
    if len(data.fresh) > 10:
        out.append(_note(f"the 10 best of {len(data.fresh)} candidates of the newest fresh evaluation"))
    return "\n".join(out)


# -- the champion --------------------------------------------------------------------------


@dataclass
class Champion:
    evolved: Node | None  # the full tree (prefix included) of best.bt
    reduced: Node | None
    evolved_source: str  # the text shown (best.bt, or the store's tree)
    reduced_source: str
    header: list[str]  # best.bt's leading comment lines
    where: str  # where the trees came from
    problems: list[str]


def _header_lines(source: str) -> list[str]:
    lines = []
    for line in source.splitlines():
        if not line.startswith(";"):
            break
        lines.append(line)
    return lines


def read_champion(data: RunData) -> Champion:
    """best.bt and best.reduced.bt of the run; the store's fittest (fresh, else EA) and its
    reduction where they are missing or do not parse."""
    from btlang.ast import with_prefix
    from btlang.parser import parse, parse_program, to_text
    from btlang.reducer import reduce_tree

    problems: list[str] = []

    def load(name: str) -> tuple[Node | None, str]:
        path = data.directory / name
        if not path.is_file():
            return None, ""
        try:
            source = path.read_text(encoding="utf-8", errors="replace")
        except OSError as e:
            problems.append(f"{name}: cannot read: {e.strerror}")
            return None, ""
        try:
            return parse_program(source, name).root, source
        except BtlangError as e:
            problems.append(str(e).splitlines()[0])
            return None, source

    evolved, evolved_source = load("best.bt")
    reduced, reduced_source = load("best.reduced.bt")
    header = _header_lines(evolved_source)
    where = "best.bt and best.reduced.bt of the run folder"
    if evolved is None:
        text = data.fresh[0]["tree"] if data.fresh else (data.ea_best or {}).get("tree")
        if text:
            try:
                evolved = with_prefix(parse(text, "<store>"))
                evolved_source = to_text(evolved)
                where = ("the store's best by fresh fitness" if data.fresh else "the store's EA fittest") + \
                    " (no readable best.bt)"
                reduced = None
            except BtlangError as e:
                problems.append(str(e).splitlines()[0])
    if reduced is None and evolved is not None:
        reduced = reduce_tree(evolved).tree
        reduced_source = to_text(reduced)
        where += "; reduced here by btlang.reducer"
    return Champion(evolved, reduced, evolved_source, reduced_source, header, where, problems)


def _param_names(law: Law) -> dict[tuple[int, int], str]:
    return {use: p.name for p in law.parameters for use in p.uses}


def outline_html(tree: Node, law: Law | None = None) -> str:
    """A ``btc show`` outline (line N = preorder node N-1) as HTML; with ``law`` (whose tree is
    ``tree``), each behaviour's acting node is marked with its name and each parameter is
    highlighted with its letter."""
    from btlang.parser import format_number

    names = _param_names(law) if law is not None else {}
    acting: dict[int, list[tuple[str, str]]] = {}
    for b in law.behaviours if law is not None else ():
        acting.setdefault(b.acting, []).append((b.name, b.label))
    rows = [(len(path), n) for path, n in iter_with_paths(tree)]
    digits = len(str(len(rows)))
    lines = []
    for i, (level, n) in enumerate(rows):
        parts = [esc(n.op)]
        for j, v in enumerate(n.params):
            text = esc(v if isinstance(v, str) else format_number(v))
            name = names.get((i, j))
            parts.append(f'<span class="param">{text}<sub>{esc(name)}</sub></span>' if name else text)
        if n.key is not None:
            parts.append(f":key {esc(n.key)}")
        marks = "".join(f'<span class="beh{" avoid" if label else ""}">{esc(name)}</span>'
                        for name, label in acting.get(i, []))
        lines.append(f"{i + 1:>{digits}}  {'  ' * level}{' '.join(parts)}{marks}")
    return '<pre class="outline">' + "\n".join(lines) + "</pre>"


def diagram_html(tree: Node, law: Law | None = None) -> str:
    """The tree as an SVG diagram, with the law's behaviours and named parameters marked."""
    from btlang.analysis.diagram import tree_svg

    if law is None:
        return '<div class="diagram">' + tree_svg(tree) + "</div>"
    names: dict[int, list[str]] = {}
    for b in law.behaviours:
        if b.acting >= 0:
            names.setdefault(b.acting, []).append(b.name)
    marks = {k: "/".join(v) for k, v in names.items()}
    return '<div class="diagram">' + tree_svg(tree, marks, _param_names(law)) + "</div>"


def explain(champion: Champion) -> tuple[Law | None, str | None]:
    """The law of the reduced champion, or why there is none."""
    from btlang.explainer.law import comment_names, explain_tree

    if champion.reduced is None:
        return None, "no champion tree"
    try:
        return explain_tree(champion.reduced, comment_names(champion.reduced_source)), None
    except BtlangError as e:
        return None, str(e).splitlines()[0] if str(e) else type(e).__name__


def evolved_section(champion: Champion) -> str:
    from btlang.ast import node_count

    if champion.evolved is None:
        return _note("no champion: the run has no best.bt and no recorded generation")
    return "\n".join([
        _note(f"from {esc(champion.where)}; {node_count(champion.evolved)} nodes (the fixed prefix "
              "<code>(sel avoiding …)</code> included)"),
        outline_html(champion.evolved),
    ])


def reduced_section(champion: Champion, law: Law | None) -> str:
    from btlang.ast import node_count
    from btlang.parser import to_text

    if champion.reduced is None:
        return _note("no champion")
    tree = law.tree if law is not None else champion.reduced
    out = [_note(f"{node_count(tree)} nodes; line N is preorder node N-1 (as <code>btc show</code>, "
                 "trajectory logs and the explanation number them)"
                 + ("; <span class=\"beh\">B1</span>, … mark the node each behaviour of the law "
                    "acts through (the last to write vgoal), <span class=\"param\">1.5<sub>A</sub>"
                    "</span> the parameters by name" if law is not None else ""))]
    out.append(diagram_html(tree, law))
    out.append(outline_html(tree, law))
    out.append("<pre>" + esc(to_text(tree)) + "</pre>")
    return "\n".join(out)


def explanation_section(champion: Champion, law: Law | None, problem: str | None) -> str:
    from btlang.explainer.report import law_lines

    if law is None:
        return _note(f"no explanation: {esc(problem)}")
    return "<pre class=\"law\">" + esc("\n".join(law_lines(law, "best.reduced.bt"))) + "</pre>"


# -- trails --------------------------------------------------------------------------------


def trails_png(log: TrajectoryLog, labels: dict[int, str], title: str) -> bytes:
    from btlang.analysis.trails import draw_trails

    with new_figure(width=8.0, height=6.4) as (fig, ax):
        draw_trails(ax, log, labels, title)
        return figure_png(fig)


def behaviour_labels(law: Law) -> dict[int, str]:
    """Legend label of each acting node of the law's tree: the behaviours acting through it."""
    from btlang.ast import flatten
    from btlang.parser import to_text

    flat = flatten(law.tree)
    by_node: dict[int, list[str]] = {}
    for b in law.behaviours:
        if b.acting >= 0:
            by_node.setdefault(b.acting, []).append(b.name + (f" ({b.label})" if b.label else ""))
    out = {}
    for k, v in by_node.items():
        node = flat[k].node
        text = node.op if node.children else to_text(node, width=1000).strip("()")
        out[k] = f"{'/'.join(v)}: {text}"[:48]
    return out


def simulated_trails(data: RunData, champion: Champion, law: Law | None) -> str:
    from runtime.api import log_trajectory

    tree = law.tree if law is not None else champion.reduced
    if tree is None or data.config is None:
        return _note("no simulation: " + ("no champion" if tree is None else "the config does not read"))
    seed = data.config.seed
    try:
        world = data.config.simulation()
        log = log_trajectory(tree, world, seed=seed, scenario=0)
    except (BtlangError, ValueError, KeyError) as e:
        return _note(f"the champion could not be simulated: {esc(str(e).splitlines()[0])}")
    labels = behaviour_labels(law) if law is not None else {}
    title = (f"champion (reduced), {world.robots} robots, {world.seconds:g} s, start {world.start}, "
             f"seed {seed}, scenario 0: sum dx = {log.meta.get('sum_dx', math.nan):.3f} m")
    return "\n".join([
        "<h3>The champion, simulated</h3>",
        _img(trails_png(log, labels, title), "trails of the simulated champion", "trails sim"),
        _note("one simulation of the reduced champion in the run's simulation world (bytecode "
              "backend, CPU); each mark is one robot at one control tick, coloured by the node acting "
              "(last writing vgoal), labelled with the behaviours of the law that act through it "
              "(behaviours sharing an acting node share a colour); grey: no vgoal write; black: the "
              "frisbee's path."),
    ])


def segment_trails(data: RunData) -> str:
    from btlang.analysis.trails import node_labels
    from btlang.ast import with_prefix
    from btlang.parser import parse, to_text
    from runtime.trajlog import TrajectoryLog

    logs = data.directory / LOGS_DIR
    kept = [s for s in data.segments if (logs / f"segment_{s.segment:02d}.npz").is_file()]
    if not kept:
        return _note("no real-swarm segment log to draw")
    s = kept[-1]
    path = logs / f"segment_{s.segment:02d}.npz"
    try:
        log = TrajectoryLog.load(str(path))
    except (BtlangError, OSError, ValueError, KeyError) as e:
        return _note(f"{esc(path)}: cannot read the log: {esc(e)}")
    labels: dict[int, str] = {}
    same = len(set(s.trees)) == 1
    if same:
        try:
            log.meta["tree"] = to_text(with_prefix(parse(s.trees[0], "<segment>")))
            labels = node_labels(log)
        except BtlangError:
            labels = {}
    title = f"real-swarm segment {s.segment} ({s.t_start:g}–{s.t_end:g} s), f = {_num(s.f_real)}"
    what = ("every robot ran controller " + esc(_controllers(s.ids[:1])) + ": a colour is a node of it "
            "(preorder index, prefix included)" if same else "the robots ran different controllers ("
            + esc(_controllers(s.ids)) + "): a colour is a preorder index in each robot's own tree")
    return "\n".join([
        "<h3>The last real-swarm segment</h3>",
        _img(trails_png(log, labels, title), "trails of the last real-swarm segment", "trails segment"),
        _note(f"the run's own log {esc(LOGS_DIR)}/{esc(path.name)} (the islands' fittest trees on the "
              f"real swarm); {what}."),
    ])


# -- studies found in RUN/analysis ---------------------------------------------------------


def _floats(rows: list[dict[str, Any]], key: str) -> list[float]:
    out = []
    for r in rows:
        v = r.get(key)
        out.append(math.nan if v is None else float(v))
    return out


def study_png(kind: str, rows: list[dict[str, Any]], title: str) -> bytes:
    """A study's figure redrawn from its JSON table (``kind``: perturb, scale or som)."""
    import numpy as np

    width = 8.0 if kind == "perturb" else None
    with new_figure(width=width) as (fig, ax):
        if kind == "perturb":
            trees = list(dict.fromkeys(str(r.get("tree")) for r in rows))
            for k, name in enumerate(trees):
                rs = [r for r in rows if str(r.get("tree")) == name]
                x = [(a + b) / 2 for a, b in zip(_floats(rs, "from_m"), _floats(rs, "to_m"), strict=True)]
                colour = COLOURS[k % len(COLOURS)]
                ax.fill_between(x, _floats(rs, "min"), _floats(rs, "max"), color=colour, alpha=0.15)
                ax.plot(x, _floats(rs, "median"), "o-", color=colour, label=f"{name} median")
                ax.plot(x, _floats(rs, "mean"), "--", color=colour, lw=0.8, label=f"{name} mean")
            ax.set_xlabel("mean starting distance of the robots from the frisbee (m)")
            ax.set_ylabel("fitness f (dimensionless)")
            ax.legend(loc="upper right")
        elif kind == "scale":
            n = _floats(rows, "robots")
            ci = [0.0 if math.isnan(c) else c for c in _floats(rows, "ci95")]
            ax.errorbar(n, _floats(rows, "mean"), yerr=ci, fmt="o-", color=COLOURS[0], capsize=3,
                        label="mean fitness, 95% interval")
            if any(r.get("linear") is not None for r in rows):
                ax.plot(n, _floats(rows, "linear"), "--", color="0.4", label="linear reference n·f(1)")
            ax.set_xlabel("swarm size n (robots)")
            ax.set_ylabel("fitness f (dimensionless)")
            ax.legend(loc="upper left")
        else:  # som: mean f of each cell on the map's grid, members counted
            r_ = [int(v) for v in _floats(rows, "row")]
            c_ = [int(v) for v in _floats(rows, "col")]
            grid = np.full((max(r_) + 1, max(c_) + 1), np.nan)
            for r, c, f, row in zip(r_, c_, _floats(rows, "f"), rows, strict=True):
                grid[r, c] = f
                ax.text(c, r, f"{row.get('cell')}\nn={row.get('n')}", ha="center", va="center", fontsize=7)
            im = ax.imshow(grid, cmap="viridis", origin="upper")
            fig.colorbar(im, ax=ax, label="mean f of the cell's segments")
            ax.set_xticks(range(grid.shape[1]))
            ax.set_yticks(range(grid.shape[0]))
            ax.set_xlabel("map column")
            ax.set_ylabel("map row")
            ax.grid(False)
        ax.set_title(title)
        return figure_png(fig)


def study_kind(columns: Sequence[str]) -> str | None:
    cols = set(columns)
    if {"tree", "from_m", "to_m", "median"} <= cols:
        return "perturb"
    if {"robots", "mean", "ci95"} <= cols:
        return "scale"
    if {"cell", "row", "col", "n", "f"} <= cols:
        return "som"
    return None


def json_study(path: Path) -> str:
    name = esc(path.name)
    try:
        payload = json.loads(path.read_text(encoding="utf-8"))
        columns = payload["columns"]
        rows = payload["rows"]
        if not (isinstance(columns, list) and all(isinstance(c, str) for c in columns)
                and isinstance(rows, list) and all(isinstance(r, dict) for r in rows)):
            raise ValueError("columns must be a list of names and rows a list of objects")
    except (OSError, ValueError, KeyError, TypeError) as e:
        return f"<h3>{name}</h3>" + _note(f"not a table of the analysis commands: {esc(e)}")
    out = [f"<h3>{name}</h3>"]
    extra = {k: v for k, v in payload.items() if k not in ("columns", "rows", "members")}
    if extra:
        out.append(_note("; ".join(f"{esc(k)} = {esc(json.dumps(v))}" for k, v in sorted(extra.items()))))
    kind = study_kind(columns)
    if kind is not None and rows:
        try:
            out.append(_img(study_png(kind, rows, f"{path.name} ({kind}, redrawn from its table)"),
                            f"{path.name} redrawn", f"study {kind}"))
        except (ValueError, TypeError, KeyError, OverflowError) as e:
            out.append(_note(f"could not redraw it: {esc(e)}"))
    shown = rows[:MAX_TABLE_ROWS]
    text_cols = tuple(i for i, c in enumerate(columns) if c in ("tree", "run", "file", "controllers"))
    out.append(_table([esc(c) for c in columns], [[esc(_num(r.get(c))) for c in columns] for r in shown],
                      "study", text_cols))
    if len(rows) > len(shown):
        out.append(_note(f"the first {len(shown)} of {len(rows)} rows"))
    return "\n".join(out)


def image_study(path: Path) -> str:
    name = esc(path.name)
    try:
        size = path.stat().st_size
        if size > MAX_IMAGE_BYTES:
            return f"<h3>{name}</h3>" + _note(f"{size} bytes: too large to embed")
        data = path.read_bytes()
    except OSError as e:
        return f"<h3>{name}</h3>" + _note(f"cannot read: {esc(e.strerror)}")
    if path.suffix.lower() == ".png":
        if not data.startswith(PNG_SIGNATURE):
            return f"<h3>{name}</h3>" + _note("not a PNG image")
        return f"<h3>{name}</h3>" + _img(data, path.name, "study figure")
    # An SVG is embedded as an image (a data: URI in <img>): a browser runs no script of it there.
    if b"<svg" not in data[:4096]:
        return f"<h3>{name}</h3>" + _note("not an SVG image")
    uri = "data:image/svg+xml;base64," + base64.b64encode(data).decode("ascii")
    return f'<h3>{name}</h3><img class="study figure" alt="{name}" src="{uri}">'


def analysis_section(directory: Path) -> str:
    folder = directory / ANALYSIS_DIR
    convention = ("studies are shown where they have been computed: put their outputs in "
                  f"<code>{esc(directory / ANALYSIS_DIR)}/</code>, e.g. <code>btc perturb … --json "
                  "RUN/analysis/perturb.json</code>, <code>btc scale … --json RUN/analysis/scale.json"
                  "</code>, <code>btc som RUN --json RUN/analysis/som.json</code> (tables are redrawn) "
                  "or their <code>-o RUN/analysis/NAME.png|.svg</code> figures (embedded)")
    files = sorted(p for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []
    files = [p for p in files if p.suffix.lower() in (".json", ".png", ".svg") and not p.name.startswith(".")]
    if not files:
        return _note("none found. " + convention)
    parts = [json_study(p) if p.suffix.lower() == ".json" else image_study(p) for p in files]
    return "\n".join([_note(convention), *parts])


# -- the page ------------------------------------------------------------------------------


def build_report(directory: str | Path, simulate: bool = True) -> str:
    """The whole HTML page for the run in ``directory``; ``simulate``: also draw one simulation of
    the champion (a Taichi compile, seconds)."""
    import matplotlib

    matplotlib.use("Agg")
    directory = Path(directory)
    data = read_run(directory)
    champion = read_champion(data)
    law, problem = explain(champion)
    trails = [simulated_trails(data, champion, law)] if simulate else \
        [_note("the champion was not simulated (--no-sim)")]
    trails.append(segment_trails(data))
    bodies = {
        "settings": settings_section(data),
        "fitness": fitness_section(data),
        "segments": segments_section(data),
        "metrics": metrics_section(data),
        "fresh": fresh_section(data, champion.header),
        "evolved": evolved_section(champion),
        "reduced": reduced_section(champion, law),
        "explanation": explanation_section(champion, law, problem),
        "trails": "\n".join(trails),
        "analysis": analysis_section(directory),
    }
    problems = "".join(_note("warning: " + esc(p)) for p in [*data.problems, *champion.problems])
    title = f"btc report: {directory}"
    nav = "".join(f'<li><a href="#{a}">{esc(h)}</a></li>' for a, h in SECTIONS)
    sections = "\n".join(f'<section id="{a}">\n<h2>{esc(h)}</h2>\n{bodies[a]}\n</section>'
                         for a, h in SECTIONS)
    footer = _note(f"made by btc report (btlang {esc(__version__)}); self-contained: it needs no network")
    return (f"<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{esc(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
            f"<h1>{esc(title)}</h1>\n{problems}<nav><ol>{nav}</ol></nav>\n{sections}\n"
            f"<footer>{footer}</footer>\n</body>\n</html>\n")
