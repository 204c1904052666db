"""Integrate one stage: the stepping loop, events, output sampling, statistics.

The loop is ours (not ``solve_ivp``) so that every method behaves the same:

* **events** are checked after every accepted step and located on the step's
  dense output with Brent's method (to ~4 ulp of t). *Breakdown* events stop
  the stage with a reason (status ``stopped``); *until* events end it as
  planned (status ``completed``).
* if the solver gives up, produces a non-finite state, exceeds the step cap
  or loses a stress target, the stage ends with status ``failed`` or
  ``stopped`` and **everything integrated up to the last good step is kept**.
* outputs are sampled afterwards from the stored dense output, so a stage that
  ends at an event still has evenly spaced output ending exactly there.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from gsh_lab.solver.methods import get_method

COMPLETED = "completed"  # reached its duration or an until condition
STOPPED = "stopped"  # physics broke down (yield, density window, ...): reason given
FAILED = "failed"  # numerics broke down (solver gave up, step cap, non-finite state)
SKIPPED = "skipped"  # not run because an earlier stage of the sample ended badly

_EPS = np.finfo(float).eps
MAX_OUTPUT_POINTS = 100_000


@dataclass(frozen=True)
class Event:
    """``function(t, y)`` crossing zero in ``direction`` ends the stage.

    direction: -1 fires on a fall to <= 0, +1 on a rise to >= 0, 0 on either.
    kind: ``breakdown`` (status stopped) or ``until`` (status completed).
    """

    name: str
    function: Callable[[float, np.ndarray], float]
    direction: int
    kind: str
    message: str


@dataclass
class StageIntegration:
    status: str
    message: str
    event: str | None
    t_start: float
    t_end: float
    y_end: np.ndarray
    solution: Callable | None  # dense output on [t_start, t_end], or None if no step was taken
    n_steps: int = 0
    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    wall_time: float = 0.0
    max_residual: float = 0.0
    stats: dict = field(default_factory=dict)

    def sample(self, points: int | None = None, every: float | None = None,
               log_from: float | None = None):
        """Output times and states: ``points`` evenly spaced, or a spacing ``every`` [s], or
        ``points`` spaced logarithmically from ``log_from`` [s] after the start (plus the start)."""
        t0, t1 = self.t_start, self.t_end
        if self.solution is None or t1 <= t0:
            return np.array([t0]), self.y_end[:, None].copy()
        if log_from is not None and log_from < t1 - t0:
            n = max(int(points or 2), 2)
            t = np.concatenate([[t0], t0 + np.geomspace(log_from, t1 - t0, n - 1)])
            t[-1] = t1
        elif every is not None:
            every = max(every, (t1 - t0) / MAX_OUTPUT_POINTS)  # never more points than the cap
            t = np.arange(t0, t1, every)
            if t1 - t[-1] > 1e-9 * every:
                t = np.append(t, t1)
            else:
                t[-1] = t1
        else:
            t = np.linspace(t0, t1, max(int(points or 2), 2))
        y = np.atleast_2d(self.solution(t))
        y[:, -1] = self.y_end
        return t, y


def _crossed(direction: int, g_old: float, g_new: float) -> bool:
    if direction < 0:
        return g_old > 0.0 and g_new <= 0.0
    if direction > 0:
        return g_old < 0.0 and g_new >= 0.0
    return (g_old < 0.0 <= g_new) or (g_old > 0.0 >= g_new)


def _locate(function, dense, t_old, t_new, g_new, brentq):
    """Root of ``function(t, dense(t))`` in ``[t_old, t_new]``; the step end if the values
    re-evaluated on the dense output do not bracket one (rounding at the step start)."""
    if g_new == 0.0:
        return t_new
    g_old = function(t_old, dense(t_old))
    if g_old == 0.0:
        return t_old
    if (g_old > 0.0) == (g_new > 0.0):
        return t_new
    try:
        return brentq(lambda t: function(t, dense(t)), t_old, t_new,
                      xtol=4 * _EPS * max(abs(t_new), 1.0), rtol=4 * _EPS)
    except (ValueError, RuntimeError):
        return t_new


def already_met(event: Event, g0: float) -> bool:
    """Is the event's condition true at the stage start?"""
    if event.direction < 0:
        return g0 <= 0.0
    if event.direction > 0:
        return g0 >= 0.0
    return g0 == 0.0


def integrate_stage(
    system,
    y0,
    t0: float,
    t_bound: float,
    method: str,
    rtol: float,
    atol,
    events: list[Event],
    max_steps: int = 200_000,
    residual_limit: float = 1e-3,
    stop_message: str | None = None,
) -> StageIntegration:
    """Integrate ``system.rhs`` from ``t0`` to ``t_bound`` or the first event.

    ``rtol``/``atol`` are the accuracy asked of the results; the integrator
    runs at the method's ``safety`` times them (see :mod:`gsh_lab.solver.methods`).
    """
    from scipy.integrate import OdeSolution
    from scipy.optimize import brentq

    y0 = np.asarray(y0, dtype=float)
    start = _time.perf_counter()
    g_prev = [ev.function(t0, y0) for ev in events]
    for ev, g in zip(events, g_prev):
        if already_met(ev, g):
            status = STOPPED if ev.kind == "breakdown" else COMPLETED
            msg = ev.message if ev.kind == "breakdown" else f"{ev.message} (already at stage start)"
            return StageIntegration(status, msg, ev.name, t0, t0, y0.copy(), None)

    m = get_method(method)
    jac = system.jacobian if m.uses_jacobian else None
    solver = m.factory(system.rhs, t0, y0, t_bound, m.safety * rtol, m.safety * np.asarray(atol),
                       jac)
    ts = [t0]
    interpolants = []
    status, message, fired = COMPLETED, stop_message or "reached the end of the stage", None
    rates_ok = getattr(system, "rates_ok", lambda t, y: True)
    n_steps = tiny_steps = 0
    max_res = system.residual(t0, y0)
    y_end = y0.copy()
    while solver.status == "running":
        try:
            step_msg = solver.step()
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            status, message = FAILED, f"solver error at t = {solver.t:.6g} s: {exc}"
            break
        if solver.status == "failed":
            status, message = FAILED, f"solver gave up at t = {solver.t:.6g} s: {step_msg}"
            break
        t_old, t_new, y_new = solver.t_old, solver.t, solver.y
        if not np.all(np.isfinite(y_new)):
            status, message = FAILED, f"non-finite state at t = {t_new:.6g} s"
            break
        n_steps += 1
        if t_new - t_old <= 1e-13 * abs(t_new):  # steps at the rounding level of t
            tiny_steps += 1
            if tiny_steps >= 20:
                status = FAILED
                message = (f"step size collapsed at t = {t_new:.6g} s: the equations are "
                           "singular or discontinuous there")
                break
        else:
            tiny_steps = 0
        dense = solver.dense_output()
        g_new = [ev.function(t_new, y_new) for ev in events]
        hit = None
        for k, ev in enumerate(events):
            if _crossed(ev.direction, g_prev[k], g_new[k]):
                root = _locate(ev.function, dense, t_old, t_new, g_new[k], brentq)
                # the earliest wins; within rounding of a tie, the one listed first
                if hit is None or root < hit[0] - 1e-9 * max(abs(root), 1.0):
                    hit = (root, k)
        if hit is not None:
            root, k = hit
            ev = events[k]
            if root > ts[-1]:
                interpolants.append(dense)
                ts.append(root)
                y_end = dense(root)
            # else: the crossing sits at the previous step's end (within root tolerance)
            fired = ev.name
            status = STOPPED if ev.kind == "breakdown" else COMPLETED
            message = ev.message
            max_res = max(max_res, system.residual(root, y_end))
            break
        interpolants.append(dense)
        ts.append(t_new)
        y_end = y_new.copy()
        if not rates_ok(t_new, y_new):
            status = STOPPED
            message = (
                f"the held stresses cannot be held at t = {t_new:.6g} s: no strain rates "
                "satisfy them (the rate equations have no solution there)"
            )
            fired = "stress_target_unsolvable"
            break
        res = system.residual(t_new, y_new)
        max_res = max(max_res, res)
        if res > residual_limit:
            status = STOPPED
            message = (
                f"stress target lost at t = {t_new:.6g} s (relative residual {res:.2e}): "
                "the sample cannot hold the prescribed stress"
            )
            fired = "stress_target_lost"
            break
        g_prev = g_new
        if n_steps >= max_steps:
            status, message = FAILED, f"step cap of {max_steps} steps reached at t = {t_new:.6g} s"
            break
    wall = _time.perf_counter() - start
    solution = OdeSolution(ts, interpolants) if interpolants else None
    return StageIntegration(
        status=status,
        message=message,
        event=fired,
        t_start=t0,
        t_end=ts[-1],
        y_end=np.asarray(y_end, dtype=float),
        solution=solution,
        n_steps=n_steps,
        nfev=int(getattr(solver, "nfev", 0)),
        njev=int(getattr(solver, "njev", 0)),
        nlu=int(getattr(solver, "nlu", 0)),
        wall_time=wall,
        max_residual=float(max_res),
        stats={
            "newton_failures": getattr(system, "newton_failures", 0),
            "newton_iterations": getattr(system, "newton_iterations", 0),
        },
    )
