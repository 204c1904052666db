"""Elastic energy and elastic stress of GSH (the paper's Sec. 2.2, "The Energy").

Pure functions of the state. Arguments are floats or numpy arrays (and, for
the complex-step Jacobian, complex numbers): only arithmetic operators are
used. Signs follow the paper: the elastic strain ``u_ij`` is tension-positive
with ``Delta = -u_ll > 0`` under compression; the elastic stress ``pi_ij`` is
compression-positive.

Symbols: ``Delta`` [-], ``u_s = sqrt(u*_ij u*_ij)`` [-] (a Frobenius norm),
``B``, ``A`` [Pa], densities as ``x = rho/rho_cp`` [-].
"""

from __future__ import annotations


def rho_lp_ratio(rho_bar_ratio):
    """Random-loose density ``rho_lp/rho_cp`` from ``rho_bar/rho_cp``.

    Inverts the definition below [2b-3]: ``rho_bar = (20 rho_lp - 11 rho_cp)/9``,
    so ``rho_lp = (9 rho_bar + 11 rho_cp)/20``.
    """
    return (9.0 * rho_bar_ratio + 11.0) / 20.0


def rho_bar_ratio_from_lp(rho_lp_ratio_value):
    """Inverse of :func:`rho_lp_ratio`: ``rho_bar/rho_cp = (20 rho_lp/rho_cp - 11)/9``."""
    return (20.0 * rho_lp_ratio_value - 11.0) / 9.0


def stiffness_B(x, B0, rho_bar_ratio, exponent=0.15):
    """Compressional stiffness ``B(rho) = B0 [(rho - rho_bar)/(rho_cp - rho)]^0.15`` [2b-4].

    Parameters
    ----------
    x : density ratio ``rho/rho_cp`` (must lie in ``(rho_bar/rho_cp, 1)``)
    B0 : Pa
    rho_bar_ratio : ``rho_bar/rho_cp``
    exponent : the paper's 0.15 (a parameter here, so overriding it works)

    Returns
    -------
    B in Pa.
    """
    return B0 * ((x - rho_bar_ratio) / (1.0 - x)) ** exponent


def shear_stiffness_A(B, B_over_A):
    """Shear stiffness ``A = B / (B/A)`` [Pa]; the paper takes ``B/A`` density independent."""
    return B / B_over_A


def elastic_energy(Delta, u_s, B, A):
    """Elastic energy density ``w_Delta = sqrt(Delta) (2/5 B Delta^2 + A u_s^2)`` [2b-2], J/m^3."""
    return Delta**0.5 * (0.4 * B * Delta**2 + A * u_s**2)


def elastic_pressure(Delta, u_s, B, A):
    """Elastic pressure ``P_Delta = sqrt(Delta) (B Delta + A u_s^2/(2 Delta))`` [2b-2b], Pa."""
    return Delta**0.5 * (B * Delta + A * u_s**2 / (2.0 * Delta))


def elastic_shear_stress(Delta, u_s, A):
    """Magnitude of the elastic shear stress ``pi_s = 2 A sqrt(Delta) u_s`` [2b-2b], Pa.

    The paper writes ``pi_s = -2 A sqrt(Delta) u_s`` (the sign of the deviator
    relative to ``u*``); this returns the magnitude ``sqrt(pi*_ij pi*_ij)`` for
    ``u_s >= 0``.
    """
    return 2.0 * A * Delta**0.5 * u_s


def elastic_stress_principal(Delta, u_dev, B, A):
    """Principal elastic stress ``pi_i = P_Delta - 2 A sqrt(Delta) u*_i`` [2b-2a], Pa.

    Parameters
    ----------
    Delta : elastic compression ``-u_ll``
    u_dev : sequence of the three principal deviatoric elastic strains ``u*_i``
        (tension-positive, summing to zero)

    Returns
    -------
    list of three compression-positive principal stresses.
    """
    u_s2 = u_dev[0] ** 2 + u_dev[1] ** 2 + u_dev[2] ** 2
    sq = Delta**0.5
    P = sq * (B * Delta + A * u_s2 / (2.0 * Delta))
    return [P - 2.0 * A * sq * u for u in u_dev]


def convexity_limit(B_over_A):
    """Largest elastic strain ratio ``u_s/Delta = sqrt(2 B/A)`` of a convex energy [2b-3]."""
    return (2.0 * B_over_A) ** 0.5


def convexity_margin(Delta, u_s, B_over_A):
    """``1 - (u_s/Delta)/sqrt(2 B/A)``: positive inside the static yield surface [2b-3]."""
    return 1.0 - u_s / (Delta * (2.0 * B_over_A) ** 0.5)


def stress_ratio_from_strain_ratio(ratio, B_over_A):
    """``pi_s/P_Delta`` as a function of ``Delta/u_s`` [2b-1].

    ``4 P_Delta/pi_s = 2 (B/A)(Delta/u_s) + u_s/Delta``.
    """
    return 4.0 / (2.0 * B_over_A * ratio + 1.0 / ratio)


def angle_of_stability(B_over_A):
    """Angle of stability ``tan(phi_st) = sqrt(A/B)`` [sb12], radians."""
    import math

    return math.atan((1.0 / B_over_A) ** 0.5)
