"""Shear jamming at constant density from zero stress (paper, Sec. "Shear Jamming").

An ``unjammed`` sample (``Delta0 = u_s = 0``, alpha saturated) sheared isochorically
follows [3b-6] from ``Delta0 = 0``: it first lies outside the yield surface [2b-3], jams
where ``u_s = sqrt(2B/A) Delta`` and then reaches the critical state [3b-3a, 3b-4a].
"""

import math
from functools import cache

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import protocol_text, run_text, scaled_error
from gsh_lab.errors import InputError
from gsh_lab.lab import UNJAMMED_STRESS_CONTROL, run_scene
from gsh_lab.material.critical import approach_at_constant_density, critical_state
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.scene.build import build_scene

X0 = 0.92
V_S = math.sqrt(1.5) * 1e-4  # Frobenius norm of the deviator of (-5e-5, -5e-5, 1e-4) /s


@cache
def shipped():
    return run_scene(build_scene(load_protocol("shear_jamming")))


def path_of(result):
    """Time, Delta, u_s, along both stages of the shipped protocol (the joint point once)."""
    a, b = (st.data for st in result.samples[0].stages)
    return {k: np.concatenate([a[k], b[k][1:]]) for k in ("time", "Delta", "u_s", "p", "sigma_s")}


def convexity(params):
    return math.sqrt(2.0 * params["B_over_A"])


def closed_form_jamming_strain(params):
    """Root of ``sqrt(2B/A) Delta(eps_s) - u_s(eps_s)`` of [3b-6] with ``Delta0 = 0`` (the
    first sign change from negative to positive on a fine grid, then Brent's method)."""
    conv = convexity(params)

    def margin(eps):
        u_s, D = approach_at_constant_density(params, X0, 0.0, eps)
        return float(conv * D - u_s)

    grid = np.linspace(1e-6, 0.5, 5001)
    values = np.array([margin(e) for e in grid])
    i = int(np.flatnonzero((values[:-1] < 0.0) & (values[1:] > 0.0))[0])
    return brentq(margin, grid[i], grid[i + 1], xtol=1e-16, rtol=4 * np.finfo(float).eps)


def test_shipped_protocol_runs_on_the_hypoplastic_level_and_completes():
    result = shipped()
    assert result.ok and result.scene.level.name == "hypoplastic"
    assert [st.spec.name for st in result.samples[0].stages] == ["unjammed", "to_critical"]
    assert result.scene.rtol == 1e-8
    assert result.samples[0].plan.spec.stress == (0.0, 0.0, 0.0)
    assert not np.any(result.samples[0].plan.y0)  # Delta0 = u0 = 0
    for st in result.samples[0].stages:  # fully strain controlled: never the fast path
        assert st.stats["stress_controlled"] == []
        assert st.stats["jacobian"].startswith("exact (implicit function theorem")


def test_u_s_and_Delta_follow_3b6_from_Delta0_zero():
    result = shipped()
    params, rtol, atol = result.scene.params, result.scene.rtol, result.scene.atol
    d = path_of(result)
    u_ref, D_ref = approach_at_constant_density(params, X0, 0.0, V_S * d["time"])
    assert scaled_error(d["u_s"], u_ref, rtol, atol).max() < 5
    assert scaled_error(d["Delta"], D_ref, rtol, atol).max() < 5
    assert d["time"][-1] * V_S > 3.5  # the whole path: to eps_s ~ 3.67 (300 % axial)


def test_margin_negative_early_and_jamming_strain_is_the_closed_form_root():
    result = shipped()
    params, rtol, atol = result.scene.params, result.scene.rtol, result.scene.atol
    first, second = result.samples[0].stages
    eps_jam = closed_form_jamming_strain(params)
    assert 0.03 < eps_jam < 0.033  # the header's number (2.58 % axial)
    got = first.stats["eps_s_at_jamming"]
    assert scaled_error(got, eps_jam, rtol, atol) < 5
    assert first.stats["jammed_at"] * V_S == pytest.approx(got, rel=1e-12)
    d = first.data
    eps = V_S * d["time"]
    margin = convexity(params) * d["Delta"] - d["u_s"]
    early = (eps > 0) & (eps < 0.98 * eps_jam)
    late = eps > 1.02 * eps_jam
    assert early.sum() > 20 and late.sum() > 20
    assert np.all(margin[early] < 0) and np.all(margin[late] > 0)
    assert np.all(d["convexity_margin"][early] < 0)  # the kernel's own u_s/Delta check agrees
    # stats of the stage after jamming: the sample was jammed at its start
    assert "jammed_at" not in second.stats


def test_after_jamming_the_sample_reaches_the_critical_state():
    result = shipped()
    params, rtol, atol = result.scene.params, result.scene.rtol, result.scene.atol
    cs = critical_state(params, X0)
    d = result.samples[0].stages[-1].data
    assert scaled_error(d["u_s"][-1], cs.u_c, rtol, atol) < 5
    assert scaled_error(d["Delta"][-1], cs.Delta_c, rtol, atol) < 5
    assert d["p"][-1] == pytest.approx(cs.P_c, rel=1e-6)
    assert d["sigma_s"][-1] == pytest.approx(cs.sigma_c, rel=1e-6)
    assert d["density_ratio"][-1] == pytest.approx(X0, rel=1e-12)  # isochoric


UNJAMMED = """
s:
  density: {density_ratio: 0.92}
  preparation: unjammed
"""

ISOCHORIC = """
- name: shear
  control:
    xx: {strain_rate: -5e-5 /s}
    yy: {strain_rate: -5e-5 /s}
    zz: {strain_rate: 1e-4 /s}
  until: [{variable: eps_a, rises_to: 5 %}]
  output: {points: 51}
"""

DRAINED = """
- name: drained
  control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
  until: [{variable: eps_a, rises_to: 6 %}]
  output: {points: 51}
"""

EXPAND = """
- name: expand
  control:
    xx: {strain_rate: -1e-4 /s}
    yy: {strain_rate: -1e-4 /s}
    zz: {strain_rate: -1e-4 /s}
  duration: 1000 s
  output: {points: 51}
"""


def run_unjammed(stages):
    return run_text(protocol_text(UNJAMMED, stages, solver="rtol: 1e-8",
                                  model="level: hypoplastic"))


def test_stress_control_before_jamming_stops_with_the_reason():
    result = run_unjammed(DRAINED + ISOCHORIC)
    first, second = result.samples[0].stages
    assert first.status == "stopped" and first.event == "unjammed_stress_control"
    assert first.message == UNJAMMED_STRESS_CONTROL
    assert second.status == "skipped"


def test_stress_control_after_jamming_runs():
    result = run_unjammed(ISOCHORIC + DRAINED)
    first, second = result.samples[0].stages
    assert first.ok and first.stats["eps_s_at_jamming"] < V_S * first.stats["t_end"]
    assert second.ok and second.stats["stress_controlled"] == ["xx", "yy"]
    # the held radial stress is the one the jammed sample had at the stage start
    sr = second.data["sigma_r"]
    assert sr[0] > 1e5 and np.all(np.abs(sr - sr[0]) < 1e-6 * sr[0])


def test_stability_events_are_armed_after_jamming():
    # isotropic extension of the jammed sample: Delta falls at fixed u_s, the yield
    # surface is breached and the stage stops there
    result = run_unjammed(ISOCHORIC + EXPAND)
    first, second = result.samples[0].stages
    assert first.ok
    assert second.status == "stopped" and second.event == "yield_surface"
    d = second.data
    conv = convexity(result.scene.params)
    assert d["u_s"][-1] / d["Delta"][-1] == pytest.approx(conv, rel=1e-6)


def test_a_stage_that_ends_before_jamming_records_nan_and_the_next_one_jams():
    early = ISOCHORIC.replace("5 %", "1 %")
    later = ISOCHORIC.replace("- name: shear", "- name: more")
    result = run_unjammed(early + later)
    first, second = result.samples[0].stages
    assert first.ok and second.ok
    assert math.isnan(first.stats["jammed_at"]) and math.isnan(first.stats["eps_s_at_jamming"])
    eps_jam = closed_form_jamming_strain(result.scene.params)
    assert scaled_error(second.stats["eps_s_at_jamming"], eps_jam, result.scene.rtol,
                        result.scene.atol) < 5


def error_of(text):
    with pytest.raises(InputError) as info:
        build_scene(parse_protocol_text(text, "test.yaml"))
    err = info.value
    assert "\n" not in str(err) and err.source == "test.yaml"
    return err


def test_unjammed_with_a_nonzero_stress_is_an_input_error():
    samples = UNJAMMED + "  stress: {isotropic: 100 kPa}\n"
    err = error_of(protocol_text(samples, ISOCHORIC))
    assert err.path == "samples.s.stress" and "no stress" in err.message
    # zero is accepted (the same as omitting it)
    ok = build_scene(parse_protocol_text(
        protocol_text(UNJAMMED + "  stress: {isotropic: 0 kPa}\n", ISOCHORIC), "test.yaml"))
    assert ok.samples[0].spec.stress == (0.0, 0.0, 0.0)
    # only an unjammed sample may omit its stress
    err = error_of(protocol_text(UNJAMMED.replace("preparation: unjammed", ""), ISOCHORIC))
    assert err.path == "samples.s"


def test_unjammed_on_the_relaxational_level_is_an_input_error():
    err = error_of(protocol_text(UNJAMMED, ISOCHORIC, model="level: relaxational"))
    assert err.path == "samples.s.preparation" and "hypoplastic level only" in err.message


def test_unjammed_in_simple_shear_is_an_input_error():
    text = protocol_text(UNJAMMED, """
- name: shear
  control: {simple_shear: {rate: 1e-4 /s, height: hold}}
  duration: 100 s
""", model="level: hypoplastic")
    with pytest.raises(InputError) as info:
        run_text(text)
    assert info.value.path == "samples.s.preparation" and "\n" not in str(info.value)


def test_unjammed_sample_without_stress_passes_the_scene_checks_of_a_stress_rate_stage():
    # the level rule's |stress rate|/K estimate must not divide by the zero stress; the
    # stage itself then stops (no stress control before jamming)
    stages = """
- name: ramp
  control: {axial: {stress_rate: 1 kPa/s}, radial: {stress_rate: 1 kPa/s}}
  duration: 10 s
"""
    result = run_unjammed(stages)
    assert result.samples[0].stages[0].event == "unjammed_stress_control"
