"""Ctrl-C that is never lost.

Python turns SIGINT into a ``KeyboardInterrupt`` raised wherever the interpreter happens
to be. When that is a weak-reference callback or a ``__del__`` (garbage collection runs
them at arbitrary points), the exception is printed as "Exception ignored in ..." and
dropped: the command runs on and exits 0, as if no one had pressed Ctrl-C.

The command line therefore installs :func:`install`: its handler records the interrupt
before raising, and :func:`check` raises it again at the points where work is committed
-- every step of the stepping loop (a grid method's stage, one ``odeint`` call, is checked
at its end), every stage, every answer a sweep's parent receives, and just before a
finished file is renamed into place (:mod:`gsh_lab.fileio`). A dropped interrupt thus
stops the command at the next such point, with exit code 130 and no output; a command
that exits on its own after it (1 on a breakdown) exits 130 too. The library API does not
install it; there, :func:`check` never raises. :func:`uninstall` puts the interpreter's
handler back when the command returns.
"""

from __future__ import annotations

import signal

_pending = [False]


def _on_sigint(signum, frame):
    _pending[0] = True
    raise KeyboardInterrupt


def install():
    """Record every SIGINT (when the interpreter's default handler is in place); returns the
    handler it replaced (None if it left the handler alone), for :func:`uninstall`."""
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)
        return previous
    return None


def uninstall(previous) -> None:
    """Put back the handler :func:`install` replaced, and forget a recorded SIGINT."""
    if previous is not None and signal.getsignal(signal.SIGINT) is _on_sigint:
        signal.signal(signal.SIGINT, previous)
    _pending[0] = False


def pending() -> bool:
    """Whether a SIGINT arrived since :func:`install`."""
    return _pending[0]


def clear() -> None:
    """Forget a recorded SIGINT (a forked worker: the interrupt was its parent's)."""
    _pending[0] = False


def check() -> None:
    """Raise ``KeyboardInterrupt`` if a SIGINT arrived (even one that was dropped)."""
    if _pending[0]:
        raise KeyboardInterrupt
