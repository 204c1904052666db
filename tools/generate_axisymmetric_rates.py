"""Generate ``gsh_lab/models/_axisymmetric_rates_generated.py`` (development time only; needs
sympy).

The right-hand side of the relaxational level for an *axisymmetric* stage of the
principal-axes element: the radial components ``xx`` and ``yy`` hold their stresses at the
same rate (held or ramped alike), the axial one ``zz`` is strain-rate driven, stress-held or
behind a spring, and the state is axisymmetric (``eps_xx = eps_yy``, ``u_xx = u_yy``). The
step motor's pulses and pauses and the spring stages of ``soft_spring_vs_step_motor``, the
held stages of ``metastability`` and ``compaction_tapping``, the creep hold of
``lab_programme``, and their like.

The equations are those of :mod:`tools.generate_element_rates` (its ``model``: one
statement of the levels for every generator), with ``u_2 = u_1`` and ``v_2 = v_1``
substituted: the radial row of the stress rate is then

    sdot_r = s0_r + L_rr v_r + L_ra v_a,    sdot_a = s0_a + L_ar v_r + L_aa v_a

(``L_rr = L_11 + L_12`` of the general element at the symmetric state), exactly linear
where ``alpha`` does not depend on ``T_g`` (``T_alpha = 0``: the ``t0`` variants; with
``T_alpha > 0`` the ``N phi`` term makes the solve quadratic, and the general closed form of
:mod:`gsh_lab.models.rates` stays in charge). Generated per ``alpha1_stress_term`` (``a0``,
``a1``), one ``build_relaxational_a<k>_t0(constants...)`` each, returning

* ``strain(t, y, v_a, goal_r)``: the axial rate ``v_a`` known (tension-positive), the radial
  row alone: ``v_r = (goal_r - s0_r - L_ra v_a) / L_rr``;
* ``held(t, y, goal_r, goal_a, K)``: the axial row held too, ``sdot_a - K v_a = goal_a``
  (``K`` a spring's stiffness and ``goal_a`` its ``K`` times the device rate; ``K = 0`` for a
  held stress), by Cramer's rule;

``y`` the full state ``(eps_xx, eps_yy, eps_zz, u_xx, u_yy, u_zz, T_g)`` (its ``xx``
components stand for both radial ones; the caller checks the symmetry); each computes the
state-only subexpressions and the coefficients its rows need, solves them inline, then
``theta = |v*|^2 + z v_ll^2`` [Tg2] and ``dy/dt`` (seven components, the radial ones twice).
None outside the physical domain (the same guard as the general generated functions) and
where the determinant vanishes: the caller then takes the general path.

About half the arithmetic of the general generated right-hand side
(:mod:`gsh_lab.models._rates_generated`), which solves the held rows of all three
components. Run from the repository root (``pip install ".[dev]"`` provides sympy)::

    python tools/generate_axisymmetric_rates.py

``tests/test_axisymmetric_rates.py`` checks the generated code against the general
generated path at random axisymmetric states, for each axial control, and the hash of this
file recorded in the generated one.
"""

from __future__ import annotations

import time
from pathlib import Path

import sympy as sp
from _codegen import generator_digest
from generate_element_rates import (
    CONSTS,
    PHI,
    RELAX,
    _head_lines,
    _printer,
    _split,
    _tdot_lines,
    model,
)

OUT = (Path(__file__).resolve().parents[1] / "gsh_lab" / "models"
       / "_axisymmetric_rates_generated.py")


def rates_function(name, level, a1, pr, axial_held):
    """``name(t, y, ...)``: ``dy/dt`` with the held rows solved inline. ``axial_held`` False:
    ``(t, y, v_a, goal_r)``, the axial rate known, the radial row alone
    (``v_r = (goal_r - s0_r - L_ra v_a) / L_rr``); True: ``(t, y, goal_r, goal_a, K)``, the
    axial row held too (``K``: a spring's stiffness, its row ``sdot_a - K v_a = goal_a``;
    0 for a held stress), the 2 x 2 solve by Cramer's rule. None where the determinant
    vanishes."""
    U, V, ydot, sdot, _sigma, _lamT, _alpha, _D, _us2, _PT = model(level, a1, False, 3)
    sym = {U[1]: U[0], V[1]: V[0]}
    v_r, v_a = V[0], V[2]
    rows = [sdot[0].subs(sym), sdot[2].subs(sym)]
    for row in rows:
        assert PHI not in row.free_symbols, "t0: the stress rate does not depend on theta"
        for v in (v_r, v_a):
            assert sp.expand(sp.diff(row, v, 2)) == 0, "the stress rate is linear in the rates"
    coeffs = [rows[0].subs({v_r: 0, v_a: 0}), sp.diff(rows[0], v_r), sp.diff(rows[0], v_a)]
    if axial_held:
        coeffs += [rows[1].subs({v_r: 0, v_a: 0}), sp.diff(rows[1], v_r), sp.diff(rows[1], v_a)]
    post_exprs = [ydot[3].subs(sym), ydot[5].subs(sym)]  # du_r/dt, du_a/dt (T_g: by hand)
    late = [v_r, v_a, PHI]
    pre, post, reduced = _split(coeffs + post_exprs, late)
    k = len(coeffs)
    z = RELAX[8]
    vll = 2 * v_r + v_a
    # theta = |v*|^2 + z v_ll^2 [Tg2]: the deviator (v_r - m, v_r - m, v_a - m), m = v_ll/3
    theta = sp.Rational(2, 3) * (v_a - v_r) ** 2 + z * vll**2
    dev = [v_r - vll / 3, v_r - vll / 3, v_a - vll / 3]
    assert sp.expand(sum(d**2 for d in dev) + z * vll**2 - theta) == 0
    args = "goal_r, goal_a, K" if axial_held else "v_a, goal_r"
    lines = [f"    def {name}(t, y, {args}, _guard=True):"]
    lines += _head_lines(3, level, False)
    lines += [f"        {s} = {pr.doprint(e)}" for s, e in pre]
    lines += [f"        _k{i} = {pr.doprint(e)}" for i, e in enumerate(reduced[:k])]
    if axial_held:  # [[L_rr, L_ra], [L_ar, L_aa - K]] (v_r, v_a) = (goal_r - s0_r, goal_a - s0_a)
        lines += ["        _m = _k5 - K",
                  "        _det = _k1*_m - _k2*_k4",
                  "        if _det == 0.0:",
                  "            return None",
                  "        _r0 = goal_r - _k0",
                  "        _r1 = goal_a - _k3",
                  "        v_1 = (_m*_r0 - _k2*_r1)/_det",
                  "        v_3 = (_k1*_r1 - _k4*_r0)/_det"]
    else:
        lines += ["        if _k1 == 0.0:",
                  "            return None",
                  "        v_1 = (goal_r - _k0 - _k2*v_a)/_k1",
                  "        v_3 = v_a"]
    sub = {v_r: sp.Symbol("v_1"), v_a: sp.Symbol("v_3")}
    lines.append(f"        phi = {pr.doprint(theta.subs(sub))}")
    lines += [f"        {s} = {pr.doprint(e.subs(sub))}" for s, e in post]
    lines += _tdot_lines()
    ur, ua = (pr.doprint(e.subs(sub)) for e in reduced[k:])
    lines += [f"        _ur = {ur}",
              "        return [v_1, v_1, v_3, _ur, _ur, " + ua + ", _Tdot]"]
    return lines


def main():
    pr = _printer()
    t0 = time.perf_counter()
    head = [
        '"""GENERATED by tools/generate_axisymmetric_rates.py -- do not edit by hand.',
        "",
        "The relaxational level's right-hand side for an axisymmetric principal-axes stage",
        "(radial components held alike; T_alpha = 0): the held rows solved inline, then dy/dt.",
        "See the generator's docstring.",
        "",
        f"generator sha256: {generator_digest(__file__)}",
        f"model sha256 (tools/generate_element_rates.py): "
        f"{generator_digest('generate_element_rates.py')}",
        '"""',
        "",
        "# ruff: noqa",
        "from math import e as _E, exp as _exp, sqrt as _sqrt",
        "",
        "",
    ]
    sig = ", ".join(str(c) for c in CONSTS) + ", _exp=_exp, _sqrt=_sqrt, _max=max):"
    body = []
    for a1 in (False, True):
        stem = f"relaxational_a{int(a1)}_t0"
        body += [f"def build_{stem}({sig}",
                 '    """``(strain, held)`` closed over the constants of one sample and stage',
                 '    (unused ones: 0)."""']
        body += rates_function("strain", "relaxational", a1, pr, axial_held=False)
        body.append("")
        body += rates_function("held", "relaxational", a1, pr, axial_held=True)
        body += ["", "    return strain, held", "", ""]
        print(f"{stem} ({time.perf_counter() - t0:.1f} s)", flush=True)
    OUT.write_text("\n".join(head + body).rstrip() + "\n")
    print(f"wrote {OUT.relative_to(OUT.parents[2])} in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
