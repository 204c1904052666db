"""Progress of long commands: done / total, elapsed time and an estimate of what is left.

``Countdown(total)`` counts finished items; ``countdown.tag()`` is the text put in front
of each progress line, ``[12/40, 8 s elapsed, ~19 s left]``. The estimate is the mean
time of the items so far times the items left (items differ in cost: it is an estimate,
shown with '~'); ``at_most=True`` marks a total that is an upper bound (``fit``: the
optimiser may stop earlier), so the estimate is an upper bound too. ``gsh-lab sweep``
has its own line (:class:`SweepProgress`) in the same words.
"""

from __future__ import annotations

import sys
import time


def duration(seconds: float) -> str:
    """``12 s``, ``3.5 min``, ``1.2 h``."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


class Countdown:
    """Items done out of ``total`` since it was made (see the module docstring)."""

    def __init__(self, total: int, at_most: bool = False, clock=time.perf_counter):
        self.total, self.done, self.at_most = max(int(total), 0), 0, at_most
        self._clock = clock
        self._t0 = clock()

    def tick(self, n: int = 1) -> None:
        self.done = min(self.done + n, self.total) if self.total else self.done + n

    def elapsed(self) -> float:
        return self._clock() - self._t0

    def left(self) -> float | None:
        """Seconds left (estimate), None before the first item."""
        if not self.done:
            return None
        return self.elapsed() / self.done * max(self.total - self.done, 0)

    def tag(self) -> str:
        total = f"at most {self.total}" if self.at_most else str(self.total)
        text = f"[{self.done}/{total}, {duration(self.elapsed())} elapsed"
        left = self.left()
        if left is not None and self.done < self.total:
            text += f", {'at most ' if self.at_most else ''}~{duration(left)} left"
        return text + "]"


class SweepProgress:
    """``sweep: 120/1000 done (3 not ok), 880 remaining, 12 s elapsed, ~1.5 min left`` on
    stderr (``header`` first, once the sweep starts): rewritten in place on a terminal,
    else a line every 10 % or 30 s; the ``progress(done, total, not_ok)`` callback of
    :func:`gsh_lab.sweep.run_sweep` (``gsh-lab sweep``, ``gsh_lab.sweep(progress=True)``)."""

    def __init__(self, header: str = "", stream=None):
        self.stream, self.header = stream if stream is not None else sys.stderr, header
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.start = self.last = self.first = None
        self.done = self.total = self.failed = self.shown = 0

    def __call__(self, done: int, total: int, failed: int) -> None:
        now = time.perf_counter()
        if self.start is None:  # the start: the header (once every input is checked)
            self.start, self.last, self.first, self.shown = now, now, done, done
            if self.header:
                self.stream.write(self.header + "\n")
        self.done, self.total, self.failed = done, total, failed
        if done > self.first and ((self.tty and now - self.last > 0.2) or (not self.tty and (
                done - self.shown >= max(1, total // 10) or now - self.last > 30))):
            self.show(now)

    def show(self, now: float | None = None, final: bool = False) -> None:
        if self.start is None or (final and not self.tty and self.shown == self.done):
            return  # nothing ran, or the last line already says it
        now = time.perf_counter() if now is None else now
        self.last, self.shown = now, self.done
        ran, elapsed, left = self.done - self.first, now - self.start, self.total - self.done
        eta = f", ~{duration(elapsed / ran * left)} left" if ran and left else ""
        line = (f"sweep: {self.done}/{self.total} done ({self.failed} not ok), {left} "
                f"remaining, {duration(elapsed)} elapsed{eta}")
        self.stream.write(("\r" if self.tty else "") + line + "\033[K" * self.tty
                          + ("\n" if final or not self.tty else ""))
        self.stream.flush()
