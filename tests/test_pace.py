"""The pace check (gsh_lab.solver.pace): a stepping stage that cannot reach its known end
within its step cap stops after two thousand steps with the figures, not at the cap; a
stage whose steps grow, or that can finish, goes on; the check can be turned off, and the
file records it."""

import math

import h5py
import numpy as np
import pytest

from gsh_lab.bench import _stiff_triaxial_text
from gsh_lab.errors import InputError
from gsh_lab.lab import run_scene
from gsh_lab.protocol.parse import parse_protocol_text
from gsh_lab.result.hdf5 import write_result
from gsh_lab.scene.build import build_scene
from gsh_lab.solver.pace import PaceCheck


def _first_stop(check, taus):
    for n, tau in enumerate(taus, start=1):
        out = check.after_step(tau, n)
        if out is not None:
            return n, out
    return None, None


def test_a_steady_pace_that_cannot_finish_stops_at_the_second_block():
    """Steps of 1e-3 s towards an end at 1e3 s (a million steps) under a cap of 20 000: it
    stops at step 2000, with the projected need and the two blocks' times."""
    check = PaceCheck(1e3, 20_000)
    n, (need, dt_last, dt_prev) = _first_stop(check, 1e-3 * np.arange(1, 20_001))
    assert n == 2000
    assert dt_last == pytest.approx(1.0) and dt_prev == pytest.approx(1.0)
    assert need == pytest.approx((1e3 - 2.0) / 1e-3)


def test_a_steady_pace_that_can_finish_goes_on():
    """The same steps towards an end at 15 s: 15 000 steps, within the cap, and within ten
    times the steps left at every block: no stop. At 1e-3 s per step towards 150 s, the
    need (148 000) stays under ten times the 18 000 left at step 2000 and fires only once it
    exceeds them (step 6000: 144 000 > 140 000; at 5000, 145 000 < 150 000)."""
    assert _first_stop(PaceCheck(15.0, 20_000), 1e-3 * np.arange(1, 20_001))[0] is None
    n, (need, _, _) = _first_stop(PaceCheck(150.0, 20_000), 1e-3 * np.arange(1, 20_001))
    assert n == 6000 and need == pytest.approx(144_000)


def test_growing_steps_never_stop_a_stage():
    """Steps growing by 0.1 % per step (a decay, tau from 1e-6 s on): every block covers
    e times the one before and more, so no stop, however far the end (1e300 s)."""
    taus = 1e-6 * np.cumprod(np.full(20_000, 1.001))
    assert _first_stop(PaceCheck(1e300, 20_000), taus)[0] is None


def test_a_slowing_pace_stops_and_a_lone_block_never_does():
    """Steps shrinking tenfold at step 1000 (a collapse): stop at 2000. Before the second
    block there is no comparison, and no stop."""
    taus = np.concatenate([1e-2 * np.arange(1, 1001), 10.0 + 1e-3 * np.arange(1, 19_001)])
    n, (_, dt_last, dt_prev) = _first_stop(PaceCheck(1e4, 20_000), taus)
    assert n == 2000 and dt_last == pytest.approx(1.0) and dt_prev == pytest.approx(10.0)
    check = PaceCheck(1e4, 20_000)
    assert all(check.after_step(tau, n) is None for n, tau in enumerate(taus[:1999], 1))


def test_skipped_step_counts_keep_the_blocks_in_step_units():
    """Block ends fall on the first reported step at or past each thousand (the stepping
    loop does not report steps below the resolution of the output times): the pace is per
    thousand steps all the same."""
    check = PaceCheck(1e3, 20_000)
    out = [check.after_step(1e-3 * n, n) for n in range(1, 3000) if n % 7]
    hits = [o for o in out if o is not None]
    assert hits and hits[0][1] == pytest.approx(1.0) and hits[0][2] == pytest.approx(1.0)


def _scene(method, extra):
    text = _stiff_triaxial_text(1e4 / 1.2e-4, method)
    text = text.replace("max_steps: 20000}", f"max_steps: 3000{extra}}}")
    return build_scene(parse_protocol_text(text, "slow.yaml"))


def test_a_crawling_stage_stops_with_the_reason_and_the_file_records_the_check(tmp_path):
    """RK45 on the stiff isochoric triaxial with the stiffness test off: it crawls at its
    stability limit, and the pace check stops it at step 2000 (the cap is 3000), failed,
    event 'too_slow', saying how far it got and what it would need; the results up to
    there are kept. With the check off it runs on to the cap."""
    result = run_scene(_scene("RK45", ", stiffness_check: false"))
    (st,) = result.samples[0].stages
    assert st.status == "failed" and st.event == "too_slow", (st.status, st.message)
    assert st.stats["n_steps"] == 2000
    assert "made too little headway" in st.message and "try another method" in st.message
    need = float(st.message.split("need about ")[1].split(" steps")[0])
    assert need > 10 * 1000 and math.isfinite(need)
    assert len(st.data["time"]) > 1 and st.data["time"][-1] > 0.0
    with h5py.File(write_result(tmp_path / "o.h5", result)) as f:
        assert f["/solver"].attrs["pace_check"]
    scene = _scene("RK45", ", stiffness_check: false, pace_check: false")
    assert scene.solver_settings["pace_check"] is False
    (st,) = run_scene(scene).samples[0].stages
    assert st.status == "failed" and st.stats["n_steps"] == 3000
    assert "step cap of 3000 steps" in st.message


def test_a_pace_check_that_is_not_a_boolean_is_refused():
    text = _stiff_triaxial_text(1e6, "RK45").replace("max_steps: 20000}", "pace_check: 1}")
    with pytest.raises(InputError, match=r"solver\.pace_check: expected true or false"):
        parse_protocol_text(text, "slow.yaml")


def test_at_the_step_cap_the_cap_speaks():
    """A block end that falls on the cap itself leaves no steps to compare with: the check
    says nothing there, and the stepping loop reports the cap as before."""
    check = PaceCheck(1e3, 2000)
    assert _first_stop(check, 1e-3 * np.arange(1, 2001))[0] is None
