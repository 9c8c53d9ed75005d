"""Tables of the analysis suite: printed aligned, written as JSON or CSV (atomically).

A table is a list of rows, each a dict from column name to a number, string or None, with the
columns in a given order. JSON files hold ``{"columns": [...], "rows": [...], **extra}``; CSV files
one header line and one line per row (None is an empty field).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from typing import Any

from btlang.errors import BtlangError
from btlang.files import atomic_file

Row = dict[str, Any]


def cell(value: Any, digits: int = 4) -> str:
    """How a value is printed: floats with ``digits`` decimals, None and NaN as '-'."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def format_table(rows: Sequence[Row], columns: Sequence[str], digits: int = 4) -> str:
    """The rows as aligned text under a header line."""
    text = [[cell(r.get(c), digits) for c in columns] for r in rows]
    widths = [max([len(c)] + [len(t[i]) for t in text]) for i, c in enumerate(columns)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(columns, widths, strict=True))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(t, widths, strict=True)) for t in text]
    return "\n".join(lines)


def _plain(value: Any) -> Any:
    """JSON-safe: NaN and infinities become None, numpy scalars Python numbers."""
    if hasattr(value, "item") and not isinstance(value, (list, dict, str)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def json_payload(rows: Sequence[Row], columns: Sequence[str], **extra: Any) -> dict[str, Any]:
    """The object ``write_json`` writes: NaN and infinities as None, tuples as lists."""
    payload: dict[str, Any] = _plain({"columns": list(columns), "rows": [dict(r) for r in rows], **extra})
    return payload


def write_json(path: str, rows: Sequence[Row], columns: Sequence[str], **extra: Any) -> None:
    payload = json_payload(rows, columns, **extra)
    try:
        with atomic_file(path) as f:
            json.dump(payload, f, indent=1, allow_nan=False)
            f.write("\n")
    except OSError as e:
        raise BtlangError(f"{path}: cannot write: {e.strerror}") from None


def write_csv(path: str, rows: Sequence[Row], columns: Sequence[str]) -> None:
    try:
        with atomic_file(path, newline="") as f:
            w = csv.writer(f)
            w.writerow(columns)
            for r in rows:
                w.writerow(["" if _plain(r.get(c)) is None else _plain(r.get(c)) for c in columns])
    except OSError as e:
        raise BtlangError(f"{path}: cannot write: {e.strerror}") from None
