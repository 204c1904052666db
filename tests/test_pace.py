"""The pace check (gsh_lab.solver.pace): an implicit method whose Newton iterations fail at
nearly every step, and that cannot reach the stage's exactly known end within its step
cap, stops after two thousand steps with the figures, not at the cap; converging Newton
iterations, growing steps, a stage that can finish, an end another condition may preempt
and the cap itself never trigger it; the check can be turned off, and the file records it."""

import math

import h5py
import numpy as np
import pytest

from gsh_lab.bench import _fd_jacobian, _stiff_triaxial_text
from gsh_lab.errors import InputError
from gsh_lab.lab import run_scene
from gsh_lab.models.element import ElementSystem
from gsh_lab.protocol.parse import parse_protocol_text
from gsh_lab.result.hdf5 import write_result
from gsh_lab.scene.build import build_scene
from gsh_lab.solver.pace import PaceCheck
from gsh_lab.solver.stage import Event, _exact_end

FAILING = (1.0, 2.5)  # Jacobians and factorisations per step of failing Newton iterations
CONVERGING = (0.1, 0.5)


def _first_stop(check, taus, per_step=FAILING, steps=None):
    jac, lu = per_step
    for n, tau in zip(steps or range(1, len(taus) + 1), taus):
        out = check.after_step(tau, n, int(jac * n), int(lu * n))
        if out is not None:
            return n, out
    return None, None


def test_failing_newton_at_a_hopeless_steady_pace_stops_at_the_second_block():
    """Steps of 1e-3 s towards an end at 1e3 s (a million steps) under a cap of 20 000, a
    Jacobian and 2.5 factorisations at every step: it stops at step 2000, with the
    projected need, the two blocks' times and the evidence."""
    n, (need, dt_last, dt_prev, share, per_step) = _first_stop(
        PaceCheck(1e3, 20_000), 1e-3 * np.arange(1, 20_001))
    assert n == 2000
    assert dt_last == pytest.approx(1.0) and dt_prev == pytest.approx(1.0)
    assert need == pytest.approx((1e3 - 2.0) / 1e-3)
    assert share == pytest.approx(1.0) and per_step == pytest.approx(2.5)


def test_converging_newton_iterations_never_stop_a_stage():
    """The same hopeless pace with converging Newton iterations (a Jacobian every tenth
    step, or a Jacobian at every step but one factorisation per step or fewer): no stop --
    the steps are the error estimate's (a fast phase that ends later, say)."""
    taus = 1e-3 * np.arange(1, 20_001)
    assert _first_stop(PaceCheck(1e3, 20_000), taus, CONVERGING)[0] is None
    assert _first_stop(PaceCheck(1e3, 20_000), taus, (1.0, 1.0))[0] is None
    assert _first_stop(PaceCheck(1e3, 20_000), taus, (0.85, 3.0))[0] is None
    # Radau counts two LU decompositions per factorisation
    assert _first_stop(PaceCheck(1e3, 20_000, lu_per_factorisation=2), taus, (1.0, 2.0))[0] \
        is None
    assert _first_stop(PaceCheck(1e3, 20_000, lu_per_factorisation=2), taus, (1.0, 2.5))[0] \
        == 2000


def test_a_steady_pace_that_can_finish_goes_on():
    """Failing Newton iterations, 1e-3 s per step towards 15 s: 15 000 steps, within the
    cap, and within ten times the steps left at every block: no stop. Towards 150 s the
    need (148 000) stays under ten times the 18 000 left at step 2000 and fires only once it
    exceeds them (step 6000: 144 000 > 140 000; at 5000, 145 000 < 150 000)."""
    assert _first_stop(PaceCheck(15.0, 20_000), 1e-3 * np.arange(1, 20_001))[0] is None
    n, (need, *_) = _first_stop(PaceCheck(150.0, 20_000), 1e-3 * np.arange(1, 20_001))
    assert n == 6000 and need == pytest.approx(144_000)


def test_slowly_growing_steps_are_projected_as_growing():
    """Steps growing 0.034 % per step (1.4 times per block), the end at 3000 times the first
    block's time: the stage ends at step ~21 000 of a 200 000 cap. The projection follows
    the growth (about 21 blocks), so no stop, even with failing Newton iterations; at a
    steady pace it would have claimed some two million steps."""
    r = 1.4 ** (1 / 1000)
    tau = np.cumsum(1e-3 * r ** np.arange(200_000))
    end = 3000 * tau[999]
    finish = int(np.searchsorted(tau, end)) + 1
    assert 20_000 < finish < 22_000
    assert _first_stop(PaceCheck(end, 200_000), tau[:finish])[0] is None
    # the same growth towards an end it cannot reach within a 3000-step cap: stopped
    n, (need, *_) = _first_stop(PaceCheck(end, 3000), tau[:3000])
    assert n == 2000 and 15_000 < need < 25_000


def test_a_collapse_stops_and_a_lone_block_never_does():
    """Steps shrinking tenfold at step 1000: stop at 2000. Before the second block there is
    no comparison, and no stop."""
    taus = np.concatenate([1e-2 * np.arange(1, 1001), 10.0 + 1e-3 * np.arange(1, 19_001)])
    n, (_, dt_last, dt_prev, *_) = _first_stop(PaceCheck(1e4, 20_000), taus)
    assert n == 2000 and dt_last == pytest.approx(1.0) and dt_prev == pytest.approx(10.0)
    check = PaceCheck(1e4, 20_000)
    assert all(check.after_step(tau, n, n, 3 * n) is None for n, tau in enumerate(taus[:1999], 1))


def test_block_ends_on_skipped_step_counts_are_normalised_per_step():
    """The stepping loop does not report steps below the resolution of the output times: a
    block ends on the first reported step at or past each thousand (here 1003 and 2005),
    and its pace is per 1000 steps all the same (1.0 s, not 1.003 or 1.002)."""
    steps = [n for n in range(1, 3001) if n not in (1000, 1001, 1002, 2000, 2001, 2002, 2003,
                                                    2004)]
    taus = [1e-3 * n for n in steps]
    check = PaceCheck(1e3, 20_000)
    n, (need, dt_last, dt_prev, *_) = _first_stop(check, taus, steps=steps)
    assert n == 2005
    assert dt_prev == pytest.approx(1.0, rel=1e-12) and dt_last == pytest.approx(1.0, rel=1e-12)
    assert [m[0] for m in check.marks] == [0, 1003, 2005]


def test_at_the_step_cap_the_cap_speaks():
    """A block end that falls on the cap itself leaves no steps to compare with: the check
    says nothing there, and the stepping loop reports the cap as before."""
    assert _first_stop(PaceCheck(1e3, 2000), 1e-3 * np.arange(1, 2001))[0] is None


def test_only_an_exact_end_is_projected():
    """The planned end is exact where no other until condition can end the stage earlier:
    a duration with an until on q is an upper bound only (the check and the stiffness test's
    projection then stay off); breakdowns do not count."""
    until_q = Event("until_q", lambda t, y: 0.0, 1, "until", "q reached")
    until_eps = Event("until_eps_a", lambda t, y: 0.0, 1, "until", "eps_a reached")
    breakdown = Event("Delta_vanished", lambda t, y: 1.0, -1, "breakdown", "Delta = 0")
    assert _exact_end((10.0, None, "duration"), [breakdown]) == 10.0
    assert _exact_end((10.0, None, "duration"), [breakdown, until_q]) is None
    assert _exact_end((5.0, "until_eps_a", "eps"), [until_eps, breakdown]) == 5.0
    assert _exact_end((5.0, "until_eps_a", "eps"), [until_eps, until_q]) is None
    assert _exact_end(None, [breakdown]) is None


def _scene(method, extra=""):
    text = _stiff_triaxial_text(1e5 / 1.2e-4, method)
    text = text.replace("max_steps: 20000}", f"max_steps: 3000{extra}}}")
    return build_scene(parse_protocol_text(text, "slow.yaml"))


@pytest.fixture
def noise_jacobian(monkeypatch):
    """The bench's forward-difference Jacobian at a step of 1e-16: rounding noise."""
    monkeypatch.setattr(ElementSystem, "jacobian",
                        lambda self, t, y: _fd_jacobian(self, t, y, 1e-16))


def test_radau_with_a_noise_jacobian_stops_with_the_reason(noise_jacobian, tmp_path):
    """Radau on the bench's isochoric triaxial with a rounding-noise Jacobian: its steps
    collapse, and the pace check stops it at step 2000 (the cap is 3000), failed, event
    'too_slow', with the evidence and the need; the results up to there are kept, and the
    file records the check. With the check off it crawls on to the cap."""
    result = run_scene(_scene("Radau"))
    (st,) = result.samples[0].stages
    assert st.status == "failed" and st.event == "too_slow", (st.status, st.message)
    assert st.stats["n_steps"] == 2000
    assert "Newton iterations failed at nearly every step" in st.message
    assert "try another method" in st.message
    need = float(st.message.split("need about ")[1].split(" steps")[0])
    assert need > 10 * 1000 and math.isfinite(need)
    assert len(st.data["time"]) > 1 and st.data["time"][-1] > 0.0
    with h5py.File(write_result(tmp_path / "o.h5", result)) as f:
        assert f["/solver"].attrs["pace_check"]
    scene = _scene("Radau", ", pace_check: false")
    assert scene.solver_settings["pace_check"] is False
    (st,) = run_scene(scene).samples[0].stages
    assert st.status == "failed" and st.stats["n_steps"] == 3000
    assert "step cap of 3000 steps" in st.message


def test_the_exact_jacobian_and_the_explicit_methods_are_left_alone():
    """With its exact Jacobian Radau finishes the same stage in a few dozen steps; RK45 (no
    Jacobian, the stiffness test off) crawls to the cap: the pace check is for failing
    Newton iterations only."""
    (st,) = run_scene(_scene("Radau")).samples[0].stages
    assert st.status == "completed" and st.stats["n_steps"] < 200
    (st,) = run_scene(_scene("RK45", ", stiffness_check: false")).samples[0].stages
    assert st.status == "failed" and st.stats["n_steps"] == 3000, st.message


def test_a_pace_check_that_is_not_a_boolean_is_refused():
    text = _stiff_triaxial_text(1e6, "RK45").replace("max_steps: 20000}", "pace_check: 1}")
    with pytest.raises(InputError, match=r"solver\.pace_check: expected true or false"):
        parse_protocol_text(text, "slow.yaml")
