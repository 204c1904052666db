"""Closed forms of the hypoplastic regime: critical state, approach to it, load/unload.

These are the paper's own analytic results (Sec. 3.1-3.2), used as test
oracles and for quick checks (``gsh-lab params show``, protocol warnings).
Densities as ``x = rho/rho_cp``; stresses compression-positive [Pa].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gsh_lab.material.elastic import elastic_pressure, elastic_shear_stress, stiffness_B
from gsh_lab.material.parameters import ParameterSet
from gsh_lab.material.transport import alpha1_bar, alpha_bar, lambda_f


@dataclass(frozen=True)
class Coefficients:
    """Hypoplastic coefficients at one density (``h = 1``, ``alpha`` saturated)."""

    x: float
    alpha: float
    alpha1: float
    lambda_f: float
    lambda1_f: float
    B: float
    A: float


def coefficients(params: ParameterSet, x: float) -> Coefficients:
    p = params.values
    lf = lambda_f(x, p["lambda0_sqrt_eta10_over_gamma10"], p["a_lambda"], p["a_eta"], p["a_gamma"])
    B = stiffness_B(x, p["B0"], p["rho_bar_over_rho_cp"], p["B_exponent"])
    return Coefficients(
        x=x,
        alpha=alpha_bar(x, p["alpha_bar0"], p["a_alpha"]),
        alpha1=alpha1_bar(x, p["alpha1_bar0"], p["a_alpha1"]),
        lambda_f=lf,
        lambda1_f=lf / p["lambda_over_lambda1"],
        B=B,
        A=B / p["B_over_A"],
    )


@dataclass(frozen=True)
class CriticalState:
    x: float
    u_c: float  # [3b-3a]
    Delta_c: float  # [3b-3a]
    P_c: float  # [3b-4a], Pa
    sigma_c: float  # [3b-4a], Pa (Frobenius norm of the stress deviator)
    q_c: float  # triaxial compression: sqrt(3/2) sigma_c
    sigma_r_c: float  # radial stress of the triaxial-compression critical state, P_c - q_c/3

    @property
    def stress_ratio(self) -> float:
        """``q/p`` at the critical state (triaxial compression)."""
        return self.q_c / self.P_c

    @property
    def friction_angle(self) -> float:
        """Critical (dynamic) friction angle in triaxial compression, degrees:
        ``sin(phi) = 3 M/(6 + M)`` with ``M = q/p`` (:func:`friction_angle_from_ratio`)."""
        return friction_angle_from_ratio(self.stress_ratio)


def critical_state(params: ParameterSet, x: float, alpha1_stress_term: bool = False):
    """Critical state at density ``x`` [3b-3a, 3b-4a, 3b-3c].

    ``u_c = (1-alpha)/(lambda f)``, ``Delta_c = u_c alpha1/(lambda1 f)``,
    ``P_c = (1-alpha) P_Delta(Delta_c, u_c)``, ``sigma_c = (1-alpha) pi_s(Delta_c, u_c)``
    (plus ``alpha1 u_c P_Delta`` if the alpha1 stress term is on [2c-2b]).
    """
    c = coefficients(params, x)
    u_c = (1.0 - c.alpha) / c.lambda_f
    D_c = u_c * c.alpha1 / c.lambda1_f
    PD = elastic_pressure(D_c, u_c, c.B, c.A)
    P_c = (1.0 - c.alpha) * PD
    sigma_c = (1.0 - c.alpha) * elastic_shear_stress(D_c, u_c, c.A)
    if alpha1_stress_term:
        sigma_c += c.alpha1 * u_c * PD
    q_c = math.sqrt(1.5) * sigma_c
    return CriticalState(x, u_c, D_c, P_c, sigma_c, q_c, P_c - q_c / 3.0)


def admissible_density_range(params: ParameterSet) -> tuple[float, float]:
    """Densities ``x`` where the hypoplastic level is valid: ``rho_lp < rho < rho_cp``
    and ``alpha_bar < 1`` (``alpha_bar0 r^a_alpha < 1``), slightly inset."""
    p = params.values
    lo = params.rho_lp_ratio
    a0, a = p["alpha_bar0"], p["a_alpha"]
    if a0 >= 1.0 and a > 0.0:
        lo = max(lo, 1.0 - (1.0 / a0) ** (1.0 / a))
    return lo * (1 + 1e-12), 1.0 - 1e-9


def critical_density_at_radial_stress(
    params: ParameterSet, sigma_r: float, alpha1_stress_term: bool = False
) -> float | None:
    """Density ``x`` of the triaxial-compression critical state at radial stress ``sigma_r``.

    Returns None if no critical state with that radial stress lies in the
    window ``(rho_lp, rho_cp)`` -- e.g. set I at 100 kPa, where it would lie
    below ``rho_lp`` (note Sec. 9).
    """
    from scipy.optimize import brentq

    bracket = _radial_stress_bracket(params, sigma_r, alpha1_stress_term)
    if bracket is None:
        return None
    f, lo, hi = bracket
    return brentq(f, lo, hi, xtol=1e-14)


def critical_state_reachable(
    params: ParameterSet, sigma_r: float, alpha1_stress_term: bool = False
) -> bool:
    """Whether a triaxial-compression critical state with radial stress ``sigma_r`` lies
    in the window ``(rho_lp, rho_cp)``: ``critical_density_at_radial_stress(...) is not
    None``, decided from the window's two ends (no root search: two critical states
    instead of about a dozen, for the scene builder's check of every drained triaxial
    stage)."""
    return _radial_stress_bracket(params, sigma_r, alpha1_stress_term) is not None


def _radial_stress_bracket(params: ParameterSet, sigma_r: float, alpha1_stress_term: bool):
    """``(f, lo, hi)``: ``f(x) = log(sigma_r_c(x) / sigma_r)`` changes sign (or is zero)
    over the admissible densities ``[lo, hi]``; ``None`` if it does not."""
    lo, hi = admissible_density_range(params)
    if lo >= hi:
        return None

    def f(x):
        return math.log(critical_state(params, x, alpha1_stress_term).sigma_r_c / sigma_r)

    if f(lo) * f(hi) > 0.0:
        return None
    return f, lo, hi


def angle_of_repose(params: ParameterSet, x: float) -> float:
    """Angle of repose at density ``x``, degrees: ``tan(phi_re) = sigma_c/(sqrt(2) P_c)``
    (Sec. "Angle of Stability and Angle of Repose"); below the angle of stability [sb12]
    because the critical state is an elastic solution."""
    cs = critical_state(params, x)
    return math.degrees(math.atan(cs.sigma_c / (math.sqrt(2.0) * cs.P_c)))


def approach_at_constant_density(params: ParameterSet, x: float, Delta0: float, eps_s):
    """Approach to the critical state at constant density [3b-6].

    ``eps_s = v_s t`` (Frobenius shear strain). Returns ``(u_s, Delta)``:
    ``u_s = u_c (1 - exp(-lambda f eps_s))``,
    ``Delta = Delta_c (1 + f1 exp(-lambda f eps_s) + f2 exp(-lambda1 f eps_s))``,
    ``f1 = lambda1/(lambda - lambda1)``, ``f2 = Delta0/Delta_c - lambda/(lambda - lambda1)``.
    Works on numpy arrays.
    """
    import numpy as np

    c = coefficients(params, x)
    cs = critical_state(params, x)
    ratio = params.values["lambda_over_lambda1"]  # lambda/lambda1
    f1 = 1.0 / (ratio - 1.0)
    f2 = Delta0 / cs.Delta_c - ratio / (ratio - 1.0)
    eps_s = np.asarray(eps_s, dtype=float)
    u_s = cs.u_c * (1.0 - np.exp(-c.lambda_f * eps_s))
    Delta = cs.Delta_c * (
        1.0 + f1 * np.exp(-c.lambda_f * eps_s) + f2 * np.exp(-c.lambda1_f * eps_s)
    )
    return u_s, Delta


# ---------------------------------------------------------------------------------------------
# triaxial-compression stress ratios, friction angles and the critical-state line
# (closed forms of [2b-1], [2b-3], [3b-3a], [3b-4a], [3b-3cA]; the calibration of
# gsh_lab.experiments.critical builds on them)
# ---------------------------------------------------------------------------------------------


def friction_angle_from_ratio(M: float) -> float:
    """Friction angle [deg] of the triaxial-compression stress ratio ``M = q/p``:
    ``sin(phi) = 3 M/(6 + M)``."""
    return math.degrees(math.asin(3.0 * M / (6.0 + M)))


def ratio_from_friction_angle(phi_deg: float) -> float:
    """Triaxial-compression stress ratio ``M = q/p = 6 sin(phi)/(3 - sin(phi))`` of the
    friction angle ``phi_deg`` [deg] (inverse of :func:`friction_angle_from_ratio`)."""
    s = math.sin(math.radians(phi_deg))
    return 6.0 * s / (3.0 - s)


def yield_cap_stress_ratio(B_over_A: float) -> float:
    """Largest triaxial-compression ``q/p`` an elastic state has: ``sqrt(3 A/B)``.

    The yield (convexity) surface [2b-3] caps ``pi_s/P_Delta`` at ``sqrt(2A/B)``; in
    triaxial compression ``q = sqrt(3/2) sigma_s``, and on the hypoplastic level the total
    stress is ``(1 - alpha) pi`` (without the optional ``alpha1 u* P_Delta`` stress term),
    so ``q/p <= sqrt(3/2) sqrt(2A/B) = sqrt(3A/B)``: 1.342 (33.2 deg) for ``B/A = 5/3``.
    """
    return math.sqrt(3.0 / B_over_A)


def critical_strain_ratio(M: float, B_over_A: float) -> float:
    """``k = Delta_c/u_c`` of a critical state with triaxial stress ratio ``M = q/p``.

    Inverts [3b-3cA], ``pi_c/P_Delta^c = 4/(2 (B/A) k + 1/k)``, for the root inside the
    yield surface [2b-3] (``k >= 1/sqrt(2B/A)``; the stress ratio falls as ``k`` grows
    there)::

        k = [4/s + sqrt(16/s^2 - 8 B/A)] / (4 B/A),   s = M/sqrt(3/2)

    Raises ValueError if ``M`` is not below the yield cap :func:`yield_cap_stress_ratio`.
    """
    if not 0.0 < M < yield_cap_stress_ratio(B_over_A):
        raise ValueError(
            f"stress ratio {M:.6g} ({friction_angle_from_ratio(M) if M > 0 else 0:.3f} deg) "
            f"is not inside (0, sqrt(3A/B)) = (0, {yield_cap_stress_ratio(B_over_A):.6g}) "
            f"for B/A = {B_over_A:g}: no elastic critical state has it [2b-3]")
    s = M / math.sqrt(1.5)
    b = B_over_A
    return (4.0 / s + math.sqrt(16.0 / s**2 - 8.0 * b)) / (4.0 * b)


def critical_ratio_exponent(params: ParameterSet) -> float:
    """Exponent of ``r = 1 - rho/rho_cp`` in ``Delta_c/u_c`` [3b-3a].

    ``Delta_c/u_c = alpha1/(lambda1 f) ∝ r^(a_alpha1 - a_lambda - (a_gamma - a_eta)/2)``
    ([DD], [Tcf]); the critical friction angle is independent of the density exactly when
    this is zero, ``a_alpha1 = a_lambda + (a_gamma - a_eta)/2`` (``a_alpha1 = a_lambda``
    for sets with ``a_eta = a_gamma``). The paper's text after [3b-3cA] writes the
    condition as ``2(a_3 - a_2) = a_5 - a_4``; with [DD] as printed (``lambda ∝ r^a_3``,
    ``eta_1 ∝ r^-a_4``, ``gamma_1 ∝ r^-a_5``) the sign of the left side is the other one.
    """
    p = params.values
    return p["a_alpha1"] - p["a_lambda"] - 0.5 * (p["a_gamma"] - p["a_eta"])


def critical_void_ratio(params: ParameterSet, p: float) -> float | None:
    """Void ratio ``e_c`` of the critical state with mean stress ``P_c = p`` [Pa] [3b-4a].

    ``P_c(rho)`` is solved for the density in the admissible window (``rho_lp < rho <
    rho_cp``, ``alpha < 1``) and converted with the set's ``rho_cp/rho_g``; None if no
    critical state in the window has that mean stress. (Without the alpha1 stress term;
    ``P_c`` does not depend on it.)
    """
    from scipy.optimize import brentq

    lo, hi = admissible_density_range(params)
    if not (lo < hi and p > 0.0):
        return None

    def f(x):
        return math.log(critical_state(params, x).P_c / p)

    try:
        f_lo, f_hi = f(lo), f(hi)
    except (ValueError, ZeroDivisionError, OverflowError):
        return None
    if not (math.isfinite(f_lo) and math.isfinite(f_hi)) or f_lo * f_hi > 0.0:
        return None
    return params.void_ratio(brentq(f, lo, hi, xtol=1e-14))


def critical_state_line(params: ParameterSet, pressures) -> list[float | None]:
    """:func:`critical_void_ratio` at each mean stress of ``pressures`` [Pa]."""
    return [critical_void_ratio(params, float(p)) for p in pressures]
