"""Dense-flow level: kernel consistency and Jacobians, reduction to the relaxational
level, the stationary dense flow [3b-17], the shear stress at constant pressure,
mu versus the inertial number, the level rule and the shipped protocol."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import protocol_text, run_text, scaled_error
from gsh_lab.compare import next_richer
from gsh_lab.errors import InputError
from gsh_lab.material.critical import critical_state
from gsh_lab.material.parameters import load_parameter_set
from gsh_lab.models.dense_flow import (
    DENSE_FLOW_PARAMETERS,
    DenseFlowLevel,
    kinetic_pressure_coefficient,
    shear_viscosity,
    stationary_shear,
)
from gsh_lab.models.element import STRAIN_RATE, Drive, ElementSystem
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.scene.build import build_scene, choose_level

# the sand the illustrative dense-flow values are calibrated on (parameter_sets/*.yaml)
GRAIN_DIAMETER = 0.14e-3  # m
GRAIN_DENSITY = 2650.0  # kg/m^3
MU1, MU2, I0 = math.sqrt(2) * math.tan(math.radians(21)), math.sqrt(2) * math.tan(
    math.radians(33)), 0.3  # the paper's mu(I) law, Eq. poul


def _shear_stages(rates, strain_step, points=5):
    """Pure shear at constant density (xx shortening, yy extending), one stage per rate."""
    out = ""
    for i, r in enumerate(rates):
        out += (f"- name: r{i}\n  control: {{xx: {{strain_rate: {r} /s}}, yy: {{strain_rate: "
                f"{-r} /s}}, zz: {{strain_rate: 0 /s}}}}\n  until: [{{variable: eps_xx, "
                f"rises_to: {strain_step * (i + 1)}}}]\n  output: {{points: {points}}}\n")
    return out


def _sample(x, p="500 kPa"):
    return f"s:\n  density: {{density_ratio: {x}}}\n  stress: {{isotropic: {p}}}\n"


# -- kernel -------------------------------------------------------------------------------
def _kernel_and_state(T):
    level = DenseFlowLevel(load_parameter_set("I"), {"alpha1_stress_term": True})
    kernel = level.kernel(0.92)
    y = np.array(level.initial_state(0.92, (5e5, 5e5, 7e5), "consolidated", 1e-3))
    y[:3] = [0.004, -0.002, 0.003]
    y[6] = T
    return kernel, y


@pytest.mark.parametrize("T", [1e-3, 30.0, 3e3])
def test_stress_rate_is_the_rate_of_the_total_stress_at_frozen_rates(T):
    """sdot = d/dt [sigma_state(y) + sigma_v(y, v)] along ydot at fixed v; J = d sdot/dv;
    the viscous stress and its v-derivative, all against central differences."""
    kernel, y = _kernel_and_state(T)
    v = [300.0, -700.0, 250.0]
    c = kernel.prepare(list(y))
    ydot, sdot, J = kernel.evaluate(c, v)

    # complex step along ydot (finite differences drown in the stiff T_g component)
    h = 1e-30
    cc = kernel.prepare([complex(a) + 1j * h * b for a, b in zip(y, ydot)])
    total = np.array(kernel.stress(cc)) + np.array(kernel.viscous_stress(cc, v)[0])
    assert np.abs(total.imag / h - sdot).max() < 1e-8 * np.abs(sdot).max()
    sv, M = kernel.viscous_stress(c, v)
    for j in range(3):
        dv = 1e-6 * max(abs(v[j]), 1.0)
        vp, vm = list(v), list(v)
        vp[j] += dv
        vm[j] -= dv
        fd_J = (np.array(kernel.evaluate(c, vp)[1]) - np.array(kernel.evaluate(c, vm)[1])) / (2 * dv)
        assert np.abs(fd_J - np.array(J)[:, j]).max() < 1e-6 * np.abs(J).max()
        fd_M = (np.array(kernel.viscous_stress(c, vp)[0]) - np.array(kernel.viscous_stress(c, vm)[0]))
        assert np.abs(fd_M / (2 * dv) - np.array(M)[:, j]).max() <= 1e-8 * np.abs(M).max() + 1e-300
    # the parts: P_T = g_p T^2 in every principal stress, viscous shear eta1 T v_s
    obs = kernel.observe(c, v)
    gp = kinetic_pressure_coefficient(c[0], load_parameter_set("I").values)[0]
    assert obs["P_T"] == pytest.approx(gp * T * T, rel=1e-12)
    vs = math.sqrt(sum((a - sum(v) / 3) ** 2 for a in v))
    eta1 = shear_viscosity(c[0], load_parameter_set("I").values)
    assert obs["viscous_shear_stress"] == pytest.approx(eta1 * T * vs, rel=1e-12)


def _fd_check(system, y, v_center):
    """Complex-step Jacobian of the closed RHS against central differences."""
    system._v_cache = list(v_center)
    J = system.jacobian(0.0, y)
    fd = np.empty_like(J)
    for j in range(len(y)):
        # steps larger than on the relaxational level: at fast rates T_c^2 and T_g^2 are
        # both large and rounding in their difference dominates small steps
        h = 1e-5 * max(abs(y[j]), 1e-3) if j < 6 else 1e-6 * max(abs(y[j]), 1e-6)
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        system._v_cache = list(v_center)
        fp = system.rhs(0.0, yp)
        system._v_cache = list(v_center)
        fd[:, j] = (fp - system.rhs(0.0, ym)) / (2 * h)
    for i in range(len(y)):
        scale = np.abs(J[i]).max() or 1.0
        assert np.abs(J[i] - fd[i]).max() < 1e-5 * scale, i


def test_jacobian_strain_control_at_random_states():
    level = DenseFlowLevel(load_parameter_set("I"), {"alpha1_stress_term": True})
    kernel = level.kernel(0.92)
    rng = np.random.default_rng(5)
    y0 = level.initial_state(0.92, (5e5, 5e5, 7e5), "consolidated", 1e-3)
    drives = [Drive(STRAIN_RATE, -500.0), Drive(STRAIN_RATE, -200.0), Drive(STRAIN_RATE, 1000.0)]
    for _ in range(3):
        y = y0.copy()
        y[:3] = rng.uniform(-0.01, 0.01, 3)
        y[6] = 10 ** rng.uniform(-3, 3.5)
        system = ElementSystem(kernel, drives, t_start=0.0)
        _fd_check(system, y, system._v_cache)


def _heat_then_p_hold(rate, strain, points=5, pset="II"):
    """Isochoric shear for a strain of 1e-4 (T_g reaches T_c), then constant-p triaxial."""
    stages = (f"- name: heat\n  control: {{axial: {{strain_rate: {rate} /s}}, radial: "
              f"{{volume: hold}}}}\n  until: [{{variable: eps_a, rises_to: 1e-4}}]\n"
              f"  output: {{points: 2}}\n"
              f"- name: shear\n  control: {{axial: {{strain_rate: {rate} /s}}, radial: "
              f"{{p: hold}}}}\n  until: [{{variable: eps_a, rises_to: {strain}}}]\n"
              f"  output: {{points: {points}}}\n")
    text = protocol_text(_sample(0.92, "300 kPa"), stages, parameter_set=pset,
                         model="level: dense_flow", solver="rtol: 1e-7")
    return run_text(text)


def test_jacobian_mixed_control_along_a_real_path():
    from gsh_lab.lab import _drives

    result = _heat_then_p_hold(1.0, 0.05)
    kernel = result.scene.level.kernel(result.samples[0].plan.x0)
    st = result.samples[0].stages[1]
    assert st.ok, st.message
    d = st.data
    for k in range(1, len(d["time"])):
        y = np.concatenate([-np.diagonal(d["strain"][k]), -np.diagonal(d["elastic_strain"][k]),
                            [d["T_g"][k]]])
        stress = [d["sigma_xx"][k], d["sigma_yy"][k], d["sigma_zz"][k]]
        system = ElementSystem(kernel, _drives(st.spec, stress), 0.0)
        system._v_cache = list(-np.diagonal(d["strain_rate"][k]))
        system.rhs(0.0, y)
        assert system.newton_failures == 0
        _fd_check(system, y, system._v_cache)


# -- reduction to the relaxational level ------------------------------------------------
def test_reduces_to_the_relaxational_level_as_the_rate_goes_to_zero():
    """Same protocol on both levels: the stress difference is P_T + viscous ~ v^2."""
    rates = [250.0, 500.0, 1000.0]
    diffs = []
    for r in rates:
        text = {lvl: protocol_text(_sample(0.92), _shear_stages([r], 0.3), model=f"level: {lvl}",
                                   solver="rtol: 1e-8") for lvl in ("relaxational", "dense_flow")}
        a = run_text(text["relaxational"]).samples[0].stages[0].data
        b = run_text(text["dense_flow"]).samples[0].stages[0].data
        np.testing.assert_allclose(b["density_ratio"], a["density_ratio"], rtol=1e-12)
        diffs.append([abs(b[k][-1] - a[k][-1]) / a[k][-1] for k in ("p", "sigma_s")])
    diffs = np.array(diffs)
    assert diffs.min() > 1e3 * 1e-8  # 1000 tolerance units: the order is measurable
    slopes = np.diff(np.log(diffs), axis=0) / np.diff(np.log(rates))[:, None]
    assert np.all(np.abs(slopes - 2.0) < 0.02), slopes


# -- stationary dense flow [3b-17] ------------------------------------------------------
@pytest.mark.parametrize("alpha1_term", [False, True])
def test_stationary_shear_at_constant_density_3b17(alpha1_term):
    """P = P_c + e_p v_s^2, sigma_s = sigma_c + e_s v_s^2 with the paper's saturated
    coefficients (T_alpha = gamma0/gamma1 = 0: h = 1, alpha = alpha_bar):
    P_c, sigma_c the critical state [3b-4a], e_p = g_p f0^2, e_s = eta1 f0."""
    rtol, atol = 1e-8, 1e-11
    x = 0.9134
    rates = [1e3, 1e4]
    overrides = "T_alpha: 0\ngamma0_over_gamma1: 0"
    text = protocol_text(_sample(x), _shear_stages(rates, 1.5), overrides=overrides,
                         model=f"level: dense_flow\noptions: {{alpha1_stress_term: "
                         f"{str(alpha1_term).lower()}}}", solver=f"rtol: {rtol}\natol: {atol}")
    result = run_text(text)
    params = result.scene.params
    cs = critical_state(params, x, alpha1_term)
    f0 = params["f0"]
    e_p = kinetic_pressure_coefficient(x, params.values)[0] * f0**2
    e_s = shear_viscosity(x, params.values) * f0
    for st, r in zip(result.samples[0].stages, rates):
        assert st.ok, st.message
        d = st.data
        vs2 = 2.0 * r * r  # v_s^2 of (r, -r, 0)
        P = cs.P_c + e_p * vs2
        sigma_s = cs.sigma_c + e_s * vs2
        assert scaled_error(d["p"][-1], P, rtol, 0.0) < 5
        assert scaled_error(d["sigma_s"][-1], sigma_s, rtol, 0.0) < 5
        assert scaled_error(d["P_T"][-1], e_p * vs2, rtol, 0.0) < 5
        assert scaled_error(d["viscous_shear_stress"][-1], e_s * vs2, rtol, 0.0) < 5
        assert abs(d["viscous_pressure"][-1]) < 1e-9 * P  # v_ll = 0


# -- constant pressure: the shear-stress minimum ---------------------------------------
def _constant_p_sigma_s(params, P, v_s):
    x = brentq(lambda x: stationary_shear(params, x, v_s)["P"] - P,
               params.rho_lp_ratio + 1e-9, 1 - 1e-9, xtol=1e-15)
    return x, stationary_shear(params, x, v_s)


def test_shear_stress_minimum_versus_rate_at_constant_pressure():
    """Set II at constant p: sigma_s first falls (alpha, alpha1, h saturate as T_g leaves
    the quasi-elastic range) then rises (P_T, eta1 T_g v_s). Integrated constant-p stages
    reach the stationary closed form where the held-p control works (low rates); at high
    rates the stationary state is run at constant density at the density the closed form
    gives for that p (a stationary state at constant p has v_ll = 0)."""
    rtol = 1e-7
    params = load_parameter_set("II")
    # integrated constant-p stages against the closed form; the falling branch lies below
    # the illustrative quasi-elastic crossover (gamma0/gamma1 = T_alpha = 1e-10: near
    # 1e-10 /s), the stage's time bound (1e9 s) limits the strain there
    for rate, strain in ((1e-9, 0.9), (1.0, 1.5)):
        st = _heat_then_p_hold(rate, strain, points=3).samples[0].stages[1]
        assert st.ok, st.message
        P_held = float(st.data["p"][0])  # the heat stage sets it (alpha(T_c) depends on rate)
        assert scaled_error(st.data["p"][-1], P_held, 1e-6, 0.0) < 5
        x, cf = _constant_p_sigma_s(params, P_held, math.sqrt(1.5) * rate)
        assert scaled_error(st.data["density_ratio"][-1], x, 1e-5, 0.0) < 5
        assert scaled_error(st.data["sigma_s"][-1], cf["sigma_s"], 1e-4, 0.0) < 5
    P = P_held
    # the rising branch: constant density at the closed-form density for this p
    fast = 3e3
    x, cf = _constant_p_sigma_s(params, P, math.sqrt(2.0) * fast)
    text = protocol_text(_sample(round(x, 12), "150 kPa"), _shear_stages([fast], 1.5),
                         parameter_set="II", model="level: dense_flow", solver=f"rtol: {rtol}")
    d = run_text(text).samples[0].stages[0].data
    assert scaled_error(d["p"][-1], P, 1e-6, 0.0) < 5
    assert scaled_error(d["sigma_s"][-1], cf["sigma_s"], 1e-6, 0.0) < 5
    # at one p (the closed form, verified above along both branches)
    sig = {v: _constant_p_sigma_s(params, P, v)[1]["sigma_s"] for v in (1e-9, 1.0)}
    sig[fast] = d["sigma_s"][-1]
    assert sig[1e-9] > 1.05 * sig[1.0] and sig[fast] > 1.05 * sig[1.0]
    # where the minimum sits (the paper gives no value): the closed form on a fine grid
    grid = 10.0 ** np.arange(-4, 3.01, 0.25)
    s = [_constant_p_sigma_s(params, P, v)[1]["sigma_s"] for v in grid]
    i = int(np.argmin(s))
    assert 0 < i < len(grid) - 1 and 1e-1 < grid[i] < 1e2, grid[i]


# -- mu versus the inertial number ------------------------------------------------------
def test_mu_versus_inertial_number_next_to_the_mu_I_law():
    """mu = sigma_s/P at constant P against I = d v_s sqrt(rho_g/P): GSH gives
    mu = mu_c + (mu_v - mu_c) I_hat with I_hat = P_T/P (exact at stationarity), flat at
    small I and rising at large I; the mu(I) law (Eq. poul) is printed next to it."""
    params = load_parameter_set("I")
    P = 5e5
    rows = []
    for I in (1e-3, 1e-2, 0.05, 0.1, 0.2, 0.3):
        v_s = I / GRAIN_DIAMETER * math.sqrt(P / GRAIN_DENSITY)
        x, cf = _constant_p_sigma_s(params, P, v_s)
        mu = cf["sigma_s"] / P
        I_hat = cf["e_p"] * v_s**2 / P
        mu_c, mu_v = cf["sigma_c"] / cf["P_c"], cf["e_s"] / cf["e_p"]
        assert mu == pytest.approx(mu_c + (mu_v - mu_c) * I_hat, rel=1e-12)
        rows.append((I, x, mu, MU1 + (MU2 - MU1) * I / (I + I0), I_hat))
    print("\n    I      rho/rho_cp   mu(GSH)   mu(I) law   P_T/P")
    for row in rows:
        print("  {:8.3g}  {:9.6f}  {:8.4f}  {:9.4f}  {:9.3g}".format(*row))
    mu = np.array([r[2] for r in rows])
    assert abs(mu[0] - mu[1]) < 1e-3 * mu[0]  # the rate-independent plateau mu_c
    assert np.all(np.diff(mu[1:]) > 0)  # rising with I
    assert abs(mu[0] - MU1) < 0.05  # set I's mu_c is close to mu1 = sqrt2 tan 21 deg
    # GSH rises like I^2 where mu(I) rises like I: below I0 GSH lies under the law
    law = np.array([r[3] for r in rows])
    assert np.all(mu[1:-1] < law[1:-1])


# -- level rule, parameters, compare ------------------------------------------------------
def test_level_rule_picks_dense_flow_when_the_kinetic_pressure_matters():
    for rate, level in ((1e-3, "hypoplastic"), (300.0, "hypoplastic"), (2e3, "dense_flow")):
        text = protocol_text(_sample(0.9134), _shear_stages([rate], 0.1))
        name, reason = choose_level(parse_protocol_text(text, "t.yaml"),
                                    load_parameter_set("I"))
        assert name == level, (rate, reason)
    assert "P_T" in reason and "1e-3" in reason.replace("0.001", "1e-3")


def test_a_set_without_the_dense_flow_values_is_refused_naming_them(tmp_path):
    src = load_parameter_set("I").text
    kept = src.split("  # -- only the dense-flow level reads")[0]
    path = tmp_path / "no_dense.yaml"
    path.write_text(kept)
    params = load_parameter_set(str(path))
    with pytest.raises(InputError) as exc:
        DenseFlowLevel(params)
    for name in DENSE_FLOW_PARAMETERS:
        assert name in str(exc.value)


def test_compare_levels_offers_dense_flow_after_relaxational():
    assert next_richer("relaxational") == "dense_flow"


# -- shipped protocol -------------------------------------------------------------------
def test_shipped_dense_flow_rheology_signature_3b17():
    scene = build_scene(load_protocol("dense_flow_rheology"))
    assert scene.level.name == "dense_flow"
    from gsh_lab.lab import run_scene

    result = run_scene(scene)
    assert result.ok
    params, x = scene.params, scene.samples[0].x0
    P_c = sigma_c = None
    for st in result.samples[0].stages:
        d = st.data
        v_s = math.sqrt(2.0) * st.spec.controls[0].value
        cf = stationary_shear(params, x, v_s)
        assert scaled_error(d["p"][-1], cf["P"], 1e-6, 0.0) < 5
        assert scaled_error(d["sigma_s"][-1], cf["sigma_s"], 1e-6, 0.0) < 5
        # the same P_c, sigma_c at every rate (alpha saturated, h = 1 to 1e-6 here)
        # the quasi-static stage runs hypoplastic (P_T/p ~ 1e-7 there): no kinetic outputs
        P_T = d["P_T"][-1] if "P_T" in d else 0.0
        visc = d["viscous_shear_stress"][-1] if "P_T" in d else 0.0
        assert ("P_T" in d) == (st.stats["level"] == "dense_flow")
        P_c = P_c or d["p"][-1] - P_T
        sigma_c = sigma_c or d["sigma_s"][-1] - visc
        assert abs(d["p"][-1] - P_T - P_c) < 1e-5 * P_c
        assert abs(d["sigma_s"][-1] - visc - sigma_c) < 1e-5 * sigma_c
    mu = [st.data["sigma_s"][-1] / st.data["p"][-1] for st in result.samples[0].stages]
    assert np.all(np.diff(mu) > 0)
    assert result.samples[0].stages[-1].data["P_T"][-1] > 0.2 * result.samples[0].stages[-1].data["p"][-1]


# -- the held total stress with a viscous stress: closed form, not Newton ----------------
def test_held_total_stress_with_viscosity_is_solved_in_closed_form_as_newton_would(
        monkeypatch):
    """Constant-p triaxial at 1 /s on the dense-flow level (eta1 > 0): every rate solve of
    the held-p stage takes the closed form with the scalar fixed point mu = d(eta1 T_g)/dt
    (ElementSystem._closed_viscous), none Newton's method; at states along the path its
    rates are Newton's to 1e-9 and hold the row W sdot + pull (W sigma_total - target) =
    goal; the whole stage matches the Newton-solved one within a few tolerance units."""
    from gsh_lab.lab import _drives

    result = _heat_then_p_hold(1.0, 0.05)
    st = result.samples[0].stages[1]
    assert st.ok, st.message
    assert st.stats["newton_fallbacks"] == 0 and st.stats["rate_solves_closed"] > 100
    kernel = result.scene.level.kernel(result.samples[0].plan.x0)
    assert kernel.viscous
    d = st.data
    for k in range(1, len(d["time"])):
        y = [float(a) for a in np.concatenate([-np.diagonal(d["strain"][k]),
                                               -np.diagonal(d["elastic_strain"][k]),
                                               [d["T_g"][k]]])]
        stress = [d["sigma_xx"][k], d["sigma_yy"][k], d["sigma_zz"][k]]
        system = ElementSystem(kernel, _drives(st.spec, stress), 0.0)
        v_guess = list(-np.diagonal(d["strain_rate"][k]))
        c = kernel.prepare(y)
        system._v_cache = v_guess
        got = system._closed(0.0, y, c, False)
        assert got is not None
        v = got[0]
        newton = ElementSystem(kernel, _drives(st.spec, stress), 0.0)
        monkeypatch.setattr(newton, "_closed_viscous", lambda *a: None)
        newton._v_cache = v_guess
        v_n = newton.solve_rates(0.0, y, c)[0]
        assert newton.newton_fallbacks == 1 and newton.converged
        assert max(abs(a - b) for a, b in zip(v, v_n)) <= 1e-9 * max(abs(a) for a in v_n)
        # the held row itself, with the viscous stress at the solved rates
        _, sdot, _ = kernel.evaluate(c, v, False)
        sv, _ = kernel.viscous_stress(c, v)
        s = kernel.stress(c)
        pull = kernel.constraint_rate(c)
        scale = max(abs(a) for a in sdot) + pull * max(abs(a) for a in s)
        for w, tgt, goal in zip(system.W, system.target(0.0, y), system._goal_rates):
            row = (sum(w[a] * sdot[a] for a in range(3)) - goal
                   + pull * (sum(w[a] * (s[a] + sv[a]) for a in range(3)) - tgt))
            assert abs(row) <= 1e-10 * scale, (row, scale)
    monkeypatch.setattr(ElementSystem, "_closed_viscous", lambda self, *a: None)
    st_n = _heat_then_p_hold(1.0, 0.05).samples[0].stages[1]
    assert st_n.stats["newton_fallbacks"] > 0
    for var in ("q", "p", "density_ratio", "T_g"):
        assert np.max(scaled_error(d[var], st_n.data[var], 1e-7, 0.0)) < 5, var
