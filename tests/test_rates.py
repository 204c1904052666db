"""Closed-form rate solves and the generated right-hand sides (gsh_lab/models/rates.py,
gsh_lab/models/_rates_generated.py): against the kernels' hand-written equations and
Newton's method, at random states of every level and variant."""

import math
from pathlib import Path

import numpy as np
import pytest

from conftest import generator_digest
from gsh_lab.material.parameters import load_parameter_set
from gsh_lab.models.dense_flow import DenseFlowLevel
from gsh_lab.models.element import SPRING, STRAIN_RATE, STRESS, Drive, ElementSystem
from gsh_lab.models.hypoplastic import HypoplasticLevel
from gsh_lab.models.relaxational import RelaxationalLevel

ROOT = Path(__file__).resolve().parent.parent


def _levels():
    """(label, level) for every generated variant: alpha1 term off/on, T_alpha 0 or not,
    dense flow without viscosity."""
    out = []
    for a1 in (False, True):
        out.append((f"hypoplastic a1={a1}", HypoplasticLevel(load_parameter_set("I"),
                                                             {"alpha1_stress_term": a1})))
        for talpha in (0.0, 1e-6):
            params = load_parameter_set("I").with_overrides({"T_alpha": str(talpha)}, "test")
            out.append((f"relaxational a1={a1} T_alpha={talpha}",
                        RelaxationalLevel(params, {"alpha1_stress_term": a1})))
            dense = params.with_overrides({"eta10_over_b0_rho_cp": "0 s", "zeta1_over_eta1": "0"},
                                          "test")  # as memory_effect: no viscous stress
            out.append((f"dense_flow a1={a1} T_alpha={talpha}",
                        DenseFlowLevel(dense, {"alpha1_stress_term": a1})))
    return out


LEVELS = _levels()


def _states(level, rng, n=4):
    """Random valid states near a consolidated one (anisotropic, T_g of the hypoplastic
    range)."""
    x0 = 0.92
    relax = len(level.state_names) == 7
    dense = isinstance(level, DenseFlowLevel)  # strongly agitated, as memory_effect's
    T0 = 1e4 if dense else 1e-4 if relax else None
    base = level.initial_state(x0, (5e5, 4e5, 7e5), "consolidated", T0)
    out = []
    for _ in range(n):
        y = np.array(base, dtype=float)
        y[:3] = rng.uniform(-0.01, 0.01, 3)
        y[3:6] *= rng.uniform(0.9, 1.1, 3)
        if relax:  # T_g of the hypoplastic range (well above T_alpha): held stresses hold
            y[6] = 10 ** rng.uniform(-3, -2)
        if dense:
            y[6] = T0 * rng.uniform(0.9, 1.1)
        out.append(y)
    return x0, out


@pytest.mark.parametrize("label,level", LEVELS, ids=[lab for lab, _ in LEVELS])
def test_rate_structure_is_the_kernels_stress_rate(label, level):
    """sdot(v) = s0 + L v + N phi(v) with the kernel's evaluate, for random v."""
    rng = np.random.default_rng(3)
    x0, states = _states(level, rng)
    k = level.kernel(x0)
    for y in states:
        c = k.prepare(list(y), 1e-8)
        s0, L, N = k.rate_structure(c)
        for _ in range(3):
            v = list(rng.normal(0.0, 1e-4, 3))
            vll = sum(v)
            w = [a - vll / 3 for a in v]
            vs2 = sum(a * a for a in w)
            phi = math.sqrt(vs2) if k.RATE_STRUCTURE == "v_s" else vs2 + k.z * vll * vll
            got = np.array(s0) + np.array(L) @ v + np.array(N) * phi
            want = np.array(k.evaluate(c, v, False)[1])
            assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max(), label


def _modes():
    """Drive sets: own held components (1, 2, 3 rows), a spring, ramps, combined (p held
    with the radial stresses equal; the volume with a held q)."""
    return {
        "radial held": [Drive(STRESS, 0.0, 4e5), Drive(STRESS, 0.0, 4e5),
                        Drive(STRAIN_RATE, 1e-4)],
        "all held": [Drive(STRESS, 0.0, 5e5), Drive(STRESS, 0.0, 4e5), Drive(STRESS, 0.0, 7e5)],
        "axial ramp, radial held": [Drive(STRESS, 0.0, 5e5), Drive(STRESS, 0.0, 4e5),
                                    Drive(STRESS, 2e4, 7e5)],
        "one held": [Drive(STRAIN_RATE, -2e-5), Drive(STRESS, 0.0, 4e5),
                     Drive(STRAIN_RATE, 1e-4)],
        "spring": [Drive(STRESS, 0.0, 5e5), Drive(STRESS, 0.0, 4e5),
                   Drive(SPRING, 1e-4, 7e5, stiffness=5e6)],
        "p held, radial equal": [Drive(STRESS, 0.0, 0.0, weights=(1.0, -1.0, 0.0)),
                                 Drive(STRESS, 0.0, 5e5, weights=(1 / 3, 1 / 3, 1 / 3)),
                                 Drive(STRESS, 2e4, 7e5)],
        "p held, spring": [Drive(STRESS, 0.0, 0.0, weights=(1.0, -1.0, 0.0)),
                           Drive(STRESS, 0.0, 5e5, weights=(1 / 3, 1 / 3, 1 / 3)),
                           Drive(SPRING, 1e-4, 7e5, stiffness=5e6)],
        "volume and q": [Drive(STRAIN_RATE, 0.0, weights=(1.0, 1.0, 1.0)),
                         Drive(STRAIN_RATE, 0.0, weights=(1.0, -1.0, 0.0)),
                         Drive(STRESS, 1e4, 2e5, weights=(-0.5, -0.5, 1.0))],
    }


MODES = _modes()


def _targets_at(drives, kernel, y):
    """The drives with every stress target at the state's own value (a dense-flow held
    stress is pulled to its target: far from it no finite rates hold it)."""
    from dataclasses import replace

    sigma = kernel.stress(kernel.prepare(list(y)))
    out = []
    for i, d in enumerate(drives):
        if d.kind == STRESS:
            w = d.weights or tuple(1.0 if k == i else 0.0 for k in range(3))
            d = replace(d, target=sum(a * b for a, b in zip(w, sigma)))
        out.append(d)
    return out


def _held_residual(system, y, v):
    """Largest |W sdot - K v_i - goal| over the held rows at rates v, relative to the
    largest stress rate (the kernel's evaluate; dense flow: with the pull of the state
    stress)."""
    k = system.kernel
    c = k.prepare(list(y), system.Ta2)
    sdot = k.evaluate(c, v, False)[1]
    s0, L, N = k.rate_structure(c)  # the size of the terms: the scale of the residual
    size = max(abs(s0[i]) + sum(abs(L[i][j] * v[j]) for j in range(3)) + abs(N[i]) * abs(
        system._solver.phi) for i in range(3))
    goal = list(system._goal_rates)
    pull = k.constraint_rate(c) + system.kappa
    sigma = k.stress(c)
    worst = 0.0
    for n, w in enumerate(system.W):
        held = sum(a * b for a, b in zip(w, sdot))
        spring = next((K * v[j] for r, j, K in system._springs if r == n), 0.0)
        pulled = pull * (system.target(0.0, y)[n] - sum(a * b for a, b in zip(w, sigma)))
        scale = max(size, abs(goal[n]), abs(pulled), 1e-300)
        worst = max(worst, abs(held - spring - goal[n] - pulled) / scale)
    return worst


#: (level, mode) pairs: a spring under the dense-flow level's strong agitation has no rates
CASES = [(lab, lev, mode) for lab, lev in LEVELS for mode in MODES
         if not ("spring" in mode and isinstance(lev, DenseFlowLevel))]


@pytest.mark.parametrize("label,level,mode", CASES, ids=[f"{c[0]}-{c[2]}" for c in CASES])
def test_closed_solve_agrees_with_newton(label, level, mode):
    """Where the closed form finds rates, they hold the rows (the kernel's equations) and
    agree with Newton's method where that converges; where it finds none, Newton's method
    finds none either. The generated right-hand side and the control determinant agree."""
    rng = np.random.default_rng(5)
    x0, states = _states(level, rng, 4)
    k = level.kernel(x0)
    T_a = 3e-5 if len(level.state_names) == 7 else 0.0
    if isinstance(level, DenseFlowLevel):
        T_a = 1e4
    solved = 0
    for y in states:
        drives = _targets_at(MODES[mode], k, y)
        closed = ElementSystem(k, drives, 0.0, T_a=T_a)
        newton = ElementSystem(k, drives, 0.0, T_a=T_a)
        newton._solver = None  # Newton's method only (the checked fallback)
        newton._fast_built = True  # and no generated right-hand side
        vn, ydn, _, _ = newton.solve_rates(0.0, list(y))
        vc, ydc, _, _ = closed.solve_rates(0.0, list(y))
        if not closed.closed_solves:  # no admissible root: Newton's method as the fallback
            assert closed.newton_fallbacks == 1
            assert not newton.converged, (label, mode, "Newton converged, the closed form not")
            continue
        solved += 1
        assert _held_residual(closed, y, vc) <= 1e-9, (label, mode)
        if not newton.converged:
            continue
        scale = max(max(abs(a) for a in vn), 1e-12)
        assert max(abs(a - b) for a, b in zip(vc, vn)) <= 1e-10 * scale, (label, mode, vc, vn)
        fast = closed.rhs(0.0, y)
        assert closed.fast_calls == 1, (label, mode)
        ref = np.array(ydn)
        for rows in (slice(0, 3), slice(3, 6), slice(6, 7)):  # each block on its own scale
            if len(ref[rows]):
                s = max(np.abs(ref[rows]).max(), 1e-300)
                assert np.abs(fast[rows] - ref[rows]).max() <= 1e-9 * s, (label, mode, rows)
        dc = closed.control_determinant(0.0, list(y))
        newton.solve_rates(0.0, list(y))
        dn = newton.control_determinant(0.0, list(y))
        # (a 3 x 3 determinant of entries ~1e9 Pa: rounding to ~1e-8 of it on dense flow)
        assert abs(dc - dn) <= 1e-6 * abs(dn) + 1e-300, (label, mode, dc, dn)
    assert solved, (label, mode)  # the test compared something


@pytest.mark.parametrize("label,level", LEVELS, ids=[lab for lab, _ in LEVELS])
def test_generated_state_and_known_rates(label, level):
    """state(y) against the kernel's stress and observables; known(y, v) against evaluate;
    the same functions on arrays of states."""
    rng = np.random.default_rng(7)
    x0, states = _states(level, rng, 5)
    k = level.kernel(x0)
    Ta2 = 1e-9 if len(level.state_names) == 7 else 0.0
    rates, known, state = k.rates_functions(Ta2)
    v = [2e-5, -7e-5, 1e-4]
    vll = sum(v)
    w = [a - vll / 3 for a in v]
    vs = math.sqrt(sum(a * a for a in w))
    phi = vs if k.RATE_STRUCTURE == "v_s" else vs * vs + k.z * vll * vll
    for y in states:
        c = k.prepare(list(y), Ta2)
        st = state(list(y))
        np.testing.assert_allclose(st[:3], k.stress(c), rtol=1e-12)
        obs = k.observe(c, v)
        np.testing.assert_allclose([st[3], st[4], st[5] ** 0.5, st[6]],
                                   [obs["density_ratio"], obs["Delta"], obs["u_s"], obs["alpha"]],
                                   rtol=1e-12)
        if len(st) > 7:
            assert st[7] == pytest.approx(obs["P_T"], rel=1e-12)
        want = np.array(k.evaluate(c, v, False)[0])
        got = np.array(known(list(y), *v, phi))
        for rows in (slice(0, 3), slice(3, 6), slice(6, 7)):
            if len(want[rows]):
                s = np.abs(want[rows]).max()
                assert np.abs(got[rows] - want[rows]).max() <= 1e-10 * s, (label, rows)
    Y = np.array(states).T
    fb = k.rates_functions(Ta2)  # the scalar closures take arrays with _guard=False ...
    from gsh_lab.models.principal import build_generated

    vec = build_generated("gsh_lab.models._rates_generated", f"build_{k.rates_variant()}",
                          k.generated_constants(Ta2), _exp=np.exp, _sqrt=np.sqrt,
                          _max=np.maximum)
    got = np.array(vec[2](list(Y), _guard=False))
    want = np.array([fb[2](list(y)) for y in states]).T
    np.testing.assert_allclose(got, want, rtol=1e-13)


def test_solve_batch_agrees_with_solve():
    level = HypoplasticLevel(load_parameter_set("I"), {})
    rng = np.random.default_rng(9)
    x0, states = _states(level, rng, 6)
    k = level.kernel(x0)
    for mode in ("radial held", "all held", "p held, radial equal", "volume and q"):
        system = ElementSystem(k, MODES[mode], 0.0)
        structs = [k.rate_structure(k.prepare(list(y))) for y in states]
        goal = system._goal_rates
        vs = [system._solver.solve(*st, goal) for st in structs]
        s0 = [np.array([st[0][i] for st in structs]) for i in range(3)]
        L = [[np.array([st[1][i][j] for st in structs]) for j in range(3)] for i in range(3)]
        N = [np.array([st[2][i] for st in structs]) for i in range(3)]
        V, phi, det, ok = system._solver.solve_batch(s0, L, N, goal)
        for n, v in enumerate(vs):
            if v is None:
                assert not ok[n]
                continue
            assert ok[n]
            np.testing.assert_allclose(V[:, n], v, rtol=1e-10, atol=1e-18)


def test_generated_files_are_current():
    for name in ("_rates_generated.py", "_tensor_rates_generated.py"):
        module = (ROOT / "gsh_lab" / "models" / name).read_text()
        assert f"generator sha256: {generator_digest('generate_element_rates.py')}" in module


def _held_radial_solver():
    from gsh_lab.models.rates import V_S, RateSolver

    # sigma_xx, sigma_yy held, eps_zz at a rate: the drained triaxial's rows
    return RateSolver(3, [0, 1], [(1, 0, 0), (0, 1, 0)], [[1, 0], [0, 1], [0, 0]],
                      [0.0, 0.0, -1e-4], [], V_S)


def test_two_roots_not_the_history_of_solves():
    """|c*| > 1 with two admissible roots of (1 - |c*|^2) s^2 + 2 (a*.c*) s - |a*|^2 = 0:
    the solve takes the root on the stage's branch (its control determinant keeps the sign
    of the stage's first solve; the smaller root where no solve came before), whatever was
    solved in between -- a right-hand side that depended on the solves before it would be
    discontinuous in time."""
    L = [[1e8, 0.0, 0.0], [0.0, 1e8, 0.0], [0.0, 0.0, 1e8]]
    N = [1.5e8, 1.5e8, 0.0]  # c = (1.5, 1.5, 0): |c*|^2 = 1.5
    s0, g = (0.0, 0.0, 0.0), [0.0, 0.0]
    # the roots by hand: a* = 1e-4 (1, 1, -2)/3, c* = 1.5 (1, 1, -2)/3
    al, be, ga = 1.0 - 1.5, 1e-4, 2e-8 / 3.0
    sq = math.sqrt(be * be + al * ga)
    small, large = sorted(((-be + sq) / al, (-be - sq) / al))
    assert 0.0 < small < large
    fresh = _held_radial_solver()
    v = fresh.solve(s0, L, N, g)
    assert fresh.ok and fresh.phi == pytest.approx(small, rel=1e-12)
    assert fresh.det > 0.0  # det(M) = 1e16 > 0, and 1 + grad(phi).c > 0 on this branch
    assert max(map(abs, fresh._residual(v, s0, L, N, g))) <= 1e-12 * 1e8 * 1e-4
    # the larger root solves the rows too, but past the fold: 1 + grad(phi).c < 0 there
    v_large = [a - c * large for a, c in zip((0.0, 0.0, -1e-4), (1.5, 1.5, 0.0))]
    assert max(map(abs, fresh._residual(v_large, s0, L, N, g))) <= 1e-12 * 1e8 * 1e-4
    assert 1.0 + fresh._grad_dot(v_large, large, (1.5, 1.5, 0.0)) < 0.0
    # after a solve with a large phi elsewhere (one root), the same state: the same answer
    used = _held_radial_solver()
    used.solve(s0, L, [0.5e8, 0.5e8, 0.0], [5e3, 5e3])
    used.phi = 10.0 * large  # (whatever the last solve left behind)
    assert used.solve(s0, L, N, g) == v and used.phi == fresh.phi and used.det == fresh.det


def test_a_returned_solve_holds_its_rows():
    """Where v = a - c phi cancels digits and the corrections do not settle, the solve
    returns None (Newton's method then decides, counted) rather than rates that miss the
    held stresses: every solve that returns rates holds the rows to rounding."""
    returned = 0
    for seed in range(4):
        rng = np.random.default_rng(seed)
        L0 = rng.normal(0, 1e8, (3, 3))
        L0[np.diag_indices(3)] += 5e8
        N = list(rng.normal(0, 1e8, 3))
        for eps in (1e-2, 1e-6, 1e-8, 1e-10, 1e-12, 1e-14):
            L = L0.copy()
            L[1, 0] = 0.7 * L[0, 0]
            L[1, 1] = 0.7 * L[0, 1] * (1 + eps)  # the held block nearly singular
            sol = _held_radial_solver()
            v = sol.solve((0.0, 0.0, 0.0), L.tolist(), N, [0.0, 0.0])
            if v is None:
                assert not sol.ok
                continue
            returned += 1
            scale = max(abs(L[i][j] * v[j]) for i in range(3) for j in range(3))
            res = sol._residual(v, (0.0, 0.0, 0.0), L.tolist(), N, [0.0, 0.0])
            assert max(map(abs, res)) <= 1e-10 * scale, (seed, eps)
    assert returned >= 2  # the well-conditioned ones are solved in closed form


def test_two_roots_the_branch_of_the_stage():
    """One held component, the same two roots with det(M) = +1e8 and -1e8 (L and N both
    negated): on a stage whose determinant started positive the solve takes the root at
    which det(M) (1 + grad(phi).c) is positive -- the smaller with det(M) > 0, the larger
    with det(M) < 0 (where the branches swap); the two roots' determinants have opposite
    signs."""
    from gsh_lab.models.rates import V_S, RateSolver

    def solver(ref):
        sol = RateSolver(3, [0], [(1, 0, 0)], [[1], [0], [0]], [0.0, 0.0, -1e-4], [], V_S)
        sol.ref_sign = ref
        return sol

    # c = (1.3, 0, 0): |c*|^2 = 2/3 1.69 > 1, a*.c* > 0, discriminant > 0: two roots
    al, be, ga = 1.0 - 1.69 * 2 / 3, 1.3e-4 / 3, 2e-8 / 3
    sq = math.sqrt(be * be + al * ga)
    small, large = sorted(((-be + sq) / al, (-be - sq) / al))
    assert 0.0 < small < large
    for l, want in ((1e8, small), (-1e8, large)):
        L = [[l, 0.0, 0.0], [0.0, 1e8, 0.0], [0.0, 0.0, 1e8]]
        N = [1.3 * l, 0.0, 0.0]
        sol = solver(1.0)
        v = sol.solve((0.0, 0.0, 0.0), L, N, [0.0])
        assert v is not None and sol.phi == pytest.approx(want, rel=1e-12)
        assert sol.det > 0.0
        fresh = solver(None)  # no solve before: the smaller root, and its sign recorded
        fresh.solve((0.0, 0.0, 0.0), L, N, [0.0])
        assert fresh.phi == pytest.approx(small, rel=1e-12)
        assert fresh.ref_sign == (1.0 if l > 0 else -1.0)
