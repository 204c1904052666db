"""The batch integrator (:mod:`gsh_lab.solver.batch`): many fast-path samples, one odeint call.

A measured building block, not used by the sweep (see docs/sweep.md). The problems are
captured from normal runs of a small Latin-hypercube design (the first stage's reduced
fast system, start state and output grid, and the one-by-one grid method's states), so
the batch integrates exactly the problems the single-sample path integrates. Tested:
the stacked right-hand side and the banded block-diagonal Jacobian against the single
sample's; the batch's states within a few tolerance units of one-by-one and of tight
single-sample references; a sample that leaves the closed form's domain is dropped with
a reason, and the others are unaffected.
"""

import numpy as np
import pytest
from scipy.integrate import odeint

import gsh_lab.lab as lab
from gsh_lab.errors import InputError
from gsh_lab.lab import run_sample
from gsh_lab.models.axisymmetric import AxisymmetricSystem, StackedRates
from gsh_lab.solver.batch import _BAND_COLS, _BAND_ROWS, BatchItem, integrate_batch
from gsh_lab.solver.stage import output_times
from gsh_lab.sweep.execute import make_plan
from gsh_lab.sweep.run import build_run
from gsh_lab.sweep.spec import load_sweep

RTOL, ATOL = 1e-4, 1e-7  # atol: the scene's default, rtol * 1e-3

#: 16 runs over void ratio and confining stress: at low stress set I has no elastically
#: stable critical state (dense samples stop at the yield surface, loose ones at rho_lp)
LHS = f"""\
protocol: drained_triaxial
samples: [dense]
set:
  solver.rtol: {RTOL}
  stages[0].output.points: 41
  stages[0].until[0].rises_to: 15 %
design: latin_hypercube
runs: 16
seed: 3
vary:
  samples.dense.density.void_ratio: {{from: 0.70, to: 1.10}}
  samples.dense.stress.isotropic: {{from: 60 kPa, to: 2 MPa, scale: log}}
"""


def _tol_units(a, b, rtol=RTOL, atol=ATOL) -> float:
    """Largest |a - b| / (atol + rtol |b|) (b: the reference)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b) / (atol + rtol * np.abs(b))))


def _reference(system, y0, t, rtol=1e-11):
    """The tight single-sample solve of a captured problem (reduced states (4, n_t))."""
    Y = odeint(system.rhs_grid, y0, t, Dfun=system.jacobian_list, tfirst=True, rtol=rtol,
               atol=1e-14, mxstep=100_000)
    return Y.T


@pytest.fixture(scope="module")
def captured(tmp_path_factory):
    """Per run of the design that builds: the first stage's fast problem as the normal path
    integrates it, and what the single-sample grid method made of it."""
    path = tmp_path_factory.mktemp("batch") / "b.yaml"
    path.write_text(LHS)
    plan = make_plan(load_sweep(path))
    real = lab.integrate_stage
    found = []

    def capture(system, y0, t0, t_bound, method, rtol, atol, events, **kw):
        integ = real(system, y0, t0, t_bound, method, rtol, atol, events, **kw)
        if isinstance(system, AxisymmetricSystem):  # the grid the grid method integrates on
            t = output_times(t0, kw["planned"][0], *kw["output"])
            found.append((system, np.array(y0, dtype=float), integ.solution,
                          str(integ.stats.get("method_used")), integ.status, t))
        return integ

    mp = pytest.MonkeyPatch()
    mp.setattr(lab, "integrate_stage", capture)
    n_invalid = 0
    try:
        for i in range(plan.spec.n_runs):
            try:
                scene = build_run(plan, i)
            except InputError:
                n_invalid += 1
                continue
            for sp in scene.samples:
                run_sample(scene, sp)
    finally:
        mp.undo()
    return found, n_invalid


def _ok(captured):
    """The captured problems the one-by-one grid method completed (odeint, no fallback)."""
    return [c for c in captured[0] if c[3] == "odeint" and c[4] == "completed"]


def test_design_has_ok_and_breaking_samples(captured):
    found, n_invalid = captured
    ok = _ok(captured)
    assert len(ok) >= 5 and len(found) - len(ok) >= 2 and n_invalid >= 1, \
        [c[3] for c in found]
    for c in ok:  # the grid method's states are on the captured grid
        assert np.array_equal(c[2].t, c[5])


def test_stacked_rates_and_banded_jacobian_match_the_single_sample(captured):
    systems = [c[0] for c in captured[0]]
    rates = StackedRates(systems, -1)
    Y = np.array([c[1] for c in captured[0]]).T
    Y = Y + 1e-3 * np.array([[-1.0], [0.3], [0.0], [0.0]])  # off the isotropic start
    F, ok = rates.rates(Y)
    J = rates.jacobians(Y)
    assert ok.all()
    for s, system in enumerate(systems):
        f1 = np.array(system.rhs_list(0.0, Y[:, s]))
        j1 = np.array(system.jacobian_list(0.0, Y[:, s]))
        assert np.allclose(F[:, s], f1, rtol=1e-13, atol=0.0)
        assert np.allclose(J[:, s].reshape(4, 4), j1, rtol=1e-13, atol=1e-300)
    # the banded storage of the whole stack (scipy's jac[i - j + mu, j], ml = mu = 3)
    # puts every entry of every 4 x 4 block back, and nothing off the blocks
    n = len(systems)
    band = np.zeros((7, 4 * n))
    cols = _BAND_COLS[:, None] + 4 * np.arange(n)[None, :]
    band[np.broadcast_to(_BAND_ROWS[:, None], cols.shape), cols] = J
    dense = np.zeros((4 * n, 4 * n))
    for i in range(4 * n):
        for j in range(max(0, i - 3), min(4 * n, i + 4)):
            dense[i, j] = band[i - j + 3, j]
    expect = np.zeros_like(dense)
    for s in range(n):
        expect[4 * s:4 * s + 4, 4 * s:4 * s + 4] = J[:, s].reshape(4, 4)
    assert np.array_equal(dense, expect)


def test_batch_within_tolerance_of_one_by_one_and_of_tight_references(captured):
    """The 1/sqrt(N) tolerance scaling keeps every sample's own error norm within its
    request: per sample, the batch is as accurate as the one-by-one grid method."""
    ok = _ok(captured)
    items = [BatchItem(c[0], c[1], c[2].t) for c in ok]
    res = integrate_batch(items, RTOL, ATOL)
    assert all(r.Y is not None for r in res), [r.why for r in res]
    assert res[0].stats.size == len(ok) and res[0].stats.nfev > 0
    e_one, e_ref, e_ref_one = [], [], []
    for c, r in zip(ok, res):
        ref = _reference(c[0], c[1], c[2].t)
        e_one.append(_tol_units(r.Y, c[2].y))
        e_ref.append(_tol_units(r.Y, ref))
        e_ref_one.append(_tol_units(c[2].y, ref))
    print(f"batch of {len(ok)}: vs one by one {max(e_one):.2f}, vs rtol 1e-11 references "
          f"{max(e_ref):.2f} (one by one: {max(e_ref_one):.2f}) tolerance units")
    assert max(e_ref) < 5.0, e_ref
    assert max(e_ref) <= 2.0 * max(e_ref_one) + 1.0, (e_ref, e_ref_one)
    assert max(e_one) < 10.0, e_one


def test_a_sample_leaving_the_domain_is_dropped_and_the_others_unaffected(captured):
    """The breaking samples (yield surface, rho_lp on the way) are dropped with the
    reason; the others' states equal, within tolerance, a batch without them."""
    ok = _ok(captured)
    bad = [c for c in captured[0] if c[3] != "odeint"]
    assert bad
    # every stage has 41 linear outputs: one normalised grid, one group
    items = [BatchItem(c[0], c[1], c[2].t) for c in ok]
    bad_items = [BatchItem(c[0], c[1], c[5]) for c in bad]
    mixed = integrate_batch(bad_items[:1] + items + bad_items[1:], RTOL, ATOL)
    alone = integrate_batch(items, RTOL, ATOL)
    dropped = [mixed[0]] + mixed[1 + len(items):]
    assert all(r.Y is None and "left the closed form's domain" in r.why for r in dropped), \
        [r.why for r in dropped]
    assert mixed[1].stats.size == len(items) + len(bad_items)
    worst = 0.0
    for c, m, a in zip(ok, mixed[1:1 + len(items)], alone):
        assert m.Y is not None, m.why
        ref = _reference(c[0], c[1], c[2].t)
        assert _tol_units(m.Y, ref) < 5.0
        worst = max(worst, _tol_units(m.Y, a.Y))
    assert worst < 10.0, worst
