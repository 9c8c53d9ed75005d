"""Where commands and the API write: never over their own input or a run's history, always
atomically.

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


def check_writable(output: str) -> None:
    """A one-line error, before any work, when ``output`` cannot be written."""
    out = Path(output)
    folder = out.parent if str(out.parent) else Path(".")
    if out.is_dir():
        raise BtlangError(f"{output}: cannot write: it is a folder")
    if not folder.is_dir():
        raise BtlangError(f"{output}: cannot write: no folder {folder}")
    if not os.access(folder, os.W_OK | os.X_OK) or (out.exists() and not os.access(out, os.W_OK)):
        raise BtlangError(f"{output}: cannot write: permission denied")


def guard_page(output: str, run: Path, inputs: Iterable[str | None], reads: str) -> None:
    """``guard_output`` and ``check_writable`` for a page about the run in ``run``, and never into
    the run's ``analysis/`` or ``logs/`` folder, which ``reads`` (the page's builder) reads."""
    guard_output(output, inputs)
    target = Path(os.path.abspath(output)).parent
    for inside in (run / "analysis", run / "logs"):
        if target == Path(os.path.abspath(inside)):
            raise UsageError(f"{output}: is in the run's {inside.name}/ folder, which {reads} reads; "
                             "refusing to write there")
    check_writable(output)
