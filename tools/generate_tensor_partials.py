"""Generate ``gsh_lab/models/_tensor_generated.py`` (development time only; needs sympy).

The equations of the full-tensor element (:mod:`gsh_lab.models.tensor`) are
restated symbolically, in the physical domain (no floors: ``rho_bar < rho <
rho_cp``, ``Delta > 0``, ``T_g > 0``), for both levels the tensor element
covers:

* [2c-7]  ``dDelta/dt = -(1-alpha) v_ll + alpha1 u*_ij v*_ij - lambda1 T_g Delta``
* [2c-8]  ``du*_ij/dt = (1-alpha) v*_ij - lambda T_g u*_ij``
* [Tg2]   relaxational: ``dT_g/dt = -R_T/h^2 (h^2 T_g^2 - T_c^2 - h_a^2 T_a^2)`` in the
  kernel's form; hypoplastic: ``T_g = f |v_s|`` (``lambda T_g = lambda f |v_s|``)
* [2b-2a, 2b-2b, 2c-2a, 2c-3]  ``sigma_ij = (1-alpha) pi_ij - a1t alpha1 u*_ij P_Delta``,
  ``alpha = alpha_bar T_g/(T_alpha + T_g)`` (relaxational; ``T_alpha = 0``: saturated)

State (Voigt ``xx, yy, zz, yz, xz, xy``, tension-positive): ``eps_ij`` (6),
``u_ij`` (6) [, ``T_g``]. The model options enter as constants of
:func:`build`, so one function per level covers every variant:
``a1t = 1`` or ``0`` (option ``alpha1_stress_term``), ``Talpha = 0`` (then
``T_g/(0 + T_g) = 1`` and its derivative 0 exactly), ``Ta2 = 0`` or not (the
ambient source term vanishes identically at 0).

What is generated, at FIXED tension-positive rates ``v`` (six Voigt components):

* ``partials(y, v)`` -> ``ydot, sdot, dydot_dy, dydot_dv, dsdot_dy, dsdot_dv``
  (``n x n``, ``n x 6``, ``6 x n``, ``6 x 6``; nested lists);
* ``stress_partials(y)`` -> ``sigma, dsigma_dy`` (for the drift correction).

``sdot`` is **not** the hand-written coefficients of :meth:`TensorKernel.prepare`
(``cD, wt, diag, cx, cT``) restated: it is formed here as the chain rule
``sum_j d sigma/d y_j  ydot_j`` of the stress itself, so the generated
``sdot`` and ``dsdot_dv`` are an independent second path for the kernel's
``sdot`` and its ``J = d sdot/d v`` (``tests/test_jacobian_tensor.py``).

Keeping it fast (about 25 s for both levels): the strains enter only through
``eps_ll = eps_xx + eps_yy + eps_zz`` (the density), so everything is
differentiated with respect to the compact state ``(eps_ll, u_ij, [T_g])``
(8 or 7 symbols instead of 13 or 12), and the three ``eps_xx, eps_yy, eps_zz``
columns are the ``eps_ll`` column repeated, the shear-strain columns are zero,
and the ``eps`` rows of ``dydot/dv`` are the identity; these structural entries
are printed as such, only the rest goes through ``sympy.cse`` (without its
``optimizations="basic"``, which takes 40 times as long for no shorter code).

The closed system (held stresses, the unknown rates ``v_S``) is assembled in
:meth:`gsh_lab.models.tensor.TensorElementSystem.jacobian` by the implicit
function theorem from these pieces.

Run from the repository root (``pip install ".[dev]"`` provides sympy)::

    python tools/generate_tensor_partials.py

``tests/test_jacobian_tensor.py`` checks the generated code against the
hand-written kernel and the complex-step Jacobian, and that the generated file
carries this generator's sha256.
"""

from __future__ import annotations

import time
from pathlib import Path

import sympy as sp
from _codegen import generator_digest, python_printer

OUT = Path(__file__).resolve().parents[1] / "gsh_lab" / "models" / "_tensor_generated.py"

MULT = (1, 1, 1, 2, 2, 2)
DIAG = (1, 1, 1, 0, 0, 0)

COMMON = sp.symbols("x0 B0 xb nB inv_BA ab0 a_alpha a10 a_alpha1 inv_ratio a1t", real=True)
HYPO = sp.symbols("lf0 k_lf", real=True)
RELAX = sp.symbols("L0 k_l F0 k_f2 RT0 k_R g01 Talpha z Ta2", real=True)
CONSTS = COMMON + HYPO + RELAX

ell = sp.Symbol("eps_ll", real=True)
U = sp.symbols("u0:6", real=True)
T = sp.Symbol("T_g", positive=True)
V = sp.symbols("v0:6", real=True)


class Sat(sp.Function):
    """``T_g/(T_alpha + T_g)`` [2c-3], differentiated as ``T_alpha/(T_alpha + T_g)^2``: with
    ``T_alpha = 0`` the printed code gives 1 and 0 exactly (``1/T - T/T^2``, what sympy's
    own derivative prints, leaves rounding noise ~1e-16/T_g, which the fast T_g
    relaxation amplifies)."""

    nargs = 1

    def fdiff(self, argindex=1):
        Talpha = RELAX[7]
        return Talpha / (Talpha + self.args[0]) ** 2


def stress(relaxational):
    """Symbolic stress [2b-2a, 2b-2b, 2c-2a] and the quantities the rates need."""
    x0, B0, xb, nB, inv_BA, ab0, a_alpha, a10, a_alpha1, inv_ratio, a1t = COMMON
    x = x0 * sp.exp(-ell)  # mass: rho = rho_0 exp(-eps_ll)
    r = 1 - x
    B = B0 * ((x - xb) / r) ** nB  # [2b-4]
    A = B * inv_BA
    D = -(U[0] + U[1] + U[2])
    d = [U[a] + D / 3 * DIAG[a] for a in range(6)]  # u*_ij
    us2 = sum(MULT[a] * d[a] ** 2 for a in range(6))
    sat = Sat(T) if relaxational else 1  # [2c-3]; hypoplastic: saturated
    alpha = ab0 * r**a_alpha * sat
    alpha1 = a10 * r**a_alpha1 * sat
    sq = sp.sqrt(D)
    PD = sq * (B * D + A * us2 / (2 * D))  # [2b-2b]
    pi = [PD * DIAG[a] - 2 * A * sq * d[a] for a in range(6)]  # [2b-2a]
    sigma = [(1 - alpha) * pi[a] - a1t * alpha1 * d[a] * PD for a in range(6)]  # [2c-2a]
    return {"x": x, "r": r, "D": D, "d": d, "alpha": alpha, "alpha1": alpha1,
            "sigma": sigma}


def model(relaxational):
    """Compact state, ``ydot`` (compact rows: u_ij [, T_g]), ``sigma`` and ``sdot``."""
    lf0, k_lf = HYPO
    L0, k_l, F0, k_f2, RT0, k_R, g01, _Talpha, z, Ta2 = RELAX
    inv_ratio = COMMON[9]
    m = stress(relaxational)
    x, r, D, d, alpha, alpha1 = m["x"], m["r"], m["D"], m["d"], m["alpha"], m["alpha1"]
    oma = 1 - alpha
    vll = V[0] + V[1] + V[2]
    w = [V[a] - vll / 3 * DIAG[a] for a in range(6)]  # v*_ij
    vs2 = sum(MULT[a] * w[a] ** 2 for a in range(6))
    if relaxational:
        lamT = L0 * r**k_l * T
    else:
        lamT = lf0 * r**k_lf * sp.sqrt(vs2)  # T_g = f |v_s| [TgVs]
    lam1T = lamT * inv_ratio
    ud = sum(MULT[a] * d[a] * w[a] for a in range(6))
    Ddot = -oma * vll + alpha1 * ud - lam1T * D  # [2c-7]
    dd = [oma * w[a] - lamT * d[a] for a in range(6)]  # [2c-8]
    udot = [dd[a] - Ddot / 3 * DIAG[a] for a in range(6)]
    state = [ell, *U]
    rates = [vll, *udot]  # d/dt of the compact state
    if relaxational:
        Rr = RT0 * r**k_R / x
        Tdot = (-Rr * (T * T + g01 * T) + Rr * Ta2 * (1 + g01 / T)
                + Rr * F0 * r**k_f2 * (vs2 + z * vll**2))  # [Tg2]
        udot.append(Tdot)
        state.append(T)
        rates.append(Tdot)
    sigma = m["sigma"]
    dsig = [[sp.diff(s, q) for q in state] for s in sigma]
    sdot = [sum(g * q for g, q in zip(row, rates)) for row in dsig]  # chain rule
    return state, udot, sigma, dsig, sdot


def _print_sat(printer, expr):
    T = printer._print(expr.args[0])
    return f"({T}/({printer._print(RELAX[7])} + {T}))"


def _printer():
    return python_printer(inverse_sqrt=True, extra={"_print_Sat": _print_sat})


def _lines(exprs, names, printer, indent="        "):
    reps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("c"))
    out = [f"{indent}{sym} = {printer.doprint(val)}" for sym, val in reps]
    out += [f"{indent}{n} = {printer.doprint(e)}" for n, e in zip(names, reduced)]
    return out


def _full_columns(row, relaxational):
    """Compact columns (eps_ll, u0..u5 [, T]) -> the names of the full columns (13 or 12)."""
    e = row[0]
    out = [e, e, e, "0.0", "0.0", "0.0", *row[1:7]]
    if relaxational:
        out.append(row[7])
    return out


def level_functions(relaxational, printer):
    """Source lines of ``partials`` and ``stress_partials`` for one level."""
    tag = "relaxational" if relaxational else "hypoplastic"
    state, ydot, sigma, dsig, sdot = model(relaxational)
    nc = len(state)  # compact state size
    n = 13 if relaxational else 12
    exprs, names = [], []

    def add(e, name):
        exprs.append(e)
        names.append(name)
        return name

    ydot_rows = [add(f, f"yd{i}") for i, f in enumerate(ydot)]
    sdot_rows = [add(f, f"sd{i}") for i, f in enumerate(sdot)]
    Ay = [[add(sp.diff(f, q), f"ay{i}_{j}") for j, q in enumerate(state)]
          for i, f in enumerate(ydot)]
    Av = [[add(sp.diff(f, q), f"av{i}_{j}") for j, q in enumerate(V)]
          for i, f in enumerate(ydot)]
    Sy = [[add(sp.diff(f, q), f"sy{i}_{j}") for j, q in enumerate(state)]
          for i, f in enumerate(sdot)]
    Sv = [[add(sp.diff(f, q), f"sv{i}_{j}") for j, q in enumerate(V)]
          for i, f in enumerate(sdot)]
    args = ["eps_ll = y[0] + y[1] + y[2]", "u0, u1, u2, u3, u4, u5 = y[6:12]",
            "v0, v1, v2, v3, v4, v5 = v"]
    if relaxational:
        args.insert(2, "T_g = y[12]")
    body = [f"    def partials_{tag}(y, v):",
            '        """ydot, sdot, dydot/dy, dydot/dv, dsdot/dy, dsdot/dv at fixed v."""']
    body += ["        " + a for a in args]
    body += _lines(exprs, names, printer)
    eye = [", ".join("1.0" if j == i else "0.0" for j in range(6)) for i in range(6)]
    zrow = ", ".join(["0.0"] * n)
    ydot_l = "[v0, v1, v2, v3, v4, v5, " + ", ".join(ydot_rows) + "]"
    sdot_l = "[" + ", ".join(sdot_rows) + "]"
    dyy = "[" + ", ".join([f"[{zrow}]"] * 6 + [
        "[" + ", ".join(_full_columns(row, relaxational)) + "]" for row in Ay]) + "]"
    dyv = "[" + ", ".join([f"[{e}]" for e in eye] + [
        "[" + ", ".join(row) + "]" for row in Av]) + "]"
    dsy = "[" + ", ".join(
        "[" + ", ".join(_full_columns(row, relaxational)) + "]" for row in Sy) + "]"
    dsv = "[" + ", ".join("[" + ", ".join(row) + "]" for row in Sv) + "]"
    body.append(f"        return ({ydot_l},\n                {sdot_l},\n                {dyy},\n"
                f"                {dyv},\n                {dsy},\n                {dsv})")
    body.append("")
    # stress and its gradient (the drift correction kappa (target - W sigma))
    sexprs, snames = [], []
    for i, s in enumerate(sigma):
        sexprs.append(s)
        snames.append(f"s{i}")
    for i, row in enumerate(dsig):
        for j, g in enumerate(row):
            sexprs.append(g)
            snames.append(f"g{i}_{j}")
    body += [f"    def stress_partials_{tag}(y):",
             '        """sigma (compression-positive) and dsigma/dy."""']
    body += ["        " + a for a in args[:2 if not relaxational else 3]]
    body += _lines(sexprs, snames, printer)
    sl = "[" + ", ".join(f"s{i}" for i in range(6)) + "]"
    gl = "[" + ", ".join(
        "[" + ", ".join(_full_columns([f"g{i}_{j}" for j in range(nc)], relaxational)) + "]"
        for i in range(6)) + "]"
    body.append(f"        return {sl}, {gl}")
    body.append("")
    return body


def main():
    t0 = time.perf_counter()
    pr = _printer()
    head = [
        '"""GENERATED by tools/generate_tensor_partials.py -- do not edit by hand.',
        "",
        "Partial derivatives of the full-tensor element (gsh_lab/models/tensor.py) at fixed",
        "rates v: ydot, sdot, dydot/dy, dydot/dv, dsdot/dy, dsdot/dv, and sigma, dsigma/dy,",
        "for the hypoplastic and the relaxational level, in the physical domain (no floors).",
        "State y: eps_ij (6), u_ij (6) [, T_g], Voigt order xx, yy, zz, yz, xz, xy;",
        "tension-positive y and v, compression-positive sigma.",
        "",
        f"generator sha256: {generator_digest(__file__)}",
        '"""',
        "",
        "# ruff: noqa",
        "from math import exp as _exp, sqrt as _sqrt",
        "",
        "",
        "def build(" + ", ".join(str(c) for c in CONSTS) + ", relaxational,"
        " _exp=_exp, _sqrt=_sqrt):",
        '    """Closures over the constants of one sample and stage.',
        "",
        "    ``a1t``: 1.0 with the option alpha1_stress_term, else 0.0; ``Talpha = 0``: alpha",
        "    saturated; ``Ta2 = T_a**2``. The constants of the other level are not read.",
        "    Returns ``(partials, stress_partials)`` of the level.",
        '    """',
    ]
    body = []
    for relax in (False, True):
        body += level_functions(relax, pr)
        print(f"{'relaxational' if relax else 'hypoplastic'}: {time.perf_counter() - t0:.1f} s")
    body.append("    if relaxational:")
    body.append("        return partials_relaxational, stress_partials_relaxational")
    body.append("    return partials_hypoplastic, stress_partials_hypoplastic")
    OUT.write_text("\n".join(head + body) + "\n")
    print(f"wrote {OUT.relative_to(OUT.parents[2])} in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
