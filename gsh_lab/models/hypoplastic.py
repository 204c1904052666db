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
``consolidated``: the sample was brought
to its initial stress under hypoplastic rates, so ``alpha`` is already
saturated and the elastic strain satisfies ``sigma0 = (1 - alpha_bar) pi(u0)``.
A sample at rest (``T_g = 0``, ``alpha = 0``, ``sigma0 = pi(u0)``) would lose
the factor ``1 - alpha_bar`` of its stress when shearing starts; resolving
that transient needs the relaxational level.

``unjammed`` (the paper's "Shear Jamming"): no elastic strain at all,
``Delta0 = u0 = 0`` (vanishing elastic pressure and shear stress, so the
sample's ``stress`` is zero), ``alpha`` saturated (``alpha_bar``). Such a
state lies on the yield surface [2b-3] and, once sheared, first outside it
(``u_s`` grows linearly, ``Delta`` only quadratically); at constant density
[3b-6] holds from ``Delta0 = 0`` and ``Delta`` catches up: the sample jams
where ``u_s = sqrt(2B/A) Delta``. :func:`gsh_lab.lab.run_sample` suspends the
stability events until then and refuses stress control before it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from gsh_lab.errors import InputError
from gsh_lab.material.transport import alpha_bar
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


class HypoplasticKernel(ElementKernel):
    """Hot-path evaluation of the hypoplastic equations for one sample."""

    def __init__(self, level: HypoplasticLevel, x0: float):
        super().__init__(level, x0)
        p = level.params.values
        self.lf0 = p["lambda0_sqrt_eta10_over_gamma10"]
        self.k_lf = p["a_lambda"] + 0.5 * (p["a_gamma"] - p["a_eta"])
        self.k_f = 0.5 * (p["a_gamma"] - p["a_eta"])

    # -- state-only part -------------------------------------------------
    def prepare(self, y, Ta2=0.0):
        x, r, B, dlnB, A = density_and_stiffness(
            self.x0, y[0] + y[1] + y[2], self.xb, self.nB, self.B0, self.inv_BA
        )
        D, d1, d2, d3, us2 = elastic_strain(y[3], y[4], y[5])
        alpha = self.ab0 * r**self.a_alpha
        alpha1 = self.a10 * r**self.a_alpha1
        dalpha = -self.a_alpha * alpha / r  # d alpha / dx
        dalpha1 = -self.a_alpha1 * alpha1 / r
        lf = self.lf0 * r**self.k_lf
        sigma, cD, wt, diag, cx, Aq, _, _ = stress_terms(
            B, A, D, d1, d2, d3, us2, 1.0 - alpha, alpha1, dalpha, dalpha1, dlnB,
            self.alpha1_term,
        )
        return (
            x, r, 1.0 - alpha, alpha, alpha1, lf, lf * self.inv_ratio, D, d1, d2, d3, us2, Aq,
            sigma, cD, wt, diag, cx,
        )

    def stress(self, c):
        return c[13]

    # -- rate-dependent part ---------------------------------------------
    def evaluate(self, c, v, need_J=True):
        x, _r, oma, _alpha, alpha1, lf, l1f, D, d1, d2, d3, us2, Aq = c[:13]
        cD, wt, diag, cx = c[14], c[15], c[16], c[17]
        v1, v2, v3 = v[0], v[1], v[2]
        vll, w1, w2, w3, vs = deviator(v1, v2, v3)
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
        if not need_J:
            return ydot, sdot, None
        # d sdot_i/d v_j = cD_i dDdot/dv_j + wt_i dS/dv_j + diag d(du*_i)/dv_j - cx_i x, with
        # dv_s/dv_j = v*_j/v_s (v_s is not differentiable at v* = 0: 0 there)
        g1, g2, g3 = (w1 / vs, w2 / vs, w3 / vs) if vs.real > 0.0 else (0.0, 0.0, 0.0)
        l1D, lus = l1f * D, lf * us2
        a = (-oma + alpha1 * d1 - l1D * g1, -oma + alpha1 * d2 - l1D * g2,
             -oma + alpha1 * d3 - l1D * g3)  # dDdot/dv_j
        b = (Aq * (oma * d1 - lus * g1), Aq * (oma * d2 - lus * g2),
             Aq * (oma * d3 - lus * g3))  # dS/dv_j
        g = (g1, g2, g3)
        dl = diag * lf
        base = -diag * oma / 3.0
        J = []
        for i, di in enumerate((d1, d2, d3)):
            ci, wi, ei = cD[i], wt[i], base - cx[i] * x
            row = [ci * a[j] + wi * b[j] - dl * di * g[j] + ei for j in range(3)]
            row[i] += diag * oma
            J.append(row)
        return ydot, sdot, J

    RATE_STRUCTURE = "v_s"
    RATES_STEM = "hypoplastic"

    def rate_structure(self, c):
        """``sdot = L v + N v_s`` (``s0 = 0``: rate independence): the linear part and the
        coefficient of ``v_s`` of :meth:`evaluate` ([2c-7, 2c-8] with ``T_g = f |v_s|``)."""
        lf, l1f, D, d, us2, Aq = c[5], c[6], c[7], (c[8], c[9], c[10]), c[11], c[12]
        cD, wt, diag = c[14], c[15], c[16]
        L = linear_rate_matrix(c)
        nD, nS = -l1f * D, -Aq * lf * us2
        N = [cD[i] * nD + wt[i] * nS - diag * lf * d[i] for i in range(3)]
        return (0.0, 0.0, 0.0), L, N

    def generated_constants(self, Ta2):
        return {**super().generated_constants(Ta2), "lf0": self.lf0, "k_lf": self.k_lf}

    def partials_function(self, Ta2=0.0):
        """Generated partials at fixed ``v`` (``T_a`` plays no role on this level); ``|v_s|``
        enters with the kernel's convention ``d v_s/d v = 0`` at ``v* = 0``."""
        f = generated_partials(self, 0.0)[f"hypoplastic_a{int(self.alpha1_term)}"]

        def partials(y, v):
            _vll, w1, w2, w3, vs = deviator(v[0], v[1], v[2])
            g = (w1 / vs, w2 / vs, w3 / vs) if vs > 0.0 else (0.0, 0.0, 0.0)
            return f(y[0], y[1], y[2], y[3], y[4], y[5], v[0], v[1], v[2], vs, *g)

        return partials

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
    OPTIONS = ALPHA1_OPTION
    PARAMETERS = ELEMENT_PARAMETERS
    PREPARATIONS = ("consolidated", "unjammed")

    def kernel(self, x0: float) -> HypoplasticKernel:
        return HypoplasticKernel(self, x0)

    def initial_state(self, x0: float, stress0: Sequence[float], preparation: str,
                      T_g0: float | None = None):
        """Elastic strain holding ``stress0`` (compression-positive, Pa) at density ``x0``.

        ``consolidated``: ``sigma0 = (1 - alpha_bar) pi(u0)`` (plus the alpha1
        term if enabled). Raises :class:`InputError` if no elastic state holds
        that stress. ``unjammed``: ``u0 = 0`` (``Delta0 = u_s0 = 0``); ``stress0``
        must be zero.
        """
        if preparation not in self.PREPARATIONS:
            raise InputError(
                f"preparation '{preparation}' is not available on the hypoplastic level "
                f"(available: {', '.join(self.PREPARATIONS)}); a sample at rest needs the "
                "relaxational level",
                path="preparation",
            )
        if T_g0:
            raise InputError(
                "T_g0 is not a state of the hypoplastic level (T_g = f|v_s| there); "
                "use the relaxational level", path="T_g0",
            )
        if preparation == "unjammed":  # no elastic strain; alpha = alpha_bar(x0) is not a state
            if any(float(s) != 0.0 for s in stress0):
                raise InputError("an unjammed sample holds no stress (Delta0 = u0 = 0)",
                                 path="stress")
            return [0.0] * 6
        prm = self.params
        oma = 1.0 - alpha_bar(x0, prm["alpha_bar0"], prm["a_alpha"])
        return consolidated_state(self.kernel(x0), x0, stress0, oma, prm, [])

    def breakdown_events(self, kernel: HypoplasticKernel) -> list[BreakdownEvent]:
        ab0, a_alpha = kernel.ab0, kernel.a_alpha
        x0 = kernel.x0

        def alpha_limit(y):
            r = max(1.0 - x0 * math.exp(-(y[0] + y[1] + y[2])), 1e-300)
            return 1.0 - ab0 * r**a_alpha

        return [  # before the common ones: at alpha = 1 every stress vanishes at once
            BreakdownEvent(
                "alpha_reached_1", alpha_limit,
                "alpha reached 1: the stress (1 - alpha) pi_ij changes sign [DD]",
            )
        ] + common_events(kernel)
