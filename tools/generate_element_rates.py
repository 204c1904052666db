"""Generate ``gsh_lab/models/_rates_generated.py`` and ``_tensor_rates_generated.py``
(development time only; needs sympy).

Straight-line right-hand sides of the element under mixed control, for the fast path of
every principal-axes stage (:class:`gsh_lab.models.element.ElementSystem`) and of simple
shear on the full-tensor element (:class:`gsh_lab.models.tensor.TensorElementSystem`).

The equations of the levels are restated symbolically, in the physical domain (no floors),
with the rates ``v`` and ``phi`` as symbols: ``phi = v_s`` on the hypoplastic level
(``T_g = f |v_s|`` [TgVs]) and ``phi = theta = v_s^2 + (zeta1/eta1) v_ll^2`` on the
relaxational level (the ``T_c^2`` source of [Tg2] is ``f^2 theta``). In these symbols the
stress rate at frozen ``v`` (the chain rule ``d sigma/d y . ydot``, [2c-2, 2c-2a, 2c-7,
2c-8, Tg2]) is exactly linear,

    sdot = s0(y) + L(y) v + N(y) phi,

and :mod:`gsh_lab.models.rates` solves mixed control with it in closed form. Generated per
level and variant (``alpha1_stress_term`` off/on: ``a0``/``a1``; ``T_alpha = 0`` or not:
``t0``/``t1``; the dense-flow level without a viscous stress, ``eta1 = 0``, i.e. the
relaxational level with ``P_T = g_p T_g^2`` [2b-5] in the stress):

one ``build_<variant>(constants...)`` each, returning three closures:

* ``rates(t, y, solve)``: the state-only subexpressions, then
  ``solve(t, y, s0_1..3, L_11..L_33, N_1..3, sigma_1..3, lamT)`` (the stage's closed-form
  solve: it returns ``(v_1, v_2, v_3, phi)`` or None), then ``dy/dt`` from the same
  subexpressions (with ``_ydot=False``: the solve's result alone). Returns None outside
  the physical domain (``r``, ``x - x_bar`` below ``R_MIN``, ``Delta`` below ``D_MIN``,
  ``T_g`` at its floor where it matters): the caller then uses the kernel's path (floors,
  Newton's method).
* ``known(y, v_1, v_2, v_3, phi)``: ``dy/dt`` at given rates (every component
  strain-rate driven).
* ``state(y)``: ``(sigma_1..3, x, Delta, u_s^2, alpha[, P_T])`` (compression-
  positive stress; for the outputs, the events and the held-stress residual).

and, in ``_tensor_rates_generated.py``, for simple shear on the tensor element (Voigt
``xx, yy, zz, yz, xz, xy``; every component strain-rate driven except, if held,
``sigma_yy``):

* ``rates(t, y, solve)`` with ``solve(t, y, s0_yy, L_yy,1..6, N_yy,
  sigma_yy)`` returning ``(v_yy, phi)``;
* ``known(y, v_1..v_6, phi)`` and ``state(y)``
  (``sigma_1..6, x, Delta, u_s^2, alpha``).

The ambient source ``R_T T_a^2 (1 + g/T_g)`` of [Tg2] is evaluated at ``max(T_g, T_reg)``
(``_max``), the kernels' regularization. Every function works on floats and, given
``numpy`` for ``_exp``, ``_sqrt``, ``_max`` and ``_guard=False``, on arrays of states.

Run from the repository root (``pip install ".[dev]"`` provides sympy)::

    python tools/generate_element_rates.py

``tests/test_rates.py`` checks the generated code against the hand-written kernels
(``rate_structure``, ``evaluate``, ``stress``) and the hash of this file recorded in the
generated one.
"""

from __future__ import annotations

import time
from pathlib import Path

import sympy as sp
from _codegen import generator_digest, python_printer

MODELS = Path(__file__).resolve().parents[1] / "gsh_lab" / "models"
OUT = MODELS / "_rates_generated.py"  # principal axes
OUT_TENSOR = MODELS / "_tensor_rates_generated.py"  # simple shear on the tensor element

COMMON = sp.symbols("x0 B0 xb nB inv_BA ab0 a_alpha a10 a_alpha1 inv_ratio", real=True)
HYPO = sp.symbols("lf0 k_lf", real=True)
RELAX = sp.symbols("L0 k_l F0 k_f2 RT0 k_R g01 Talpha z Ta2 Treg", real=True)
DENSE = sp.symbols("a_b b0_rho_cp a_b1 b1_rho_cp", real=True)
CONSTS = COMMON + HYPO + RELAX + DENSE

X = sp.Symbol("x", positive=True)  # rho/rho_cp = x0 exp(-eps_ll), printed first
TG = sp.Symbol("T_g", positive=True)
TE = sp.Symbol("T_e", positive=True)  # max(T_g, Treg): where the ambient source is taken
PHI = sp.Symbol("phi", nonnegative=True)
TDOT = sp.Symbol("_Tdot", real=True)


def _tdot_lines(indent="        "):
    """``dT_g/dt`` [Tg2] printed in the order of ``RelaxationalKernel.prepare/evaluate``, so
    that it rounds as the kernels do (where ``T_g`` sits at its fixed point ``T_c`` the
    terms cancel to the last bit, and an integrator sees that noise)."""
    return [f"{indent}_r = 1.0 - x",
            f"{indent}_Rr = RT0*_r**k_R/x",
            f"{indent}_Tdot = -_Rr*(T_g*T_g + g01*T_g)",
            f"{indent}if Ta2:",
            f"{indent}    _Tdot = _Tdot + _Rr*Ta2*(1.0 + g01/T_e)",
            f"{indent}_Tdot = _Tdot + _Rr*F0*_r**k_f2*phi"]

#: Voigt multiplicities and the diagonal of the tensor element
MULT6 = (1, 1, 1, 2, 2, 2)
DIAG6 = (1, 1, 1, 0, 0, 0)

OPT = "basic"  # sympy.cse optimizations (measured: shorter code, faster right-hand sides)
R_MIN, D_MIN, T_FLOOR = "1e-12", "1e-15", "1e-300"  # the kernels' floors (principal.py)


class Sat(sp.Function):
    """``T_g/(T_alpha + T_g)`` [2c-3], differentiated as ``T_alpha/(T_alpha + T_g)^2``
    (printed so; sympy's own derivative would leave rounding noise at ``T_alpha = 0``)."""

    nargs = 1

    def fdiff(self, argindex=1):
        Talpha = RELAX[7]
        return Talpha / (Talpha + self.args[0]) ** 2


def model(level, alpha1_term, talpha, n):
    """Symbolic ``(ydot, sdot, sigma, lamT, alpha, D, us2, PT)`` of one level and variant,
    for ``n = 3`` (principal axes) or ``6`` (Voigt), in the symbols ``X, U, T_g, V, PHI``."""
    _x0, B0, xb, nB, inv_BA, ab0, a_alpha, a10, a_alpha1, inv_ratio = COMMON
    mult = (1,) * 3 if n == 3 else MULT6
    diag = (1,) * 3 if n == 3 else DIAG6
    U = sp.symbols(f"u_1:{n + 1}", real=True)
    V = sp.symbols(f"v_1:{n + 1}", real=True)
    hypo = level == "hypoplastic"
    r = 1 - X
    B = B0 * ((X - xb) / r) ** nB  # [2b-4]
    A = B * inv_BA
    D = -(U[0] + U[1] + U[2])
    d = [U[a] + D / 3 * diag[a] for a in range(n)]  # u*_ij
    us2 = sum(mult[a] * d[a] ** 2 for a in range(n))
    vll = V[0] + V[1] + V[2]
    w = [V[a] - vll / 3 * diag[a] for a in range(n)]  # v*_ij
    if hypo:
        lf0, k_lf = HYPO
        sat = 1
        lamT = lf0 * r**k_lf * PHI  # lambda f |v_s| [TgVs]
    else:
        L0, k_l, F0, k_f2, RT0, k_R, g01, Talpha, z, Ta2, Treg = RELAX
        sat = Sat(TG) if talpha else 1  # [2c-3]
        lamT = L0 * r**k_l * TG  # [DD]
    alpha = ab0 * r**a_alpha * sat
    alpha1 = a10 * r**a_alpha1 * sat
    oma = 1 - alpha
    ud = sum(mult[a] * d[a] * w[a] for a in range(n))
    Ddot = -oma * vll + alpha1 * ud - lamT * inv_ratio * D  # [2c-7]
    dd = [oma * w[a] - lamT * d[a] for a in range(n)]  # [2c-8]
    udot = [dd[a] - Ddot / 3 * diag[a] for a in range(n)]
    xdot = -X * vll
    sq = sp.sqrt(D)
    PD = sq * (B * D + A * us2 / (2 * D))  # [2b-2b]
    sigma = [oma * (PD * diag[a] - 2 * A * sq * d[a]) for a in range(n)]  # [2b-2a, 2c-2]
    if alpha1_term:
        sigma = [sigma[a] - alpha1 * d[a] * PD for a in range(n)]  # [2c-2a]
    prim, rates = [X, *U], [xdot, *udot]
    ydot = list(V) + list(udot)
    PT = None
    if not hypo:
        Rr = RT0 * r**k_R / X  # R_T / h^2
        Tdot = (-Rr * (TG**2 + g01 * TG) + Rr * Ta2 * (1 + g01 / TE)
                + Rr * F0 * r**k_f2 * PHI)  # [Tg2]; T_c^2 = f^2 theta
        prim.append(TG)
        rates.append(Tdot)
        ydot.append(TDOT)  # printed by hand (_tdot_lines), in the kernels' order
    if level == "dense_flow":  # eta1 = 0: only the kinetic pressure [2b-5]
        a_b, b0, a_b1, b1 = DENSE
        gp = (a_b * b0 * X**2 * r ** (a_b - 1) - a_b1 * b1 * X ** (a_b1 + 1)) / 2
        PT = gp * TG**2
        sigma = [sigma[a] + PT * diag[a] for a in range(n)]
    sdot = [sum(sp.diff(s, q) * f for q, f in zip(prim, rates)) for s in sigma]
    return U, V, ydot, sdot, sigma, lamT, alpha, D, us2, PT


def _split(exprs, late):
    """CSE of ``exprs``; the subexpressions split into those free of the symbols ``late``
    (printed before the solve) and the rest."""
    reps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("c"), optimizations=OPT,
                           order="none")
    late = set(late)
    pre, post = [], []
    for sym, val in reps:
        if val.free_symbols & late:
            post.append((sym, val))
            late.add(sym)
        else:
            pre.append((sym, val))
    return pre, post, reduced


def _printer():
    def _print_sat(printer, expr):
        T = printer._print(expr.args[0])
        return f"({T}/({printer._print(RELAX[7])} + {T}))"

    return python_printer(square_symbols=True, extra={"_print_Sat": _print_sat})


def _head_lines(n, level, talpha):
    """Unpack the state, the density and the guard (``_guard=False`` for arrays): outside the
    physical domain the function returns None; so at ``T_g <= 0`` on the relaxational levels
    where ``T_g`` enters a division (``alpha(T_g)`` with ``T_alpha > 0``, the ambient
    source); with neither the equations are polynomial in ``T_g`` and hold for the slightly
    negative ``T_g`` an integrator may leave behind (as the kernels' ``in_generated_domain``)."""
    e = ", ".join(f"eps_{i}" for i in range(1, n + 1))
    u = ", ".join(f"u_{i}" for i in range(1, n + 1))
    lines = [f"        {e}, {u}{', T_g' if level != 'hypoplastic' else ''} = y",
             "        x = x0*_E**(-(eps_1 + eps_2 + eps_3))"]  # as density_and_stiffness
    guard = f"x - xb < {R_MIN} or 1.0 - x < {R_MIN} or -(u_1 + u_2 + u_3) < {D_MIN}"
    if level != "hypoplastic":
        guard += f" or T_g <= {T_FLOOR}" if talpha else f" or (T_g <= {T_FLOOR} and Ta2)"
    lines.append(f"        if _guard and ({guard}):")
    lines.append("            return None")
    if level != "hypoplastic":
        lines.append("        T_e = _max(T_g, Treg)")
    return lines


def rates_function(name, level, a1, ta, pr, tensor=False):
    n = 6 if tensor else 3
    U, V, ydot, sdot, sigma, lamT, _alpha, _D, _us2, _PT = model(level, a1, ta, n)
    if tensor:  # simple shear: the row of sigma_yy only
        coeffs = [sdot[1].subs({**{v: 0 for v in V}, PHI: 0})]
        coeffs += [sp.diff(sdot[1], V[j]) for j in range(n)]
        coeffs += [sp.diff(sdot[1], PHI), sigma[1]]
        late = [V[1], PHI]
        call = "        _v = solve(t, y, " + ", ".join(f"_k{i}" for i in range(len(coeffs))) + ")"
        unpack = ["        if _v is None:", "            return None", "        v_2, phi = _v"]
    else:
        coeffs = [s.subs({**{v: 0 for v in V}, PHI: 0}) for s in sdot]
        coeffs += [sp.diff(s, V[j]) for s in sdot for j in range(n)]
        coeffs += [sp.diff(s, PHI) for s in sdot] + list(sigma) + [lamT.subs(PHI, 0)]
        late = list(V) + [PHI]
        call = "        _v = solve(t, y, " + ", ".join(f"_k{i}" for i in range(len(coeffs))) + ")"
        unpack = ["        if _v is None:", "            return None",
                  "        v_1, v_2, v_3, phi = _v"]
    # the solve's inputs do not depend on v; on the tensor element the prescribed rates
    # (every component but yy) are constants of the closure (build's known_rates)
    pre, post, reduced = _split(coeffs + ydot, late)
    k = len(coeffs)
    lines = [f"    def {name}(t, y, solve, _guard=True, _ydot=True):"]
    if tensor:
        lines.append("        v_1, _, v_3, v_4, v_5, v_6 = known_rates")
    lines += _head_lines(n, level, ta)
    lines += [f"        {s} = {pr.doprint(v_)}" for s, v_ in pre]
    lines += [f"        _k{i} = {pr.doprint(e)}" for i, e in enumerate(reduced[:k])]
    lines.append(call)
    lines += unpack[:2] + ["        if not _ydot:  # the rates alone (the checks at a state)",
                           "            return _v"] + unpack[2:]
    lines += [f"        {s} = {pr.doprint(v_)}" for s, v_ in post]
    if level != "hypoplastic":
        lines += _tdot_lines()
    lines.append("        return [" + ", ".join(pr.doprint(e) for e in reduced[k:]) + "]")
    return lines


def known_function(name, level, a1, ta, pr, tensor=False):
    n = 6 if tensor else 3
    U, V, ydot, *_ = model(level, a1, ta, n)
    pre, post, reduced = _split(ydot, [])
    args = ", ".join(f"v_{j}" for j in range(1, n + 1))
    lines = [f"    def {name}(y, {args}, phi, _guard=True):"]
    lines += _head_lines(n, level, ta)
    lines += [f"        {s} = {pr.doprint(v_)}" for s, v_ in pre + post]
    if level != "hypoplastic":
        lines += _tdot_lines()
    lines.append("        return [" + ", ".join(pr.doprint(e) for e in reduced) + "]")
    return lines


def state_function(name, level, a1, ta, pr, tensor=False):
    n = 6 if tensor else 3
    _U, _V, _ydot, _sdot, sigma, _lamT, alpha, D, us2, PT = model(level, a1, ta, n)
    outs = list(sigma) + [X, D, us2, alpha] + ([PT] if PT is not None else [])
    pre, post, reduced = _split(outs, [])
    lines = [f"    def {name}(y, _guard=True):"]
    lines += _head_lines(n, level, ta)
    lines += [f"        {s} = {pr.doprint(v_)}" for s, v_ in pre + post]
    lines.append("        return (" + ", ".join(pr.doprint(e) for e in reduced) + ")")
    return lines


def variants():
    """``(stem, level, alpha1_term, talpha)`` of every principal-axes variant."""
    out = [(f"hypoplastic_a{int(a1)}", "hypoplastic", a1, False) for a1 in (False, True)]
    for level in ("relaxational", "dense_flow"):
        for a1 in (False, True):
            for ta in (False, True):
                out.append((f"{level}_a{int(a1)}_t{int(ta)}", level, a1, ta))
    return out


def tensor_variants():
    out = [(f"hypoplastic_a{int(a1)}", "hypoplastic", a1, False) for a1 in (False, True)]
    for a1 in (False, True):
        for ta in (False, True):
            out.append((f"relaxational_a{int(a1)}_t{int(ta)}", "relaxational", a1, ta))
    return out


def main():
    pr = _printer()
    t0 = time.perf_counter()
    head = [
        '"""GENERATED by tools/generate_element_rates.py -- do not edit by hand.',
        "",
        "Straight-line right-hand sides of the element under mixed control: the stress",
        "rate's structure sdot = s0 + L v + N phi handed to the stage's closed-form solve,",
        "then dy/dt (rates_*), dy/dt at given rates (known_*) and the state's stress and",
        "scalars (state_*); principal axes per level and variant, and simple shear on the",
        "tensor element (tensor_*). See the generator's docstring and",
        "gsh_lab/models/rates.py.",
        "",
        f"generator sha256: {generator_digest(__file__)}",
        '"""',
        "",
        "# ruff: noqa",
        "from math import e as _E, exp as _exp, sqrt as _sqrt",
        "",
        "",
    ]
    sig = (", ".join(str(c) for c in CONSTS)
           + ", known_rates=(0.0,) * 6, _exp=_exp, _sqrt=_sqrt, _max=max):")
    for out, prefix, vs in ((OUT, "", variants()), (OUT_TENSOR, "tensor_", tensor_variants())):
        body = []
        for stem, level, a1, ta in vs:
            body += [f"def build_{stem}({sig}",
                     '    """``(rates, known, state)`` closed over the constants of one sample and',
                     "    stage (unused ones: 0; ``known_rates``: the tensor element's prescribed",
                     '    rates, Voigt, tension-positive)."""']
            for kind, fn in (("rates", rates_function), ("known", known_function),
                             ("state", state_function)):
                body += fn(kind, level, a1, ta, pr, tensor=bool(prefix))
                body.append("")
            body += ["    return rates, known, state", "", ""]
            print(f"{prefix}{stem} ({time.perf_counter() - t0:.1f} s)", flush=True)
        out.write_text("\n".join(head + body).rstrip() + "\n")
        print(f"wrote {out.relative_to(out.parents[2])} in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
