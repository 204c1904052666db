"""The control vocabulary: invariant targets, isochoric and oedometric paths,
proportional strain paths, repeat blocks, stationarity."""

import numpy as np
import pytest

from conftest import protocol_text, run_text, sample
from gsh_lab.errors import InputError
from gsh_lab.material.critical import critical_density_at_radial_stress, critical_state
from gsh_lab.protocol.parse import parse_protocol_text


def _stage(control, end="until: [{variable: eps_a, rises_to: 5 %}]", extra=""):
    return f"- name: s\n  control: {control}\n  {end}\n{extra}"


def test_constant_mean_stress():
    st = run_text(protocol_text(sample(x0=0.93), _stage(
        "{axial: {strain_rate: 1e-4 /s}, radial: {p: hold}}"), solver="rtol: 1e-8")
    ).samples[0].stages[0]
    assert st.ok, st.message
    assert np.abs(st.data["p"] / 5e5 - 1).max() < 1e-6
    assert np.abs(st.data["sigma_xx"] - st.data["sigma_yy"]).max() < 1e-6 * 5e5
    assert st.data["q"][-1] > 1e5 and st.data["sigma_r"][-1] < 5e5  # radial stress falls


def test_constant_volume_is_isochoric():
    st = run_text(protocol_text(sample(x0=0.93), _stage(
        "{axial: {strain_rate: 1e-4 /s}, radial: {volume: hold}}"))).samples[0].stages[0]
    assert st.ok
    assert np.abs(st.data["eps_v"]).max() < 1e-12
    assert np.ptp(st.data["density_ratio"]) < 1e-12


def test_oedometric_compression_has_no_lateral_strain():
    st = run_text(protocol_text(sample(x0=0.93), _stage(
        "{axial: {strain_rate: 1e-4 /s}, radial: {strain_rate: 0 /s}}",
        "until: [{variable: eps_a, rises_to: 1 %}]"))).samples[0].stages[0]
    assert st.ok
    assert np.abs(st.data["eps_r"]).max() == 0.0
    assert st.data["eps_v"][-1] == pytest.approx(st.data["eps_a"][-1])
    k0 = st.data["sigma_r"][-1] / st.data["sigma_a"][-1]
    assert 0.3 < k0 < 1.0  # lateral stress below the axial one


def test_proportional_strain_path():
    st = run_text(protocol_text(sample(x0=0.93), _stage(
        "{xx: {strain_rate: -2e-5 /s}, yy: {strain_rate: -2e-5 /s}, zz: {strain_rate: 1e-4 /s}}",
        "duration: 300 s"))).samples[0].stages[0]
    assert st.ok
    ratio = st.data["eps_xx"][1:] / st.data["eps_zz"][1:]
    assert np.allclose(ratio, -0.2, rtol=1e-12)


def test_repeat_blocks_expand_with_numbered_names():
    text = protocol_text(sample(x0=0.93), """
- name: load
  control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
  duration: 20 s
- repeat: 3
  stages:
    - name: unload
      control: {axial: {strain_rate: -1e-4 /s}, radial: {stress: hold}}
      duration: 10 s
    - name: reload
      control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
      duration: 10 s
""")
    p = parse_protocol_text(text, "t.yaml")
    assert [s.name for s in p.stages] == ["load", "unload_1", "reload_1", "unload_2",
                                          "reload_2", "unload_3", "reload_3"]
    result = run_text(text)
    assert result.ok
    ends = [st.data["eps_a"][-1] for st in result.samples[0].stages]
    assert ends == pytest.approx([0.002, 0.001, 0.002, 0.001, 0.002, 0.001, 0.002], rel=1e-9)


@pytest.mark.parametrize("bad, message", [
    ("repeat: 0", "stages[1].repeat: repeat must be a positive integer"),
    ("repeat: two", "stages[1].repeat: repeat must be a positive integer"),
])
def test_bad_repeat(bad, message):
    text = protocol_text(sample(x0=0.93), f"""
- control: {{axial: {{strain_rate: 1e-4 /s}}, radial: {{stress: hold}}}}
  duration: 1 s
- {bad}
  stages:
    - control: {{axial: {{strain_rate: 1e-4 /s}}, radial: {{stress: hold}}}}
      duration: 1 s
""")
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_protocol_text(text, "t.yaml")


def test_volume_hold_needs_an_axial_rate():
    text = protocol_text(sample(x0=0.93), _stage("{axial: {stress: hold}, radial: {volume: hold}}",
                                                 "duration: 1 s"))
    with pytest.raises(InputError, match="volume: hold needs a strain-rate controlled axial"):
        parse_protocol_text(text, "t.yaml")


def test_stationarity_ends_at_the_critical_state():
    """Dense and loose samples sheared until q and e stop changing reach the closed-form
    critical state of their radial stress [3b-3a, 3b-4a]."""
    stages = _stage("{axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}",
                    "until:\n    - {stationary: [q, void_ratio], per: eps_a, below: 1e-3}\n"
                    "    - {variable: eps_a, rises_to: 500 %}")
    result = run_text(protocol_text(sample("d", x0=0.95) + sample("l", x0=0.86), stages,
                                    solver="rtol: 1e-8"))
    params = result.scene.params
    x_c = critical_density_at_radial_stress(params, 5e5)
    cs = critical_state(params, x_c)
    for s in result.samples:
        st = s.stages[0]
        assert st.event == "until_stationary", st.message
        assert st.data["eps_a"][-1] < 4.0  # it did not run to the strain limit
        assert st.data["density_ratio"][-1] == pytest.approx(x_c, rel=1e-3)
        assert st.data["q"][-1] == pytest.approx(cs.q_c, rel=1e-2)
