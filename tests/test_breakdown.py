"""Every physics or numerics breakdown stops the stage with a stated reason, keeps
the results up to that point (finite, never NaN) and skips the later stages."""

import math

import numpy as np
import pytest

from conftest import drained_stage, protocol_text, run_text, sample
from gsh_lab.solver.stage import FAILED, Event, integrate_stage

ISOTROPIC = "- name: iso\n  control: {{xx: {{strain_rate: {r} /s}}, yy: {{strain_rate: {r} /s}}, " \
            "zz: {{strain_rate: {r} /s}}}}\n  duration: 1000 s\n"
AFTER = "- name: after\n  control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}\n" \
        "  duration: 10 s\n"


def _stopped(text, event, status="stopped"):
    result = run_text(text)
    assert not result.ok
    st = result.samples[0].stages[0]
    assert st.status == status, st.message
    assert st.event == event
    d = st.data
    assert len(d["time"]) > 10
    for key, arr in d.items():
        assert np.all(np.isfinite(arr)), key
    return st, result


def test_yield_surface_breached():
    # set I at 100 kPa: a dense sample reaches the convexity limit [2b-3] near 1.3 %
    st, _ = _stopped(protocol_text(sample(x0=0.95, stress="100 kPa"), drained_stage()),
                     "yield_surface")
    assert "yield (convexity) surface" in st.message
    assert 0.005 < st.data["eps_a"][-1] < 0.03
    assert st.data["convexity_margin"][-1] == pytest.approx(0.0, abs=1e-9)


def test_density_falls_to_rho_lp():
    # set I at 100 kPa: the critical state lies below rho_lp, a loose sample dilates into it
    st, result = _stopped(protocol_text(sample(x0=0.86, stress="100 kPa"), drained_stage()),
                          "density_below_rho_lp")
    assert st.data["density_ratio"][-1] == pytest.approx(result.scene.params.rho_lp_ratio,
                                                         rel=1e-9)
    assert any("cannot reach it" in w for w in result.scene.warnings)


def test_density_reaches_rho_cp():
    st, _ = _stopped(protocol_text(sample(x0=0.95), ISOTROPIC.format(r="1e-4")),
                     "density_at_rho_cp")
    assert st.data["density_ratio"][-1] == pytest.approx(1.0, abs=1e-9)
    assert st.data["eps_v"][-1] == pytest.approx(math.log(1 / 0.95), rel=1e-6)


def test_delta_vanishes_on_unloading():
    st, _ = _stopped(protocol_text(sample(x0=0.95), ISOTROPIC.format(r="-1e-4")),
                     "Delta_vanished")
    assert st.data["Delta"][-1] == pytest.approx(0.0, abs=1e-12)
    assert st.data["p"][-1] < 1.0  # Pa: all elastic stress lost


def test_alpha_reaches_one():
    # an (unphysical) override where alpha grows with density: compaction drives it to 1
    text = protocol_text(sample(x0=0.9), ISOTROPIC.format(r="1e-4"),
                         overrides="alpha_bar0: 0.2\na_alpha: -0.5")
    st, _ = _stopped(text, "alpha_reached_1")
    assert st.data["alpha"][-1] == pytest.approx(1.0, abs=1e-9)


def test_stress_target_beyond_the_peak():
    # ramp the axial stress of a dense sample: past its peak strength no rate can hold it
    stages = ("- name: ramp\n  control: {axial: {stress_rate: 1 kPa/s}, radial: {stress: hold}}\n"
              "  duration: 2000 s\n" + AFTER)
    # a 1 kPa/s ramp strains at ~1e-5 /s, below the hypoplastic range: auto would pick the
    # relaxational level; the peak is a property of the hypoplastic one, forced here
    st, result = _stopped(protocol_text(sample(x0=0.95), stages, model="level: hypoplastic"),
                          "stress_target_singular")
    assert "cannot be held" in st.message
    # the strain-controlled test peaks at the same q (drained, same sample)
    ref = run_text(protocol_text(sample(x0=0.95), drained_stage("10 %", points=2001)))
    q_peak = ref.samples[0].stages[0].data["q"].max()
    assert st.data["q"][-1] == pytest.approx(q_peak, rel=2e-3)
    assert st.data["q"][-1] < q_peak
    assert result.samples[0].stages[1].status == "skipped"


def test_solver_step_cap():
    st, _ = _stopped(protocol_text(sample(x0=0.95), drained_stage(points=11),
                                   solver="max_steps: 30"), None, status="failed")
    assert "step cap of 30 steps" in st.message


class _Blowup:
    """A toy system whose solution leaves the floats: y' = y^2, y(0) = 1, blows up at t = 1."""

    def rhs(self, t, y):
        return np.array([y[0] ** 2])

    def jacobian(self, t, y):
        return np.array([[2 * y[0]]])

    def residual(self, t, y):
        return 0.0


@pytest.mark.parametrize("method", ["RK45", "LSODA", "Radau"])
def test_solver_giving_up_keeps_what_was_integrated(method):
    with np.errstate(over="ignore", invalid="ignore"):
        integ = integrate_stage(_Blowup(), [1.0], 0.0, 2.0, method, 1e-6, 1e-9, [])
    assert integ.status == FAILED
    assert integ.t_end < 1.0 + 1e-6 and np.isfinite(integ.y_end).all()
    assert integ.n_steps > 5  # it did integrate before giving up
    t, y = integ.sample(11)
    assert np.all(np.isfinite(y))


class _Decay:
    """dy/dt = -y: y = exp(-t)."""

    def rhs(self, t, y):
        return -y

    def jacobian(self, t, y):
        return np.array([[-1.0]])

    def residual(self, t, y):
        return 0.0


def test_events_are_located_precisely():
    """An until event lands on its value to rounding, with any method."""
    for method in ("RK45", "DOP853", "Radau", "BDF", "LSODA"):
        ev = Event("t_half", lambda t, y: y[0] - 0.5, -1, "until", "y fell to 0.5")
        integ = integrate_stage(_Decay(), [1.0], 0.0, 10.0, method, 1e-8, 1e-12, [ev])
        assert integ.event == "t_half"
        assert integ.y_end[0] == pytest.approx(0.5, abs=1e-13)
        assert integ.t_end == pytest.approx(math.log(2.0), rel=1e-6)


def test_grid_method_runs_on_its_grid_and_falls_back_where_an_event_crosses():
    """odeint integrates the whole output grid in one call when nothing fires; an event
    crossing between grid points sends the stage to the stepping loop, which locates it."""
    quiet = Event("low", lambda t, y: y[0] - 0.1, -1, "until", "y fell to 0.1")
    integ = integrate_stage(_Decay(), [1.0], 0.0, 1.0, "odeint", 1e-8, 1e-12, [quiet],
                            planned=(1.0, None, "reached the stage duration"),
                            output=(11, None, None))
    assert integ.stats["method_used"] == "odeint" and integ.event is None
    assert integ.status == "completed" and integ.t_end == 1.0
    t, y = integ.sample(11)
    assert np.allclose(y[0], np.exp(-t), rtol=1e-7, atol=0)
    ev = Event("t_half", lambda t, y: y[0] - 0.5, -1, "until", "y fell to 0.5")
    integ = integrate_stage(_Decay(), [1.0], 0.0, 1.0, "odeint", 1e-8, 1e-12, [ev],
                            planned=(1.0, None, "reached the stage duration"),
                            output=(11, None, None))
    assert integ.stats["method_used"].startswith("LSODA (fallback of odeint")
    assert integ.event == "t_half"
    assert integ.y_end[0] == pytest.approx(0.5, abs=1e-13)
    # without a stage end known in advance the grid method cannot run: the fallback does
    integ = integrate_stage(_Decay(), [1.0], 0.0, 10.0, "odeint", 1e-8, 1e-12, [ev])
    assert "end is not known in advance" in integ.stats["method_used"]
    assert integ.t_end == pytest.approx(math.log(2.0), rel=1e-6)


def test_grid_method_giving_up_keeps_what_was_integrated():
    with np.errstate(over="ignore", invalid="ignore"):
        integ = integrate_stage(_Blowup(), [1.0], 0.0, 2.0, "odeint", 1e-6, 1e-9, [],
                                planned=(2.0, None, "reached the stage duration"),
                                output=(21, None, None))
    assert integ.status == FAILED
    assert "fallback of odeint: odeint stopped" in integ.stats["method_used"]
    assert integ.t_end < 1.0 + 1e-6 and np.isfinite(integ.y_end).all()


def test_planned_end_of_a_driven_strain_is_exact():
    """The drained triaxial's until eps_a = 25 % is predicted in advance (eps_a is linear in
    time), and the grid method ends exactly there."""
    from gsh_lab.lab import run_scene
    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.scene.build import build_scene

    result = run_scene(build_scene(load_protocol("drained_triaxial"), method="odeint"))
    for s in result.samples:
        st = s.stages[0]
        assert st.stats["method_used"] == "odeint" and st.event == "until_eps_a"
        assert st.data["eps_a"][-1] == pytest.approx(0.25, rel=1e-14)


def test_grid_method_gives_up_soon_after_a_breakdown():
    """The fast path's grid right-hand side is NaN beyond the yield surface, so odeint does
    not integrate on through meaningless states to the end of its grid: the abandoned
    attempt costs about what the stepping loop needs to reach the breakdown."""
    text = protocol_text(sample(e0=0.70, stress="300 kPa"), drained_stage(points=201),
                         overrides="B0: 10.77 GPa\nlambda_over_lambda1: 1.166")
    st = run_text(text).samples[0].stages[0]
    assert st.status == "stopped" and st.event == "yield_surface"
    assert st.stats["method_used"].startswith("LSODA (fallback of odeint")
    assert 0 < st.stats["grid_nfev"] < 3 * st.stats["nfev"] + 50
