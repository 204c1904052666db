"""Loading devices: the soft spring (a drive) and the step motor (expanded stages).

Paper: Jiang & Liu, Sec. "Soft Springs versus Step Motors". The spring holds
``sigma_a = sigma_a0 + K (eps_device - (eps_a - eps_a0))`` with the device at a
prescribed rate; the step motor is a train of strain-rate pulses and pauses.
"""

from functools import cache

import h5py
import numpy as np
import pytest

from conftest import protocol_text, run_text, scaled_error
from gsh_lab.errors import InputError
from gsh_lab.lab import run_scene
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.result.hdf5 import write_result
from gsh_lab.scene.build import build_scene

SAMPLE = """
s:
  density: {density_ratio: 0.9}
  stress: {isotropic: 500 kPa}
"""


def _stages(text):
    return parse_protocol_text(protocol_text(SAMPLE, text), "t.yaml").stages


# -- parsing -----------------------------------------------------------------------------

def test_spring_is_parsed_in_si():
    (st,) = _stages("""
        - control: {axial: {spring: {stiffness: 5 MPa, rate: 1e-6 /s}}, radial: {stress: hold}}
          duration: 10 s
    """)
    zz = st.controls[2]
    assert (zz.kind, zz.value, zz.stiffness) == ("spring", 1e-6, 5e6)
    assert st.device == "spring"


def test_step_motor_expands_to_pulses_and_pauses():
    stages = _stages("""
        - name: m
          control:
            axial: {step_motor: {rate: 1e-4 /s, pulse: 2 s, pause: 8 s, steps: 3}}
            radial: {volume: hold}
    """)
    assert [s.name for s in stages] == ["m_pulse_1", "m_pause_1", "m_pulse_2", "m_pause_2",
                                        "m_pulse_3", "m_pause_3"]
    assert [s.duration for s in stages] == [2.0, 8.0] * 3
    assert [s.controls[2].value for s in stages] == [1e-4, 0.0] * 3
    assert all(s.device == "step_motor" and s.controls[0].kind == "volume" for s in stages)


def test_step_motor_inside_repeat_gets_suffixes():
    stages = _stages("""
        - repeat: 2
          stages:
            - name: m
              control:
                axial: {step_motor: {rate: 1e-4 /s, pulse: 1 s, pause: 1 s, steps: 1}}
                radial: {stress: hold}
    """)
    assert [s.name for s in stages] == ["m_pulse_1_1", "m_pause_1_1", "m_pulse_1_2",
                                        "m_pause_1_2"]


@pytest.mark.parametrize("control, extra, where", [
    ("{axial: {spring: {stiffness: 5 MPa}}, radial: {stress: hold}}", "duration: 1 s",
     "stages[0].control.axial.spring: missing required key 'rate'"),
    ("{axial: {spring: {stiffness: -5 MPa, rate: 1e-6 /s}}, radial: {stress: hold}}",
     "duration: 1 s", "stages[0].control.axial.spring.stiffness: spring stiffness must be"),
    ("{axial: {strain_rate: 1e-4 /s}, radial: {spring: {stiffness: 5 MPa, rate: 1 /s}}}",
     "duration: 1 s", "stages[0].control.radial: loading devices"),
    ("{axial: {step_motor: {rate: 1e-4 /s, pulse: 1 s, pause: 1 s, steps: 0}}, "
     "radial: {stress: hold}}", "", "stages[0].control.axial.step_motor.steps: steps must"),
    ("{axial: {step_motor: {rate: 1e-4 /s, pulse: 1 s, pause: 1 s, steps: 2}}, "
     "radial: {stress: hold}}", "duration: 5 s", "stages[0].duration: a step_motor stage"),
    ("{axial: {step_motor: {rate: 1e-4 /s, pulse: 1 kPa, pause: 1 s, steps: 2}}, "
     "radial: {stress: hold}}", "", "stages[0].control.axial.step_motor.pulse"),
])
def test_bad_devices_are_located(control, extra, where):
    text = protocol_text(SAMPLE, f"- control: {control}\n  {extra}\n")
    with pytest.raises(InputError) as exc:
        parse_protocol_text(text, "t.yaml")
    assert f"t.yaml: {where}" in exc.value.one_line()


def test_loading_devices_send_the_scene_to_the_relaxational_level():
    spring = "- control: {axial: {spring: {stiffness: 5 MPa, rate: 1e-3 /s}}, " \
             "radial: {stress: hold}}\n  duration: 1 s\n"
    scene = build_scene(parse_protocol_text(protocol_text(SAMPLE, spring), "t.yaml"))
    assert scene.level.name == "relaxational"
    assert "loading device (spring)" in scene.level_reason
    # representable on the hypoplastic level (rate-independent), so forcing it only warns
    forced = build_scene(parse_protocol_text(protocol_text(SAMPLE, spring), "t.yaml"),
                         level="hypoplastic")
    assert any("loading device" in w for w in forced.warnings)


# -- the spring drive ----------------------------------------------------------------------

def _spring_vs_strain(K):
    stages = f"""
        - name: spring
          control: {{axial: {{spring: {{stiffness: {K}, rate: 1e-3 /s}}}}, radial: {{stress: hold}}}}
          until: [{{variable: eps_a, rises_to: 1 %}}]
    """
    strain = """
        - name: strain
          control: {axial: {strain_rate: 1e-3 /s}, radial: {stress: hold}}
          until: [{variable: eps_a, rises_to: 1 %}]
    """
    model, solver = "level: hypoplastic", "{rtol: 1e-8, method: LSODA}"
    a = run_text(protocol_text(SAMPLE, stages, model=model, solver=solver))
    b = run_text(protocol_text(SAMPLE, strain, model=model, solver=solver))
    return a, b


def test_spring_relation_holds_along_the_solution():
    a, _ = _spring_vs_strain("5 MPa")
    st = a.samples[0].stages[0]
    assert st.ok, st.message
    d = st.data
    K, s0 = 5e6, d["sigma_a"][0]
    # the device end moves at the prescribed rate; the spring carries the axial stress
    assert np.allclose(d["eps_device"], 1e-3 * d["time"], rtol=1e-12, atol=1e-15)
    spring_stress = s0 + K * (d["eps_device"] - d["eps_a"])
    assert scaled_error(d["sigma_a"], spring_stress, 1e-8, 1e-2).max() < 10
    # softer than the sample: the sample lags far behind the device
    assert d["eps_device"][-1] > 2 * d["eps_a"][-1]
    assert np.allclose(d["sigma_r"], 5e5, rtol=1e-7)


def test_stiff_spring_is_strain_control():
    """Second path: K -> infinity is a strain-rate drive at the device rate."""
    a, b = _spring_vs_strain("1e6 GPa")
    sa, sb = a.samples[0].stages[0].data, b.samples[0].stages[0].data
    q_interp = np.interp(sb["eps_a"], sa["eps_a"], sa["q"])
    # the spring's own compliance shifts eps_a by q/K ~ 1e-10: far inside 1e-6 of q
    assert scaled_error(q_interp, sb["q"], 1e-6, 1.0).max() < 1


def test_device_strain_is_the_sample_strain_without_a_spring(tmp_path):
    _, b = _spring_vs_strain("1 GPa")
    d = b.samples[0].stages[0].data
    assert np.array_equal(d["eps_device"], d["eps_a"])
    path = write_result(tmp_path / "b.h5", b, command=["test"])
    with h5py.File(path) as f:
        ds = f["runs/s/stages/00_strain/eps_device"]
        assert ds.attrs["units"] == "1" and ds.shape == d["eps_a"].shape


# -- the shipped comparison ----------------------------------------------------------------

@cache
def _shipped():
    return run_scene(build_scene(load_protocol("soft_spring_vs_step_motor")))


def _branch(stages, prefix):
    sel = [s for s in stages if s.spec.name.startswith(prefix)]
    cat = {k: np.concatenate([s.data[k] for s in sel]) for k in ("time", "eps_a", "q", "T_g")}
    return sel, cat


def _q_at(branch, eps):
    order = np.argsort(branch["eps_a"], kind="stable")
    return float(np.interp(eps, branch["eps_a"][order], branch["q"][order]))


def test_soft_spring_vs_step_motor_signature():
    result = _shipped()
    assert result.ok and result.scene.level.name == "relaxational"
    stages = result.samples[0].stages
    _, s_load = _branch(stages, "spring_load")
    _, s_unload = _branch(stages, "spring_unload")
    pulses, m_load = _branch(stages, "motor_load")
    _, m_unload = _branch(stages, "motor_unload")
    # the same mean strain rate (to 10 %)
    rate_spring = 2e-3 / (s_load["time"][-1] - s_load["time"][0])
    rate_motor = 2e-3 / (m_load["time"][-1] - m_load["time"][0])
    assert rate_spring == pytest.approx(rate_motor, rel=0.1)
    # the step motor: T_g = f v_max (hypoplastic) in every pulse, decaying in every pause
    pulse_peaks = [s.data["T_g"].max() for s in pulses if "_pulse_" in s.spec.name]
    assert len(pulse_peaks) == 20 and min(pulse_peaks) > 0.8e-4  # f0 = 1 s, v_max 1e-4 /s
    steps = [s for s in pulses if "_pulse_" in s.spec.name]
    pauses = [s for s in pulses if "_pause_" in s.spec.name]
    for pulse, pause in zip(steps, pauses):
        # at the plateau the strain is fixed and T_g dies away; the stress stays nearly
        # where the pulse left it ("the stress is being held constant at the plateaus")
        d = pause.data
        assert np.ptp(d["eps_a"]) < 1e-15 and d["T_g"][-1] < 1e-3 * d["T_g"][0]
        step = abs(pulse.data["q"][-1] - pulse.data["q"][0])
        assert 0 < abs(d["q"][-1] - d["q"][0]) < 2e-3 * step
    # behind the spring: T_g quadratically small, q rising smoothly without relaxation
    assert s_load["T_g"].max() < 1e-3 * min(pulse_peaks)
    assert np.all(np.diff(s_load["q"]) > 0)
    # hysteresis: the motor's unloading branch lies far below its loading branch, the
    # spring's nearly retraces
    amp_m = m_load["q"][-1] - m_load["q"][0]
    amp_s = s_load["q"][-1] - s_load["q"][0]
    gap_m = (_q_at(m_load, 1e-3) - _q_at(m_unload, 1e-3)) / amp_m
    gap_s = (_q_at(s_load, 1e-3) - _q_at(s_unload, 1e-3)) / amp_s
    assert gap_m > 0.15 and gap_s < 0.05 and gap_m > 4 * gap_s, (gap_m, gap_s)


def test_spring_carries_the_sample_past_its_peak():
    """A dense sample softens after its peak; a stress ramp would stop there, the spring
    (stiffer than the softening) follows it. On the rate-independent level the path
    q(eps_a) is the strain-controlled one (second path), the peak included."""
    dense = """
    s:
      density: {void_ratio: 0.765}
      stress: {isotropic: 500 kPa}
    """
    run = {}
    for name, axial in (("spring", "{spring: {stiffness: 50 MPa, rate: 1e-4 /s}}"),
                        ("strain", "{strain_rate: 1e-4 /s}")):
        stages = f"""
        - name: {name}
          control: {{axial: {axial}, radial: {{stress: hold}}}}
          until: [{{variable: eps_a, rises_to: 12 %}}]
          output: {{points: 401}}
        """
        res = run_text(protocol_text(dense, stages, model="level: hypoplastic",
                                     solver="{rtol: 1e-8, method: LSODA}"))
        run[name] = res.samples[0].stages[0]
        assert run[name].ok, run[name].message
    sp, st = run["spring"].data, run["strain"].data
    k = int(np.argmax(st["q"]))
    assert 0 < k < len(st["q"]) - 1 and st["q"][-1] < 0.95 * st["q"][k]  # peak, then softening
    q_spring = np.interp(st["eps_a"], sp["eps_a"], sp["q"])
    assert scaled_error(q_spring, st["q"], 1e-5, 10.0).max() < 1
    assert np.all(np.diff(sp["eps_device"] - sp["eps_a"]) * np.diff(sp["q"]) >= 0)
