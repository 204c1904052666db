"""One ``odeint`` call for many samples: a batch integrator of fast-path stages.

A measured building block, NOT used by the sweep. The issue asked whether one
integrator over a batch of samples beats process parallelism for the hypoplastic level.
Measured on the shipped 1000-run Latin-hypercube sweep of the drained triaxial, serially
(``benchmarks/bench_batch_solve.py``, ``docs/bench/batch_solve.txt``, docs/sweep.md):
against one scalar ``odeint`` call per sample (0.35 ms, 106 right-hand sides), the
batch's ODE costs per sample 25x at ``N = 1``, 3-4x at ``N = 10``, 0.9-1.3x at
``N = 100-1000`` over the whole design (the batch steps as its hardest sample, and the
samples that break down on the way need small steps), and 0.44x / 0.15x at ``N = 100`` /
``1000`` over the samples that stay in the domain. But the ODE is only about a sixth of a
run (parsing and building the scene, setting up the stage, collecting and recording the
outputs stay per sample, and the batch adds predicting each first stage), so a whole run
batched costs 1.09x (``N = 100``) to 1.31x (``N = 1000``) the normal one over the design,
0.8-0.92x at best; the sweep solves each run alone. This module and its tests
(``tests/test_batch_solve.py``) stay as the measured study, for scenes whose single solve
needs many more right-hand sides per output than the drained triaxial.

What it integrates
------------------
``N`` stages on the axisymmetric fast path (:mod:`gsh_lab.models.axisymmetric`), each a
reduced state ``y_s = (eps_a, eps_r, u_a, u_r)``, stacked into one ODE system of
``4 N`` states ``z = (y_0, y_1, ...)`` (sample-major) and integrated by ONE
:func:`scipy.integrate.odeint` call (ODEPACK LSODA, stepping in Fortran). The samples are
independent: the Jacobian is block-diagonal with 4 x 4 blocks, passed in banded form
(``ml = mu = 3``, seven bands), so LSODA's stiff steps factor a banded matrix (``O(N)``)
and the exact symbolic Jacobians of the generated code are used
(:meth:`~gsh_lab.models.axisymmetric.StackedRates.jacobians`). Right-hand side and
Jacobian are evaluated for all samples by one vectorised call of the generated closures
(:class:`~gsh_lab.models.axisymmetric.StackedRates`).

A common time
-------------
Each sample integrates over its own stage, ``[t0_s, t_end_s]`` (known in advance, as for
the single-sample grid method). The batch runs on the normalised time
``tau = (t - t0_s) / (t_end_s - t0_s)`` in ``[0, 1]`` with ``dy_s/dtau = T_s f_s(y_s)``,
``T_s = t_end_s - t0_s`` (the fast-path rates do not depend on ``t`` explicitly), so
samples of different durations share one call. Samples are grouped by branch (the sign
of ``v_a - v_r``) and by their output grid in ``tau`` (equal to 1e-12): a linear grid of
``points`` outputs is the same for every duration, so a sweep over densities, stresses
and strain rates is one group. Each sample's states come out at its own output times.

Tolerances
----------
LSODA accepts a step when the weighted RMS norm of the local error estimate over ALL
``4 N`` components is at most 1, ``sqrt(sum e_i^2 / w_i^2 / 4N) <= 1`` with
``w_i = rtol |z_i| + atol``. Run at ``rtol / sqrt(N)`` and ``atol / sqrt(N)`` this means
``sum_i e_i^2 / w_i^2 <= 4`` over all samples together, so for EVERY sample its own
4-component RMS norm is at most 1: each sample meets the test a single-sample solve
would (and the batch's steps are those of its hardest sample, at the same or a tighter
tolerance). The method's ``safety`` factor (:mod:`gsh_lab.solver.methods`) applies on
top, as for a single solve. ``tests/test_batch_solve.py`` measures the per-sample
deviation from tight references in tolerance units.

What the batch cannot do, and gives back
----------------------------------------
The batch does not locate events or hand over between branches. A sample whose state
leaves the closed form's domain in any evaluation (elastic domain, density window, the
assumed branch, a non-finite rate or Jacobian) is *dropped*: from then on its rates are
zero (the other samples are unaffected: the samples are uncoupled) and it is reported
as not solved, with the reason. Every sample's result is then checked by
:func:`complete_on_grid` exactly as :func:`gsh_lab.solver.stage._integrate_on_grid`
checks its own (events crossed between output points, the stress residual, the rates at
the end); a caller would re-run any sample that fails a check, or was dropped, alone on the
normal path, so that the batch never changes what a run reports, except within
tolerance (``benchmarks/bench_batch_solve.py`` does so for its whole-run figures).
"""

from __future__ import annotations

import math
import time as _time
import warnings
from dataclasses import dataclass, field

import numpy as np

from gsh_lab.solver.stage import (
    COMPLETED,
    GridSolution,
    StageIntegration,
    _crossed_on_grid,
    _event_values,
    already_met,
)

#: the name recorded as a batched stage's ``method_used``
BATCH_METHOD = "odeint-batch"
#: normalised output grids equal to this are one group
GRID_DECIMALS = 12

# banded storage of a block-diagonal matrix of 4 x 4 blocks (ml = mu = 3): entry (a, b) of
# block s goes to band row a - b + 3, column 4 s + b (scipy's jac[i - j + mu, j])
_BAND_ROWS = np.array([a - b + 3 for a in range(4) for b in range(4)])
_BAND_COLS = np.array([b for a in range(4) for b in range(4)])


@dataclass
class BatchItem:
    """One sample's stage for the batch: its fast system, reduced start state (4,) and
    output times (``t[0]`` the stage start, ``t[-1]`` its planned end)."""

    system: object  # gsh_lab.models.axisymmetric.AxisymmetricSystem
    y0: np.ndarray
    t: np.ndarray


@dataclass
class BatchStats:
    """What one ``odeint`` call over a batch cost (shared by its samples)."""

    size: int
    nfev: int = 0
    njev: int = 0
    n_steps: int = 0
    wall_time: float = 0.0
    message: str = ""


@dataclass
class BatchResult:
    """One item's answer: states ``Y`` (4, n_t) at its output times, or None with
    ``why`` (the caller then solves it alone)."""

    Y: np.ndarray | None
    why: str
    stats: BatchStats = field(default_factory=lambda: BatchStats(0))


def group_key(item: BatchItem) -> tuple:
    t = np.asarray(item.t, dtype=float)
    tau = (t - t[0]) / (t[-1] - t[0])
    return (item.system.branch, len(t), np.round(tau, GRID_DECIMALS).tobytes())


def integrate_batch(items: list[BatchItem], rtol: float, atol, safety: float = 1.0,
                    max_steps: int = 100_000) -> list[BatchResult]:
    """Integrate every item; one ``odeint`` call per group (see the module docstring).

    ``rtol``/``atol``: the accuracy asked per sample (scalars; ``atol`` may also be a
    length-4 array, per reduced component); ``safety``: the method's factor
    (``integrator tolerance = safety * tolerance``, before the ``1/sqrt(N)`` of the batch).
    ``max_steps``: the step cap of one sample's stage; the batch gets the same cap.
    """
    results: list[BatchResult | None] = [None] * len(items)
    groups: dict[tuple, list[int]] = {}
    for i, item in enumerate(items):
        t = np.asarray(item.t, dtype=float)
        if len(t) < 2 or not t[-1] > t[0]:
            results[i] = BatchResult(None, "no time to integrate over")
            continue
        groups.setdefault(group_key(item), []).append(i)
    for members in groups.values():
        for i, res in zip(members, _integrate_group([items[i] for i in members], rtol, atol,
                                                    safety, max_steps)):
            results[i] = res
    return results  # type: ignore[return-value]


def _integrate_group(items: list[BatchItem], rtol, atol, safety, max_steps) -> list[BatchResult]:
    from scipy.integrate import odeint

    from gsh_lab.models.axisymmetric import StackedRates

    start = _time.perf_counter()
    n = len(items)
    rates = StackedRates([it.system for it in items], items[0].system.branch)
    t0 = np.array([float(it.t[0]) for it in items])
    T = np.array([float(it.t[-1]) - float(it.t[0]) for it in items])  # durations
    tau = (np.asarray(items[0].t, dtype=float) - t0[0]) / T[0]
    tau[0], tau[-1] = 0.0, 1.0
    z0 = np.concatenate([np.asarray(it.y0, dtype=float) for it in items])
    dropped = np.zeros(n, dtype=bool)
    why = [""] * n
    band = np.zeros((7, 4 * n))
    cols = (_BAND_COLS[:, None] + 4 * np.arange(n)[None, :])  # (16, N)
    rows = np.broadcast_to(_BAND_ROWS[:, None], cols.shape)
    nfev = [0]

    def drop(bad, what):
        for s in np.flatnonzero(bad & ~dropped):
            why[s] = what
        dropped[bad] = True

    def fun(z, _tau):
        nfev[0] += 1
        Y = z.reshape(n, 4).T
        F, ok = rates.rates(Y)
        if not ok.all():
            drop(~ok, "left the closed form's domain or branch in the batch (a breakdown or "
                      "a branch hand-over on the way)")
        F *= T
        F[:, dropped] = 0.0
        return F.T.ravel()

    def jac(z, _tau):
        Y = z.reshape(n, 4).T
        J = rates.jacobians(Y) * T
        bad = ~np.isfinite(J).all(axis=0)
        if bad.any():
            drop(bad, "non-finite Jacobian in the batch")
        J[:, dropped] = 0.0
        band[rows, cols] = J
        return band

    sq = math.sqrt(n)
    a = np.asarray(atol, dtype=float)
    atol_b = safety * (np.tile(a, n) if a.ndim else a) / sq
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        Z, info = odeint(fun, z0, tau, Dfun=jac, ml=3, mu=3, rtol=safety * rtol / sq,
                         atol=atol_b, full_output=True,
                         mxstep=max(int(max_steps) // max(len(tau) - 1, 1), 10))
    ok_call = info["message"] == "Integration successful."
    stats = BatchStats(n, nfev=int(info["nfe"][-1]) if ok_call else nfev[0],
                       njev=int(info["nje"][-1]) if ok_call else 0,
                       n_steps=int(info["nst"][-1]) if ok_call else 0,
                       wall_time=_time.perf_counter() - start, message=info["message"].strip())
    if not ok_call:
        return [BatchResult(None, f"odeint-batch stopped: {stats.message}", stats)] * n
    if stats.n_steps > max_steps:
        return [BatchResult(None, f"the step cap of {max_steps} steps was exceeded", stats)] * n
    out = []
    for s in range(n):
        if dropped[s]:
            out.append(BatchResult(None, why[s], stats))
            continue
        Y = np.ascontiguousarray(Z[:, 4 * s:4 * s + 4].T)
        if not np.all(np.isfinite(Y)):
            out.append(BatchResult(None, "non-finite state in the batch", stats))
            continue
        out.append(BatchResult(Y, "", stats))
    return out


def complete_on_grid(system, y0, t0: float, events, residual_limit: float, planned, t, Y,
                     stats: BatchStats, wall_time: float) -> StageIntegration | None:
    """The stage's :class:`~gsh_lab.solver.stage.StageIntegration` from a batch's states
    ``Y`` (4, n_t) at the output times ``t``, after the checks that
    :func:`gsh_lab.solver.stage._integrate_on_grid` makes of its own ``odeint`` result
    (no event holds at the start; none but the planned one crosses between output points
    or is not finite there; the stress target held on the grid; rates exist at the end).
    None if any check fails: the caller then integrates the stage alone, on the normal
    path, which locates the event. ``wall_time``: this sample's share of the batch."""
    t_end, planned_event, planned_message = planned
    y0 = np.asarray(y0, dtype=float)
    for ev in events:
        if ev.name != planned_event and already_met(ev, ev.function(t0, y0)):
            return None
    for ev in events:
        if ev.name == planned_event:
            continue
        g = _event_values(ev, t, Y)
        if not np.all(np.isfinite(g)) or _crossed_on_grid(ev.direction, g):
            return None
    res = system.batch_residual(t, Y)
    max_res = float(np.max(res))
    if not max_res <= residual_limit:
        return None
    if not system.rates_ok(t_end, Y[:, -1]):
        return None
    return StageIntegration(
        status=COMPLETED, message=planned_message, event=planned_event, t_start=float(t[0]),
        t_end=float(t[-1]), y_end=Y[:, -1].copy(), solution=GridSolution(t, Y),
        n_steps=stats.n_steps, nfev=stats.nfev, njev=stats.njev, nlu=0, wall_time=wall_time,
        max_residual=max_res,
        stats={"newton_failures": getattr(system, "newton_failures", 0),
               "newton_iterations": getattr(system, "newton_iterations", 0),
               "method_used": f"{BATCH_METHOD} (one odeint/LSODA call over a batch of "
                              f"{stats.size} samples; nfev, njev and n_steps are the "
                              "batch's, shared)",
               "batch_size": stats.size},
    )
