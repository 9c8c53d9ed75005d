"""What a benchmark's results file says about the machine, and how it is written (atomically,
as JSON, announced on stdout)."""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

from btlang.files import atomic_write


def machine() -> str:
    """The machine a benchmark ran on, as its results file records it."""
    return f"{platform.machine()} {os.cpu_count()}-core {platform.system()}"


def write_result(out: Path, result: dict) -> None:
    """``result`` as indented JSON at ``out`` (its folder made, the file replaced atomically)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(out, json.dumps(result, indent=1) + "\n")
    print(f"wrote {out}")
