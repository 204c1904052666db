"""Exact Jacobian of the full-tensor element (gsh_lab.models.tensor) against second paths.

* the sympy-generated partials (gsh_lab/models/_tensor_generated.py) reproduce the
  hand-written kernel: ``ydot``, ``sdot`` (formed there as ``d sigma/dy . ydot``, not from
  the kernel's coefficients) and ``J = d sdot/d v``;
* the implicit-function-theorem Jacobian of the closed system equals the complex-step one
  (to 1e-7 relative) and central differences (looser), at random valid states with rotated
  principal axes, for each level and option variant times each kind of control;
* the fallback to the complex step where the generated partials do not apply is counted and
  the stage statistics say which Jacobian was used;
* the generated module carries the hash of its generator.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from conftest import generator_digest, protocol_text, run_text, scaled_error
from gsh_lab.models.element import STRAIN_RATE, STRESS, Drive
from gsh_lab.models.tensor import TensorElementSystem, TensorKernel, breakdown_events
from test_tensor_element import level, random_tensor_state

ROOT = Path(__file__).resolve().parents[1]

#: (level, alpha1_stress_term, T_alpha override or None, T_a): every variant of the equations
VARIANTS = [
    ("hypoplastic", False, None, 0.0),
    ("hypoplastic", True, None, 0.0),
    ("relaxational", False, None, 0.0),
    ("relaxational", True, None, 3e-4),
    ("relaxational", False, 0.0, 0.0),
]
CONTROLS = ["strain_rates", "shear_normal_stress", "shear_height", "two_stresses"]
SHEAR = 5e-4  # eps_xy rate (compression-positive user rate, as tensor_drives gives it)


def tensor_kernel(name, a1, Talpha):
    base = level(name, a1).kernel(0.9)
    if Talpha is not None:
        base.Talpha = Talpha
    return TensorKernel(base)


def valid_state(lv, tk, rng):
    """Rotated principal axes, all components non-zero, strictly inside every breakdown
    boundary (density window, yield surface, ...), ``T_g`` of order ``T_c`` of the shear."""
    for _ in range(50):
        y = random_tensor_state(lv, rng)
        if tk.relaxational:
            y[12] = rng.uniform(1.5, 3.0) * math.sqrt(2.0) * SHEAR
        if all(b.function(list(y)) > 0.0 for b in breakdown_events(lv, tk)):
            return y
    raise AssertionError("no valid state drawn")


def system_for(control, tk, y, rng, T_a):
    s = tk.stress(tk.prepare(list(y)))
    kappa = 0.0
    if control == "strain_rates":
        drives = [Drive(STRAIN_RATE, float(r)) for r in rng.normal(0.0, 1e-4, 6)]
    else:
        drives = [Drive(STRAIN_RATE, 0.0)] * 6
        drives[5] = Drive(STRAIN_RATE, SHEAR)
        if control == "shear_normal_stress":
            drives[1] = Drive(STRESS, 0.0, s[1])
        elif control == "two_stresses":  # sigma_yy held, (sigma_xx + sigma_zz)/2 ramped
            drives[1] = Drive(STRESS, 0.0, s[1])
            drives[0] = Drive(STRESS, 20.0, 0.5 * (s[0] + s[2]), (0.5, 0.0, 0.5, 0.0, 0.0, 0.0))
            kappa = 2.0  # the drift correction's d sigma/dy enters
    return TensorElementSystem(tk, drives, 0.0, kappa, T_a)


def cases():
    for variant in VARIANTS:
        for control in CONTROLS:
            yield (*variant, control)


def closed_system(name, a1, Talpha, T_a, control, seed):
    """A system and a state at which its rates solve (``converged``)."""
    lv = level(name, a1)
    tk = tensor_kernel(name, a1, Talpha)
    rng = np.random.default_rng(seed)
    for _ in range(20):
        y = valid_state(lv, tk, rng)
        system = system_for(control, tk, y, rng, T_a)
        system.rhs(0.0, y)
        if system.converged:
            return system, y
    raise AssertionError("no state where the held stresses have rates")


@pytest.mark.parametrize("name,a1,Talpha,T_a", VARIANTS)
def test_generated_partials_reproduce_the_hand_written_kernel(name, a1, Talpha, T_a):
    """ydot, sdot and J = d sdot/dv of the kernel against the generated code: sdot there is
    the chain rule on the generated stress, a second path for the kernel's coefficients."""
    lv = level(name, a1)
    tk = tensor_kernel(name, a1, Talpha)
    Ta2 = T_a**2
    partials, stress_partials = tk.generated(Ta2)
    rng = np.random.default_rng(11)
    for _ in range(4):
        y = valid_state(lv, tk, rng)
        v = list(rng.normal(0.0, 1e-4, 6))
        c = tk.prepare(list(y), Ta2)
        ydot, sdot, J = tk.evaluate(c, v)
        g_ydot, g_sdot, _, g_dyv, _, g_dsv = partials(list(y), v)
        sigma, _ = stress_partials(list(y))
        for got, ref in ((g_ydot, ydot), (g_sdot, sdot), (g_dsv, J), (sigma, tk.stress(c))):
            got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
            assert scaled_error(got, ref, 1e-11, 1e-13 * np.abs(ref).max()).max() < 1.0
        # the strain rows of d ydot/dv are the identity (the strains integrate v)
        np.testing.assert_array_equal(np.asarray(g_dyv)[:6], np.eye(6))


@pytest.mark.parametrize("name,a1,Talpha,T_a,control", list(cases()))
def test_exact_jacobian_against_complex_step_and_central_differences(name, a1, Talpha, T_a,
                                                                     control):
    for seed in (1, 2):
        system, y = closed_system(name, a1, Talpha, T_a, control, seed)
        v_here = list(system._v_cache)
        J = system.jacobian(0.0, y)
        assert system.jacobian_exact == 1 and system.jacobian_fallbacks == 0
        system._v_cache = list(v_here)
        Jc = system.jacobian_complex_step(0.0, y)
        # per-row scale in units of the state: d ydot_i/dy_j * |typical y_j|
        ys = np.where(np.arange(len(y)) < 6, 1e-2, np.maximum(np.abs(y), 1e-4))
        ys[6:12] = np.abs(y[6:9]).max()
        row = (np.abs(Jc) * ys).max(axis=1, keepdims=True) / ys + 1e-300
        err = scaled_error(J, Jc, 1e-7, 1e-9 * row)
        i = np.unravel_index(err.argmax(), err.shape)
        assert err.max() < 1.0, (err.max(), i, J[i], Jc[i])
        fd = np.empty_like(J)
        for j in range(len(y)):
            h = 1e-6 * ys[j]
            yp, ym = y.copy(), y.copy()
            yp[j] += h
            ym[j] -= h
            system._v_cache = list(v_here)
            fp = system.rhs(0.0, yp)
            system._v_cache = list(v_here)
            fd[:, j] = (fp - system.rhs(0.0, ym)) / (2 * h)
        err = scaled_error(J, fd, 1e-4, 1e-6 * row)  # FD noise ~1e-6 of the row
        i = np.unravel_index(err.argmax(), err.shape)
        assert err.max() < 1.0, (err.max(), i, J[i], fd[i])
        if system.S:  # the held rates depend on the state: the closure matters
            assert np.abs(J[system.S]).max() > 0.0


def test_fallback_to_complex_step_is_counted():
    """Hypoplastic with no strain rate at all: v_s = 0, where T_g = f |v_s| is not
    differentiable; the Jacobian is the complex-step one and is counted as a fallback."""
    lv = level("hypoplastic")
    tk = tensor_kernel("hypoplastic", False, None)
    y = valid_state(lv, tk, np.random.default_rng(5))
    system = TensorElementSystem(tk, [Drive(STRAIN_RATE, 0.0)] * 6, 0.0)
    J = system.jacobian(0.0, y)
    assert (system.jacobian_exact, system.jacobian_fallbacks) == (0, 1)
    np.testing.assert_array_equal(J, system.jacobian_complex_step(0.0, y))
    assert system.jacobian_description("LSODA").startswith("complex-step")


def test_stage_statistics_name_the_exact_jacobian():
    sample = """
s:
  density: {density_ratio: 0.9}
  stress: {xx: 300 kPa, yy: 500 kPa, zz: 300 kPa}
"""
    stage = """
- name: shear
  control: {simple_shear: {rate: 1e-3 /s, normal_stress: hold}}
  until: [{variable: gamma_xy, rises_to: 5 %}]
  output: {points: 5}
"""
    for method, start in (("BDF", "exact (implicit function theorem"), ("RK45", "not used")):
        result = run_text(protocol_text(sample, stage, solver=f"method: {method}"))
        st = result.samples[0].stages[0]
        assert result.ok, st.message
        assert st.stats["jacobian"].startswith(start), st.stats["jacobian"]
        if method == "BDF":
            assert st.stats["njev"] > 0 and "complex-step" not in st.stats["jacobian"]
            assert st.stats["jacobian_exact"] >= st.stats["njev"]
            assert st.stats["jacobian_fallbacks"] == 0


def test_generated_code_is_up_to_date_with_its_generator():
    """The generated module records the hash of the generator that wrote it."""
    module = (ROOT / "gsh_lab" / "models" / "_tensor_generated.py").read_text()
    assert f"generator sha256: {generator_digest('generate_tensor_partials.py')}" in module
