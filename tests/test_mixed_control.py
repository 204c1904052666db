"""Mixed control: the solved rates hold the stress targets; the complex-step Jacobian
of the closed system matches finite differences in every control mode."""

import numpy as np
import pytest

from conftest import protocol_text, run_text, sample
from gsh_lab.material.parameters import load_parameter_set
from gsh_lab.models.element import STRAIN_RATE, STRESS, Drive, ElementSystem
from gsh_lab.models.hypoplastic import HypoplasticLevel

MODES = {
    "strain": [Drive(STRAIN_RATE, -5e-5), Drive(STRAIN_RATE, -2e-5), Drive(STRAIN_RATE, 1e-4)],
    "drained": [Drive(STRESS, 0.0, 5e5), Drive(STRESS, 0.0, 5e5), Drive(STRAIN_RATE, 1e-4)],
    "one_stress": [Drive(STRAIN_RATE, -3e-5), Drive(STRESS, 0.0, 5e5), Drive(STRAIN_RATE, 1e-4)],
    "ramp": [Drive(STRESS, 0.0, 5e5), Drive(STRESS, 0.0, 5e5), Drive(STRESS, 50.0, 5e5)],
}


def _states(level, x0, rng, n=4):
    """Valid random states near the consolidated start (some shear, some strain)."""
    y0 = level.initial_state(x0, (5e5, 5e5, 5e5), "consolidated")
    D0 = -y0[3:].sum()
    out = []
    for _ in range(n):
        y = y0.copy()
        y[:3] = rng.uniform(-0.02, 0.02, 3)
        dev = rng.normal(size=3)
        dev -= dev.mean()
        y[3:] += 0.2 * D0 * dev / np.linalg.norm(dev)
        out.append(y)
    return out


@pytest.mark.parametrize("mode", list(MODES))
@pytest.mark.parametrize("alpha1_term", [False, True])
def test_jacobian_matches_finite_differences(mode, alpha1_term):
    level = HypoplasticLevel(load_parameter_set("I"), {"alpha1_stress_term": alpha1_term})
    kernel = level.kernel(0.9)
    rng = np.random.default_rng(7)
    for y in _states(level, 0.9, rng):
        system = ElementSystem(kernel, MODES[mode], t_start=0.0)
        J = system.jacobian(0.0, y)
        fd = np.empty_like(J)
        for j in range(6):
            h = 1e-7 * max(abs(y[j]), 1e-3)
            yp, ym = y.copy(), y.copy()
            yp[j] += h
            ym[j] -= h
            fd[:, j] = (system.rhs(0.0, yp) - system.rhs(0.0, ym)) / (2 * h)
        scale = np.abs(J).max()
        assert np.abs(J - fd).max() < 1e-6 * scale, (mode, np.abs(J - fd).max() / scale)


def test_solved_rates_hold_the_targets_exactly():
    level = HypoplasticLevel(load_parameter_set("I"))
    kernel = level.kernel(0.9)
    y = _states(level, 0.9, np.random.default_rng(3), n=1)[0]
    for mode in ("drained", "one_stress", "ramp"):
        system = ElementSystem(kernel, MODES[mode], t_start=0.0)
        v, _, sdot, _ = system.solve_rates(0.0, y)
        for i in system.S:
            assert sdot[i] == pytest.approx(MODES[mode][i].rate, abs=1e-9 * 5e5 * 1e-4)


def test_true_triaxial_holds_two_different_stresses():
    """General principal-axes control: sigma_xx held at 500 kPa, sigma_yy at 700 kPa."""
    s = "s:\n  density: {density_ratio: 0.93}\n  stress: {xx: 500 kPa, yy: 700 kPa, zz: 700 kPa}\n"
    stages = ("- control: {xx: {stress: hold}, yy: {stress: hold}, zz: {strain_rate: 1e-4 /s}}\n"
              "  until: [{variable: eps_a, rises_to: 10 %}]\n")
    st = run_text(protocol_text(s, stages, solver="rtol: 1e-8")).samples[0].stages[0]
    assert st.ok, st.message
    assert np.abs(st.data["sigma_xx"] / 5e5 - 1).max() < 1e-6
    assert np.abs(st.data["sigma_yy"] / 7e5 - 1).max() < 1e-6
    assert st.data["sigma_zz"][-1] > 7e5
    assert not np.allclose(st.data["eps_xx"], st.data["eps_yy"])  # truly 3-D


def test_ramped_stress_follows_its_target():
    stages = ("- control: {axial: {stress_rate: 0.5 kPa/s}, radial: {stress: hold}}\n"
              "  duration: 400 s\n  output: {points: 41}\n")
    st = run_text(protocol_text(sample(x0=0.95), stages, solver="rtol: 1e-8",
                                model="level: hypoplastic")).samples[0].stages[0]
    assert st.ok, st.message
    target = 5e5 + 500.0 * st.data["time"]
    assert np.abs(st.data["sigma_zz"] / target - 1).max() < 1e-6
    assert np.abs(st.data["sigma_xx"] / 5e5 - 1).max() < 1e-6
    assert st.data["eps_a"][-1] > 0.001


def test_constraint_residual_floor_at_rtol_1e8(shipped_triaxial_result):
    worst = max(s.stages[0].stats["constraint_residual"] for s in shipped_triaxial_result.samples)
    assert worst < 1e-6


@pytest.mark.parametrize("method", ["odeint", "LSODA", "Radau", "BDF", "RK45", "DOP853"])
def test_every_method_finishes_the_shipped_scene_within_an_nfev_cap(method):
    """A stiff solver silently working like an explicit one (or worse) would blow the cap."""
    from gsh_lab.lab import run_scene
    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.scene.build import build_scene

    caps = {"odeint": 400, "LSODA": 400, "Radau": 1500, "BDF": 800, "RK45": 700, "DOP853": 700}
    result = run_scene(build_scene(load_protocol("drained_triaxial"), method=method))
    for s in result.samples:
        st = s.stages[0]
        assert st.ok, st.message
        assert st.stats["nfev"] < caps[method], (method, st.stats["nfev"])
