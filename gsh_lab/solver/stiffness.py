"""Stiffness detection for the explicit Runge-Kutta methods (Hairer's test).

An explicit method on a stiff problem does not fail: it takes steps at the edge of its
stability region, whatever the tolerance, and crawls -- a relaxational stage whose
``T_g`` relaxes at ``R_T T_g`` ~ 1e5 /s needs millions of steps for a minute of loading.
Without a test it runs into the step cap after minutes and says only that. With it a
stage that could not finish within its cap stops after 1000-2000 steps and says why, how
many steps it would need, and which methods to use instead; one that can finish goes on,
noted (:func:`gsh_lab.solver.stage._integrate_stepping` decides).

The test is the one of Hairer's codes DOPRI5 and DOP853 (E. Hairer, G. Wanner, *Solving
Ordinary Differential Equations II*, 2nd ed., Springer 1996, Sec. IV.2, "Automatic
stiffness detection"; scipy's RK45 and DOP853 leave it out). Both methods' last stage is
evaluated at the end of the step (``c_s = 1``), like the first-same-as-last evaluation
``f(y_new)``, so

    h |lambda| ~ h ||f(y_new) - f(y_s)|| / ||y_new - y_s||

estimates the step size times the dominant eigenvalue of the Jacobian along the
difference. When it lies beyond the method's stability boundary on the negative real axis
(3.25 for DOPRI5, 6.1 for DOP853: the constants of Hairer's codes) at 15 checks in a row
-- checked every 1000 accepted steps, and at every step while a run of such checks is
open; six checks below the boundary close the run -- the problem is declared stiff.

Contract: :meth:`StiffnessDetector.after_step` is called after every accepted step of a
scipy ``RungeKutta`` solver (it reads ``K``, ``A``, ``y_old``, ``y``, ``h_previous``) and
returns the estimate ``h |lambda|`` when the problem is declared stiff, else None. It costs
nothing between checks. A protocol turns it off with ``solver: {stiffness_check: false}``.
"""

from __future__ import annotations

import math

import numpy as np

#: h |lambda| beyond which a step counts as stability-limited, per method (Hairer's codes)
STABILITY_LIMITS = {"RK45": 3.25, "DOP853": 6.1}


class StiffnessDetector:
    """Hairer's stiffness test for one stage (see the module docstring).

    Parameters
    ----------
    limit : float
        The method's stability boundary ``h |lambda|`` on the negative real axis.
    every : int
        Accepted steps between two checks while no run of stiff checks is open.
    needed : int
        Stiff checks in a row that declare the problem stiff.
    reset : int
        Non-stiff checks in a row that close a run of stiff checks.
    """

    def __init__(self, limit: float, every: int = 1000, needed: int = 15, reset: int = 6):
        self.limit, self.every, self.needed, self.reset = limit, every, needed, reset
        self.accepted = self.stiff_run = self.calm_run = 0
        self.last_estimate = math.nan

    def after_step(self, solver) -> float | None:
        self.accepted += 1
        if self.accepted % self.every and not self.stiff_run:
            return None
        K, A = solver.K, solver.A
        s = A.shape[0] - 1  # the last stage, evaluated at c = 1
        h = solver.h_previous
        y_stage = solver.y_old + h * (A[s, :s] @ K[:s])
        den = float(np.sum((solver.y - y_stage) ** 2))
        if den <= 0.0:
            return None
        estimate = abs(h) * math.sqrt(float(np.sum((K[-1] - K[s]) ** 2)) / den)
        self.last_estimate = estimate
        if estimate > self.limit:
            self.calm_run = 0
            self.stiff_run += 1
            if self.stiff_run >= self.needed:
                return estimate
        else:
            self.calm_run += 1
            if self.calm_run >= self.reset:
                self.stiff_run = 0
        return None
