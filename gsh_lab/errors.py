"""Exceptions shared by every stage of the pipeline.

Contract
--------
* :class:`InputError` -- the user's input (protocol, parameter file, command
  line override) is wrong. It always knows *where*: the file and the key path
  inside it, and renders as one line ``file: key.path: message``. The CLI
  turns it into exit code 2 and writes nothing.
* Physics or numerics breaking down is not an exception: a stage ends with a
  status and a reason (:mod:`gsh_lab.solver.stage`), and the CLI exits with 1.
"""

from __future__ import annotations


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
        parts = []
        if self.source:
            parts.append(self.source)
        if self.path:
            parts.append(self.path)
        parts.append(self.message)
        return ": ".join(parts)
