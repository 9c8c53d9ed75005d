"""Where commands write: never over their own input or a run's history, always atomically.

``guard_output`` refuses (bad usage, exit 2) an output path that is one of the command's
inputs, an SQLite database (a run store), or an existing file of a run folder (its store,
checkpoint, ``best.bt``, trajectory logs; a new file beside them is fine); ``btc fmt -i``
is the one command that rewrites its input, on purpose. ``write_text_atomic`` writes a
temporary file beside the target and moves it into place, so a failed write leaves the old
file whole.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from btlang.errors import BtlangError, UsageError
from btlang.files import atomic_write

SQLITE_HEADER = b"SQLite format 3\x00"
RUN_FILES = ("run.sqlite", "run.sqlite-wal", "run.sqlite-shm", "checkpoint.json")  # docs/store.md


def guard_output(output: str, inputs: Iterable[str | None] = ()) -> None:
    """A UsageError if writing ``output`` would destroy an input or a run's history."""
    out = Path(output)
    if out.name in RUN_FILES and (out.parent / "run.sqlite").exists():
        raise UsageError(f"{output}: is part of a run folder; refusing to write over it")
    if not out.is_file():
        return
    in_run = (out.parent / "run.sqlite").exists() or (
        out.parent.name == "logs" and (out.parent.parent / "run.sqlite").exists())
    if in_run:  # best.bt, best.reduced.bt, logs/segment_NN.npz: the run's results
        raise UsageError(f"{output}: is a file of a run folder; refusing to write over it")
    for path in inputs:
        if path is not None and path != "-" and os.path.exists(path) and os.path.samefile(out, path):
            raise UsageError(f"{output}: is an input of this command; refusing to write over it")
    try:
        with open(out, "rb") as f:
            head = f.read(len(SQLITE_HEADER))
    except OSError:
        return  # unreadable: the write itself will say why it fails
    if head == SQLITE_HEADER:
        raise UsageError(f"{output}: is an SQLite database (a run store?); refusing to write over it")


def write_text_atomic(path: str, text: str) -> None:
    """``text`` into ``path`` through a temporary file in the same folder and ``os.replace``."""
    try:
        atomic_write(path, text)
    except OSError as e:
        raise BtlangError(f"{path}: cannot write: {e.strerror}") from None
