"""Writing files so that a reader never sees half of one: btlang's one atomic write.

Every file btlang writes (trees, checkpoints, logs, figures, exports, generated kernels, benchmark
results) goes through a temporary file in the target's own folder that is flushed to disk and then
renamed over the target with ``os.replace``. An interrupted or failed write leaves the old file as
it was and no temporary file behind. Errors are ``OSError``; callers say which file in their terms.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any


def new_file_mode() -> int:
    """The permissions ``open()`` gives a new file here: 0o666 less the process's umask."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:  # Linux: read without changing it
            for line in f:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def _is_special(path: Path) -> bool:
    """Whether ``path`` exists (after links) as something other than a regular file or a folder."""
    try:
        kind = os.stat(path).st_mode
    except OSError:
        return False  # absent (or out of reach): the new file takes its place, or the write says why
    return not (stat.S_ISREG(kind) or stat.S_ISDIR(kind))


@contextmanager
def atomic_file(path: str | os.PathLike[str], binary: bool = False, mode: int | None = None,
                newline: str | None = "\n") -> Iterator[IO[Any]]:
    """A file object whose contents replace ``path`` in one step when the block ends without error.

    ``mode``: the permission bits of the result (default: those of the file replaced, else what
    ``open()`` would give a new file under the umask; mkstemp's own are private).
    ``newline``: for text, how line ends are written (default ``\\n`` whatever the platform; ``""``
    writes them untranslated, as the csv module wants). A symbolic link at ``path`` is replaced by
    the file; pass ``os.path.realpath(path)`` to write through it instead. A target that is not a
    regular file (``/dev/null``, ``/dev/stdout``, a named pipe, or a link to one) is written into
    directly, as ``open()`` would: replacing it would put a plain file where the device was.
    """
    target = Path(path)
    if _is_special(target):
        with (open(target, "wb") if binary else open(target, "w", encoding="utf-8", newline=newline)) as out:
            yield out
        return
    if mode is None:
        try:
            mode = os.stat(target).st_mode & 0o7777
        except OSError:
            mode = new_file_mode()
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        if binary:
            f: IO[Any] = os.fdopen(fd, "wb")
        else:
            f = os.fdopen(fd, "w", encoding="utf-8", newline=newline)
        with f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write(path: str | os.PathLike[str], data: str | bytes, mode: int | None = None) -> None:
    """Replace ``path`` by ``data`` (text as UTF-8 with ``\\n`` line ends, or bytes) in one step."""
    with atomic_file(path, binary=isinstance(data, bytes), mode=mode) as f:
        f.write(data)
