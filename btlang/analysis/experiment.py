"""An experiment's results in the paper's layout: Table 2 and Figure 2 (``btc experiment``).

Table 2: one row per run: its seed, f_EA (the EA's fitness at the last generation: the mean over
islands of each island's fittest, as the paper reports it), f_real,k (the real swarm's fitness
in segment k) and, beyond the paper, the champion's fresh fitness (best.bt's mean over held-out
scenarios, the figure that says how good the controller is); then the mean and the standard
deviation (ddof 1) over the runs of each column. Figure 2: (a) the EA fitness of every run by
generation, (b) the real fitness of every run by segment, each with the mean over runs.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from btlang.analysis.figures import COLOURS, new_figure, save_figure
from btlang.evolution.experiment import Plan, run_directory, run_state


def _stats(values: list[float]) -> tuple[float, float]:
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return math.nan, math.nan
    return float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else math.nan


def run_results(out: Path, plan: Plan) -> list[dict[str, Any]]:
    """Per run: run, seed, state, generations, f_ea, f_real (list by segment), fresh (mean of
    the best by fresh fitness, or None), the EA curve (f_EA by generation)."""
    from btlang.evolution.store import RunStore

    rows = []
    for k in range(1, plan.runs + 1):
        directory = run_directory(out, k)
        row: dict[str, Any] = {"run": k, "seed": plan.run_config(k).seed, "state": run_state(directory),
                               "generations": 0, "f_ea": None, "f_real": [], "fresh": None, "curve": []}
        if (directory / "run.sqlite").exists():
            store = RunStore.open(directory)
            try:
                by_gen: dict[int, list[float]] = defaultdict(list)
                for g in store.generations():
                    by_gen[int(g["generation"])].append(float(g["best_fitness"]))
                islands = plan.config.islands
                curve = [float(np.mean(by_gen[g])) for g in sorted(by_gen) if len(by_gen[g]) == islands]
                row["curve"] = curve
                row["generations"] = len(curve)
                row["f_ea"] = curve[-1] if curve else None
                row["f_real"] = [None if s["f_real"] is None else float(s["f_real"])
                                 for s in store.segments()]
                fresh = store.fresh()
                if fresh:  # the latest fresh evaluation's best mean: best.bt's fresh fitness
                    latest = max(int(f["evaluation"]) for f in fresh)
                    row["fresh"] = max(float(f["mean"]) for f in fresh if int(f["evaluation"]) == latest)
            finally:
                store.close(None)
        rows.append(row)
    return rows


def table2(rows: list[dict[str, Any]]) -> tuple[list[str], list[dict[str, Any]]]:
    """The columns and the rows of Table 2 (one per run, then the mean and the σ rows)."""
    segments = max((len(r["f_real"]) for r in rows), default=0)
    reals = [f"f_real{k + 1}" for k in range(segments)]
    columns = ["run", "seed", "generations", "f_EA", *reals, "fresh"]
    body = []
    for r in rows:
        row = {"run": str(r["run"]), "seed": r["seed"], "generations": r["generations"], "f_EA": r["f_ea"],
               "fresh": r["fresh"]}
        row.update({c: (r["f_real"][k] if k < len(r["f_real"]) else None) for k, c in enumerate(reals)})
        body.append(row)
    mean: dict[str, Any] = {"run": "mean"}
    sigma: dict[str, Any] = {"run": "σ"}
    for c in ["f_EA", *reals, "fresh"]:
        mean[c], sigma[c] = _stats([r[c] for r in body if r[c] is not None])
    return columns, body + [mean, sigma]


def figure2(rows: list[dict[str, Any]], path: str) -> None:
    """Figure 2: (a) EA fitness by generation, (b) real fitness by segment, every run and the mean."""
    with new_figure(width=11.0, height=4.2, ncols=2) as (fig, axes):
        a, b = axes
        curves = [r["curve"] for r in rows if r["curve"]]
        for c in curves:
            a.plot(range(1, len(c) + 1), c, color="0.7", lw=0.8)
        if curves:
            n = min(len(c) for c in curves)
            a.plot(range(1, n + 1), np.mean([c[:n] for c in curves], axis=0), color=COLOURS[0], lw=2,
                   label=f"mean of {len(curves)} runs")
            a.legend(loc="lower right", fontsize=8)
        a.set_xlabel("generation")
        a.set_ylabel("EA fitness (mean of the islands' fittest)")
        a.set_title("(a) the EA's own fitness")
        reals = [[math.nan if v is None else v for v in r["f_real"]] for r in rows if r["f_real"]]
        for rr in reals:
            b.plot(range(1, len(rr) + 1), rr, "o-", color="0.7", lw=0.8, ms=3)
        if reals:
            n = max(len(rr) for rr in reals)
            padded = np.array([rr + [math.nan] * (n - len(rr)) for rr in reals], dtype=float)
            b.plot(range(1, n + 1), np.nanmean(padded, axis=0), "o-", color=COLOURS[1], lw=2,
                   label=f"mean of {len(reals)} runs")
            b.legend(loc="lower right", fontsize=8)
        b.axhline(0, color="k", lw=0.5)
        b.set_xlabel("real-swarm segment")
        b.set_ylabel("real fitness f_real")
        b.set_title("(b) the real swarm")
        save_figure(fig, path)
