"""Simple shear through the whole pipeline: protocol -> scene -> tensor element -> HDF5.

Signature of the shipped protocol, the tensor path on principal-axes stages against the
principal-axes path, simple shear at constant height against the critical state at that
density [3b-3a, 3b-4a], the HDF5 record (element, off-diagonal tensors), and bad input.
"""

import math
from functools import cache

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from conftest import protocol_text, run_text, scaled_error
from gsh_lab.cli import cli
from gsh_lab.errors import InputError
from gsh_lab.lab import run_scene
from gsh_lab.material.critical import angle_of_repose, critical_state
from gsh_lab.models.tensor import critical_density_at_pressure
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.result.hdf5 import write_result
from gsh_lab.scene.build import build_scene


@cache
def shipped():
    return run_scene(build_scene(load_protocol("simple_shear")))


def data_of(result, sample):
    return next(s for s in result.samples if s.plan.spec.name == sample).stages[0].data


def test_shipped_simple_shear_signature():
    result = shipped()
    assert result.ok, [s.stages[0].message for s in result.samples]
    assert result.scene.level.name == "hypoplastic"  # the level rule sees the shear rate
    params = result.scene.params
    x_c = critical_density_at_pressure(params, 5e5)
    e_c = params.void_ratio(x_c)
    ratio_c = math.tan(math.radians(angle_of_repose(params, x_c)))
    dense, loose = data_of(result, "dense"), data_of(result, "loose")
    for d in (dense, loose):
        assert np.abs(d["sigma_yy"] / 5e5 - 1).max() < 1e-5  # the normal stress is held
        assert np.abs(d["eps_xx"]).max() == 0.0 and np.abs(d["eps_zz"]).max() == 0.0
        # principal axes: from the vertical to 45 degrees
        assert d["principal_stress_angle"][0] == 0.0
        assert d["principal_stress_angle"][-1] == pytest.approx(45.0, abs=0.05)
        # both at the same critical state
        assert d["tau_over_sigma_n"][-1] == pytest.approx(ratio_c, rel=2e-3)
        assert abs(d["void_ratio"][-1] - e_c) < 0.02 * abs(d["void_ratio"][0] - e_c)
        np.testing.assert_allclose(d["gamma_xy"], 2 * d["eps_xy"], rtol=1e-15)
    # dense: peak, then softening and dilation
    i = int(np.argmax(dense["tau_over_sigma_n"]))
    assert 0.02 < dense["gamma_xy"][i] < 0.5
    assert dense["tau_over_sigma_n"][i] > 1.5 * ratio_c
    assert dense["eps_v"][-1] < -0.03  # dilated (compression-positive eps_v)
    # loose: hardens monotonically, contracts
    assert np.all(np.diff(loose["tau_over_sigma_n"]) > 0)
    assert np.all(np.diff(loose["eps_v"]) > 0)
    assert dense["void_ratio"][0] < e_c < loose["void_ratio"][0]


def test_shipped_simple_shear_hdf5_records_the_tensor_element(tmp_path):
    out = write_result(tmp_path / "ss.h5", shipped(), command=["test"])
    with h5py.File(out) as f:
        assert f["model"].attrs["element"] == "tensor"
        assert f["model"].attrs["level"] == "hypoplastic"
        st = f["runs/dense/stages/00_shear"]
        strain, stress = st["strain"][()], st["stress"][()]
        assert strain.shape[1:] == (3, 3)
        np.testing.assert_array_equal(strain, np.swapaxes(strain, 1, 2))
        np.testing.assert_array_equal(strain[:, 0, 1], st["eps_xy"][()])
        np.testing.assert_array_equal(stress[:, 0, 1], st["sigma_xy"][()])
        assert stress[-1, 0, 1] > 0.3 * stress[-1, 1, 1]
        assert st.attrs["shear"] and '"normal": "stress"' in st.attrs["shear"]
        assert st["principal_stress_angle"].attrs["units"] == "deg"


SAMPLE = """
s:
  density: {density_ratio: 0.9}
  stress: {xx: 300 kPa, yy: 500 kPa, zz: 300 kPa}
"""


def test_triaxial_stage_on_the_tensor_path_matches_the_principal_path():
    """A drained triaxial stage, then simple shear: the first stage runs on the tensor
    element (the scene needs it) and must reproduce the principal-axes run of that stage."""
    triax = """
- name: triax
  control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
  until: [{variable: eps_a, rises_to: 2 %}]
  output: {points: 21}
"""
    shear = """
- name: shear
  control: {simple_shear: {rate: 1e-3 /s, height: hold}}
  until: [{variable: gamma_xy, rises_to: 20 %}]
"""
    solver = "method: LSODA\nrtol: 1e-8"
    principal = run_text(protocol_text(SAMPLE, triax, solver=solver))
    tensor = run_text(protocol_text(SAMPLE, triax + shear, solver=solver))
    assert principal.ok and tensor.ok
    p = principal.samples[0].stages[0].data
    t = tensor.samples[0].stages[0].data
    np.testing.assert_allclose(t["time"], p["time"], rtol=1e-12)  # the event, to rounding
    for key in ("eps_a", "eps_v", "q", "p", "void_ratio", "Delta", "u_s"):
        assert scaled_error(t[key], p[key], 1e-8, 1e-11 * max(1.0, abs(p[key]).max())).max() < 20
    assert np.abs(t["strain"][:, 0, 1]).max() == 0.0  # no shear in the triaxial stage
    s2 = tensor.samples[0].stages[1].data
    assert s2["gamma_xy"][-1] == pytest.approx(0.2, rel=1e-9)
    assert np.abs(s2["void_ratio"] - s2["void_ratio"][0]).max() == 0.0  # height held


def test_simple_shear_at_constant_height_reaches_the_critical_state_of_its_density():
    stage = """
- name: shear
  control: {simple_shear: {rate: 1e-3 /s, height: hold}}
  until: [{variable: gamma_xy, rises_to: 400 %}]
  output: {points: 11}
"""
    result = run_text(protocol_text(SAMPLE, stage))
    assert result.ok
    d = result.samples[0].stages[0].data
    cs = critical_state(result.scene.params, 0.9)
    assert d["density_ratio"][-1] == pytest.approx(0.9, rel=1e-12)
    assert d["p"][-1] == pytest.approx(cs.P_c, rel=1e-5)
    assert d["sigma_xy"][-1] == pytest.approx(cs.sigma_c / math.sqrt(2), rel=1e-5)
    assert d["sigma_xx"][-1] == pytest.approx(d["sigma_yy"][-1], rel=1e-5)


def test_until_on_the_shear_stress_ratio():
    stage = """
- name: shear
  control: {simple_shear: {rate: 1e-3 /s, normal_stress: 500 kPa}}
  until: [{variable: tau_over_sigma_n, rises_to: 0.2}]
"""
    result = run_text(protocol_text(SAMPLE, stage))
    st = result.samples[0].stages[0]
    assert st.status == "completed" and st.event == "until_tau_over_sigma_n", st.message
    assert st.data["tau_over_sigma_n"][-1] == pytest.approx(0.2, rel=1e-6)


def test_a_principal_scene_records_the_principal_element(tmp_path):
    stage = """
- name: triax
  control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
  until: [{variable: eps_a, rises_to: 1 %}]
  output: {points: 5}
"""
    out = write_result(tmp_path / "p.h5", run_text(protocol_text(SAMPLE, stage)), command=[])
    with h5py.File(out) as f:
        assert f["model"].attrs["element"] == "principal"


@pytest.mark.parametrize("control,path,words", [
    ("{simple_shear: {rate: 1e-3 /s}}", "stages[0].control.simple_shear",
     "exactly one of normal_stress, height"),
    ("{simple_shear: {rate: 1e-3 /s, height: hold, normal_stress: hold}}",
     "stages[0].control.simple_shear", "exactly one of"),
    ("{simple_shear: {rate: 1e-3, height: hold}}", "stages[0].control.simple_shear.rate", ""),
    ("{simple_shear: {rate: 1e-3 /s, height: 5 mm}}", "stages[0].control.simple_shear.height",
     "height takes 'hold'"),
    ("{simple_shear: {rate: 1e-3 /s, normal_stres: hold}}",
     "stages[0].control.simple_shear.normal_stres", "did you mean 'normal_stress'"),
    ("{simple_shear: {rate: 1e-3 /s, normal_stress: -5 kPa}}",
     "stages[0].control.simple_shear.normal_stress", "positive"),
    ("{simple_shear: {rate: 1e-3 /s, height: hold}, axial: {strain_rate: 1e-4 /s}}",
     "stages[0].control.axial", "unknown key 'axial'"),
    ("{simple_shear: {height: hold}}", "stages[0].control.simple_shear", "missing required key"),
    ("{simple_sheer: {rate: 1e-3 /s, height: hold}}", "stages[0].control.simple_sheer",
     "did you mean 'simple_shear'"),
])
def test_bad_simple_shear_input_is_one_line_with_key_path(control, path, words):
    text = protocol_text(SAMPLE, f"- name: shear\n  control: {control}\n  duration: 10 s\n")
    with pytest.raises(InputError) as exc:
        parse_protocol_text(text, "bad.yaml")
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(f"bad.yaml: {path}:"), msg
    assert words in msg


def test_bad_simple_shear_input_exits_with_code_2(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(protocol_text(SAMPLE, "- name: shear\n  control: {simple_shear: {rate: 1 /s, "
                                       "height: up}}\n  duration: 1 s\n"))
    res = CliRunner().invoke(cli, ["validate", str(p)])
    assert res.exit_code == 2
    assert "bad.yaml: stages[0].control.simple_shear.height: height takes 'hold'" in res.output


def test_relaxational_simple_shear_at_constant_height_reaches_its_critical_state():
    """Relaxational level: T_g -> T_c with T_c^2 + (gamma0/gamma1) T_c = f^2 v_s^2 [Tg2],
    and the critical state [3b-3a, 3b-4a] with lambda T_c/v_s in place of lambda f and
    alpha, alpha1 at T_c [2c-3], built here from the material functions."""
    from gsh_lab.material.elastic import elastic_pressure, elastic_shear_stress, stiffness_B
    from gsh_lab.material.transport import alpha1_bar, alpha_bar, temperature_saturation

    sample = SAMPLE + "  T_g0: 1.4e-3\n"
    stage = """
- name: shear
  control: {simple_shear: {rate: 2e-3 /s, height: hold}}
  until: [{variable: gamma_xy, rises_to: 400 %}]
  output: {points: 5}
"""
    result = run_text(protocol_text(sample, stage, model="level: relaxational"))
    assert result.ok and result.scene.level.name == "relaxational"
    d = result.samples[0].stages[0].data
    p = result.scene.params
    x, r = 0.9, 0.1
    v_s = 2e-3 / math.sqrt(2.0)
    g = p["gamma0_over_gamma1"]
    f2 = p["f0"] ** 2 * r ** (p["a_gamma"] - p["a_eta"])
    T_c = 0.5 * (-g + math.sqrt(g * g + 4.0 * f2 * v_s**2))
    sat = temperature_saturation(T_c, p["T_alpha"])
    alpha = alpha_bar(x, p["alpha_bar0"], p["a_alpha"]) * sat
    alpha1 = alpha1_bar(x, p["alpha1_bar0"], p["a_alpha1"]) * sat
    lam_T = p["lambda0_sqrt_eta10_over_gamma10"] / p["f0"] * r ** p["a_lambda"] * T_c
    u_c = (1.0 - alpha) * v_s / lam_T  # steady [2c-8]: (1 - alpha) v_s = lambda T u_s
    D_c = u_c * alpha1 * v_s * p["lambda_over_lambda1"] / lam_T  # steady [2c-7]
    B = stiffness_B(x, p["B0"], p["rho_bar_over_rho_cp"], p["B_exponent"])
    A = B / p["B_over_A"]
    assert d["T_g"][-1] == pytest.approx(T_c, rel=1e-6)
    assert d["u_s"][-1] == pytest.approx(u_c, rel=1e-5)
    assert d["Delta"][-1] == pytest.approx(D_c, rel=1e-5)
    assert d["p"][-1] == pytest.approx((1 - alpha) * elastic_pressure(D_c, u_c, B, A), rel=1e-5)
    assert d["sigma_xy"][-1] == pytest.approx(
        (1 - alpha) * elastic_shear_stress(D_c, u_c, A) / math.sqrt(2.0), rel=1e-5)


def test_simple_shear_on_a_level_the_tensor_element_lacks_is_refused():
    sample = SAMPLE + "  T_g0: 1e-3\n"
    stage = """
- name: shear
  control: {simple_shear: {rate: 1e-3 /s, height: hold}}
  duration: 10 s
"""
    with pytest.raises(InputError) as exc:
        run_text(protocol_text(sample, stage, model="level: dense_flow"))
    assert str(exc.value).startswith("test.yaml: model.level: the full-tensor element")
