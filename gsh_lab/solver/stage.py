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
  ends at an event still has evenly spaced output ending exactly there (a step's
  interpolant is built only where an output or an event needs it: :func:`_dense_maker`).
* a grid method (``odeint`` over the output grid) checks every event on the grid at
  once (vectorised where the event gives a ``batch`` function); a breakdown with a
  ``bound`` makes its right-hand side give up at once; logarithmic outputs get the
  stepping loop's first step.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from gsh_lab.interrupt import check as check_interrupt
from gsh_lab.solver.methods import get_method
from gsh_lab.solver.pace import PaceCheck
from gsh_lab.solver.stiffness import StiffnessDetector

COMPLETED = "completed"  # reached its duration or an until condition
STOPPED = "stopped"  # physics broke down (yield, density window, ...): reason given
FAILED = "failed"  # numerics broke down (solver gave up, step cap, non-finite state)
SKIPPED = "skipped"  # not run because an earlier stage of the sample ended badly

_EPS = np.finfo(float).eps
MAX_OUTPUT_POINTS = 100_000


def numerical_reason(exc: BaseException) -> str:
    """An arithmetic exception of the model's equations in the project's words (a stage's
    reason never quotes a library's text such as 'math range error')."""
    if isinstance(exc, OverflowError):
        return ("a value overflowed: the state left the range in which the model's equations "
                "can be evaluated")
    if isinstance(exc, ZeroDivisionError):
        return ("a division by zero in the model's equations: the state reached a singular "
                "point (zero stress or elastic strain, or the density at rho_cp)")
    if isinstance(exc, np.linalg.LinAlgError):
        return ("the rate equations became singular: no unique strain rates hold the "
                "prescribed stresses")
    if isinstance(exc, (ValueError, FloatingPointError)):
        return ("the state left the domain of the model's equations (a root or a logarithm of "
                "a negative number)")
    return "the model's equations could not be evaluated"


def solver_reason(message: str) -> str:
    """Why a scipy step failed, in the project's words."""
    if "step size" in str(message).lower():
        return ("the step size fell below the resolution of the stage clock: the equations are "
                "too stiff or singular there")
    return "the integrator rejected every step size it tried"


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
    batch: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None  # (t (n,), y (m, n))
    #: ``(i, limit)``: the event is state component ``i`` reaching ``limit`` from below (a
    #: grid method's right-hand side gives up past it; see ``BreakdownEvent.bound``)
    bound: tuple[int, float] | None = None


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
    #: a grid method's ``(output spec, t, Y)``: the states it integrated at these times
    grid: tuple | None = None

    def sample(self, points: int | None = None, every: float | None = None,
               log_from: float | None = None):
        """Output times and states: ``points`` evenly spaced, or a spacing ``every`` [s], or
        ``points`` spaced logarithmically from ``log_from`` [s] after the start (plus the start)."""
        t0, t1 = self.t_start, self.t_end
        if self.solution is None or t1 <= t0:
            return np.array([t0]), self.y_end[:, None].copy()
        if every is not None and (t1 - t0) / every > MAX_OUTPUT_POINTS:  # said, not silent
            self.stats["output_note"] = (
                f"output every {every:g} s asked, every {(t1 - t0) / MAX_OUTPUT_POINTS:.6g} s "
                f"given: at most {MAX_OUTPUT_POINTS} points a stage")
        if self.grid is not None and self.grid[0] == (points, every, log_from):
            y = self.grid[2].copy()  # the grid method's own output times
            y[:, -1] = self.y_end
            return self.grid[1], y
        t = output_times(t0, t1, points, every, log_from)
        if points and every is None and len(t) < points:
            self.stats["output_note"] = merged_note(points, len(t))
        y = np.atleast_2d(self.solution(t))
        y[:, -1] = self.y_end
        return t, y


def output_times(t0: float, t1: float, points: int | None = None, every: float | None = None,
                 log_from: float | None = None, resolve: bool = True) -> np.ndarray:
    """The output grid of a stage on ``[t0, t1]`` (see :meth:`StageIntegration.sample`);
    ``resolve``: without the points the time cannot resolve (:func:`resolvable_index`)."""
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
    return t[resolvable_index(t)] if resolve else t


#: failed rate solves in a row (no rates hold the targets) after which a grid method gives
#: up and the stage falls back to the stepping loop, which stops it with the reason
GRID_FAILED_SOLVES = 20

#: output times closer than this many rounding units of the protocol time are one point
_RESOLUTION_ULPS = 1e3
_EPS = float(np.finfo(float).eps)


def merged_note(asked: int, given: int) -> str:
    """A stage's ``output_note`` where :func:`resolvable_index` merged output points."""
    return (f"{asked} output points asked, {given} given: points closer together than the "
            "protocol time resolves are merged")


def resolvable_index(t: np.ndarray):
    """The points of the grid ``t`` (protocol times) to keep: none closer to the one before
    than the protocol time resolves (``_RESOLUTION_ULPS`` rounding units of ``max(|t|, 1
    s)``); a stage that stops at its first step, 1e-12 s after a start late in a protocol,
    gives its start and its end, not N copies of one state whose time differences are
    rounding noise; the end is kept. A slice (every point) where all resolve."""
    if len(t) < 3:
        return slice(None)
    tres = _RESOLUTION_ULPS * _EPS * max(abs(float(t[0])), abs(float(t[-1])), 1.0)
    if (t[1:] - t[:-1]).min() > tres:
        return slice(None)
    keep = [0]
    for k in range(1, len(t)):
        if t[k] - t[keep[-1]] > tres:
            keep.append(k)
    if keep[-1] != len(t) - 1:
        if len(keep) > 1:
            keep[-1] = len(t) - 1  # (the end replaces the last point before it)
        else:
            keep.append(len(t) - 1)
    return np.array(keep)


class GridSolution:
    """States on a grid (a grid method's output): exact at the grid times, a cubic spline
    in between (only used if someone asks for times off the grid)."""

    def __init__(self, t, y):
        self.t = np.asarray(t, dtype=float)
        self.y = np.asarray(y, dtype=float)  # (n_state, n_t)
        self._spline = None

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        if t.shape == self.t.shape and np.array_equal(t, self.t):
            return self.y.copy()
        if self._spline is None:
            from scipy.interpolate import CubicSpline

            self._spline = CubicSpline(self.t, self.y, axis=1)
        return self._spline(t)


def rate_solve_stats(system) -> dict:
    """How a stage's held stresses were solved: in closed form (``rate_solves_closed``, see
    :mod:`gsh_lab.models.rates`; ``rate_solves_axisymmetric`` of them by the axisymmetric
    right-hand side, :meth:`gsh_lab.models.element.ElementSystem._axisymmetric_fast`), by
    Newton's method as the fallback (``newton_fallbacks``, its ``newton_iterations`` and the
    solves that did not converge, ``newton_failures``)."""
    return {"rate_solves_closed": getattr(system, "closed_solves", 0),
            "rate_solves_axisymmetric": getattr(system, "axisymmetric_calls", 0),
            "newton_fallbacks": getattr(system, "newton_fallbacks", 0),
            "newton_failures": getattr(system, "newton_failures", 0),
            "newton_iterations": getattr(system, "newton_iterations", 0)}


def _crossed(direction: int, g_old: float, g_new: float) -> bool:
    if direction < 0:
        return g_old > 0.0 and g_new <= 0.0
    if direction > 0:
        return g_old < 0.0 and g_new >= 0.0
    return (g_old < 0.0 <= g_new) or (g_old > 0.0 >= g_new)


def _crossed_on_grid(direction: int, g: np.ndarray) -> bool:
    """Vectorised :func:`_crossed` between consecutive grid values."""
    a, b = g[:-1], g[1:]
    if direction < 0:
        return bool(np.any((a > 0.0) & (b <= 0.0)))
    if direction > 0:
        return bool(np.any((a < 0.0) & (b >= 0.0)))
    return bool(np.any(((a < 0.0) & (b >= 0.0)) | ((a > 0.0) & (b <= 0.0))))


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
    planned: tuple[float, str | None, str] | None = None,
    output: tuple | None = None,
    stiffness_check: bool = True,
    pace_check: bool = True,
) -> StageIntegration:
    """Integrate ``system.rhs`` from ``t0`` to ``t_bound`` or the first event.

    ``rtol``/``atol`` are the accuracy asked of the results; the integrator
    runs at the method's ``safety`` times them (see :mod:`gsh_lab.solver.methods`).

    ``planned = (t_end, event_name, message)`` is the stage end known in advance
    (``t_end <= t_bound``; ``event_name`` the ``until`` event that fires exactly
    there, or None for a duration) and ``output = (points, every, log_from)`` the
    output specification: a grid method integrates over that output grid. Without
    ``planned`` a grid method runs on its fallback stepping method.

    ``stiffness_check``: an explicit method's stage stops (failed, event ``stiff``) when
    Hairer's test finds the problem stiff (:mod:`gsh_lab.solver.stiffness`) and, its end
    known (``planned``), it would need more steps at its stability-limited step than
    ``max_steps`` leaves; otherwise it goes on and records ``stiffness_note``.

    ``pace_check``: a Radau stage whose end is known exactly stops (failed, event
    ``too_slow``) where its Newton iterations fail at nearly every step, its pace has
    collapsed, and at that pace it would need more than ten times the steps ``max_steps``
    leaves (:mod:`gsh_lab.solver.pace`).

    The end ``planned`` gives the stiffness test and the pace check their projection only
    where it is exact: where another ``until`` condition could end the stage earlier, both
    go on (the stiffness test then only notes what it found).
    """
    m = get_method(method)
    if m.grid:
        if planned is None:
            integ = integrate_stage(system, y0, t0, t_bound, m.fallback, rtol, atol, events,
                                    max_steps, residual_limit, stop_message,
                                    stiffness_check=stiffness_check, pace_check=pace_check)
            integ.stats["method_used"] = (f"{m.fallback} (fallback of {m.name}: the stage's "
                                          "end is not known in advance)")
            return integ
        return _integrate_on_grid(system, y0, t0, m, rtol, atol, events, max_steps,
                                  residual_limit, planned, output or (None, None, None),
                                  pace_check)
    integ = _integrate_stepping(system, y0, t0, t_bound, m, rtol, atol, events, max_steps,
                                residual_limit, stop_message, stiffness_check,
                                exact_end(planned, events), pace_check)
    integ.stats.setdefault("method_used", m.name)
    return integ


def exact_end(planned, events) -> float | None:
    """The planned end's time where it is exact: no ``until`` event but the planned one
    can end the stage earlier (breakdowns aside). Otherwise the end is an upper bound: the
    stiffness test and the pace check do not project to it, and an automatic grid method
    gives way to the stepping loop, which locates such an event per step."""
    if planned is None or any(ev.kind == "until" and ev.name != planned[1] for ev in events):
        return None
    return planned[0]


def _event_values(ev: Event, t, Y) -> np.ndarray:
    if ev.batch is not None:
        return np.asarray(ev.batch(t, Y), dtype=float)
    return np.array([ev.function(t[i], Y[:, i]) for i in range(len(t))])


def _integrate_on_grid(system, y0, t0, m, rtol, atol, events, max_steps, residual_limit,
                       planned, output, pace_check=True) -> StageIntegration:
    """One ``odeint`` call over the output grid; events checked on the grid; on any crossing
    or failure the stage is re-integrated with the fallback stepping method."""
    import warnings

    from scipy.integrate import odeint

    y0 = np.asarray(y0, dtype=float)
    t_end, planned_event, planned_message = planned
    start = _time.perf_counter()

    def fallback(why: str) -> StageIntegration:
        integ = _integrate_stepping(system, y0, t0, t_end, get_method(m.fallback), rtol, atol,
                                    events, max_steps, residual_limit, planned_message,
                                    known_end=exact_end(planned, events),
                                    pace_check=pace_check)
        if integ.status == COMPLETED and integ.event is None and planned_event is not None:
            integ.event = planned_event  # ended at the planned crossing (exact in time)
        integ.stats["method_used"] = f"{m.fallback} (fallback of {m.name}: {why})"
        integ.stats["grid_nfev"] = grid_nfev[0]  # spent by the abandoned grid attempt
        integ.wall_time = _time.perf_counter() - start
        return integ

    grid_nfev = [0]

    for ev in events:  # the planned until event is not met at the start: its crossing is later
        if ev.name != planned_event and already_met(ev, ev.function(t0, y0)):
            return fallback("an event holds at the stage start")
    # odeint runs in the stage's own time tau = t - t0 (as the stepping loop does): a short
    # stage late in a protocol would otherwise step below the spacing of doubles at t0
    tau = output_times(0.0, t_end - t0, *output, resolve=False)
    t = t0 + tau
    t[-1] = t_end
    asked = len(t)
    keep = resolvable_index(t)  # (in protocol time, as the stepping loop's outputs)
    tau, t = tau[keep], t[keep]
    fun = getattr(system, "rhs_grid", None) or getattr(system, "rhs_list", system.rhs)
    jac = getattr(system, "jacobian_list", system.jacobian)
    if t0 != 0.0:  # (the first stage, t0 = 0, calls the system directly)
        jac_t = jac

        def jac(tau_, y_):
            return jac_t(t0 + tau_, y_)
    # rates that no solve finds: give up at once (NaN), and let the stepping loop stop the
    # stage with its reason -- a state without rates had odeint call the failing solve
    # thousands of times first (4752 for one step, 4.9 s); counted in a row, not a stray
    # failure at a trial state
    guard = (getattr(system, "newton_failures", None) is not None
             and not getattr(system, "grid_guards_failed_solves", False))
    # past a bound the stage breaks down: odeint gives up at once (NaN)
    bounds = [ev.bound for ev in events if ev.bound is not None]
    if t0 != 0.0 or guard or bounds:  # one wrapper for all three (a call costs ~0.5 us)
        base, nan, in_a_row = fun, [math.nan] * len(y0), [0]

        def fun(tau_, y_):
            for i, limit in bounds:
                if y_[i] >= limit:
                    return nan
            if not guard:
                return base(t0 + tau_, y_)
            if in_a_row[0] > GRID_FAILED_SOLVES:
                return nan
            before = system.newton_failures
            out = base(t0 + tau_, y_)
            in_a_row[0] = in_a_row[0] + 1 if system.newton_failures > before else 0
            return out

        if guard and hasattr(system, "grid_rhs"):  # the system's own lean common case
            fun = system.grid_rhs(t0, bounds, fun, in_a_row) or fun
    h0, extra = 0.0, 0
    if len(tau) > 2 and tau[1] - tau[0] < 1e-3 * (tau[-1] - tau[0]):
        # LSODA bounds its first step by the first output interval; where that is much
        # shorter than the stage (logarithmic outputs) it would then climb for a dozen steps
        # to the size the stepping loop starts with: the same initial step as scipy's
        # integrators, by the same estimate (two right-hand sides, counted)
        from scipy.integrate._ivp.common import select_initial_step

        def f(t_, y_):
            return np.asarray(fun(t_, y_), dtype=float)

        try:
            h0 = float(select_initial_step(f, 0.0, y0, tau[-1], np.inf, f(0.0, y0), 1.0, 1,
                                           m.safety * rtol, m.safety * np.asarray(atol)))
            extra = 2
        except (ArithmeticError, ValueError, TypeError):
            h0 = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        Y, info = odeint(fun, y0, tau, Dfun=jac, tfirst=True, rtol=m.safety * rtol,
                         atol=m.safety * np.asarray(atol), full_output=True, h0=h0,
                         mxstep=max(int(max_steps) // max(len(t) - 1, 1), 10))
    # on failure the counters of the later output rows are not defined: use the system's own
    grid_nfev[0] = int(getattr(system, "grid_calls", -1))
    if info["message"] != "Integration successful.":
        return fallback(f"odeint stopped: {info['message'].strip()}")
    if not np.all(np.isfinite(Y)):
        return fallback("odeint left the physical domain (a breakdown on the way)")
    if int(info["nst"][-1]) > max_steps:
        return fallback(f"the step cap of {max_steps} steps was exceeded")
    grid_nfev[0] = int(info["nfe"][-1])
    Y = Y.T  # (n_state, n_t)
    watched = [ev for ev in events if ev.name != planned_event]
    if watched:  # every event's values on the grid at once
        G = np.array([_event_values(ev, t, Y) for ev in watched], dtype=float)
        bad = ~np.isfinite(G).all(axis=1)
        a, b = G[:, :-1], G[:, 1:]
        down = ((a > 0.0) & (b <= 0.0)).any(axis=1)
        up = ((a < 0.0) & (b >= 0.0)).any(axis=1)
        for k, ev in enumerate(watched):
            if bad[k]:
                return fallback(f"event {ev.name} not finite on the grid")
            if down[k] if ev.direction < 0 else up[k] if ev.direction > 0 else (down[k] or up[k]):
                return fallback(f"event {ev.name} crossed between output points")
    if hasattr(system, "batch_residual"):
        res = system.batch_residual(t, Y)
    else:
        res = np.array([system.residual(t[i], Y[:, i]) for i in range(len(t))])
    max_res = float(np.max(res))
    if max_res > residual_limit or not np.isfinite(max_res):
        return fallback("stress target lost on the grid")
    if not getattr(system, "rates_ok", lambda t_, y_: True)(t_end, Y[:, -1]):
        return fallback("no rates hold the stress targets at the end")
    return StageIntegration(
        status=COMPLETED, message=planned_message, event=planned_event, t_start=t0,
        t_end=float(t[-1]), y_end=Y[:, -1].copy(), solution=GridSolution(t, Y),
        grid=(tuple(output), t, Y),
        n_steps=int(info["nst"][-1]), nfev=int(info["nfe"][-1]) + extra,
        njev=int(info["nje"][-1]),
        nlu=0, wall_time=_time.perf_counter() - start, max_residual=max_res,
        stats={**rate_solve_stats(system), "method_used": m.name,
               **({"output_note": merged_note(asked, len(t))} if len(t) < asked else {})},
    )


def _built(dense):
    return lambda: dense


class _Lazy:
    """Interpolants built on first use (:func:`_dense_maker`): ``OdeSolution`` indexes them
    as a list; a stage's outputs and events need only the steps they fall in."""

    def __init__(self, makers):
        self.makers = makers
        self.built = {}

    def __len__(self):
        return len(self.makers)

    def __getitem__(self, i):
        got = self.built.get(i)
        if got is None:
            got = self.built[i] = self.makers[i]()
        return got


def _dense_maker(solver, late=None):
    """``maker(solver)``: a function of the solver that, called right after a step, returns a
    function building that step's dense output later: what it needs of the solver's state
    is copied then (the next step overwrites it). For the Runge-Kutta methods that saves the
    interpolant's construction on every step whose interpolant no output and no event needs
    (for DOP853 also its three extra right-hand sides, evaluated then, and counted); LSODA
    keeps its Nordsieck history; any other method builds its dense output at once.
    ``late``: a one-item list that, once the stage's :class:`StageIntegration` is in it,
    receives the right-hand sides spent after the stepping (its ``nfev``)."""
    from types import SimpleNamespace

    from scipy.integrate import DOP853, LSODA
    from scipy.integrate._ivp.rk import RungeKutta

    cls = type(solver)
    if issubclass(cls, DOP853):
        def fun(t, y, f=solver.fun):
            if late and late[0] is not None:
                late[0].nfev += 1
            return f(t, y)

        impl = DOP853._dense_output_impl

        def dop853(s):
            snap = SimpleNamespace(
                K_extended=s.K_extended.copy(), h_previous=s.h_previous, A_EXTRA=s.A_EXTRA,
                C_EXTRA=s.C_EXTRA, n_stages=s.n_stages, fun=fun, t_old=s.t_old, t=s.t,
                y_old=s.y_old.copy(), y=s.y.copy(), f=s.f.copy(), n=s.n, D=s.D)
            return lambda: impl(snap)

        return dop853
    if issubclass(cls, RungeKutta):
        impl = RungeKutta._dense_output_impl

        def rk(s):
            snap = SimpleNamespace(K=s.K.copy(), P=s.P, t_old=s.t_old, t=s.t,
                                   y_old=s.y_old.copy())
            return lambda: impl(snap)

        return rk
    if issubclass(cls, LSODA):
        from scipy.integrate._ivp.lsoda import LsodaDenseOutput

        integ = solver._lsoda_solver._integrator
        n = solver.n

        def lsoda(s):  # scipy's LSODA._dense_output_impl (scipy >= 1.8), copied at the step
            order, h = int(integ.iwork[13]), float(integ.rwork[11])  # the order last used
            yh = np.reshape(integ.rwork[20:20 + (order + 1) * n], (n, order + 1),
                            order="F").copy()
            if integ.iwork[14] < order:  # the order drops: the last column is not updated
                yh[:, -1] *= (h / float(integ.rwork[10])) ** order
            t_old, t = s.t_old, s.t
            return lambda: LsodaDenseOutput(t_old, t, h, order, yh)

        return lsoda

    def other(s):
        dense = s.dense_output()
        return lambda: dense

    return other


def _integrate_stepping(system, y0, t0, t_bound, m, rtol, atol, events, max_steps,
                        residual_limit, stop_message, stiffness_check=True,
                        known_end=None, pace_check=True) -> StageIntegration:
    """Our stepping loop over a scipy ``OdeSolver`` (events on the dense output).

    The solver runs in the stage's own time ``tau = t - t0``: a stage that starts late in a
    protocol (``t0`` of 1e5 s) can take steps far below the spacing of floating-point
    numbers at ``t0`` (a step motor's pulse, ``T_g`` rising from 1e-9 under a relative
    tolerance). The system, the events and the returned solution see the protocol's time
    ``t0 + tau``."""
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

    rhs, jacobian = system.rhs, system.jacobian

    # (float: scipy's RK45 and Radau pass numpy scalars, which would make every quantity
    # derived from the time -- a ramp's target, a spring's -- a numpy scalar too: slower
    # arithmetic, and warnings where a division by zero should raise)
    def fun(tau, y):
        return rhs(t0 + float(tau), y)

    def jac(tau, y):
        return jacobian(t0 + float(tau), y)

    solver = m.factory(fun, 0.0, y0, t_bound - t0, m.safety * rtol, m.safety * np.asarray(atol),
                       jac if m.uses_jacobian else None)
    local = [(lambda tau, y, f=ev.function: f(t0 + tau, y)) for ev in events]
    ts = [0.0]  # stage time tau
    interpolants = []  # makers of the steps' dense outputs (built on first use)
    late = [None]  # the StageIntegration, for the right-hand sides of later dense outputs
    make_dense = _dense_maker(solver, late)
    status, message, fired = COMPLETED, stop_message or "reached the end of the stage", None
    rates_ok = getattr(system, "rates_ok", lambda t, y: True)
    n_steps = tiny_steps = 0
    stiff = (StiffnessDetector(m.stiffness_limit)
             if stiffness_check and m.stiffness_limit and hasattr(solver, "K") else None)
    stiff_from = None  # (t, |lambda|) where a stage found stiff went on: it can finish
    pace = (PaceCheck(known_end - t0, max_steps, m.lu_per_factorisation)
            if pace_check and known_end is not None and m.newton_evidence else None)
    max_res = system.residual(t0, y0)
    y_end = y0.copy()
    while solver.status == "running":
        check_interrupt()
        try:
            step_msg = solver.step()
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            status = FAILED
            message = f"solver error at t = {t0 + solver.t:.6g} s: {numerical_reason(exc)}"
            break
        if solver.status == "failed":
            status = FAILED
            message = f"solver gave up at t = {t0 + solver.t:.6g} s: {solver_reason(step_msg)}"
            break
        t_old, t_new, y_new = solver.t_old, solver.t, solver.y  # stage time
        if not np.all(np.isfinite(y_new)):
            status, message = FAILED, f"non-finite state at t = {t0 + t_new:.6g} s"
            break
        n_steps += 1
        if t_new - t_old <= 1e-13 * abs(t_new):  # steps at the rounding level of t
            tiny_steps += 1
            if tiny_steps >= 20:
                status = FAILED
                message = (f"step size collapsed at t = {t0 + t_new:.6g} s: the equations "
                           "are singular or discontinuous there")
                break
        else:
            tiny_steps = 0
        if t_new <= ts[-1]:  # a step below the resolution of tau: nothing to record
            continue
        maker = make_dense(solver)
        dense = None
        g_new = [ev.function(t0 + t_new, y_new) for ev in events]
        hit = None
        for k, ev in enumerate(events):
            if _crossed(ev.direction, g_prev[k], g_new[k]):
                if dense is None:
                    dense = maker()
                    maker = _built(dense)
                root = _locate(local[k], dense, t_old, t_new, g_new[k], brentq)
                # the earliest wins; within rounding of a tie, the one listed first
                if hit is None or root < hit[0] - 1e-9 * max(abs(root), 1.0):
                    hit = (root, k)
        if hit is not None:
            root, k = hit
            ev = events[k]
            if root > ts[-1]:
                interpolants.append(maker)
                ts.append(root)
                y_end = dense(root)
            # else: the crossing sits at the previous step's end (within root tolerance)
            fired = ev.name
            status = STOPPED if ev.kind == "breakdown" else COMPLETED
            message = ev.message
            max_res = max(max_res, system.residual(t0 + root, y_end))
            break
        interpolants.append(maker)
        ts.append(t_new)
        y_end = y_new.copy()
        if not rates_ok(t0 + t_new, y_new):
            status = STOPPED
            message = (
                f"the held stresses cannot be held at t = {t0 + t_new:.6g} s: no strain rates "
                "satisfy them (the rate equations have no solution there)"
            )
            fired = "stress_target_unsolvable"
            break
        res = system.residual(t0 + t_new, y_new)
        max_res = max(max_res, res)
        if res > residual_limit:
            status = STOPPED
            message = (
                f"stress target lost at t = {t0 + t_new:.6g} s (relative residual {res:.2e}): "
                "the sample cannot hold the prescribed stress"
            )
            fired = "stress_target_lost"
            break
        g_prev = g_new
        estimate = stiff.after_step(solver) if stiff is not None else None
        if estimate is not None:
            h = solver.h_previous
            # at the stability-limited step the stage still needs (t_end - t)/h steps: it
            # stops only where they exceed what its step cap leaves (it would fail there,
            # after minutes); with its end unknown, or within the cap, it goes on, noted
            need = (known_end - t0 - t_new) / h if known_end is not None else None
            if need is None or need <= max_steps - n_steps:
                stiff_from, stiff = (t0 + t_new, estimate / h), None
            else:
                status, fired = FAILED, "stiff"
                stiff_from = (t0 + t_new, estimate / h)
                message = (f"{m.name} found the problem stiff at t = {t0 + t_new:.6g} s: steps "
                           f"of {h:.3g} s held at its stability limit (h|lambda| = "
                           f"{estimate:.3g}, |lambda| ~ {estimate / h:.3g} /s) for "
                           f"{stiff.needed} checks in a row; at that step the stage needs "
                           f"about {need:.3g} more steps, beyond the {max_steps - n_steps} "
                           "its step cap leaves: use odeint, LSODA or Radau (or raise "
                           "solver.max_steps, or solver: {stiffness_check: false})")
                break
        slow = (pace.after_step(t_new, n_steps, solver.njev, solver.nlu) if pace is not None
                else None)
        if slow is not None:
            need, dt_last, dt_fastest, share, per_step = slow
            status, fired = FAILED, "too_slow"
            message = (f"{m.name} made too little headway to finish the stage: its Newton "
                       f"iterations failed at nearly every step (over the last {pace.every} "
                       f"steps it re-evaluated the Jacobian at {100 * share:.0f} % of them and "
                       f"factorised {per_step:.2g} times per step), and at t = {t0 + t_new:.6g}"
                       f" s those steps covered {dt_last:.3g} s (its fastest {pace.every} "
                       f"steps, {dt_fastest:.3g} s); at that pace the remaining "
                       f"{known_end - t0 - t_new:.3g} s need about {need:.3g} steps, more than "
                       f"{pace.factor:g} times the {max_steps - n_steps} its step cap leaves: "
                       "the Jacobian may not match the equations; try another method (or raise "
                       "solver.max_steps, or solver: {pace_check: false})")
            break
        if n_steps >= max_steps:
            status, message = (FAILED, f"step cap of {max_steps} steps reached at "
                               f"t = {t0 + t_new:.6g} s")
            break
    wall = _time.perf_counter() - start
    solution = None
    if interpolants:
        in_stage_time = OdeSolution(ts, _Lazy(interpolants))

        def solution(t):
            return in_stage_time(np.asarray(t, dtype=float) - t0)
    late[0] = StageIntegration(
        status=status,
        message=message,
        event=fired,
        t_start=t0,
        t_end=t_bound if ts[-1] == t_bound - t0 else t0 + ts[-1],
        y_end=np.asarray(y_end, dtype=float),
        solution=solution,
        n_steps=n_steps,
        nfev=int(getattr(solver, "nfev", 0)),
        njev=int(getattr(solver, "njev", 0)),
        nlu=int(getattr(solver, "nlu", 0)),
        wall_time=wall,
        max_residual=float(max_res),
        stats=rate_solve_stats(system),
    )
    if stiff_from is not None:  # the dominant eigenvalue the stiffness test measured [1/s]
        late[0].stats["stiffness_lambda"] = float(stiff_from[1])
        if fired != "stiff":
            late[0].stats["stiffness_note"] = (
                f"{m.name} found the problem stiff from t = {stiff_from[0]:.6g} s (|lambda| ~ "
                f"{stiff_from[1]:.3g} /s): its steps were held at the stability limit; "
                "odeint, LSODA or Radau take far fewer")
    return late[0]
