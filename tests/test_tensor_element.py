"""The full-tensor element (gsh_lab.models.tensor) against independent second paths.

* on diagonal states it reproduces the principal-axes kernels (a separately written
  implementation of the same equations), pointwise and along integrated paths;
* in axes rotated by 45 degrees (pure shear that looks like simple shear without
  rotation) it gives the same invariants and the rotated principal solution;
* its analytic d(sigmadot)/dv and the complex-step Jacobian of the closed right-hand
  side (the rate solve included) agree with central differences at random valid states;
* simple shear at constant height follows the closed form [3b-6] (the Delta law even from
  an anisotropic start, since u*_0 : v* = 0) and ends at the critical state [3b-3a, 3b-4a].
"""

import math

import numpy as np
import pytest

from conftest import scaled_error
from gsh_lab.material.critical import (
    angle_of_repose,
    approach_at_constant_density,
    coefficients,
    critical_state,
)
from gsh_lab.material.parameters import load_parameter_set
from gsh_lab.models.element import STRAIN_RATE, STRESS, Drive, ElementSystem
from gsh_lab.models.hypoplastic import HypoplasticLevel
from gsh_lab.models.relaxational import RelaxationalLevel
from gsh_lab.models.tensor import (
    TensorElementSystem,
    TensorKernel,
    breakdown_events,
    embed_principal_state,
    rotate_state,
    to_matrix,
)
from gsh_lab.solver.stage import integrate_stage

RTOL, ATOL = 1e-8, 1e-11
METHOD = "LSODA"


def level(name, alpha1_stress_term=False):
    cls = {"hypoplastic": HypoplasticLevel, "relaxational": RelaxationalLevel}[name]
    return cls(load_parameter_set("I"), {"alpha1_stress_term": alpha1_stress_term})


def start(lv, x0=0.9, stress=(4e5, 4e5, 5e5), T_g0=None):
    if lv.name == "relaxational":
        T_g0 = 1e-4 if T_g0 is None else T_g0
    return np.array(lv.initial_state(x0, stress, "consolidated", T_g0), dtype=float)


def rotation_z(deg):
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0],
                     [0.0, 0.0, 1.0]])


LEVELS = [("hypoplastic", False), ("relaxational", False), ("hypoplastic", True),
          ("relaxational", True)]


@pytest.mark.parametrize("name,a1", LEVELS)
def test_diagonal_states_reproduce_the_principal_kernel(name, a1):
    lv = level(name, a1)
    base = lv.kernel(0.9)
    tk = TensorKernel(base)
    rng = np.random.default_rng(1)
    y0 = start(lv)
    for _ in range(10):
        y = y0.copy()
        y[:3] += rng.normal(0, 3e-3, 3)
        y[3:6] *= 1 + rng.normal(0, 0.1, 3)
        if name == "relaxational":
            y[6] = 10 ** rng.uniform(-6, -3)
        v = rng.normal(0, 1e-4, 3)
        cp = base.prepare(list(y), 1e-9)
        yd, sd, J = base.evaluate(cp, list(v))
        yt = embed_principal_state(y)
        ct = tk.prepare(list(yt), 1e-9)
        ydt, sdt, Jt = tk.evaluate(ct, list(v) + [0.0, 0.0, 0.0])
        np.testing.assert_allclose(tk.stress(ct)[:3], base.stress(cp), rtol=1e-13)
        np.testing.assert_allclose(tk.stress(ct)[3:], 0.0, atol=1e-20)
        np.testing.assert_allclose(ydt[:3], yd[:3], rtol=1e-13)
        np.testing.assert_allclose(ydt[6:9], yd[3:6], rtol=1e-12, atol=1e-25)
        np.testing.assert_allclose(ydt[9:12], 0.0, atol=1e-25)
        np.testing.assert_allclose(ydt[12:], yd[6:], rtol=1e-12, atol=1e-25)
        np.testing.assert_allclose(sdt[:3], sd, rtol=1e-11, atol=1e-12 * max(map(abs, sd)))
        np.testing.assert_allclose(np.array(Jt)[:3, :3], np.array(J), rtol=1e-10,
                                   atol=1e-10 * np.abs(J).max())


def random_tensor_state(lv, rng):
    """A valid state with all six components of eps and u non-zero (inside the yield surface)."""
    y = embed_principal_state(start(lv))
    R = rotation_z(rng.uniform(0, 90)) @ np.array(
        [[1, 0, 0], [0, math.cos(0.7), -math.sin(0.7)], [0, math.sin(0.7), math.cos(0.7)]])
    y = rotate_state(y, R)
    y[:6] += rng.normal(0, 2e-3, 6)
    y[9:12] += rng.normal(0, 1e-5, 3)
    return y


@pytest.mark.parametrize("name,a1", LEVELS)
def test_analytic_dsigmadot_dv_against_central_differences(name, a1):
    lv = level(name, a1)
    tk = TensorKernel(lv.kernel(0.9))
    rng = np.random.default_rng(2)
    for _ in range(5):
        y = random_tensor_state(lv, rng)
        c = tk.prepare(list(y), 1e-9)
        v = rng.normal(0, 1e-4, 6)
        _, _, J = tk.evaluate(c, list(v))
        J = np.array(J)
        h = 1e-9
        fd = np.empty((6, 6))
        for b in range(6):
            vp, vm = v.copy(), v.copy()
            vp[b] += h
            vm[b] -= h
            fd[:, b] = (np.array(tk.evaluate(c, list(vp), False)[1])
                        - np.array(tk.evaluate(c, list(vm), False)[1])) / (2 * h)
        err = np.abs(J - fd) / (1e-7 * np.abs(J).max() + 1e-6 * np.abs(fd))
        assert err.max() < 1.0, err.max()


def shear_system(tk, y):
    """Simple shear, eps_xy driven, sigma_yy held at its value in ``y``."""
    s = tk.stress(tk.prepare(list(y)))
    drives = [Drive(STRAIN_RATE, 0.0)] * 6
    drives[5] = Drive(STRAIN_RATE, 5e-4)
    drives[1] = Drive(STRESS, 0.0, s[1])
    return TensorElementSystem(tk, drives, 0.0)


@pytest.mark.parametrize("name", ["hypoplastic", "relaxational"])
def test_closed_system_jacobian_against_central_differences(name):
    """Complex-step Jacobian of the closed RHS under simple shear with sigma_yy held, at
    states along a simple-shear path. Relaxational level: from T_g0 = 2 T_c, over the first
    10 ms; later, as T_g relaxes to T_c, the held-stress rate equation (quadratic in v_yy
    through the T_g source) loses its root at t = 0.029 s, on the principal-axes element
    too (a property of the level with the illustrative R_T0, T_alpha, not of this one)."""
    lv = level(name)
    tk = TensorKernel(lv.kernel(0.9))
    relax = name == "relaxational"
    y0 = embed_principal_state(start(lv, stress=(3e5, 5e5, 3e5),
                                     T_g0=2 * math.sqrt(2.0) * 5e-4 if relax else None))
    integ = integrate_stage(shear_system(tk, y0), y0, 0.0, 0.01 if relax else 400.0, METHOD,
                            RTOL, ATOL, [])
    assert integ.status == "completed", integ.message
    _, states = integ.sample(4)
    for y in states.T[1:]:
        system = shear_system(tk, y)
        system.rhs(0.0, y)
        v_here = list(system._v_cache)
        J = system.jacobian(0.0, y)
        fd = np.empty_like(J)
        for j in range(len(y)):
            h = 1e-6 * max(abs(y[j]), 1e-2 if j < 6 else 1e-4)  # strains, elastic, T_g
            yp, ym = y.copy(), y.copy()
            yp[j] += h
            ym[j] -= h
            system._v_cache = list(v_here)
            fp = system.rhs(0.0, yp)
            system._v_cache = list(v_here)
            fd[:, j] = (fp - system.rhs(0.0, ym)) / (2 * h)
        scale = np.abs(J).max(axis=1, keepdims=True) + 1e-300  # rows of the driven eps: 0
        err = np.abs(J - fd) / (1e-6 * scale + 1e-4 * np.abs(fd))  # FD noise ~1e-6
        i = np.unravel_index(err.argmax(), err.shape)
        assert err.max() < 1.0, (err.max(), i, J[i], fd[i], scale[i[0]])
        assert np.abs(y[[5, 11]]).min() > 0  # shear components present


def run(system, y0, t_end, n=41):
    integ = integrate_stage(system, y0, 0.0, t_end, METHOD, RTOL, ATOL, [])
    assert integ.status == "completed", integ.message
    return integ.sample(n)


@pytest.mark.parametrize("name", ["hypoplastic", "relaxational"])
def test_coaxial_drained_triaxial_matches_the_principal_element(name):
    """sigma_xx, sigma_yy held, eps_zz driven: the tensor path against ElementSystem."""
    lv = level(name)
    base = lv.kernel(0.9)
    y0 = start(lv, stress=(5e5, 5e5, 5e5))
    s0 = base.stress(base.prepare(list(y0)))
    pdr = [Drive(STRESS, 0.0, s0[0]), Drive(STRESS, 0.0, s0[1]), Drive(STRAIN_RATE, 1e-4)]
    tdr = pdr + [Drive(STRAIN_RATE, 0.0)] * 3
    t_end = 1000.0  # 10 % axial strain
    tp, yp = run(ElementSystem(base, pdr, 0.0), y0, t_end)
    tt, yt = run(TensorElementSystem(TensorKernel(base), tdr, 0.0), embed_principal_state(y0),
                 t_end)
    np.testing.assert_array_equal(tp, tt)
    assert np.abs(yt[3:6]).max() == 0.0 and np.abs(yt[9:12]).max() == 0.0
    # two integrations to rtol each: their difference is a few tolerance units at most
    pairs = [(yt[:3], yp[:3]), (yt[6:9], yp[3:6])] + ([(yt[12], yp[6])] if len(yt) > 12 else [])
    for a, b in pairs:
        assert scaled_error(a, b, RTOL, ATOL).max() < 20
    assert abs(yp[2, -1]) > 0.09  # it did shear


@pytest.mark.parametrize("name", ["hypoplastic", "relaxational"])
def test_pure_shear_in_rotated_axes_gives_the_same_invariants(name):
    """Pure shear v = diag(a, -a, 0) from an anisotropic start, integrated in principal axes,
    and in axes rotated by 45 degrees about z, where it is v_xy = a only (simple shear
    without the rotation): the rotated tensor solution is the principal one, rotated."""
    lv = level(name)
    base = lv.kernel(0.9)
    a = 1e-4  # compression-positive rate of eps_1
    y0 = start(lv, stress=(4.5e5, 4e5, 4.2e5))
    pdr = [Drive(STRAIN_RATE, a), Drive(STRAIN_RATE, -a), Drive(STRAIN_RATE, 0.0)]
    R = rotation_z(45.0)
    v_rot = R @ np.diag([a, -a, 0.0]) @ R.T
    assert abs(v_rot[0, 0]) < 1e-20 and abs(v_rot[1, 1]) < 1e-20
    tdr = [Drive(STRAIN_RATE, float(v_rot[i, j]))
           for i, j in ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))]
    tk = TensorKernel(base)
    t_end = 3000.0
    tp, yp = run(ElementSystem(base, pdr, 0.0), y0, t_end)
    y0t = rotate_state(embed_principal_state(y0), R)
    assert abs(y0t[11]) > 1e-6  # the start has shear components in the rotated axes
    tt, yt = run(TensorElementSystem(tk, tdr, 0.0), y0t, t_end)
    for k in range(len(tt)):
        back = rotate_state(yt[:, k], R.T)
        ref = embed_principal_state(yp[:, k])
        assert scaled_error(back, ref, RTOL, ATOL).max() < 20
        # invariants: principal stresses, p, sigma_s, Delta, u_s, density
        sig_t = np.linalg.eigvalsh(to_matrix(tk.stress(tk.prepare(list(yt[:, k])))))
        sig_p = np.sort(base.stress(base.prepare(list(yp[:, k]))))
        assert scaled_error(sig_t, sig_p, 10 * RTOL, 1e-3).max() < 20
        ot = tk.observe(tk.prepare(list(yt[:, k])), [0.0] * 6)
        op = base.observe(base.prepare(list(yp[:, k])), [0.0] * 3)
        for key in ("Delta", "u_s", "density_ratio", "alpha"):
            assert scaled_error(ot[key], op[key], 10 * RTOL, ATOL) < 20, key


def test_simple_shear_at_constant_height_follows_3b6_to_the_critical_state():
    params = load_parameter_set("I")
    lv = HypoplasticLevel(params)
    base = lv.kernel(0.9)
    tk = TensorKernel(base)
    y0 = embed_principal_state(start(lv, stress=(3e5, 5e5, 3e5)))  # anisotropic start
    rate = 2e-3  # engineering dgamma_xy/dt
    drives = [Drive(STRAIN_RATE, 0.0)] * 5 + [Drive(STRAIN_RATE, rate / 2)]
    system = TensorElementSystem(tk, drives, 0.0)
    t_end = 4.0 / rate  # gamma = 400 %
    t, y = run(system, y0, t_end, n=81)
    eps_s = rate / math.sqrt(2.0) * t  # v_s = sqrt(2) v_xy
    D0 = -(y0[6] + y0[7] + y0[8])
    u_ref, D_ref = approach_at_constant_density(params, 0.9, D0, eps_s)
    D = -(y[6] + y[7] + y[8])
    assert scaled_error(D, D_ref, RTOL, ATOL).max() < 20
    # u*_xy -> -u_c/sqrt(2) (tension-positive), the initial diagonal deviator decays
    decay = np.exp(-coefficients(params, 0.9).lambda_f * eps_s)
    assert scaled_error(-y[11] * math.sqrt(2.0), u_ref, RTOL, ATOL).max() < 20
    dev0 = y0[6:9] + D0 / 3.0
    dev = y[6:9] + D / 3.0
    assert scaled_error(dev, dev0[:, None] * decay, RTOL, ATOL).max() < 20
    # the end is the critical state: P = P_c, sigma_xy = sigma_c/sqrt(2), angle 45 degrees
    cs = critical_state(params, 0.9)
    obs = system.observe(params, t[-1], y[:, -1])
    assert obs["p"] == pytest.approx(cs.P_c, rel=1e-5)
    assert obs["sigma_xy"] == pytest.approx(cs.sigma_c / math.sqrt(2.0), rel=1e-5)
    assert obs["sigma_s"] == pytest.approx(cs.sigma_c, rel=1e-5)
    assert math.degrees(math.atan(obs["tau_over_sigma_n"])) == pytest.approx(
        angle_of_repose(params, 0.9), rel=1e-5)
    assert obs["principal_stress_angle"] == pytest.approx(45.0, abs=1e-3)
    assert obs["gamma_xy"] == pytest.approx(4.0, rel=1e-9)


def test_breakdown_events_match_the_principal_ones_on_diagonal_states():
    lv = level("relaxational")
    base = lv.kernel(0.9)
    tk = TensorKernel(base)
    y = start(lv)
    principal = {b.name: b.function(list(y)) for b in lv.breakdown_events(base)}
    tensor = {b.name: b.function(list(embed_principal_state(y)))
              for b in breakdown_events(lv, tk)}
    assert tensor.keys() == principal.keys()
    for k, val in principal.items():
        assert tensor[k] == pytest.approx(val, rel=1e-12), k
