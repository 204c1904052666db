"""Dense-flow model level: the relaxational level plus the kinetic pressure ``P_T``
and the viscous stresses (the note's Sec. 5, 6.3, 7; the paper's Sec. "Rapid Dense
Flow", [2c-2, 2c-2a, 2b-5, 3b-17]).

Equations (tension-positive strain rates ``v_i``, principal axes fixed)
-----------------------------------------------------------------------
The state ``(eps_i, u_i, T_g)`` and its dynamics are those of
:mod:`gsh_lab.models.relaxational` ([2c-7, 2c-8, Tg2, 2c-3, DD]); only the
stress is richer:

* [2c-2]   ``P = (1 - alpha) P_Delta + P_T - zeta1 T_g v_ll``
* [2c-2a]  ``sigma*_ij = (1 - alpha) pi*_ij [- alpha1 u*_ij P_Delta] - eta1 T_g v*_ij``
* [2b-5]   ``P_T = g_p(rho) T_g^2`` with ``P_T = -(rho^2 T_g^2/2) db/drho`` for
  ``b = b1 rho^a1 + b0 (1 - rho/rho_cp)^a``, i.e.
  ``g_p = [a (b0 rho_cp) x^2 r^(a-1) - a1 (b1 rho_cp^(a1+1)) x^(a1+1)]/2``
  (``x = rho/rho_cp``, ``r = 1 - x``; ``a`` is the parameter ``a_b`` the
  relaxational level already uses, ``a1`` is ``a_b1``). The paper's printed
  form of [2b-5] writes ``a b x/r`` for the first term; the derivative gives
  ``a b0 r^a x/r`` (the two agree when ``b1 = 0``, as in the shipped sets).
* [2c-3, DD] ``eta1 = eta10 r^-a_eta``, ``eta10 = (eta10/(b0 rho_cp)) (b0 rho_cp)``,
  ``zeta1 = (zeta1/eta1) eta1``.

``T_g`` is in units of ``f0`` times 1/s, as on the relaxational level, so ``g_p``
and ``eta1 T_g v_s`` are in Pa.

Stationary simple shear at constant density [3b-17] (the closed form the tests use)
-------------------------------------------------------------------------------------
At constant density, ``v_ll = 0``, constant ``v*_ij`` and ``T_a = 0``, set every
time derivative to zero:

* [Tg2]: ``T_g^2 + (gamma0/gamma1) T_g = f0^2 r^(a5-a4) v_s^2``, so ``T_g = f v_s``
  with ``f^2 = eta1/(gamma1 h^2)`` at ``h^2 = 1 + gamma0/(gamma1 T_g)`` (the
  positive root of the quadratic gives ``T_g``; ``f = T_g/v_s``).
* [2c-8]: ``u*_ij = (1 - alpha) v*_ij/(lambda T_g)``, so ``u_s = u_c = (1 - alpha)/(lambda f)``.
* [2c-7]: ``lambda1 T_g Delta = alpha1 u*_ij v*_ij``, so ``Delta_c = alpha1 u_c/(lambda1 f)``.
* Stress: ``u*`` is parallel to ``v*``, hence [2c-2b] holds exactly and

      P       = (1 - alpha) P_Delta(Delta_c, u_c) + g_p T_g^2       = P_c + e_p v_s^2,
      sigma_s = (1 - alpha) pi_s(Delta_c, u_c) [+ alpha1 u_c P_Delta] + eta1 T_g v_s
              = sigma_c + e_s v_s^2,

  with ``e_p = g_p f^2`` and ``e_s = eta1 f``. With ``alpha`` saturated and
  ``h = 1`` (``T_g >> T_alpha, gamma0/gamma1``) ``f``, ``alpha``, ``u_c``,
  ``Delta_c`` are rate independent and this is the paper's [3b-17] exactly:
  ``P_c, sigma_c`` are the critical state [3b-4a], ``e_p = g_p f^2``, ``e_s = eta1 f``.
  The friction is then ``mu = sigma_s/P = mu_c + (mu_v - mu_c) I_hat`` with
  ``mu_c = sigma_c/P_c``, ``mu_v = e_s/e_p``, ``I_hat = e_p v_s^2/P`` (the paper's
  remark closing Sec. "The Dense Flow Results of GSH").

Mixed control (a stress that depends on the strain rates)
----------------------------------------------------------
:class:`~gsh_lab.models.element.ElementSystem` solves held stresses in rate form,
``d sigma_S/dt = goal``, for the unknown rates. Here the total stress
``sigma(y, v) = sigma_state(y) + M(y) v`` (``M = -T_g (eta1 (delta_ij - 1/3) + zeta1)``)
depends on ``v``, so its rate contains ``M dv/dt``, which the rate form cannot carry
(``v`` is not a state). Decision (overridable through the option
``held_stress_pull``):

* ``sdot`` of :meth:`DenseFlowKernel.evaluate` is the rate of the total stress at
  frozen ``v`` (the state part including ``P_T`` and the change of ``eta1 T_g``, ``zeta1 T_g``);
* the neglected ``M dv/dt`` is compensated by a stabilization (Baumgarte) term: the
  system solves ``W sdot - goal + k (W sigma(y, v) - target) = 0`` with
  ``k = held_stress_pull * lambda T_g`` (the kernel's ``constraint_rate``), the
  held *total* stress entering at the solved ``v``.

Why this and not the algebraic constraint ``W sigma(y, v) = target`` solved for ``v``:
that one is exact but has the retardation time ``eta1 T_g/E`` (``E`` the elastic
modulus), 1e-16 s at quasi-static rates and singular at ``T_g = 0`` (a sample at
rest), so it is unusable outside fast flow. The stabilized rate form is the plain
rate form at ``T_g = 0`` (where ``M = 0`` and it is exact), holds the total stress
exactly in any stationary state (there ``dv/dt = 0`` and the extra term must
vanish), and in transients lags by about ``M dv/dt / k``, i.e. ``1/held_stress_pull``
of the viscous stress change over one elastic-relaxation time. The held-stress
residual the run reports includes the viscous stress, so the lag is visible.
A ``stress: hold`` target at a stage start is the state part ``sigma_state`` (the
rates of the new stage are not known yet); samples that start with ``T_g0 = 0``
carry no viscous stress at the start.

Known limit (measured, not solved): with ``R_T0 = 1e7 /s`` (the sets' value before
the creep-visible ones) ``T_g`` is slaved to ``T_c(v)`` within nanoseconds, so
``d P_T/dt = 2 g_p T_g dT_g/dt`` responds to the *solved* rates with the gain
``~ 4 g_p T_g R_T f^2 v_s``. Once that exceeds the elastic stiffness (set II at
125 kPa: between 10 and 30 /s; ``held_stress_pull`` 100 or 1000 alike) a held mean
stress no longer fixes the rates: the solved dilation heats ``T_g`` (through ``v_s``
and ``zeta1 v_ll^2``), ``P_T`` grows, the held ``p`` demands more dilation, and the
stage ends at a breakdown event (stress target lost, yield surface, ``rho_lp``). With
the present ``R_T f = 1e6`` held-p stages of set II at 125 kPa run at 30 /s
(``protocols/dense_flow_constant_pressure.yaml``) and, from about 100 /s on, stop at
their start: the held stress includes the viscous stress of the rates solved there.
Making the constraint algebraic in ``T_c(v)`` (slaving ``T_g`` where
``R_T T_g >> lambda T_g``) would be the remedy; it is not done. Strain-controlled
scenes (constant density, the main use) are unaffected. A slow ``R_T0`` (e.g.
1e2 /s) removes the runaway, at the price of a ``T_g`` that lags the shear.

Parameters: a thermodynamic link the shipped values do not keep
----------------------------------------------------------------
With ``w_T = rho b T_g^2/2`` the relaxation coefficient of [Tg2] is
``R_T = gamma1 h^2/(b rho)``: ``R_T0 = gamma10/(b0 rho_cp)``, ``gamma10 = eta10/f0^2``.
Keeping this link with ``e_s/e_p ~ mu2 ~ 0.9`` gives ``R_T T_g ~ mu2 a x v_s/r``,
of the order of the shear rate, far *slower* than the elastic relaxation
``lambda T_g ~ 100 v_s``, against the paper's premise that ``T_g`` relaxes fast.
The shipped sets keep ``R_T0`` (fast ``T_g``, chosen for the relaxational level) and
fix ``b0_rho_cp``, ``eta10_over_b0_rho_cp`` from the mu(I) law instead (their
``reason`` fields); the link is broken knowingly. Set ``R_T0`` from the link with
``--set`` to explore the consistent model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from gsh_lab.errors import InputError
from gsh_lab.models.principal import ALPHA1_OPTION, consolidated_state, deviator
from gsh_lab.models.relaxational import _T_FLOOR, RelaxationalKernel, RelaxationalLevel

#: parameters only this level reads (the illustrative block of the shipped sets)
DENSE_FLOW_PARAMETERS = ("b0_rho_cp", "b1_rho_cp", "a_b1", "eta10_over_b0_rho_cp")


def kinetic_pressure_coefficient(x, params, r=None) -> tuple[float, float]:
    """``g_p(x)`` [Pa per T_g^2] of [2b-5] and ``d g_p/dx`` (``x = rho/rho_cp``; ``r``
    defaults to ``1 - x``, the kernel passes its floored one).

    Plain arithmetic: floats, arrays and complex numbers work.
    """
    a, b0 = params["a_b"], params["b0_rho_cp"]
    a1, b1 = params["a_b1"], params["b1_rho_cp"]
    r = 1.0 - x if r is None else r
    dense = a * b0 * x * x * r ** (a - 1.0)
    ddense = a * b0 * (2.0 * x * r ** (a - 1.0) + (1.0 - a) * x * x * r ** (a - 2.0))
    gp = 0.5 * (dense - a1 * b1 * x ** (a1 + 1.0))
    dgp = 0.5 * (ddense - a1 * (a1 + 1.0) * b1 * x**a1)
    return gp, dgp


def shear_viscosity(x, params) -> float:
    """``eta1 = eta10 r^-a_eta`` [Pa s per unit T_g] [2c-3, DD]."""
    eta10 = params["eta10_over_b0_rho_cp"] * params["b0_rho_cp"]
    return eta10 * (1.0 - x) ** (-params["a_eta"])


def dense_flow_coefficients(x, params) -> tuple[float, float]:
    """``e_p = g_p f^2`` and ``e_s = eta1 f`` [Pa s^2] of [3b-17] at ``h = 1``
    (``f = f0 r^((a5 - a4)/2)``): ``P_T = e_p v_s^2``, viscous ``sigma_s = e_s v_s^2``."""
    f = params["f0"] * (1.0 - x) ** (0.5 * (params["a_gamma"] - params["a_eta"]))
    return kinetic_pressure_coefficient(x, params)[0] * f * f, shear_viscosity(x, params) * f


class DenseFlowKernel(RelaxationalKernel):
    """The relaxational kernel with ``P_T`` in the state stress and a viscous stress."""

    def __init__(self, level: DenseFlowLevel, x0: float):
        super().__init__(level, x0)
        p = level.params.values
        self._p = {k: p[k] for k in ("a_b", "b0_rho_cp", "a_b1", "b1_rho_cp")}
        self.eta10 = p["eta10_over_b0_rho_cp"] * p["b0_rho_cp"]
        self.k_eta = p["a_eta"]
        self.pull = float(level.options["held_stress_pull"])

    def prepare(self, y, Ta2=0.0):
        c = super().prepare(y, Ta2)
        x, r, T = c[0], c[1], c[21]
        gp, dgp = kinetic_pressure_coefficient(x, self._p, r)
        PT = gp * T * T  # [2b-5]
        cxT, cTT = dgp * T * T, 2.0 * gp * T  # dP_T/dx, dP_T/dT_g
        s = c[13]
        cx, cT = c[17], c[18]
        eta1 = self.eta10 * r ** (-self.k_eta)
        deta1 = self.k_eta * eta1 / r  # d eta1/dx (dr/dx = -1)
        return c[:13] + (
            (s[0] + PT, s[1] + PT, s[2] + PT),
            c[14], c[15], c[16],
            [cx[0] + cxT, cx[1] + cxT, cx[2] + cxT],
            [cT[0] + cTT, cT[1] + cTT, cT[2] + cTT],
        ) + c[19:] + (PT, eta1, deta1, c[5] + self.RT0 * r**self.k_R / x * (2.0 * T + self.g01))

    def evaluate(self, c, v, need_J=True):
        ydot, sdot, J = super().evaluate(c, v, need_J)
        x, T, eta1, deta1 = c[0], c[21], c[23], c[24]
        z = self.z
        vll, w1, w2, w3, _vs = deviator(v[0], v[1], v[2])
        w = (w1, w2, w3)
        xdot = -x * vll
        Tdot = ydot[6]
        G = deta1 * T * xdot + eta1 * Tdot  # d(eta1 T_g)/dt
        Q = [-(z * vll + wi) for wi in w]  # sigma_v,i = eta1 T_g Q_i
        sdot = [sdot[i] + Q[i] * G for i in range(3)]
        if not need_J:
            return ydot, sdot, None
        RrF = c[20]
        e = [2.0 * RrF * (wj + z * vll) for wj in w]  # d Tdot/d v_j
        dG = [-deta1 * T * x + eta1 * e[j] for j in range(3)]
        J = [
            [J[i][j] - (z + (1.0 if i == j else 0.0) - 1.0 / 3.0) * G + Q[i] * dG[j]
             for j in range(3)]
            for i in range(3)
        ]
        return ydot, sdot, J

    GENERATED = "dense_flow"

    def rates_variant(self):
        """The generated functions of the level without a viscous stress: the dynamics
        ``dy/dt`` are the relaxational ones at any ``eta1`` (the viscous stress enters the
        stress only), the state stress includes ``P_T``; with ``eta1 > 0`` (:attr:`viscous`)
        they serve stages without held stresses (the outputs add the viscous stress); held
        stresses take the kernel's path (:meth:`viscous_structure`)."""
        return f"dense_flow_a{int(self.alpha1_term)}_t{int(bool(self.Talpha))}"

    @property
    def viscous(self) -> bool:
        """Is there a viscous stress (``eta1 > 0``)?"""
        return self.eta10 != 0.0

    def rate_structure(self, c):
        """The relaxational structure where there is no viscous stress (``eta1 = 0``: the
        ``P_T`` terms are in ``cx``, ``cT``); with one, ``d(eta1 T_g)/dt`` times the viscous
        direction makes ``sdot`` cubic in ``v``: None (:meth:`viscous_structure` then)."""
        if self.eta10 != 0.0:
            return None
        return super().rate_structure(c)

    def viscous_structure(self, c):
        """The structure of a held *total* stress where there is a viscous stress
        (``eta1 > 0``; None without one, where :meth:`rate_structure` applies):

            sdot(v)    = s0 + L v + N theta + (P v) G(v),   sigma_v(v) = eta1 T_g P v,
            G(v)       = d(eta1 T_g)/dt = G0 + G1 v_ll + G2 theta,

        with ``s0, L, N`` the relaxational structure (``P_T`` in it), ``P_ij = -(delta_ij +
        zeta1/eta1 - 1/3)`` (so ``sigma_v = eta1 T_g P v`` is [2c-2, 2c-2a]), ``G0 = eta1
        Tdot0``, ``G1 = -x T_g d eta1/dx`` (``dx/dt = -x v_ll``) and ``G2 = eta1 R_T f^2``
        ([Tg2]: ``dT_g/dt = Tdot0 + R_T f^2 theta``). At a given scalar ``mu = G(v)`` the
        held rows are the relaxational structure with ``L + mu P``: the rates in closed
        form, and ``mu`` a scalar fixed point (:meth:`ElementSystem._closed`).

        Returns ``(s0, L, N, G0, G1, G2, eta1 T_g)``."""
        if self.eta10 == 0.0:
            return None
        s0, L, N = super().rate_structure(c)
        x, T, eta1, deta1, Tdot0, RrF = c[0], c[21], c[23], c[24], c[19], c[20]
        return s0, L, N, eta1 * Tdot0, -deta1 * T * x, eta1 * RrF, eta1 * T

    def generated_constants(self, Ta2):
        return {**super().generated_constants(Ta2), **self._p, "eta10": self.eta10,
                "k_eta": self.k_eta}

    def in_generated_domain(self, y, Ta2=0.0):
        """``T_g`` above its floor always: at ``T_g <= 0`` the pull is off
        (:meth:`constraint_rate`) and a drift correction holds the state stress, which the
        generated partials do not describe."""
        return y[6] > _T_FLOOR and super().in_generated_domain(y, Ta2)

    def viscous_stress(self, c, v):
        """``sigma_v,i = -zeta1 T_g v_ll - eta1 T_g v*_i`` [2c-2, 2c-2a] and its v-derivative."""
        eta1T = c[23] * c[21]
        z = self.z
        vll, w1, w2, w3, _ = deviator(v[0], v[1], v[2])
        sv = [-eta1T * (z * vll + w1), -eta1T * (z * vll + w2), -eta1T * (z * vll + w3)]
        M = [[-eta1T * (z + (1.0 if i == j else 0.0) - 1.0 / 3.0) for j in range(3)]
             for i in range(3)]
        return sv, M

    def constraint_rate(self, c):
        rate = c[5]  # lambda T_g: the elastic relaxation rate
        return self.pull * rate if rate.real > 0.0 else 0.0

    def observe(self, c, v):
        out = super().observe(c, v)
        eta1T = c[23] * c[21]
        vll, _, _, _, vs = deviator(*(float(a.real) for a in v))
        out["P_T"] = c[22]
        out["viscous_shear_stress"] = eta1T * vs
        out["viscous_pressure"] = -self.z * eta1T * vll
        return out


class DenseFlowLevel(RelaxationalLevel):
    name = "dense_flow"
    description = (
        "relaxational GSH plus the kinetic pressure P_T = g_p T_g^2 [2b-5] and the viscous "
        "stresses -zeta1 T_g v_ll, -eta1 T_g v*_ij [2c-2, 2c-2a]: rapid dense flow [3b-17]"
    )
    OPTIONS = {
        **ALPHA1_OPTION,
        "held_stress_pull": (
            100.0,
            "a held total stress (it depends on the rates here) is pulled back to its target "
            "at this multiple of lambda T_g (see gsh_lab.models.dense_flow)",
        ),
    }
    PARAMETERS = RelaxationalLevel.PARAMETERS + DENSE_FLOW_PARAMETERS

    def __init__(self, params, options=None):
        super().__init__(params, options)
        pull = self.options["held_stress_pull"]
        if isinstance(pull, bool) or not isinstance(pull, (int, float)) or not pull > 0.0:
            raise InputError(f"option 'held_stress_pull' must be a positive number, got {pull!r}",
                             path="model.options.held_stress_pull")

    def kernel(self, x0: float) -> DenseFlowKernel:
        return DenseFlowKernel(self, x0)

    def initial_state(self, x0: float, stress0: Sequence[float], preparation: str,
                      T_g0: float | None = None):
        """As on the relaxational level; the held ``stress0`` includes ``P_T(T_g0)``."""
        T0 = float(T_g0 or 0.0)
        if not T0 > 0.0 or preparation != "consolidated":
            return super().initial_state(x0, stress0, preparation, T_g0)  # P_T = 0 (or refused)
        prm = self.params.values
        PT = kinetic_pressure_coefficient(x0, prm)[0] * T0 * T0
        if not PT < min(stress0):
            raise InputError(
                f"the kinetic pressure P_T = {PT:.6g} Pa of T_g0 = {T0:g} exceeds the initial "
                "stress: no elastic state holds it", path="T_g0",
            )
        r = 1.0 - x0
        sat = 1.0 if prm["T_alpha"] == 0.0 else T0 / (prm["T_alpha"] + T0)
        oma = 1.0 - prm["alpha_bar0"] * r ** prm["a_alpha"] * sat
        # the elastic part holds stress0 - P_T: solve it with the relaxational (P_T-free) kernel
        return consolidated_state(RelaxationalKernel(self, x0), x0, [a - PT for a in stress0],
                                  oma, prm, [T0])


def stationary_shear(params, x: float, v_s: float, alpha1_stress_term: bool = False) -> dict:
    """Closed form of stationary shear at constant density ``x`` and shear rate ``v_s``
    [1/s] (``T_a = 0``): the module docstring's derivation of [3b-17], with ``T_g`` from
    the quadratic of [Tg2] (so ``h`` and ``alpha(T_g)`` need not be saturated).

    Returns ``T_g, alpha, u_c, Delta_c, P_c, sigma_c, e_p, e_s, P, sigma_s`` (Pa, SI)."""
    from gsh_lab.material.elastic import elastic_pressure, elastic_shear_stress, stiffness_B

    p = params.values if hasattr(params, "values") else params
    r = 1.0 - x
    g = p["gamma0_over_gamma1"]
    F = p["f0"] ** 2 * r ** (p["a_gamma"] - p["a_eta"])
    T = -0.5 * g + math.sqrt(0.25 * g * g + F * v_s * v_s)  # T^2 + g T = F v_s^2 [Tg2]
    sat = 1.0 if p["T_alpha"] == 0.0 else T / (p["T_alpha"] + T)  # [2c-3]
    alpha = p["alpha_bar0"] * r ** p["a_alpha"] * sat
    alpha1 = p["alpha1_bar0"] * r ** p["a_alpha1"] * sat
    lam = p["lambda0_sqrt_eta10_over_gamma10"] / p["f0"] * r ** p["a_lambda"]  # [DD]
    lam1 = lam / p["lambda_over_lambda1"]
    u_c = (1.0 - alpha) * v_s / (lam * T)  # [2c-8] stationary
    D_c = alpha1 * u_c * v_s / (lam1 * T)  # [2c-7] stationary
    B = stiffness_B(x, p["B0"], p["rho_bar_over_rho_cp"], p["B_exponent"])
    A = B / p["B_over_A"]
    PD = elastic_pressure(D_c, u_c, B, A)
    P_c = (1.0 - alpha) * PD
    sigma_c = (1.0 - alpha) * abs(elastic_shear_stress(D_c, u_c, A))
    if alpha1_stress_term:
        sigma_c += alpha1 * u_c * PD
    gp = kinetic_pressure_coefficient(x, p)[0]
    eta1 = shear_viscosity(x, p)
    f = T / v_s
    e_p, e_s = gp * f * f, eta1 * f
    return {
        "T_g": T, "alpha": alpha, "u_c": u_c, "Delta_c": D_c, "P_c": P_c, "sigma_c": sigma_c,
        "e_p": e_p, "e_s": e_s, "P": P_c + e_p * v_s**2, "sigma_s": sigma_c + e_s * v_s**2,
    }
