"""The pace check (gsh_lab.solver.pace): Radau, where its Newton iterations fail at nearly
every step, its pace has collapsed and it cannot reach the stage's exactly known end within
its step cap, stops after two thousand steps with the figures, not at the cap; converging
Newton iterations, a slow pace that has not fallen (a review's toys with exact Jacobians
among them), a pace growing again, a stage that can finish, an end another condition may
preempt and the cap itself never trigger it; the check can be turned off, and the file
records it."""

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
from gsh_lab.solver.stage import Event, exact_end

FAILING = (1.0, 2.5)  # Jacobians and factorisations per step of failing Newton iterations
CONVERGING = (0.1, 0.5)


def _first_stop(check, taus, per_step=FAILING, steps=None):
    jac, lu = per_step
    for n, tau in zip(steps or range(1, len(taus) + 1), taus):
        out = check.after_step(tau, n, int(jac * n), int(lu * n))
        if out is not None:
            return n, out
    return None, None


def _collapsed(n=20_000, fast=1e-2, slow=1e-3, at=1000):
    """Stage times of steps of ``fast`` seconds up to step ``at``, then of ``slow``."""
    steps = np.arange(1, n + 1)
    return np.where(steps <= at, fast * steps, fast * at + slow * (steps - at))


def test_failing_newton_after_a_collapse_stops_at_the_second_block():
    """Steps of 1e-2 s, then from step 1000 of 1e-3 s, towards an end at 1e3 s (a million
    steps) under a cap of 20 000, a Jacobian and 2.5 factorisations at every step: it stops
    at step 2000, with the projected need, the two paces and the evidence."""
    n, (need, dt_last, dt_fastest, share, per_step) = _first_stop(
        PaceCheck(1e3, 20_000), _collapsed())
    assert n == 2000
    assert dt_last == pytest.approx(1.0) and dt_fastest == pytest.approx(10.0)
    assert need == pytest.approx((1e3 - 11.0) / 1e-3)
    assert share == pytest.approx(1.0) and per_step == pytest.approx(2.5)


def test_a_slow_pace_that_has_not_fallen_never_stops_a_stage():
    """Failing Newton iterations at a steady hopeless pace (1e-3 s per step towards 1e3 s):
    no stop. With an exact Jacobian Radau's Newton iterations can fail so in a hard phase
    that ends later (a review's toys; test below), so a slow pace alone is not enough."""
    assert _first_stop(PaceCheck(1e3, 20_000), 1e-3 * np.arange(1, 20_001))[0] is None
    # fallen, but only to 0.6 of its fastest block: no stop either
    assert _first_stop(PaceCheck(1e3, 20_000), _collapsed(slow=6e-3))[0] is None


def test_converging_newton_iterations_never_stop_a_stage():
    """The same collapse with converging Newton iterations (a Jacobian every tenth step, or
    a Jacobian at every step but one factorisation per step or fewer): no stop -- the steps
    are the error estimate's."""
    taus = _collapsed()
    assert _first_stop(PaceCheck(1e3, 20_000), taus, CONVERGING)[0] is None
    assert _first_stop(PaceCheck(1e3, 20_000), taus, (1.0, 1.0))[0] is None
    assert _first_stop(PaceCheck(1e3, 20_000), taus, (0.85, 3.0))[0] is None
    # Radau counts two LU decompositions per factorisation
    assert _first_stop(PaceCheck(1e3, 20_000, lu_per_factorisation=2), taus, (1.0, 2.0))[0] \
        is None
    assert _first_stop(PaceCheck(1e3, 20_000, lu_per_factorisation=2), taus, (1.0, 2.5))[0] \
        == 2000


def test_a_collapsed_pace_that_can_finish_goes_on():
    """After the collapse at 1e-3 s per step, an end at 25 s is 15 000 steps away, within
    the cap and within ten times the steps left at every block: no stop. Towards 160 s the
    need (149 000 at step 2000) stays under ten times the 18 000 left and fires only once it
    exceeds them (step 6000: 145 000 > 140 000; at 5000, 146 000 < 150 000)."""
    assert _first_stop(PaceCheck(25.0, 20_000), _collapsed())[0] is None
    n, (need, *_) = _first_stop(PaceCheck(160.0, 20_000), _collapsed())
    assert n == 6000 and need == pytest.approx(145_000)


def test_a_pace_growing_again_is_projected_as_growing():
    """Blocks of 10 s, then 1 s, then 1.4 s (a collapse, and the pace growing 1.4 times per
    block since), the Newton iterations failing from the third block on. An end 300 s past
    the third block needs some 214 blocks at a steady pace but 12-13 if the growth goes on:
    under a 20 000-step cap (170 000 steps x 10 left) it is not stopped; under a 4000-step
    cap (10 000 left) it is, at step 3000."""
    per_block = [10.0, 1.0] + [1.4 ** k for k in range(1, 20)]
    starts = np.cumsum([0.0] + per_block[:-1])
    taus = np.concatenate([t0 + d * np.arange(1, 1001) / 1000 for t0, d in zip(starts, per_block)])
    end = taus[2999] + 300.0

    def run(cap):
        check = PaceCheck(end, cap)
        for n in range(1, cap + 1):
            if n <= 2000:  # converging Newton iterations
                njev, nlu = n // 10, n // 2
            else:  # failing from the third block on
                njev, nlu = 200 + (n - 2000), 1000 + int(2.5 * (n - 2000))
            out = check.after_step(taus[n - 1], n, njev, nlu)
            if out is not None:
                return n, out
        return None, None

    assert run(20_000)[0] is None
    n, (need, dt_last, dt_fastest, *_) = run(4000)
    assert n == 3000 and dt_last == pytest.approx(1.4) and dt_fastest == pytest.approx(10.0)
    blocks = math.log1p(300.0 / 1.4 * 0.4 / 1.4) / math.log(1.4)
    assert need == pytest.approx(1000 * blocks) and 12 < blocks < 13


def test_a_collapse_stops_and_a_lone_block_never_does():
    """Steps shrinking tenfold at step 1000: stop at 2000. Before the second block there is
    no comparison, and no stop."""
    taus = np.concatenate([1e-2 * np.arange(1, 1001), 10.0 + 1e-3 * np.arange(1, 19_001)])
    n, (_, dt_last, dt_fastest, *_) = _first_stop(PaceCheck(1e4, 20_000), taus)
    assert n == 2000 and dt_last == pytest.approx(1.0) and dt_fastest == pytest.approx(10.0)
    check = PaceCheck(1e4, 20_000)
    assert all(check.after_step(tau, n, n, 3 * n) is None for n, tau in enumerate(taus[:1999], 1))


def test_block_ends_on_skipped_step_counts_are_normalised_per_step():
    """The stepping loop does not report steps below the resolution of the output times: a
    block ends on the first reported step at or past each thousand (here 1003 and 2005),
    and its pace is per 1000 steps all the same (10 s and 1 s, to 1e-12)."""
    taus_all = _collapsed(n=3000, at=1003)
    steps = [n for n in range(1, 3001) if n not in (1000, 1001, 1002, 2000, 2001, 2002, 2003,
                                                    2004)]
    taus = [taus_all[n - 1] for n in steps]
    check = PaceCheck(1e3, 20_000)
    n, (need, dt_last, dt_fastest, *_) = _first_stop(check, taus, steps=steps)
    assert n == 2005
    assert dt_fastest == pytest.approx(10.0, rel=1e-12)
    assert dt_last == pytest.approx(1.0, rel=1e-12)
    assert [m[0] for m in check.marks] == [0, 1003, 2005]


def test_at_the_step_cap_the_cap_speaks():
    """A block end that falls on the cap itself leaves no steps to compare with: the check
    says nothing there, and the stepping loop reports the cap as before."""
    assert _first_stop(PaceCheck(1e3, 2000), _collapsed(n=2000))[0] is None


def test_only_anexact_end_is_projected():
    """The planned end is exact where no other until condition can end the stage earlier:
    a duration with an until on q is an upper bound only (the check and the stiffness test's
    projection then stay off); breakdowns do not count."""
    until_q = Event("until_q", lambda t, y: 0.0, 1, "until", "q reached")
    until_eps = Event("until_eps_a", lambda t, y: 0.0, 1, "until", "eps_a reached")
    breakdown = Event("Delta_vanished", lambda t, y: 1.0, -1, "breakdown", "Delta = 0")
    assert exact_end((10.0, None, "duration"), [breakdown]) == 10.0
    assert exact_end((10.0, None, "duration"), [breakdown, until_q]) is None
    assert exact_end((5.0, "until_eps_a", "eps"), [until_eps, breakdown]) == 5.0
    assert exact_end((5.0, "until_eps_a", "eps"), [until_eps, until_q]) is None
    assert exact_end(None, [breakdown]) is None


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


class _Hover:
    """A review's toy, with its exact Jacobian: y' = -sign(y) sqrt|y| + 0.01 sin t hovers
    at a non-Lipschitz point until 200 s (Radau's Newton iterations fail at nearly every
    step there: the Jacobian changes fast within a step), then relaxes smoothly."""

    def rhs(self, t, y):
        if t < 200.0:
            return np.array([-math.copysign(math.sqrt(abs(y[0])), y[0]) + 0.01 * math.sin(t)])
        return np.array([-y[0]])

    def jacobian(self, t, y):
        if t < 200.0:
            return np.array([[-0.5 / math.sqrt(max(abs(y[0]), 1e-300))]])
        return np.array([[-1.0]])

    def residual(self, t, y):
        return 0.0


def test_a_hard_phase_with_an_exact_jacobian_is_not_stopped():
    """The toy: Newton failing at nearly every step for some 4000 steps at a slow, steady
    pace, then the stage finishes (5293 steps of a 30 000 cap, towards 1e6 s). An earlier
    version of the check, without the collapse condition, stopped it at step 2000."""
    from gsh_lab.solver.stage import integrate_stage

    for pace in (True, False):
        integ = integrate_stage(_Hover(), np.array([1.0]), 0.0, 1e6, "Radau", 1e-6, 1e-9, [],
                                max_steps=30_000, stop_message="end", pace_check=pace,
                                planned=(1e6, None, "end"), residual_limit=1e-3)
        assert integ.status == "completed" and integ.t_end == 1e6, integ.message
        assert integ.n_steps > 4000 and integ.njev > 0.8 * integ.n_steps  # the hard phase
