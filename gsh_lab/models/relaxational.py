"""Relaxational model level: the granular temperature ``T_g`` is a state
(the note's Sec. 6.2; the paper's [Tg1, Tg2] and Sec. 3.4, 3.5).

Equations (tension-positive strain rates ``v_i``, principal axes fixed)
-----------------------------------------------------------------------
* [2c-7]  ``dDelta/dt = -(1-alpha) v_ll + alpha1 u*_ij v*_ij - lambda1 T_g Delta``
* [2c-8]  ``du*_ij/dt = (1-alpha) v*_ij - lambda T_g u*_ij``
* [Tg2]   ``dT_g/dt = -R_T (T_g^2 - T_c^2 - T_a^2)``, with
  ``T_c^2 = (eta1 v_s^2 + zeta1 v_ll^2)/(gamma1 h^2)`` and ``R_T = gamma1 h^2/(b rho)``;
  multiplied out (no division by ``h``), this is
  ``dT_g/dt = -R_T0 r^-(a5 + a_b) (rho_cp/rho) [T_g^2 + g T_g - T_a^2 (1 + g/T_g)
  - f0^2 r^(a5 - a4) (v_s^2 + (zeta1/eta1) v_ll^2)]``, ``g = gamma0/gamma1``.
* [2c-3]  ``alpha = alpha_bar T_g/(T_alpha + T_g)``, ``alpha1 = alpha1_bar T_g/(T_alpha + T_g)``
* [DD]    ``lambda = lambda0 r^a3`` with ``lambda0 = (lambda0 f0)/f0``;
  ``lambda1 = lambda/(lambda/lambda1)``
* stress as on the hypoplastic level, ``sigma_ij = (1 - alpha(T_g)) pi_ij``
  [- alpha1 u*_ij P_Delta]; no kinetic pressure and no viscous stress (those
  are the dense-flow level).

``T_g`` is measured in units of ``f0`` times 1/s (so ``T_c = f0 |v_s|`` in the
hypoplastic limit with ``a4 = a5``). The parameters the paper's sets lack live
in each set's ``illustrative`` block (``f0, R_T0, a_b, gamma0_over_gamma1,
T_alpha, zeta1_over_eta1``).

Stiff by nature: ``R_T T_g`` is about 1e3 /s where ``lambda T_g`` is about 1e-2 /s.

The ambient source ``R_T T_a^2 = R_T0 (...) T_a^2 (1 + g/T_g)`` diverges as
``T_g -> 0`` (a sample at rest under tapping: ``T_g`` rises like ``sqrt(t)``);
it is evaluated at ``max(T_g, 1e-3 T_a)``, which changes only the first
microseconds of such a start.

Preparations: ``consolidated`` -- the sample holds ``sigma0 = (1 - alpha(T_g0)) pi(u0)``
with the sample's ``T_g0`` (default 0); ``at_rest`` -- ``T_g0 = 0``, ``sigma0 = pi(u0)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from gsh_lab.errors import InputError
from gsh_lab.models.base import BreakdownEvent, ModelLevel
from gsh_lab.models.principal import (
    ALPHA1_OPTION,
    ELEMENT_PARAMETERS,
    ElementKernel,
    common_events,
    consolidated_state,
    density_and_stiffness,
    deviator,
    elastic_strain,
    generated_partials,
    linear_rate_matrix,
    stress_terms,
)

_T_FLOOR = 1e-300  # T_g enters divisions (h^2 = 1 + g/T_g) only through this floor
_T_REG = 1e-3  # the ambient source R_T T_a^2 ~ 1/T_g is evaluated at T_g >= _T_REG T_a


class RelaxationalKernel(ElementKernel):
    """Hot-path evaluation of the relaxational equations for one sample."""

    def __init__(self, level: RelaxationalLevel, x0: float):
        super().__init__(level, x0)
        p = level.params.values
        f0 = p["f0"]
        self.L0 = p["lambda0_sqrt_eta10_over_gamma10"] / f0  # lambda0 [1/s per unit T_g]
        self.k_l = p["a_lambda"]
        self.F0 = f0 * f0  # f0^2 [s^2]
        self.k_f2 = p["a_gamma"] - p["a_eta"]
        self.RT0 = p["R_T0"]
        self.k_R = -(p["a_gamma"] + p["a_b"])
        self.g01 = p["gamma0_over_gamma1"]
        self.Talpha = p["T_alpha"]
        self.z = p["zeta1_over_eta1"]

    def absolute_tolerances(self, atol: float):
        """``atol`` on the strains and elastic strains; on ``T_g`` (state component 6)
        ``atol T_ref / 1e-3`` (at most ``atol``), ``T_ref = min(T_alpha, gamma0/gamma1)``
        of the positive ones.

        The default ``atol = 1e-3 rtol`` asks the elastic strains (of order 1e-3) for about
        ``rtol`` relative accuracy; ``T_g`` is asked the same down to ``T_ref``, the
        temperature below which ``alpha`` desaturates [2c-3] and the ``gamma0`` term takes
        over [Tg2]. ``T_g`` spans many decades in one stage (creep: ``T_g = T0/(1 + r_T T0
        t)`` [3b-10] falls from ``f v_s`` towards ``T_ref``, 1e-10 and less with the shipped
        illustrative values), and the creep rate and ``alpha(T_g)`` are proportional to it.
        An absolute tolerance of the strains' size left such a ``T_g`` unresolved: at
        ``rtol 1e-8`` the creep strain of ``lab_programme``'s hold was 4.7e-4 off in
        relative terms (6e-9 with this tolerance), and at ``rtol 1e-4`` Radau lost its held
        stress 700 s into the hold, with ``T_g ~ 1e-9`` below ``atol = 1e-7``.
        """
        scales = [v for v in (self.Talpha, self.g01) if v > 0.0]
        t_ref = min(scales, default=1e-3)
        return [float(atol)] * 6 + [atol * min(1.0, t_ref / 1e-3)]

    def prepare(self, y, Ta2=0.0):
        x, r, B, dlnB, A = density_and_stiffness(
            self.x0, y[0] + y[1] + y[2], self.xb, self.nB, self.B0, self.inv_BA
        )
        D, d1, d2, d3, us2 = elastic_strain(y[3], y[4], y[5])
        T = y[6]
        Tf = T if T.real > _T_FLOOR else _T_FLOOR
        if self.Talpha:
            sat = Tf / (self.Talpha + Tf)  # [2c-3]
            dsat = self.Talpha / (self.Talpha + Tf) ** 2
        else:  # T_alpha = 0: alpha saturated at any T_g > 0
            sat, dsat = 1.0, 0.0
        ab = self.ab0 * r**self.a_alpha
        a1b = self.a10 * r**self.a_alpha1
        alpha, alpha1 = ab * sat, a1b * sat
        dalpha_dx = -self.a_alpha * ab / r * sat
        dalpha1_dx = -self.a_alpha1 * a1b / r * sat
        sigma, cD, wt, diag, cx, Aq, PD, phi = stress_terms(
            B, A, D, d1, d2, d3, us2, 1.0 - alpha, alpha1, dalpha_dx, dalpha1_dx, dlnB,
            self.alpha1_term,
        )
        dalpha_dT = ab * dsat
        cT = [-dalpha_dT * phi[0], -dalpha_dT * phi[1], -dalpha_dT * phi[2]]
        if self.alpha1_term:
            g = a1b * dsat * PD
            cT = [cT[0] - g * d1, cT[1] - g * d2, cT[2] - g * d3]
        lam = self.L0 * r**self.k_l
        Rr = self.RT0 * r**self.k_R / x  # R_T / h^2
        RrF = Rr * self.F0 * r**self.k_f2  # R_T f^2 (the T_c^2 source coefficient)
        h2T2 = T * T + self.g01 * T  # h^2 T_g^2 = T_g^2 + (gamma0/gamma1) T_g
        Tdot0 = -Rr * h2T2
        if Ta2:
            # + R_T T_a^2 = Rr T_a^2 (1 + g/T_g): the source diverges like 1/T_g as T_g -> 0
            # (T_g then rises like sqrt(t)); regularized below T_g = T_REG T_a
            Treg = _T_REG * Ta2**0.5
            Tdot0 += Rr * Ta2 * (1.0 + self.g01 / (Tf if Tf.real > Treg else Treg))
        return (
            x, r, 1.0 - alpha, alpha, alpha1, lam * T, lam * T * self.inv_ratio, D, d1, d2, d3,
            us2, Aq, sigma, cD, wt, diag, cx, cT, Tdot0, RrF, T,
        )

    def stress(self, c):
        return c[13]

    def evaluate(self, c, v, need_J=True):
        x, _r, oma, _alpha, alpha1, lamT, lam1T, D, d1, d2, d3, _us2, Aq = c[:13]
        cD, wt, diag, cx, cT, Tdot0, RrF = c[14], c[15], c[16], c[17], c[18], c[19], c[20]
        v1, v2, v3 = v[0], v[1], v[2]
        vll, w1, w2, w3, vs = deviator(v1, v2, v3)
        z = self.z
        Ddot = -oma * vll + alpha1 * (d1 * w1 + d2 * w2 + d3 * w3) - lam1T * D  # [2c-7]
        dd1, dd2, dd3 = oma * w1 - lamT * d1, oma * w2 - lamT * d2, oma * w3 - lamT * d3  # [2c-8]
        xdot = -x * vll
        Tdot = Tdot0 + RrF * (vs * vs + z * vll * vll)  # [Tg2]
        D3 = Ddot / 3.0
        ydot = [v1, v2, v3, dd1 - D3, dd2 - D3, dd3 - D3, Tdot]
        S = Aq * (d1 * dd1 + d2 * dd2 + d3 * dd3)
        sdot = [
            cD[0] * Ddot + wt[0] * S + diag * dd1 + cx[0] * xdot + cT[0] * Tdot,
            cD[1] * Ddot + wt[1] * S + diag * dd2 + cx[1] * xdot + cT[1] * Tdot,
            cD[2] * Ddot + wt[2] * S + diag * dd3 + cx[2] * xdot + cT[2] * Tdot,
        ]
        if not need_J:
            return ydot, sdot, None
        a = (-oma + alpha1 * d1, -oma + alpha1 * d2, -oma + alpha1 * d3)  # dDdot/dv_j
        b = (Aq * oma * d1, Aq * oma * d2, Aq * oma * d3)  # dS/dv_j
        zv = z * vll
        e = (2.0 * RrF * (w1 + zv), 2.0 * RrF * (w2 + zv), 2.0 * RrF * (w3 + zv))  # dTdot/dv_j
        base = -diag * oma / 3.0
        J = []
        for i in range(3):
            ci, wi, ti, ei = cD[i], wt[i], cT[i], base - cx[i] * x
            row = [ci * a[j] + wi * b[j] + ti * e[j] + ei for j in range(3)]
            row[i] += diag * oma
            J.append(row)
        return ydot, sdot, J

    RATE_STRUCTURE = "theta"
    RATES_STEM = "relaxational"

    def rate_structure(self, c):
        """``sdot = s0 + L v + N theta``, ``theta = v_s^2 + (zeta1/eta1) v_ll^2``: [2c-7, 2c-8]
        are linear in ``v`` at a given ``T_g``; ``v`` enters beyond that only through the
        ``T_c^2`` source of [Tg2] times ``d sigma/d T_g`` (``N = 0`` where ``alpha`` does not
        depend on ``T_g``, ``T_alpha = 0``)."""
        lamT, lam1T, D, d, us2, Aq = c[5], c[6], c[7], (c[8], c[9], c[10]), c[11], c[12]
        cD, wt, diag, cT, Tdot0, RrF = c[14], c[15], c[16], c[18], c[19], c[20]
        L = linear_rate_matrix(c)
        D0, S0 = -lam1T * D, -Aq * lamT * us2
        s0 = [cD[i] * D0 + wt[i] * S0 - diag * lamT * d[i] + cT[i] * Tdot0 for i in range(3)]
        return s0, L, [cT[0] * RrF, cT[1] * RrF, cT[2] * RrF]

    #: name stem of this level's functions in :mod:`gsh_lab.models._element_generated`
    GENERATED = "relaxational"

    def generated_constants(self, Ta2):
        out = super().generated_constants(Ta2)
        out.update({k: getattr(self, k) for k in (
            "L0", "k_l", "F0", "k_f2", "RT0", "k_R", "g01", "Talpha", "z")})
        out.update(Ta2=Ta2, Treg=_T_REG * Ta2**0.5)
        return out

    def partials_function(self, Ta2=0.0):
        """Generated partials at fixed ``v``: the variant of ``alpha1_stress_term``,
        ``T_alpha = 0`` or not, and of the ambient source (off at ``T_a = 0``; analytic
        above the regularization ``T_g > 1e-3 T_a``, constant in ``T_g`` below it)."""
        fns = generated_partials(self, Ta2)
        stem = f"{self.GENERATED}_a{int(self.alpha1_term)}_t{int(bool(self.Talpha))}_"
        if not Ta2:
            f = fns[stem + "none"]
            return lambda y, v: f(*y[:7], v[0], v[1], v[2])
        fa, fr, Treg = fns[stem + "analytic"], fns[stem + "regularized"], _T_REG * Ta2**0.5
        return lambda y, v: (fa if y[6] > Treg else fr)(*y[:7], v[0], v[1], v[2])

    def in_generated_domain(self, y, Ta2=0.0):
        """As on every level, and ``T_g`` above its floor where the floor enters (``alpha(T_g)``
        with ``T_alpha > 0``, the ambient source): with ``T_alpha = 0`` and ``T_a = 0`` the
        equations are polynomial in ``T_g`` and hold for the slightly negative ``T_g`` an
        integrator may leave behind."""
        T_ok = y[6] > _T_FLOOR or not (self.Talpha or Ta2)
        return T_ok and super().in_generated_domain(y, Ta2)

    def observe(self, c, v):
        x, alpha, D, us2, T = c[0], c[3], c[7], c[11], c[21]
        u_s = us2**0.5
        return {
            "T_g": T if T > 0.0 else 0.0,  # the integrator may leave it a few atol below 0
            "alpha": alpha,
            "density_ratio": x,
            "Delta": D,
            "u_s": u_s,
            "convexity_margin": 1.0 - u_s / (D * self.convexity),
        }


class RelaxationalLevel(ModelLevel):
    name = "relaxational"
    description = (
        "GSH with T_g as a state [Tg2]: h(T_g), alpha(T_g), alpha1(T_g), ambient T_a; "
        "no P_T or viscous stress"
    )
    state_names = ("eps_1", "eps_2", "eps_3", "u_1", "u_2", "u_3", "T_g")
    OPTIONS = ALPHA1_OPTION
    PARAMETERS = ELEMENT_PARAMETERS + (
        "f0", "R_T0", "a_b", "gamma0_over_gamma1", "T_alpha", "zeta1_over_eta1",
    )
    PREPARATIONS = ("consolidated", "at_rest")

    def kernel(self, x0: float) -> RelaxationalKernel:
        return RelaxationalKernel(self, x0)

    def initial_state(self, x0: float, stress0: Sequence[float], preparation: str,
                      T_g0: float | None = None):
        """Elastic strain and ``T_g`` of a sample holding ``stress0`` at density ``x0``."""
        if preparation == "unjammed":  # refused: alpha would not start saturated here
            raise InputError(
                "preparation 'unjammed' is available on the hypoplastic level only (shear "
                "jamming from Delta0 = u0 = 0 with alpha saturated); use model: {level: "
                "hypoplastic}", path="preparation")
        if preparation not in self.PREPARATIONS:
            raise InputError(
                f"unknown preparation '{preparation}' (available: "
                f"{', '.join(self.PREPARATIONS)})", path="preparation",
            )
        T0 = float(T_g0 or 0.0)
        if T0 < 0.0:
            raise InputError(f"T_g0 must not be negative, got {T0:g}", path="T_g0")
        if preparation == "at_rest" and T0 != 0.0:
            raise InputError("a sample at rest has T_g0 = 0", path="T_g0")
        prm = self.params.values
        r = 1.0 - x0
        if prm["T_alpha"] == 0.0:
            sat = 1.0  # T_alpha = 0: alpha saturated at any T_g (the kernel's convention)
        else:
            sat = T0 / (prm["T_alpha"] + T0)
        oma = 1.0 - prm["alpha_bar0"] * r ** prm["a_alpha"] * sat
        return consolidated_state(self.kernel(x0), x0, stress0, oma, prm, [T0])

    def breakdown_events(self, kernel: RelaxationalKernel) -> list[BreakdownEvent]:
        ab0, a_alpha, Talpha, x0 = kernel.ab0, kernel.a_alpha, kernel.Talpha, kernel.x0

        def alpha_limit(y):
            r = max(1.0 - x0 * math.exp(-(y[0] + y[1] + y[2])), 1e-300)
            T = max(y[6], 0.0)
            sat = 1.0 if Talpha == 0.0 else T / (Talpha + T)
            return 1.0 - ab0 * r**a_alpha * sat

        return [  # before the common ones: at alpha = 1 every stress vanishes at once
            BreakdownEvent(
                "alpha_reached_1", alpha_limit,
                "alpha reached 1: the stress (1 - alpha) pi_ij changes sign [2c-3, DD]",
            )
        ] + common_events(kernel)

    #: T_g may grow to this multiple of its natural scale in a stage before it counts as runaway
    RUNAWAY_FACTOR = 1e3

    def stage_events(self, kernel, y0, rate_scale, T_a):
        """``T_g`` runaway: above the critical shear stress a held stress makes
        ``r_T = R_T (1 - u_s^2/u_c^2)`` negative and ``T_g`` blows up in finite time."""
        p = self.params
        # floor: T_g well into the hypoplastic range (a stage may start from rest)
        floor = max(100.0 * max(p["T_alpha"], p["gamma0_over_gamma1"]), 1e-6)
        scale = max(float(y0[6]), p["f0"] * rate_scale, T_a, floor)
        limit = self.RUNAWAY_FACTOR * scale

        def runaway(y):
            return 1.0 - y[6] / limit

        return [BreakdownEvent(
            "T_g_runaway", runaway,
            f"T_g ran away (grew past {self.RUNAWAY_FACTOR:g} times its scale at the stage "
            "start): the held shear stress exceeds the critical one and the sample fails "
            "(r_T < 0 in [3b-9])", bound=(6, limit),
        )]
