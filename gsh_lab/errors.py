"""Exceptions shared by every stage of the pipeline, and the one-line rule of messages.

Contract
--------
* :class:`InputError` -- the user's input (protocol, parameter file, command
  line override, output path) is wrong. It always knows *where*: the file and
  the key path inside it, and renders as one line ``file: key.path: message``
  of at most :data:`MAX_LINE` characters (echoed values are shortened). The CLI
  turns it into exit code 2 and writes nothing.
* :class:`WriteError` -- a file could not be written (no space left, a quota, a
  file-size limit, a read-only or vanished folder): exit code 1, one line,
  temporary files removed, nothing half-written.
* Physics or numerics breaking down is not an exception: a stage ends with a
  status and a reason (:mod:`gsh_lab.solver.stage`), and the CLI exits with 1.
"""

from __future__ import annotations

#: the longest error line (characters)
MAX_LINE = 300
#: a word (an echoed value, a path) longer than this is shortened in the middle
MAX_WORD = 120


def shorten(text: str, limit: int) -> str:
    """``text`` cut in the middle to at most ``limit`` characters (``...`` marks the cut)."""
    if len(text) <= limit:
        return text
    keep = max(limit - 3, 2)
    return text[:keep - keep // 3] + "..." + text[len(text) - keep // 3:]


def one_line(text: str, limit: int = MAX_LINE) -> str:
    """``text`` as one line of at most ``limit`` characters: line breaks become spaces,
    words longer than :data:`MAX_WORD` (a 100 000-character value) are shortened in the
    middle, and a line still too long is cut at its end."""
    words = [shorten(w, MAX_WORD) for w in str(text).split()]
    line = " ".join(words)
    return line if len(line) <= limit else line[:limit - 3].rstrip() + "..."


class GshLabError(Exception):
    """Base class of all errors raised on purpose by gsh-lab."""


class InputError(GshLabError):
    """Bad user input, located by source (file name or 'command line') and key path."""

    def __init__(self, message: str, source: str | None = None, path: str | None = None):
        self.message = message
        self.source = source
        self.path = path
        super().__init__(self.one_line())

    def one_line(self) -> str:
        parts = [str(p) for p in (self.source, self.path) if p]
        return one_line(": ".join([*parts, str(self.message)]))


class WriteError(GshLabError):
    """A file could not be written; the message is one line naming the file and why."""

    def __init__(self, message: str):
        super().__init__(one_line(message))
