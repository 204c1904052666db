"""Axisymmetric fast path of the hypoplastic level: closed-form rates, symbolic Jacobian.

When it applies
---------------
A stage on the hypoplastic level (without the ``alpha1_stress_term`` option)
whose axial component ``zz`` is strain-rate driven and whose two radial
components hold the *same* stress target (held or ramped alike, no drift
correction), starting from an axisymmetric state. That is the drained
triaxial test and its stress-ramped variants -- the scene a sweep runs a
thousand times. :func:`reduce_system` decides; every other stage uses the
general :class:`~gsh_lab.models.element.ElementSystem`.

What is different
-----------------
* The state is reduced to ``y = (eps_a, eps_r, u_a, u_r)`` (tension-positive);
  :meth:`AxisymmetricSystem.expand` restores the six components
  ``(eps_xx, eps_yy, eps_zz, u_xx, u_yy, u_zz)`` of the general path.
* With ``delta = v_a - v_r`` and ``s = sign(delta)`` the shear rate
  ``v_s = sqrt(2/3) s delta`` is linear, so the held radial stress rate is an
  affine equation in ``delta`` [2c-7, 2c-8, 2c-2]: the unknown rate is
  explicit (no Newton iteration). The branch ``s`` is the one whose solution
  has the assumed sign; if neither has (or the state is outside the density
  window or the elastic domain), that evaluation is delegated to the general
  system, so such states behave exactly as on the general path (e.g. "no
  strain rates satisfy the held stresses").
* Right-hand side, Jacobian and control determinant are straight-line code
  generated with sympy by ``tools/generate_axisymmetric.py`` into
  :mod:`gsh_lab.models._axisymmetric_generated`: the Jacobian is exact
  (symbolic), not a complex-step derivative.

Control determinant
-------------------
At an axisymmetric state ``d sdot_xx/d v_xx = d sdot_yy/d v_yy`` and
``d sdot_xx/d v_yy = d sdot_yy/d v_xx``, so the general 2 x 2 determinant
factorises into the symmetric mode ``-P1`` (``P1 = d sdot_r/d delta``) and the
antisymmetric mode ``diag (1 - alpha) = -2 (1 - alpha)^2 A sqrt(Delta)``,
which never vanishes. The product is what the general path reports.

The same equations, the same events and the same outputs as the general path:
``tests/test_axisymmetric.py`` compares right-hand side, Jacobian (against
central differences and the complex-step one of the general path), control
determinant and whole stage results.
"""

from __future__ import annotations

import math

import numpy as np

from gsh_lab.models._axisymmetric_generated import build
from gsh_lab.models.element import STRAIN_RATE, STRESS, ElementSystem
from gsh_lab.solver.stage import GRID_FAILED_SOLVES

#: relative asymmetry of the state above which the fast path is not used
SYMMETRY_TOLERANCE = 1e-10

_NAN4 = [math.nan] * 4
_SQRT15 = math.sqrt(1.5)


def reduce_system(system: ElementSystem, y) -> AxisymmetricSystem | None:
    """The fast system equivalent to ``system`` at state ``y``, or None if it does not apply."""
    from gsh_lab.models.hypoplastic import HypoplasticKernel

    k = system.kernel
    if type(k) is not HypoplasticKernel or k.alpha1_term or system.kappa != 0.0:
        return None
    dx, dy, dz = system.drives
    if dz.kind != STRAIN_RATE or dx.kind != STRESS or dy.kind != STRESS:
        return None
    if dx.weights is not None or dy.weights is not None:
        return None
    if dx.rate != dy.rate or dx.target != dy.target:
        return None
    if not is_axisymmetric(y):
        return None
    return AxisymmetricSystem(system)


def is_axisymmetric(y) -> bool:
    """Are the radial components of the state ``y`` (six or more) equal, to
    :data:`SYMMETRY_TOLERANCE` of its largest strain?"""
    y = [float(a) for a in y[:6]]
    tol = SYMMETRY_TOLERANCE * (max(abs(a) for a in y) or 1.0)
    return abs(y[0] - y[1]) <= tol and abs(y[3] - y[4]) <= tol


class AxisymmetricSystem:
    """Reduced right-hand side, Jacobian and diagnostics (same contract as ElementSystem)."""

    jacobian_kind = "symbolic (generated with sympy), axisymmetric closed-form rates"

    def __init__(self, general: ElementSystem):
        k = general.kernel
        self.general = general
        self.kernel = k
        self.Ta2 = general.Ta2
        self.t_start = general.t_start
        self.S = general.S
        drive = general.drives[0]
        self.radial_target = drive.target
        self.radial_rate = drive.rate  # compression-positive stress rate [Pa/s]
        v_a = -general.drives[2].rate  # tension-positive axial strain rate
        consts = (k.x0, k.B0, k.xb, k.nB, k.inv_BA, k.ab0, k.a_alpha, k.a10, k.a_alpha1, k.lf0,
                  k.k_lf, k.inv_ratio, v_a, self.radial_rate)
        cache = k.__dict__.setdefault("_axisymmetric_functions", {})  # per kernel (sample)
        if consts not in cache:
            cache[consts] = (build(*consts), build(*consts, _exp=np.exp, _sqrt=np.sqrt))
        f, fb = cache[consts]
        self._rhs = {-1: f["rhs_neg"], 1: f["rhs_pos"]}
        self._jac = {-1: f["jac_neg"], 1: f["jac_pos"]}
        self._det = {-1: f["det_neg"], 1: f["det_pos"]}
        self._stress = f["stress"]
        self._batch = fb
        self._stress_cache = [None, None]
        self._breakdown_last = None
        self.branch = 1 if v_a > 0.0 else -1  # axial compression: v_a - v_r < 0
        self.x0, self.xb, self.conv = k.x0, k.xb, k.convexity
        self.x_lp = (9.0 * k.xb + 11.0) / 20.0  # rho_lp / rho_cp, as in principal.common_events
        self.ab0, self.a_alpha = k.ab0, k.a_alpha
        self.grid_calls = 0  # right-hand sides evaluated by a grid method (rhs_grid)
        self._grid_failed = 0  # failed rate solves in a row on rhs_grid's general path
        self.converged = True

    #: rhs_grid gives up on failed rate solves itself (``_integrate_on_grid`` need not wrap
    #: it): only its delegations to the general system can fail
    grid_guards_failed_solves = True

    @property
    def newton_failures(self) -> int:
        """Newton's method runs only on the states delegated to the general system."""
        return self.general.newton_failures

    @property
    def newton_iterations(self) -> int:
        return self.general.newton_iterations

    @property
    def newton_fallbacks(self) -> int:
        return self.general.newton_fallbacks

    # -- state mapping ---------------------------------------------------
    @staticmethod
    def reduce(y6) -> np.ndarray:
        y6 = np.asarray(y6, dtype=float)
        return np.array([y6[2], 0.5 * (y6[0] + y6[1]), y6[5], 0.5 * (y6[3] + y6[4])])

    @staticmethod
    def expand(y4):
        """Reduced states (4,) or (4, n) -> the general path's six components."""
        y4 = np.asarray(y4, dtype=float)
        return y4[[1, 1, 0, 3, 3, 2]]

    # -- rates -----------------------------------------------------------
    # Outside the density window or the elastic domain the generated code raises
    # (math.sqrt of a negative Delta) or turns complex (a negative base to a real power,
    # which then fails the sign comparison): both mean "no valid rates here".
    _INVALID = (ZeroDivisionError, OverflowError, ValueError, TypeError)

    def _solve(self, y):
        """``(ydot, delta, branch)`` or None if no branch is consistent (or outside)."""
        ea, er, ua, ur = y
        s = self.branch
        try:
            f, delta = self._rhs[s](ea, er, ua, ur)
            if s * delta >= 0.0:
                return f, delta, s
            f, delta = self._rhs[-s](ea, er, ua, ur)
            if -s * delta >= 0.0:
                return f, delta, -s
        except self._INVALID:
            pass
        return None

    def rhs(self, t, y):
        """``dy/dt`` of the reduced state (NaN where no rate holds the radial stress)."""
        return np.array(self.rhs_list(t, y))

    def rhs_list(self, t, y):
        """As :meth:`rhs`, returning a list (for ``odeint``, which converts it itself)."""
        y = y.tolist() if isinstance(y, np.ndarray) else list(y)
        sol = self._solve(y)
        if sol is None:  # no closed-form rate: the general path decides (Newton, floors)
            d = self.general.rhs(t, self.expand(y))
            return [d[2], 0.5 * (d[0] + d[1]), d[5], 0.5 * (d[3] + d[4])]
        self.branch = sol[2]
        return sol[0]

    def rhs_grid(self, t, y):
        """:meth:`rhs_list` for a grid method, NaN outside the physical domain (Delta <= 0,
        beyond the yield surface, density outside (rho_lp, rho_cp)): a grid method that
        integrated past a breakdown would otherwise carry on through meaningless states
        until the end of its grid; with NaN it gives up at once and the stage driver
        re-integrates with the stepping loop, which locates the breakdown."""
        self.grid_calls += 1
        if self._grid_failed > GRID_FAILED_SOLVES:  # given up: NaN for the rest of the call
            return _NAN4
        ea, er, ua, ur = y.tolist()
        D = -(ua + 2.0 * ur)
        x = self.x0 * math.exp(-(ea + 2.0 * er))
        if (D <= 0.0 or D * self.conv < _SQRT15 * abs(0.6666666666666666 * (ua - ur))
                or not self.x_lp < x < 1.0):
            return _NAN4
        s = self.branch
        try:  # the common case inline: the current branch is consistent
            f, delta = self._rhs[s](ea, er, ua, ur)
            if s * delta >= 0.0:
                if self._grid_failed:
                    self._grid_failed = 0
                return f
        except self._INVALID:
            pass
        # the other branch, or the general system: after GRID_FAILED_SOLVES failed rate
        # solves in a row, NaN from then on (odeint gives up, and the stepping loop stops the
        # stage with its reason), as stage._integrate_on_grid does for the other systems
        before = self.general.newton_failures
        out = self.rhs_list(t, y)
        self._grid_failed = self._grid_failed + 1 if self.general.newton_failures > before else 0
        return out

    def jacobian(self, t, y):
        """Exact (symbolic) Jacobian of :meth:`rhs` on the current branch."""
        return np.array(self.jacobian_list(t, y))

    def jacobian_list(self, t, y):
        y = y.tolist() if isinstance(y, np.ndarray) else list(y)
        try:
            return self._jac[self.branch](*y)
        except self._INVALID:
            return [_NAN4] * 4

    def strain_rates(self, y):
        """Principal strain rates (tension-positive, xx, yy, zz) at the reduced state."""
        sol = self._solve(list(map(float, y)))
        if sol is None:
            return None
        v_a = sol[0][0]
        return [v_a - sol[1], v_a - sol[1], v_a]

    def at6(self, t, y6):
        """The general system's ``at`` (:meth:`gsh_lab.models.element.ElementSystem.at`) at
        the full state ``y6`` from the closed forms: ``(None, v, True, det, sigma)``, or None
        where no branch is consistent (the general system decides)."""
        y4 = [y6[2], 0.5 * (y6[0] + y6[1]), y6[5], 0.5 * (y6[3] + y6[4])]
        sol = self._solve(y4)
        if sol is None:
            return None
        v_a, v_r = sol[0][0], sol[0][0] - sol[1]
        sa, sr = self._stress(*y4)
        return None, [v_r, v_r, v_a], True, self._det[sol[2]](*y4), [sr, sr, sa]

    def rates_ok(self, t, y) -> bool:
        if self._solve(list(map(float, y))) is not None:
            return True
        return self.general.rates_ok(t, self.expand(y))

    # -- diagnostics -----------------------------------------------------
    def target(self, t):
        return self.radial_target + self.radial_rate * (t - self.t_start)

    def residual(self, t, y):
        """Relative deviation of the radial stress from its target (as ElementSystem's)."""
        sa, sr = self._stress(*map(float, y))
        tgt = self.target(t)
        return abs(sr - tgt) / max(abs(tgt), abs(sa), abs(sr), 1.0)

    def control_determinant(self, t, y):
        sol = self._solve(list(map(float, y)))
        s = self.branch if sol is None else sol[2]
        return self._det[s](*map(float, y))

    # -- vectorised versions over a grid of states (4, n), for grid-stepping methods --
    def batch_residual(self, t, Y):
        sa, sr = self._batch_stress(Y)
        tgt = self.target(np.asarray(t))
        return np.abs(sr - tgt) / np.maximum(np.maximum(np.abs(tgt), np.abs(sa)),
                                             np.maximum(np.abs(sr), 1.0))

    def batch_control_determinant(self, t, Y):
        """Control determinant on the consistent branch of each state (NaN if none)."""
        return self._batch_eval(Y)[2]

    def _batch_eval(self, Y):
        """``(stress, delta, det)`` at states ``Y`` (4, n): the stresses, and on each state's
        consistent branch ``delta = v_a - v_r`` and the control determinant (NaN where no
        branch is consistent); kept for the next call with equal states (the grid's events
        and the outputs on the same grid)."""
        cache = self._stress_cache
        if cache[0] is not None and (cache[0] is Y or (cache[0].shape == Y.shape
                                                      and np.array_equal(cache[0], Y))):
            return cache[1]
        b = self._batch
        with np.errstate(all="ignore"):
            sa, sr, delta, det = b["stress_delta_det_neg"](*Y)
            stress = (sa, sr)
            ea, er, ua, ur = Y
            x = self.x0 * np.exp(-(ea + 2.0 * er))
            basics = {"x": x, "r": 1.0 - x, "D": -(ua + 2.0 * ur),
                      "u_s": np.sqrt(1.5) * np.abs((2.0 / 3.0) * (ua - ur))}
            basics["alpha"] = self.ab0 * np.maximum(basics["r"], 1e-300) ** self.a_alpha
            delta, det = np.array(delta, dtype=float), np.array(det, dtype=float)
            pos = ~(delta <= 0.0)
            if pos.any():
                d_pos, det_pos = b["delta_det_pos"](*Y[:, pos])
                ok = d_pos >= 0.0
                delta[pos] = np.where(ok, d_pos, np.nan)
                det[pos] = np.where(ok, det_pos, np.nan)
        cache[:] = [np.array(Y, dtype=float), (stress, delta, det, basics)]
        return cache[1]

    def _batch_stress(self, Y):
        return self._batch_eval(Y)[0]

    def batch_rates(self, Y):
        """Tension-positive ``(v_r, v_a)`` at states (4, n) on each state's consistent branch."""
        delta = self._batch_eval(Y)[1]
        v_a = -self.general.drives[2].rate
        return v_a - delta, np.full_like(delta, v_a)

    #: the names :meth:`batch_breakdown` gives
    BREAKDOWN_NAMES = frozenset({"alpha_reached_1", "density_below_rho_lp", "density_at_rho_cp",
                                 "Delta_vanished", "tension", "yield_surface"})

    def breakdown_values(self, y) -> dict[str, float]:
        """:meth:`batch_breakdown` at one reduced state (floats; kept for the next call at the
        same state: the stage's events are evaluated one after the other)."""
        last = self._breakdown_last
        if last is not None and last[2] is y:  # the same state object (the stage's events)
            return last[1]
        key = tuple(float(a) for a in y)
        if last is not None and last[0] == key:
            return last[1]
        ea, er, ua, ur = key
        x = self.x0 * math.exp(-(ea + 2.0 * er))
        r = max(1.0 - x, 1e-300)
        D = -(ua + 2.0 * ur)
        try:
            sa, sr = self._stress(ea, er, ua, ur)
            tension = min(sa, sr)
        except (ValueError, ZeroDivisionError, OverflowError, TypeError):
            tension = min(self.general.kernel.stress(self.general.kernel.prepare(
                list(self.expand(key)))))  # outside the closed form's domain: the floors
        out = {
            "alpha_reached_1": 1.0 - self.ab0 * r**self.a_alpha,
            "density_below_rho_lp": x / self.x_lp - 1.0,
            "density_at_rho_cp": 1.0 - x,
            "Delta_vanished": D,
            "tension": float(tension.real) if isinstance(tension, complex) else tension,
            "yield_surface": D * self.conv - _SQRT15 * abs(0.6666666666666666 * (ua - ur)),
        }
        self._breakdown_last = (key, out, y)
        return out

    def batch_breakdown(self, Y) -> dict[str, np.ndarray]:
        """The hypoplastic level's breakdown functions (same names and values) on states (4, n)."""
        (sa, sr), _, _, basics = self._batch_eval(Y)
        x, D, us = basics["x"], basics["D"], basics["u_s"]
        with np.errstate(all="ignore"):
            x_lp = (9.0 * self.xb + 11.0) / 20.0
            return {
                "alpha_reached_1": 1.0 - basics["alpha"],
                "density_below_rho_lp": x / x_lp - 1.0,
                "density_at_rho_cp": 1.0 - x,
                "Delta_vanished": D,
                "tension": np.minimum(sa, sr),
                "yield_surface": D * self.conv - us,
            }

    def collect_batch(self, params, t, Y6) -> dict[str, np.ndarray]:
        """Every output of :func:`gsh_lab.lab._collect` at states (6, n), vectorised
        (compression-positive, SI; ``tests/test_axisymmetric.py`` checks it against the
        general path point by point)."""
        t = np.asarray(t, dtype=float)
        Y = np.array([Y6[2], 0.5 * (Y6[0] + Y6[1]), Y6[5], 0.5 * (Y6[3] + Y6[4])])
        ea, er, ua, ur = Y
        k = self.kernel
        (sa, sr), delta, _, basics = self._batch_eval(Y)  # the grid's events computed them
        v_a = np.full_like(delta, -self.general.drives[2].rate)
        v_r = v_a - delta
        x, r, D, u_s = basics["x"], basics["r"], basics["D"], basics["u_s"]
        with np.errstate(all="ignore"):
            vs = np.sqrt(2.0 / 3.0) * np.abs(delta)
            p = (sa + 2.0 * sr) / 3.0
            q = sa - sr
            e_a, e_r = 0.0 - ea, 0.0 - er  # compression-positive (no negative zeros)
            out = {
                "time": t,
                "eps_xx": e_r, "eps_yy": e_r.copy(), "eps_zz": e_a,
                "eps_a": e_a.copy(), "eps_r": e_r.copy(), "eps_v": e_a + 2.0 * e_r,
                "eps_q": 2.0 / 3.0 * (e_a - e_r), "eps_a_engineering": -np.expm1(-e_a),
                "sigma_xx": sr, "sigma_yy": sr.copy(), "sigma_zz": sa, "sigma_a": sa.copy(),
                "sigma_r": sr.copy(), "p": p, "q": q,
                "sigma_s": np.sqrt(2.0 * (sr - p) ** 2 + (sa - p) ** 2),
                "stress_ratio": q / p, "q_over_sigma_r": q / sr,
                "void_ratio": params.void_ratio(x),
                "eps_device": e_a.copy(),  # no spring on this path: the device is the sample
                "T_g": r**k.k_f * vs,
                "alpha": basics["alpha"].copy(),
                "density_ratio": x,
                "Delta": D,
                "u_s": u_s,
                "convexity_margin": 1.0 - u_s / (D * k.convexity),
            }

        tensors = np.zeros((4, len(t), 3, 3))  # (n, 3, 3) each, a on xx, yy and b on zz
        for m, a, b in zip(tensors, (e_r, sr, 0.0 - ur, 0.0 - v_r), (e_a, sa, 0.0 - ua, 0.0 - v_a)):
            m[:, 0, 0] = m[:, 1, 1] = a
            m[:, 2, 2] = b
        out["strain"], out["stress"], out["elastic_strain"], out["strain_rate"] = tensors
        return out


# -- many samples at once (the batch integrator, gsh_lab.solver.batch) --------------------

def batch_constants(system: AxisymmetricSystem) -> tuple[float, ...]:
    """The constants of one sample and stage, in the order ``build`` takes them (those
    :class:`AxisymmetricSystem` builds its closures from)."""
    k = system.kernel
    return (k.x0, k.B0, k.xb, k.nB, k.inv_BA, k.ab0, k.a_alpha, k.a10, k.a_alpha1, k.lf0,
            k.k_lf, k.inv_ratio, -system.general.drives[2].rate, system.radial_rate)


class StackedRates:
    """Right-hand sides and Jacobians of ``N`` fast-path samples at once, on one branch.

    The generated closures take arrays: built with every constant an array over the
    samples (:func:`batch_constants`), one call evaluates all ``N`` samples' rates at
    states ``Y`` (4, N), elementwise -- the same arithmetic as :meth:`AxisymmetricSystem.rhs`
    per sample, to rounding. ``branch`` is the sign of ``delta = v_a - v_r`` assumed for
    every sample (that of the axial rate: -1 in axial compression).
    """

    def __init__(self, systems: list[AxisymmetricSystem], branch: int):
        consts = np.array([batch_constants(s) for s in systems], dtype=float).T  # (14, N)
        fb = build(*consts, _exp=np.exp, _sqrt=np.sqrt)
        key = "pos" if branch > 0 else "neg"
        self._rhs, self._jac = fb[f"rhs_{key}"], fb[f"jac_{key}"]
        self.branch = branch
        self.n = len(systems)
        self.x0 = consts[0]
        self.conv = np.array([s.conv for s in systems], dtype=float)
        self.x_lp = np.array([s.x_lp for s in systems], dtype=float)
        self._J = np.empty((16, self.n))

    def rates(self, Y) -> tuple[np.ndarray, np.ndarray]:
        """``(F, ok)``: ``dy/dt`` (4, N) at states ``Y`` (4, N), and per sample whether the
        closed form holds there on this branch: inside the elastic domain and the density
        window (the tests of :meth:`AxisymmetricSystem.rhs_grid`), the solved ``delta`` of
        the assumed sign, every rate finite. Where ``ok`` is False, ``F`` is meaningless
        (the single-sample path would hand over to the other branch or the general path)."""
        ea, er, ua, ur = Y
        with np.errstate(all="ignore"):
            D = -(ua + 2.0 * ur)
            x = self.x0 * np.exp(-(ea + 2.0 * er))
            ok = ((D > 0.0) & (D * self.conv >= _SQRT15 * np.abs(0.6666666666666666 * (ua - ur)))
                  & (self.x_lp < x) & (x < 1.0))
            f, delta = self._rhs(ea, er, ua, ur)
            F = np.empty((4, self.n))
            for i in range(4):
                F[i] = f[i]
            ok &= (self.branch * delta >= 0.0) & np.isfinite(F).all(axis=0)
        return F, ok

    def jacobians(self, Y) -> np.ndarray:
        """The exact Jacobians ``d(dy/dt)/dy`` (16, N) at states ``Y`` (4, N), row-major
        per sample (entry ``4 i + j`` is ``d f_i / d y_j``)."""
        J = self._J
        with np.errstate(all="ignore"):
            rows = self._jac(*Y)
            for i in range(4):
                for j in range(4):
                    J[4 * i + j] = rows[i][j]
        return J
