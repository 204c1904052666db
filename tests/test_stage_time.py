"""Every method integrates a stage in its own time tau = t - t0: a short stage late in a
protocol (t0 = 1e5 s) is as accurate as the same stage at the start (a solver stepping in
protocol time would step below the spacing of doubles at t0)."""

import pytest

from conftest import run_text

SCENE = """
name: late
material:
  parameter_set: I
  overrides: {{T_alpha: 0, gamma0_over_gamma1: 1e-6, R_T0: 1e7 /s}}
model: {{level: relaxational}}
solver: {{rtol: 1e-6, method: {method}}}
samples:
  s:
    density: {{density_ratio: 0.92}}
    stress: {{isotropic: 500 kPa}}
    T_g0: 1e-12
stages:
  - name: rest
    control: {{axial: {{strain_rate: 0 /s}}, radial: {{strain_rate: 0 /s}}}}
    duration: {rest}
    output: {{points: 3}}
  - name: shear
    control: {{axial: {{strain_rate: 1e-1 /s}}, radial: {{stress: hold}}}}
    duration: 2e-6 s
    output: {{points: 41}}
"""


@pytest.mark.parametrize("method", ["odeint", "LSODA"])
def test_a_short_stage_late_in_a_protocol(method):
    ends = {}
    for rest in ("1e-3 s", "1e5 s"):
        shear = run_text(SCENE.format(method=method, rest=rest)).samples[0].stages[1]
        assert shear.status == "completed", shear.message
        assert shear.stats["method_used"] == method
        duration = shear.stats["t_end"] - shear.stats["t_start"]  # as the run represents it
        # the axial strain is the driven rate times the stage's duration, to rounding
        # (odeint stepping in protocol time missed it by 4.3e-5 at t0 = 1e5 s)
        assert shear.data["eps_a"][-1] == pytest.approx(0.1 * duration, rel=1e-9)
        ends[rest] = shear.data["q"][-1] / duration
    # the deviator per unit time the same late as early (the duration's own rounding at
    # t0 = 1e5 s is 1.5e-11 s of 2e-6 s)
    assert ends["1e5 s"] == pytest.approx(ends["1e-3 s"], rel=1e-4)
