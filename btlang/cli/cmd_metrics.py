"""``btc metrics LOG|RUN``: the paper's five behaviour metrics (section 4.1) of trajectory logs,
or of every real-swarm segment of a run (docs/analysis.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from btlang.analysis.metrics import METRICS, UNITS
from btlang.analysis.tables import Row
from btlang.cli.analysis_options import add_output_arguments, check_outputs, write_outputs
from btlang.errors import BtlangError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("paths", metavar="LOG|RUN", nargs="+",
                        help="trajectory logs (.npz, from btc sim --log) or run directories (their "
                             "real-swarm segments)")
    add_output_arguments(parser, figure=None)


def rows_for(path: str) -> list[Row]:
    from btlang.analysis.segments import is_run, log_metrics, run_segments

    p = Path(path)
    if not p.exists():
        raise BtlangError(f"{path}: no such file or directory")
    if is_run(p):
        rows = []
        for s in run_segments(p):
            row: Row = {"source": path, "segment": s.segment, "f": s.f_real}
            row.update(s.metrics or dict.fromkeys(METRICS))
            row["controllers"] = " ".join(sorted({str(i) for i in s.ids if i is not None}))
            rows.append(row)
        if not rows:
            raise BtlangError(f"{path}: the run has no real-swarm segments (run with the real swarm on)")
        return rows
    if p.is_dir():
        raise BtlangError(f"{path}: not a run directory (no run.sqlite in it)")
    return [{"source": path, "segment": None, "f": None, **log_metrics(path), "controllers": ""}]


def run(args: argparse.Namespace) -> int:
    check_outputs(args, args.paths)
    rows = [r for path in args.paths for r in rows_for(path)]
    columns = ["source", "segment", "f", *METRICS, "controllers"]
    units = ", ".join(f"{m} [{UNITS[m]}]" for m in METRICS)
    write_outputs(args, rows, columns, title=f"behaviour metrics: {units}", units=UNITS)
    return 0
