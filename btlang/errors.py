"""Errors that a btlang user sees: ``FILE:LINE:COL: error: MESSAGE``.

The parser works on ``(source, position)`` and turns a position into a line and
column only when it raises (as CPython's ``tomllib`` does). The CLI catches
``BtlangError`` and prints ``str(err)``; a user never sees a traceback.
"""

from __future__ import annotations

# C0 and C1 controls (but the newline) and the bidirectional overrides, which can rewrite what
# a terminal shows.
_CONTROL = {c: f"\\x{c:02x}" for c in [*range(0x20), *range(0x7F, 0xA0)] if c != 0x0A}
_CONTROL |= {c: f"\\u{c:04x}" for c in [*range(0x202A, 0x202F), *range(0x2066, 0x206A)]}


def shown(text: str) -> str:
    """``text`` safe for a terminal: control characters (ESC, NUL, CR, ...) as ``\\xNN``, so
    bytes from a file or the network never reach the terminal raw. Every message the CLI
    prints goes through this."""
    return text.translate(_CONTROL)


class BtlangError(Exception):
    """Any error caused by bad input (exit code 1 in the CLI)."""


class ParseError(BtlangError):
    """Bad btlang text: ``str()`` is ``FILE:LINE:COL: error: MESSAGE`` (``line``, ``column``)."""

    def __init__(self, message: str, source: str, pos: int, filename: str = "<input>"):
        self.message = message
        self.source = source
        self.pos = pos
        self.filename = filename
        super().__init__(message)

    @property
    def line(self) -> int:
        return self.source.count("\n", 0, self.pos) + 1

    @property
    def column(self) -> int:
        return self.pos - (self.source.rfind("\n", 0, self.pos) + 1) + 1

    def __str__(self) -> str:
        name = self.filename.replace("\n", "\\n")  # one line, whatever the file is called
        return f"{name}:{self.line}:{self.column}: error: {self.message}"


class UsageError(BtlangError):
    """Bad usage: a command-line flag, or an argument of the Python API, of the wrong kind or out of
    range (exit code 2 in the CLI)."""
