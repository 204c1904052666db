"""Ctrl-C that is never lost.

Python turns SIGINT into a ``KeyboardInterrupt`` raised wherever the interpreter happens
to be. When that is a weak-reference callback or a ``__del__`` (garbage collection runs
them at arbitrary points), the exception is printed as "Exception ignored in ..." and
dropped: the command runs on and exits 0, as if no one had pressed Ctrl-C.

The command line therefore installs :func:`install`: its handler records the interrupt
before raising, and :func:`check` raises it again at the points where work is committed
-- every solver step, every stage, and just before a finished file is renamed into place
(:mod:`gsh_lab.fileio`). A dropped interrupt thus stops the command at the next such
point, with exit code 130 and no output. The library API does not install it; there,
:func:`check` never raises.
"""

from __future__ import annotations

import signal

_pending = [False]


def _on_sigint(signum, frame):
    _pending[0] = True
    raise KeyboardInterrupt


def install() -> None:
    """Record every SIGINT (when the interpreter's default handler is in place)."""
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)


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
