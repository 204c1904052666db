"""Pieces shared by the model levels in fixed principal axes (the hot path).

Plain float arithmetic (complex-safe for the complex-step Jacobian). Signs:
elastic strain ``u_i`` tension-positive, ``Delta = -(u_1 + u_2 + u_3)``,
stresses compression-positive.
"""

from __future__ import annotations

import math

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.material.elastic import stiffness_B
from gsh_lab.models.base import BreakdownEvent, Kernel

#: parameters every principal-axes level reads (the paper's sets I-III give them)
ELEMENT_PARAMETERS = (
    "B0", "B_over_A", "rho_bar_over_rho_cp", "B_exponent", "alpha_bar0", "alpha1_bar0",
    "lambda0_sqrt_eta10_over_gamma10", "lambda_over_lambda1", "a_alpha", "a_alpha1",
    "a_lambda", "a_eta", "a_gamma",
)

#: the model option every principal-axes level has
ALPHA1_OPTION = {
    "alpha1_stress_term": (
        False,
        "include -alpha1 u*_ij P_Delta in the deviatoric stress [2c-2a] "
        "(the paper neglects it; with sets I-III it is not small)",
    ),
}


class ElementKernel(Kernel):
    """The constants every principal-axes kernel reads, resolved once per sample."""

    def __init__(self, level, x0: float):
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
        self.inv_ratio = 1.0 / p["lambda_over_lambda1"]
        self.alpha1_term = bool(level.options["alpha1_stress_term"])
        self.convexity = (2.0 * p["B_over_A"]) ** 0.5

    # -- generated partial derivatives (the exact Jacobian of ElementSystem) --------
    def generated_constants(self, Ta2: float) -> dict:
        """Constants of :func:`gsh_lab.models._element_generated.build` this kernel sets."""
        return {k: getattr(self, k) for k in (
            "x0", "B0", "xb", "nB", "inv_BA", "ab0", "a_alpha", "a10", "a_alpha1", "inv_ratio")}

    def partials_function(self, Ta2: float = 0.0):
        """``partials(y, v)``: the generated partials at fixed rates (a flat list, layout in
        :mod:`gsh_lab.models._element_generated`), or None where none are generated."""
        return None

    #: the stem of this level's builders in :mod:`gsh_lab.models._rates_generated`
    RATES_STEM: str | None = None

    def rates_variant(self) -> str | None:
        """Name of this kernel's builder in :mod:`gsh_lab.models._rates_generated` (the
        level, ``alpha1_stress_term`` and, with ``T_g`` a state, ``T_alpha = 0`` or not), or
        None where none is generated."""
        if self.RATES_STEM is None:
            return None
        stem = f"{self.RATES_STEM}_a{int(self.alpha1_term)}"
        return stem if self.RATES_STEM == "hypoplastic" else f"{stem}_t{int(bool(self.Talpha))}"

    def rates_functions(self, Ta2: float = 0.0, arrays: bool = False):
        """``(rates, known, state)``: the generated right-hand sides of
        :mod:`gsh_lab.models._rates_generated` over this kernel's constants and the stage's
        ``T_a^2`` (cached per ``T_a``), or None where none are generated. ``arrays``: built
        on numpy's ``exp``, ``sqrt``, ``maximum``, for arrays of states (call them with
        ``_guard=False``)."""
        cache = self.__dict__.setdefault("_rates_functions", {})
        key = (float(Ta2), arrays)
        if key not in cache:
            name = self.rates_variant()
            extra = dict(_exp=np.exp, _sqrt=np.sqrt, _max=np.maximum) if arrays else {}
            cache[key] = None if name is None else build_generated(
                "gsh_lab.models._rates_generated", f"build_{name}",
                self.generated_constants(Ta2), **extra)
        return cache[key]

    def axisymmetric_rates_function(self, Ta2: float = 0.0):
        """``(strain, held)`` of :mod:`gsh_lab.models._axisymmetric_rates_generated` over this
        kernel's constants and the stage's ``T_a^2`` (cached per ``T_a``): the right-hand
        sides of an axisymmetric stage, the radial components held alike, with the axial
        rate known or the axial row held too
        (:meth:`gsh_lab.models.element.ElementSystem._axisymmetric_fast`); None where none
        is generated (every level but the relaxational one with ``T_alpha = 0``)."""
        name = self.rates_variant()
        if name not in AXISYMMETRIC_RATES_VARIANTS:
            return None
        cache = self.__dict__.setdefault("_axisymmetric_rates", {})
        key = float(Ta2)
        if key not in cache:
            cache[key] = build_generated("gsh_lab.models._axisymmetric_rates_generated",
                                         f"build_{name}", self.generated_constants(Ta2))
        return cache[key]

    def in_generated_domain(self, y, Ta2: float = 0.0) -> bool:
        """Is ``y`` inside the domain the generated partials describe (no floor of
        :func:`density_and_stiffness` or :func:`elastic_strain` active)?"""
        x = self.x0 * math.exp(-(y[0] + y[1] + y[2]))
        return 1.0 - x >= R_MIN and x - self.xb >= R_MIN and -(y[3] + y[4] + y[5]) >= D_MIN

_E = math.e
#: the variants with an axisymmetric right-hand side (tools/generate_axisymmetric_rates.py)
AXISYMMETRIC_RATES_VARIANTS = ("relaxational_a0_t0", "relaxational_a1_t0")
R_MIN = 1e-12  # floor of r and (x - x_bar) when evaluating outside the density window
D_MIN = 1e-15  # floor of Delta when evaluating outside the elastic domain


def generated_partials(kernel, Ta2: float) -> dict:
    """The generated functions of :mod:`gsh_lab.models._element_generated` built over the
    constants of ``kernel`` (:meth:`ElementKernel.generated_constants`) and the stage's
    ``T_a^2``; a dict by variant name (built once per kernel and ``T_a``, as
    :meth:`ElementKernel.rates_functions`: every stage of a sample shares them)."""
    cache = kernel.__dict__.setdefault("_generated_partials", {})
    key = float(Ta2)
    if key not in cache:
        from gsh_lab.models import _element_generated as gen

        code = gen.build.__code__
        consts = kernel.generated_constants(Ta2)
        cache[key] = gen.build(*(float(consts.get(name, 0.0)) for name in
                                 code.co_varnames[:code.co_argcount] if name[0] != "_"))
    return cache[key]


_BUILDERS: dict = {}


def build_generated(module: str, builder: str, consts: dict, **extra):
    """Call the generated ``module.builder`` with the constants it names (from ``consts``,
    0.0 where absent) and ``extra`` keyword arguments."""
    got = _BUILDERS.get((module, builder))
    if got is None:
        import importlib

        fn = getattr(importlib.import_module(module), builder)
        code = fn.__code__
        names = tuple(n for n in code.co_varnames[:code.co_argcount] if n[0] != "_"
                      and n != "known_rates")
        got = _BUILDERS[(module, builder)] = (fn, names)
    fn, names = got
    return fn(*[float(consts.get(n, 0.0)) for n in names], **extra)


def density_and_stiffness(x0, eps_ll, xb, nB, B0, inv_BA):
    """``x = x0 exp(-eps_ll)``, ``r = 1 - x``, ``B(x)`` [2b-4], ``d ln B/dx``, ``A = B/(B/A)``.

    ``r`` and ``x - x_bar`` are floored at :data:`R_MIN` so that states outside
    the density window (seen only by trial steps; events stop the stage) stay
    finite.
    """
    x = x0 * _E ** (-eps_ll)
    r = 1.0 - x
    if r.real < R_MIN:
        r = R_MIN
    xs = x - xb
    if xs.real < R_MIN:
        xs = R_MIN
    B = B0 * (xs / r) ** nB
    dlnB = nB * (1.0 / xs + 1.0 / r)
    return x, r, B, dlnB, B * inv_BA


def elastic_strain(u1, u2, u3):
    """``Delta``, the deviator ``u*_i`` and ``u_s^2`` of the principal elastic strain."""
    D = -(u1 + u2 + u3)
    if D.real < D_MIN:
        D = D_MIN
    m = D / 3.0
    d1, d2, d3 = u1 + m, u2 + m, u3 + m
    return D, d1, d2, d3, d1 * d1 + d2 * d2 + d3 * d3


def stress_terms(B, A, D, d1, d2, d3, us2, oma, alpha1, dalpha_dx, dalpha1_dx, dlnB, alpha1_term):
    """Total stress [2c-2, 2c-2a] and the coefficients of its time derivative.

    ``sigma_i = (1 - alpha) pi_i [- alpha1 u*_i P_Delta]`` with ``pi_i`` of [2b-2a].
    At fixed ``T_g``,

        d sigma_i/dt = cD_i dDelta/dt + wt_i Aq sum_k u*_k du*_k/dt + diag du*_i/dt + cx_i dx/dt

    Returns ``(sigma, cD, wt, diag, cx, Aq, PD, phi)``.
    """
    sq = D**0.5
    PD = sq * (B * D + A * us2 / (2.0 * D))  # [2b-2b]
    tAs = 2.0 * A * sq
    phi = (PD - tAs * d1, PD - tAs * d2, PD - tAs * d3)  # [2b-2a]
    dPD_dD = 1.5 * B * sq - A * us2 / (4.0 * D * sq)
    Aq = A / sq
    cxf = oma * dlnB - dalpha_dx
    s1, s2, s3 = oma * phi[0], oma * phi[1], oma * phi[2]
    cD = [oma * (dPD_dD - Aq * d1), oma * (dPD_dD - Aq * d2), oma * (dPD_dD - Aq * d3)]
    wt = [oma, oma, oma]
    diag = -oma * tAs
    cx = [phi[0] * cxf, phi[1] * cxf, phi[2] * cxf]
    if alpha1_term:
        d = (d1, d2, d3)
        s1, s2, s3 = s1 - alpha1 * d1 * PD, s2 - alpha1 * d2 * PD, s3 - alpha1 * d3 * PD
        g = PD * (dalpha1_dx + alpha1 * dlnB)
        for i in range(3):
            cD[i] -= alpha1 * d[i] * dPD_dD
            wt[i] = oma - alpha1 * d[i]
            cx[i] -= d[i] * g
        diag -= alpha1 * PD
    return (s1, s2, s3), cD, wt, diag, cx, Aq, PD, phi


def linear_rate_matrix(c) -> list[list[float]]:
    """``L = d sigmadot/d v`` at fixed ``T_g`` (or ``|v_s|``) from a level's evaluation
    terms ``c`` ([2c-7, 2c-8]; the layout of :meth:`ElementKernel.evaluate`'s terms:
    ``x, 1 - alpha, alpha1, d1..d3, A_q, cD, wt, diag, cx``): the part of the stress rate's
    structure ``s0 + L v + N phi`` that the hypoplastic and the relaxational level share."""
    x, oma, alpha1, d1, d2, d3, Aq = c[0], c[2], c[4], c[8], c[9], c[10], c[12]
    cD, wt, diag, cx = c[14], c[15], c[16], c[17]
    a = (-oma + alpha1 * d1, -oma + alpha1 * d2, -oma + alpha1 * d3)  # d Ddot/d v_j
    b = (Aq * oma * d1, Aq * oma * d2, Aq * oma * d3)  # dS/d v_j
    dg, off = diag * oma, -diag * oma / 3.0
    L = []
    for i in range(3):
        ci, wi, ei = cD[i], wt[i], off - cx[i] * x
        row = [ci * a[0] + wi * b[0] + ei, ci * a[1] + wi * b[1] + ei,
               ci * a[2] + wi * b[2] + ei]
        row[i] += dg
        L.append(row)
    return L


def deviator(v1, v2, v3):
    """``v_ll``, the deviator ``v*_i`` and ``v_s = sqrt(v*_ij v*_ij)`` of principal rates."""
    vll = v1 + v2 + v3
    t = vll / 3.0
    w1, w2, w3 = v1 - t, v2 - t, v3 - t
    return vll, w1, w2, w3, (w1 * w1 + w2 * w2 + w3 * w3) ** 0.5


def consolidated_state(kernel, x0, stress0, oma, params, extra_state):
    """State at zero strain whose total stress is ``stress0`` [Pa, compression-positive].

    ``oma`` is ``1 - alpha`` at the start (the isotropic guess uses it);
    ``extra_state`` is appended after the six strain components (e.g. ``[T_g0]``).
    Raises :class:`InputError` if no elastic state inside the yield surface holds it.
    """
    s = np.asarray(stress0, dtype=float)
    p0 = float(s.mean())
    B = stiffness_B(x0, params["B0"], params["rho_bar_over_rho_cp"], params["B_exponent"])
    # isotropic part: (1 - alpha) B Delta^1.5 = p0  [2b-2b with u_s = 0]
    D0 = (p0 / (oma * B)) ** (2.0 / 3.0)
    u = np.full(3, -D0 / 3.0)
    extra = list(extra_state)

    def state(u_):
        return np.concatenate([np.zeros(3), u_, extra])

    if np.ptp(s) > 1e-14 * p0:
        from scipy.optimize import root

        def residual(u_):
            return (np.array(kernel.stress(kernel.prepare(state(u_)))) - s) / p0

        u = root(residual, u, method="hybr", options={"xtol": 1e-14}).x
    y0 = state(u)
    c = kernel.prepare(y0)
    got = np.array(kernel.stress(c), dtype=float)
    if not np.allclose(got, s, rtol=1e-10, atol=0.0):
        raise InputError(
            f"no elastic state holds the initial stress {s.tolist()} Pa at rho/rho_cp = {x0:.6g}",
            path="stress",
        )
    D, _, _, _, us2 = elastic_strain(u[0], u[1], u[2])
    if math.sqrt(us2) >= D * math.sqrt(2.0 * params["B_over_A"]):
        raise InputError(
            "initial stress lies outside the yield (convexity) surface [2b-3]", path="stress"
        )
    return y0


def common_events(kernel) -> list[BreakdownEvent]:
    """Breakdown events every principal-axes level shares (density window, Delta, yield)."""
    x0, xb, conv = kernel.x0, kernel.xb, kernel.convexity
    x_lp = (9.0 * xb + 11.0) / 20.0

    def density(y):
        return x0 * math.exp(-(y[0] + y[1] + y[2]))

    def density_low(y):
        return density(y) / x_lp - 1.0

    def density_high(y):
        return 1.0 - density(y)

    def delta_positive(y):
        return -(y[3] + y[4] + y[5])

    def compression(y):
        return min(kernel.stress(kernel.prepare(y)))  # Pa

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
            "Delta_vanished", delta_positive,
            "elastic compression Delta reached 0: the sample lost all elastic stress",
        ),
        BreakdownEvent(
            "tension", compression,
            "a principal stress fell to zero: a granular sample cannot carry tension",
        ),
        BreakdownEvent(
            "yield_surface", convexity,
            "yield (convexity) surface breached: u_s/Delta reached sqrt(2B/A) [2b-3]",
        ),
    ]
