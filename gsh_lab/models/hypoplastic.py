"""Hypoplastic model level: rate-independent GSH for a uniform element
(the note's Sec. 6.1; the paper's Sec. 3, "The Hypoplastic Regime").

Equations (tension-positive strain rates ``v_i``, principal axes fixed)
-----------------------------------------------------------------------
With ``T_g = f |v_s|`` [TgVs, Tcf], ``h = 1``, ``alpha = alpha_bar(rho)``,
``alpha1 = alpha1_bar(rho)``, and ``P_T``, viscous stresses dropped:

* [2c-7]  ``dDelta/dt = -(1-alpha) v_ll + alpha1 u*_ij v*_ij - lambda1 f |v_s| Delta``
* [2c-8]  ``du*_ij/dt = (1-alpha) v*_ij - lambda f |v_s| u*_ij``
  (the deviatoric *tensor* is integrated, not the scalar ``u_s`` of [2c-9],
  so rate reversals are right)
* mass    ``drho/dt = -rho v_ll``, i.e. ``rho = rho_0 exp(-eps_ll)``
* [2c-2, 2c-2a]  ``sigma_ij = (1-alpha) pi_ij`` with ``pi_ij`` of [2b-2a];
  the ``-alpha1 u*_ij P_Delta`` term of [2c-2a] is the option
  ``alpha1_stress_term`` (default off, as in the paper's own calculations).

State vector: ``eps_1, eps_2, eps_3`` (total log strain, tension-positive)
and ``u_1, u_2, u_3`` (principal elastic strain, tension-positive, so
``Delta = -(u_1 + u_2 + u_3)``).

Initial state ("preparation")
-----------------------------
``consolidated`` (the only preparation of this level): the sample was brought
to its initial stress under hypoplastic rates, so ``alpha`` is already
saturated and the elastic strain satisfies ``sigma0 = (1 - alpha_bar) pi(u0)``.
A sample at rest (``T_g = 0``, ``alpha = 0``, ``sigma0 = pi(u0)``) would lose
the factor ``1 - alpha_bar`` of its stress when shearing starts; resolving
that transient needs the relaxational level.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.material.elastic import stiffness_B
from gsh_lab.material.transport import alpha_bar
from gsh_lab.models.base import BreakdownEvent, Kernel, ModelLevel

_E = math.e
_R_MIN = 1e-12  # floor of r and (x - x_bar) when evaluating outside the density window
_D_MIN = 1e-15  # floor of Delta when evaluating outside the elastic domain


class HypoplasticKernel(Kernel):
    """Hot-path evaluation of the hypoplastic equations for one sample."""

    def __init__(self, level: HypoplasticLevel, x0: float):
        p = level.params.values
        self.x0 = float(x0)
        self.B0 = p["B0"]
        self.xb = p["rho_bar_over_rho_cp"]
        self.nB = p["B_exponent"]
        self.inv_BA = 1.0 / p["B_over_A"]
        self.ab0 = p["alpha_bar0"]
        self.a_alpha = p["a_alpha"]
        self.a10 = p["alpha1_bar0"]
        self.a_alpha1 = p["a_alpha1"]
        self.lf0 = p["lambda0_sqrt_eta10_over_gamma10"]
        self.k_lf = p["a_lambda"] + 0.5 * (p["a_gamma"] - p["a_eta"])
        self.k_f = 0.5 * (p["a_gamma"] - p["a_eta"])
        self.inv_ratio = 1.0 / p["lambda_over_lambda1"]
        self.alpha1_term = bool(level.options["alpha1_stress_term"])
        self.convexity = (2.0 * p["B_over_A"]) ** 0.5

    # -- state-only part -------------------------------------------------
    def prepare(self, y):
        e1, e2, e3, u1, u2, u3 = y[0], y[1], y[2], y[3], y[4], y[5]
        x = self.x0 * _E ** (-(e1 + e2 + e3))
        r = 1.0 - x
        if r.real < _R_MIN:
            r = _R_MIN
        xs = x - self.xb
        if xs.real < _R_MIN:
            xs = _R_MIN
        alpha = self.ab0 * r**self.a_alpha
        dalpha = -self.a_alpha * alpha / r  # d alpha / dx
        lf = self.lf0 * r**self.k_lf
        B = self.B0 * (xs / r) ** self.nB  # [2b-4]
        dlnB = self.nB * (1.0 / xs + 1.0 / r)
        A = B * self.inv_BA
        D = -(u1 + u2 + u3)
        if D.real < _D_MIN:
            D = _D_MIN
        m = D / 3.0
        d1, d2, d3 = u1 + m, u2 + m, u3 + m  # u*_i
        us2 = d1 * d1 + d2 * d2 + d3 * d3
        sq = D**0.5
        PD = sq * (B * D + A * us2 / (2.0 * D))  # [2b-2b]
        tAs = 2.0 * A * sq
        phi1, phi2, phi3 = PD - tAs * d1, PD - tAs * d2, PD - tAs * d3  # [2b-2a]
        oma = 1.0 - alpha
        dPD_dD = 1.5 * B * sq - A * us2 / (4.0 * D * sq)
        Aq = A / sq
        cxf = oma * dlnB - dalpha
        alpha1 = self.a10 * r**self.a_alpha1
        s1, s2, s3 = oma * phi1, oma * phi2, oma * phi3  # [2c-2, 2c-2a]
        # d sigma_i/dt = cD_i dDelta/dt + wt_i Aq sum_k u*_k du*_k/dt + diag du*_i/dt + cx_i dx/dt
        cD1, cD2, cD3 = oma * (dPD_dD - Aq * d1), oma * (dPD_dD - Aq * d2), oma * (dPD_dD - Aq * d3)
        wt1 = wt2 = wt3 = oma
        diag = -oma * tAs
        cx1, cx2, cx3 = phi1 * cxf, phi2 * cxf, phi3 * cxf
        if self.alpha1_term:
            dalpha1 = -self.a_alpha1 * alpha1 / r
            s1, s2, s3 = s1 - alpha1 * d1 * PD, s2 - alpha1 * d2 * PD, s3 - alpha1 * d3 * PD
            cD1 -= alpha1 * d1 * dPD_dD
            cD2 -= alpha1 * d2 * dPD_dD
            cD3 -= alpha1 * d3 * dPD_dD
            wt1, wt2, wt3 = oma - alpha1 * d1, oma - alpha1 * d2, oma - alpha1 * d3
            diag -= alpha1 * PD
            g = PD * (dalpha1 + alpha1 * dlnB)
            cx1, cx2, cx3 = cx1 - d1 * g, cx2 - d2 * g, cx3 - d3 * g
        return (
            x, r, oma, alpha, alpha1, lf, lf * self.inv_ratio, D, d1, d2, d3, us2, Aq,
            (s1, s2, s3), (cD1, cD2, cD3), (wt1, wt2, wt3), diag, (cx1, cx2, cx3),
        )

    def stress(self, c):
        return c[13]

    # -- rate-dependent part ---------------------------------------------
    def evaluate(self, c, v):
        x, _r, oma, _alpha, alpha1, lf, l1f, D, d1, d2, d3, us2, Aq = c[:13]
        cD, wt, diag, cx = c[14], c[15], c[16], c[17]
        v1, v2, v3 = v[0], v[1], v[2]
        vll = v1 + v2 + v3
        t = vll / 3.0
        w1, w2, w3 = v1 - t, v2 - t, v3 - t  # v*_i
        vs = (w1 * w1 + w2 * w2 + w3 * w3) ** 0.5
        lvs, l1vs = lf * vs, l1f * vs
        Ddot = -oma * vll + alpha1 * (d1 * w1 + d2 * w2 + d3 * w3) - l1vs * D  # [2c-7]
        dd1, dd2, dd3 = oma * w1 - lvs * d1, oma * w2 - lvs * d2, oma * w3 - lvs * d3  # [2c-8]
        xdot = -x * vll
        D3 = Ddot / 3.0
        ydot = [v1, v2, v3, dd1 - D3, dd2 - D3, dd3 - D3]
        S = Aq * (d1 * dd1 + d2 * dd2 + d3 * dd3)
        sdot = [
            cD[0] * Ddot + wt[0] * S + diag * dd1 + cx[0] * xdot,
            cD[1] * Ddot + wt[1] * S + diag * dd2 + cx[1] * xdot,
            cD[2] * Ddot + wt[2] * S + diag * dd3 + cx[2] * xdot,
        ]
        # derivative of sdot with respect to v_j (vs is not differentiable at v* = 0: use 0 there)
        if vs.real > 0.0:
            g = (w1 / vs, w2 / vs, w3 / vs)
        else:
            g = (0.0, 0.0, 0.0)
        d = (d1, d2, d3)
        third = oma / 3.0
        J = []
        for i in range(3):
            row = []
            for j in range(3):
                dDdot = -oma + alpha1 * d[j] - l1f * D * g[j]
                ddd_ij = (oma if i == j else 0.0) - third - lf * d[i] * g[j]
                dS = Aq * (oma * d[j] - lf * us2 * g[j])
                row.append(cD[i] * dDdot + wt[i] * dS + diag * ddd_ij - cx[i] * x)
            J.append(row)
        return ydot, sdot, J

    def observe(self, c, v):
        x, r, _oma, alpha = c[0], c[1], c[2], c[3]
        D, us2 = c[7], c[11]
        v1, v2, v3 = v
        t = (v1 + v2 + v3) / 3.0
        vs = ((v1 - t) ** 2 + (v2 - t) ** 2 + (v3 - t) ** 2) ** 0.5
        u_s = us2**0.5
        return {
            "T_g": r**self.k_f * vs,  # T_c = f |v_s|, in units of f0 = sqrt(eta10/gamma10)
            "alpha": alpha,
            "density_ratio": x,
            "Delta": D,
            "u_s": u_s,
            "convexity_margin": 1.0 - u_s / (D * self.convexity),
        }


class HypoplasticLevel(ModelLevel):
    name = "hypoplastic"
    description = "rate-independent GSH: T_g = f|v_s|, alpha saturated, no P_T or viscous stress"
    state_names = ("eps_1", "eps_2", "eps_3", "u_1", "u_2", "u_3")
    OPTIONS = {
        "alpha1_stress_term": (
            False,
            "include -alpha1 u*_ij P_Delta in the deviatoric stress [2c-2a] "
            "(the paper neglects it; with sets I-III it is not small)",
        ),
    }
    PARAMETERS = (
        "B0", "B_over_A", "rho_bar_over_rho_cp", "B_exponent", "alpha_bar0", "alpha1_bar0",
        "lambda0_sqrt_eta10_over_gamma10", "lambda_over_lambda1", "a_alpha", "a_alpha1",
        "a_lambda", "a_eta", "a_gamma",
    )
    PREPARATIONS = ("consolidated",)

    def kernel(self, x0: float) -> HypoplasticKernel:
        return HypoplasticKernel(self, x0)

    def initial_state(self, x0: float, stress0: Sequence[float], preparation: str):
        """Elastic strain holding ``stress0`` (compression-positive, Pa) at density ``x0``.

        ``consolidated``: ``sigma0 = (1 - alpha_bar) pi(u0)`` (plus the alpha1
        term if enabled). Raises :class:`InputError` if no elastic state holds
        that stress.
        """
        if preparation not in self.PREPARATIONS:
            raise InputError(
                f"preparation '{preparation}' is not available on the hypoplastic level "
                f"(available: {', '.join(self.PREPARATIONS)}); a sample at rest needs the "
                "relaxational level",
                path="preparation",
            )
        k = self.kernel(x0)
        s = np.asarray(stress0, dtype=float)
        p0 = float(s.mean())
        prm = self.params
        oma = 1.0 - alpha_bar(x0, prm["alpha_bar0"], prm["a_alpha"])
        B = stiffness_B(x0, prm["B0"], prm["rho_bar_over_rho_cp"], prm["B_exponent"])
        # isotropic part: (1 - alpha) B Delta^1.5 = p0  [2b-2b with u_s = 0]
        D0 = (p0 / (oma * B)) ** (2.0 / 3.0)
        u = np.full(3, -D0 / 3.0)
        if np.ptp(s) > 1e-14 * p0:
            u = _solve_elastic_strain(k, s, u)
        y0 = np.concatenate([np.zeros(3), u])
        c = k.prepare(y0)
        got = np.array(k.stress(c))
        if not np.allclose(got, s, rtol=1e-10, atol=0.0):
            raise InputError(
                f"no elastic state holds the initial stress {s.tolist()} Pa at "
                f"rho/rho_cp = {x0:.6g}",
                path="stress",
            )
        margin = 1.0 - math.sqrt(c[11]) / (c[7] * math.sqrt(2.0 * self.params["B_over_A"]))
        if margin <= 0.0:
            raise InputError(
                "initial stress lies outside the yield (convexity) surface [2b-3]",
                path="stress",
            )
        return y0

    def breakdown_events(self, kernel: HypoplasticKernel) -> list[BreakdownEvent]:
        x0, xb = kernel.x0, kernel.xb
        x_lp = (9.0 * xb + 11.0) / 20.0
        ab0, a_alpha, conv = kernel.ab0, kernel.a_alpha, kernel.convexity

        def density(y):
            return x0 * math.exp(-(y[0] + y[1] + y[2]))

        def density_low(y):
            return density(y) / x_lp - 1.0

        def density_high(y):
            return 1.0 - density(y)

        def alpha_limit(y):
            r = max(1.0 - density(y), 1e-300)
            return 1.0 - ab0 * r**a_alpha

        def delta_positive(y):
            return -(y[3] + y[4] + y[5])

        def convexity(y):
            D = -(y[3] + y[4] + y[5])
            m = D / 3.0
            us = math.sqrt((y[3] + m) ** 2 + (y[4] + m) ** 2 + (y[5] + m) ** 2)
            return D * conv - us  # >= 0 inside the yield surface [2b-3]

        return [
            BreakdownEvent(
                "density_below_rho_lp", density_low,
                "density fell to rho_lp: below the random-loose density no elastic state "
                "is stable [2b-4]",
            ),
            BreakdownEvent(
                "density_at_rho_cp", density_high, "density reached rho_cp (random close packing)"
            ),
            BreakdownEvent(
                "alpha_reached_1", alpha_limit,
                "alpha reached 1: the stress (1 - alpha) pi_ij changes sign [DD]",
            ),
            BreakdownEvent(
                "Delta_vanished", delta_positive,
                "elastic compression Delta reached 0: the sample lost all elastic stress",
            ),
            BreakdownEvent(
                "yield_surface", convexity,
                "yield (convexity) surface breached: u_s/Delta reached sqrt(2B/A) [2b-3]",
            ),
        ]


def _solve_elastic_strain(kernel: HypoplasticKernel, target, guess):
    from scipy.optimize import root

    scale = float(np.mean(target))

    def residual(u):
        c = kernel.prepare([0.0, 0.0, 0.0, u[0], u[1], u[2]])
        return (np.array(kernel.stress(c)) - target) / scale

    sol = root(residual, guess, method="hybr", options={"xtol": 1e-14})
    return sol.x
