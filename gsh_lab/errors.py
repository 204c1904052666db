"""Exceptions shared by every stage of the pipeline.

Contract
--------
* :class:`InputError` -- the user's input (protocol, parameter file, command
  line override) is wrong. It always knows *where*: the file and the key path
  inside it, and renders as one line ``file: key.path: message``. The CLI
  turns it into exit code 2 and writes nothing.
* :class:`PhysicsBreakdown` -- raised inside a model level when the physics or
  the numerics leave their domain (used to stop a stage with a stated reason;
  results up to that point are kept). The CLI reports it with exit code 1.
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

    def located(self, source: str | None = None, prefix: str | None = None) -> InputError:
        """Return a copy with the source set (if missing) and ``prefix`` prepended to the path."""
        path = self.path
        if prefix:
            if path is None:
                path = prefix
            else:
                path = prefix + (path if path.startswith("[") else "." + path)
        return InputError(self.message, self.source or source, path)


class PhysicsBreakdown(GshLabError):
    """The physics or numerics broke down; ``reason`` is a short machine tag."""

    def __init__(self, reason: str, message: str):
        self.reason = reason
        self.message = message
        super().__init__(message)
