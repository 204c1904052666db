"""The pace check: a stage that cannot reach its end within its step cap stops early.

A stepping method can fall into a pace at which the stage will not end: an implicit method
whose Newton iterations fail at every step size but tiny ones (a Jacobian that does not
match the right-hand side), or any method in a region where its steps have collapsed. It
does not fail: it takes steps until ``max_steps`` and then says only that the cap was
reached, after minutes. The stiffness test (:mod:`gsh_lab.solver.stiffness`) covers the
explicit methods on stiff problems; this check covers every stepping method, on any
cause, by the arithmetic of the step cap alone.

Rule. Where the stage's end ``t_end`` is known in advance, after every ``every`` accepted
steps (from the second block on), with ``dt_last`` and ``dt_prev`` the stage time the last
two blocks of ``every`` steps covered:

* the pace is steady or slowing: ``dt_last <= growth * dt_prev`` (the steps are not growing
  block on block, as they do on a decay or after a transient), and
* at that pace the rest of the stage needs ``need = (t_end - t) / dt_last * every`` steps,
  more than ``factor`` times the steps its cap leaves.

Then the stage stops (failed, event ``too_slow``) with the figures; otherwise it goes on.
With ``growth = 1.5`` and ``factor = 10`` a stage is stopped only where its steps would
have to grow more than tenfold later in the stage, without having grown by half over the
last block, to finish within the cap. On steps that grow geometrically, as on a decay
(step sizes growing by a tenth of a per cent per step or more), a block covers e times
the time of the one before or more, and the rule does not apply. A protocol turns it off with
``solver: {pace_check: false}``.

Contract: :meth:`PaceCheck.after_step` is called after every accepted, recorded step with
the stage time reached and the steps taken; it returns None, or ``(need, dt_last,
dt_prev)`` when the stage should stop. It does no work between block ends.
"""

from __future__ import annotations


class PaceCheck:
    """The pace check of one stage (see the module docstring).

    Parameters
    ----------
    tau_end : float
        The stage time [s] of the stage's known end.
    max_steps : int
        The stage's step cap.
    every : int
        Steps per block.
    growth : float
        A block covering more than ``growth`` times the time of the one before counts as
        growing: no stop.
    factor : float
        The stage stops only where it would need more than ``factor`` times the steps its
        cap leaves.
    """

    def __init__(self, tau_end: float, max_steps: int, every: int = 1000,
                 growth: float = 1.5, factor: float = 10.0):
        self.tau_end, self.max_steps = tau_end, max_steps
        self.every, self.growth, self.factor = every, growth, factor
        self.marks: list[tuple[int, float]] = [(0, 0.0)]  # (steps, stage time) at block ends

    def after_step(self, tau: float, n_steps: int):
        if n_steps < self.marks[-1][0] + self.every or n_steps >= self.max_steps:
            return None  # (at the cap the cap speaks: no steps are left to compare with)
        self.marks.append((n_steps, tau))
        if len(self.marks) < 3:
            return None
        (n0, t0), (n1, t1), (n2, t2) = self.marks[-3:]
        # the stage time per `every` steps over the last two blocks
        dt_prev = (t1 - t0) / (n1 - n0) * self.every
        dt_last = (t2 - t1) / (n2 - n1) * self.every
        if dt_last <= 0.0 or dt_last > self.growth * dt_prev:
            return None
        need = (self.tau_end - tau) / dt_last * self.every
        if need > self.factor * (self.max_steps - n_steps):
            return need, dt_last, dt_prev
        return None
