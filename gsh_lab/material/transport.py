"""Transport coefficients of GSH and their density and temperature dependence
(the paper's Sec. 2.3, "The Dynamics": [2c-3], [DD], [2c-6], [Tcf]).

Density enters only through ``r = 1 - rho/rho_cp``. The paper names the
exponents ``a1 ... a5``; ``a1`` is also the exponent of ``b(rho)`` in [2b-5],
so here they are ``a_alpha, a_alpha1, a_lambda, a_eta, a_gamma``.

Pure functions; arithmetic only, so floats, numpy arrays and complex numbers
all work.
"""

from __future__ import annotations


def alpha_bar(x, alpha_bar0, a_alpha):
    """Saturated softening coefficient ``alpha_bar = alpha_bar0 r^a_alpha`` [DD]."""
    return alpha_bar0 * (1.0 - x) ** a_alpha


def alpha1_bar(x, alpha1_bar0, a_alpha1):
    """Saturated dilatancy coefficient ``alpha1_bar = alpha1_bar0 r^a_alpha1`` [DD]."""
    return alpha1_bar0 * (1.0 - x) ** a_alpha1


def lambda_f(x, lambda0_f0, a_lambda, a_eta, a_gamma, h=1.0):
    """Relaxation coefficient times ``f``: ``lambda f`` [DD, Tcf].

    ``lambda = lambda0 r^a_lambda`` and ``f = sqrt(eta1/gamma1)/h`` with
    ``eta1 = eta10 r^-a_eta``, ``gamma1 = gamma10 r^-a_gamma``, hence
    ``lambda f = lambda0 sqrt(eta10/gamma10) r^(a_lambda + (a_gamma - a_eta)/2) / h``.
    ``lambda0_f0`` is the parameter sets' ``lambda0 sqrt(eta10/gamma10)``
    (dimensionless: in the hypoplastic level ``lambda T_g = lambda f |v_s|``).
    """
    return lambda0_f0 * (1.0 - x) ** (a_lambda + 0.5 * (a_gamma - a_eta)) / h


def temperature_saturation(T_g, T_alpha):
    """``alpha/alpha_bar = alpha1/alpha1_bar = T_g/(T_alpha + T_g)`` [2c-3]."""
    return T_g / (T_alpha + T_g)


def h_squared(T_g, gamma0_over_gamma1):
    """``h^2 = 1 + gamma0/(gamma1 T_g)`` [2c-6]; ``h -> 1`` in the hypoplastic regime."""
    return 1.0 + gamma0_over_gamma1 / T_g
