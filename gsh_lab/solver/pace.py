"""The pace check: Radau, where its Newton iterations fail at every step and its pace has
collapsed, stops early where it cannot reach the stage's end within its step cap.

Radau with a Jacobian that does not match the right-hand side -- a difference Jacobian at a
step of rounding size, say -- does not fail: its Newton iterations fail at all but tiny
steps, it re-evaluates the Jacobian and refactorises at every step, and it crawls on until
``max_steps``, to say only that the cap was reached, after minutes (the bench's isochoric
triaxial: 20 000 steps, 20 s, 13.7 s of the stage's 500 s). The stiffness test
(:mod:`gsh_lab.solver.stiffness`) is the counterpart for the explicit methods.

Only Radau shows it in its counters: it re-evaluates the Jacobian after every step whose
Newton iterations converged slowly. BDF and LSODA re-evaluate theirs rarely even when they
crawl (a review measured 0.3-0.83 Jacobians per step with grossly wrong Jacobians), so the
check cannot tell there, and does not run (``Method.newton_evidence``).

Rule. Where the stage's end ``t_end`` is known exactly in advance (its duration, or an
``until`` crossing of time or of a driven strain, and no other ``until`` condition), after
every ``every`` accepted steps from the second block on:

* **evidence** -- over the last block the method re-evaluated its Jacobian at
  ``jacobian_share`` (90 %) of its steps or more, *and* factorised its iteration matrix more
  than once per step (step sizes cut after failed Newton iterations): its Newton iterations
  fail at nearly every step. That alone is not enough: with an exact Jacobian they can
  fail so where the Jacobian changes fast within a step (a review's toys: a non-Lipschitz
  point, a fast-oscillating stiffness), and such a stage may still finish;
* **collapse** -- the last block covered less than ``collapse`` (half) the stage time of the
  fastest block before it: the pace has fallen, not merely stayed slow (the rounding-noise
  Jacobian above: 0.0004 of it);
* **projection** -- with ``dt_last`` and ``dt_prev`` the stage time the last two blocks
  covered and ``g = dt_last/dt_prev``, the blocks the rest of the stage needs if the pace
  keeps growing by ``g`` per block (``(t_end - t)/dt_last`` at ``g <= 1``) exceed ``factor``
  (10) times the blocks its cap leaves.

Then the stage stops (failed, event ``too_slow``) with the figures; otherwise it goes on.
At the cap itself the cap's own message stands. A protocol turns it off with ``solver:
{pace_check: false}``.

Contract: :meth:`PaceCheck.after_step` is called after every accepted, recorded step with
the stage time reached, the steps taken and the solver's ``njev`` and ``nlu``; it returns
None, or ``(need, dt_last, dt_fastest, jacobian_share, factorisations_per_step)`` when the
stage should stop (stage times per ``every`` steps: the last block's, the fastest one's).
It does no work between block ends.
"""

from __future__ import annotations

import math


class PaceCheck:
    """The pace check of one stage (see the module docstring).

    Parameters
    ----------
    tau_end : float
        The stage time [s] of the stage's exactly known end.
    max_steps : int
        The stage's step cap.
    lu_per_factorisation : int
        LU decompositions the method counts per factorisation of its iteration matrix
        (Radau: 2, a real and a complex one; BDF and LSODA: 1).
    every : int
        Steps per block.
    jacobian_share : float
        Jacobian evaluations per step, over a block, from which the Newton iterations count
        as failing (with more than one factorisation per step).
    collapse : float
        The last block must cover less than this share of the fastest block's stage time.
    factor : float
        The stage stops only where it would need more than ``factor`` times the steps its
        cap leaves.
    """

    def __init__(self, tau_end: float, max_steps: int, lu_per_factorisation: int = 1,
                 every: int = 1000, jacobian_share: float = 0.9, collapse: float = 0.5,
                 factor: float = 10.0):
        self.tau_end, self.max_steps = tau_end, max_steps
        self.lus = lu_per_factorisation
        self.every, self.jacobian_share, self.factor = every, jacobian_share, factor
        self.collapse = collapse
        self.fastest = 0.0  # the largest stage time per `every` steps of a block so far
        #: (steps, stage time, njev, nlu) at the block ends
        self.marks: list[tuple[int, float, int, int]] = [(0, 0.0, 0, 0)]

    def after_step(self, tau: float, n_steps: int, njev: int, nlu: int):
        if n_steps < self.marks[-1][0] + self.every or n_steps >= self.max_steps:
            return None  # (at the cap the cap speaks: no steps are left to compare with)
        self.marks.append((n_steps, tau, njev, nlu))
        if len(self.marks) < 3:
            return None
        (n0, t0, _, _), (n1, t1, j1, l1), (n2, t2, j2, l2) = self.marks[-3:]
        steps = n2 - n1
        # the stage time per `every` steps over the last two blocks
        dt_prev = (t1 - t0) / (n1 - n0) * self.every
        dt_last = (t2 - t1) / steps * self.every
        self.fastest = fastest = max(self.fastest, dt_prev)
        share = (j2 - j1) / steps
        per_step = (l2 - l1) / self.lus / steps
        if share < self.jacobian_share or per_step <= 1.0:
            return None  # the Newton iterations converge: the steps are the error estimate's
        if dt_last <= 0.0 or dt_last >= self.collapse * fastest:
            return None  # slow, perhaps, but not fallen: it may be a hard phase that ends
        rest = (self.tau_end - tau) / dt_last  # blocks at the last block's pace
        g = dt_last / dt_prev if dt_prev > 0.0 else math.inf
        if g > 1.0:  # growing: the blocks if the pace keeps growing by g per block
            rest = (math.log1p(rest * (g - 1.0) / g) / math.log(g) if math.isfinite(g)
                    else 1.0)
        need = rest * self.every
        if need > self.factor * (self.max_steps - n_steps):
            return need, dt_last, fastest, share, per_step
        return None
