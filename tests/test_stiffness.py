"""Hairer's stiffness test for the explicit methods (gsh_lab.solver.stiffness): it finds a
stiff problem within about a thousand steps, estimates h|lambda| correctly, stays silent on a
non-stiff one, stops a relaxational stage with a stated reason, and can be turned off."""

import h5py
import numpy as np
import pytest
from scipy.integrate import DOP853, RK45

from gsh_lab.bench import _stiff_triaxial_text
from gsh_lab.errors import InputError
from gsh_lab.lab import run_scene
from gsh_lab.protocol.parse import parse_protocol_text
from gsh_lab.result.hdf5 import write_result
from gsh_lab.scene.build import build_scene
from gsh_lab.solver.stiffness import STABILITY_LIMITS, StiffnessDetector


def _steps(cls, fun, y0, t_end, limit_steps=200_000):
    solver = cls(fun, 0.0, np.array(y0, dtype=float), t_end, rtol=1e-6, atol=1e-9)
    detector = StiffnessDetector(STABILITY_LIMITS[cls.__name__])
    n = 0
    while solver.status == "running" and n < limit_steps:
        solver.step()
        n += 1
        estimate = detector.after_step(solver)
        if estimate is not None:
            return n, estimate, solver.h_previous
    return n, None, None


@pytest.mark.parametrize("cls", [RK45, DOP853])
def test_a_stiff_linear_problem_is_found_with_the_right_eigenvalue(cls):
    """y' = lambda (y - cos t), lambda = -1e4, beside a slow component: stiff after 1000
    steps plus the 15 checks of a run, with h|lambda| / h = |lambda| to a few per cent."""
    lam = -1e4
    n, estimate, h = _steps(cls, lambda t, y: np.array([lam * (y[0] - np.cos(t)), -y[1]]),
                            [1.0, 1.0], 1e3)
    assert estimate is not None and 1000 < n < 1100, n
    assert estimate > STABILITY_LIMITS[cls.__name__]
    assert abs(estimate / h / abs(lam) - 1.0) < 0.05, estimate / h


@pytest.mark.parametrize("cls", [RK45, DOP853])
def test_a_non_stiff_problem_is_not_flagged(cls):
    """The harmonic oscillator over 1e4 s (many thousands of accuracy-limited steps)."""
    n, estimate, _ = _steps(cls, lambda t, y: np.array([y[1], -y[0]]), [1.0, 0.0], 1e4)
    assert estimate is None and n > 5000, n


def _scene(method, extra=""):
    text = _stiff_triaxial_text(1e4 / 1.2e-4, method)
    text = text.replace("max_steps: 20000}", f"max_steps: 3000{extra}}}")
    return build_scene(parse_protocol_text(text, "stiff.yaml"))


@pytest.mark.parametrize("method", ["RK45", "DOP853"])
def test_a_stiff_relaxational_stage_stops_with_the_reason(method, tmp_path):
    """The isochoric relaxational triaxial at R_T T_g ~ 1e4 /s: the explicit method stops after
    about a thousand steps (not at the step cap), failed, event 'stiff', saying what to use;
    results up to there are kept; the file records that the test was on."""
    scene = _scene(method)
    result = run_scene(scene)
    (st,) = result.samples[0].stages
    assert st.status == "failed" and st.event == "stiff", (st.status, st.message)
    assert st.stats["n_steps"] < 1100
    # the eigenvalue it measured: the T_g relaxation rate R_T T_g = 1e4 /s of the scene,
    # times density factors of order one
    assert 3e3 < st.stats["stiffness_lambda"] < 1e5, st.stats["stiffness_lambda"]
    assert f"{method} found the problem stiff" in st.message and "Radau" in st.message
    assert len(st.data["time"]) > 1 and st.data["time"][-1] > 0.0
    path = write_result(tmp_path / "o.h5", result)
    with h5py.File(path) as f:
        assert f["/solver"].attrs["stiffness_check"]


def test_the_test_can_be_turned_off_and_implicit_methods_ignore_it():
    """stiffness_check: false -- the explicit method crawls on to the step cap; LSODA on the
    same stage finishes, and the file says the check does not apply to it."""
    (st,) = run_scene(_scene("RK45", ", stiffness_check: false")).samples[0].stages
    assert st.status == "failed" and st.stats["n_steps"] == 3000
    assert "step cap of 3000 steps" in st.message and "stiffness_lambda" not in st.stats
    scene = _scene("LSODA")
    (st,) = run_scene(scene).samples[0].stages
    assert st.status == "completed", st.message
    assert scene.solver_settings["stiffness_check"].startswith("not used")
    assert _scene("RK45").solver_settings["stiffness_check"] is True


def test_a_stiff_stage_that_can_finish_within_its_step_cap_goes_on():
    """Found stiff, but at the stability-limited step the stage needs fewer steps than its cap
    leaves (the isochoric triaxial to 0.5 %, R_T T_g = 1e2 /s: some 4500 steps): it goes on
    and completes, as it did before the test existed, with a note; with a cap it cannot
    finish within (3000), it stops at the detection, saying how many steps it would need."""
    text = _stiff_triaxial_text(1e2 / 1.2e-4, "RK45").replace("rises_to: 5 %", "rises_to: 0.5 %")
    st = run_scene(build_scene(parse_protocol_text(text, "s.yaml"))).samples[0].stages[0]
    assert st.status == "completed", st.message
    assert 3000 < st.stats["n_steps"] < 20000
    assert "found the problem stiff from t =" in st.stats["stiffness_note"]
    assert 1e2 < st.stats["stiffness_lambda"] < 1e3
    text = text.replace("max_steps: 20000}", "max_steps: 3000}")
    st = run_scene(build_scene(parse_protocol_text(text, "s.yaml"))).samples[0].stages[0]
    assert st.status == "failed" and st.event == "stiff" and st.stats["n_steps"] < 2100
    assert "more steps, beyond the" in st.message


def test_a_stiffness_check_that_is_not_a_boolean_is_refused():
    text = _stiff_triaxial_text(1e6, "RK45").replace("max_steps: 20000}",
                                                     "stiffness_check: 'yes'}")
    with pytest.raises(InputError, match=r"solver\.stiffness_check: expected true or false"):
        parse_protocol_text(text, "stiff.yaml")
