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


def test_output_points_the_protocol_time_cannot_resolve_are_merged():
    """A stage that stops at its first step, 1e-12 s after a start at 1e4 s, gives its start
    and its end (not 201 rows of one state whose time differences are rounding noise, which
    a user differentiating the CSV divides by); a logarithmic grid starting 1e-10 s into a
    stage at 1e5 s keeps only the times doubles there resolve, strictly increasing; grids
    that resolve are untouched."""
    import numpy as np

    from gsh_lab.solver.stage import output_times

    t = output_times(1e4, 1e4 + 1e-12, 201)
    assert len(t) == 2 and t[0] == 1e4 and t[-1] == 1e4 + 1e-12
    t = output_times(1e5, 1e5 + 3600.0, 21, log_from=1e-10)
    assert 2 < len(t) < 21 and t[-1] == 1e5 + 3600.0
    assert np.all(np.diff(t) > 1e3 * np.finfo(float).eps * 1e5)
    for args in ((0.0, 100.0, 201), (1e5, 1e5 + 2e-6, 41)):
        assert np.array_equal(output_times(*args), np.linspace(*args))
    assert len(output_times(0.0, 3600.0, 31, log_from=1e-6)) == 31


@pytest.mark.parametrize("method", ["odeint", "LSODA"])
def test_every_method_merges_the_same_unresolvable_output_points(method):
    """401 points on a 2 us stage at t0 = 1e5 s: the grid method (odeint) merges them by the
    same rule as the stepping loop's outputs, in protocol time, and says so."""
    import numpy as np

    text = SCENE.format(method=method, rest="1e5 s").replace("points: 41", "points: 401")
    shear = run_text(text).samples[0].stages[1]
    t = shear.data["time"]
    assert len(t) < 401 and "401 output points asked" in shear.stats["output_note"]
    assert np.min(np.diff(t)) > 1e3 * np.finfo(float).eps * 1e5
    assert shear.stats["method_used"].split()[0] == method


@pytest.mark.parametrize("method", ["RK45", "Radau"])
def test_the_system_sees_python_float_times(method, monkeypatch):
    """scipy's RK45 and Radau step in numpy scalars; the system gets Python floats, so that a
    target ramped in time stays a float (numpy scalars are slower, and turn a division by
    zero into a warning and a NaN instead of the exception the rate solve catches)."""
    from gsh_lab.models.element import ElementSystem

    seen = set()
    real = ElementSystem.rhs

    def recording(self, t, y, fast=True):
        seen.add(type(t))
        return real(self, t, y, fast)

    monkeypatch.setattr(ElementSystem, "rhs", recording)
    run_text(SCENE.format(method=method, rest="1 s"))
    assert seen == {float}, seen
