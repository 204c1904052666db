"""The shipped drained triaxial protocol: the paper's Fig. 3 signatures, sigma_r held."""

import numpy as np

from gsh_lab.material.critical import critical_density_at_radial_stress, critical_state


def _data(result, name):
    sample = next(s for s in result.samples if s.plan.spec.name == name)
    st = sample.stages[0]
    assert st.status == "completed", st.message
    return st


def test_dense_sample_peaks_softens_and_dilates(shipped_triaxial_result):
    d = _data(shipped_triaxial_result, "dense").data
    q, ev, eps = d["q"], d["eps_v"], d["eps_a"]
    i_peak = int(np.argmax(q))
    assert 0.01 < eps[i_peak] < 0.15  # an interior peak
    assert q[-1] < 0.75 * q[i_peak]  # softening after it
    assert ev[-1] < 0.0 and ev[-1] < ev.max() - 0.02  # net dilation (eps_v < 0)
    assert np.all(np.diff(q[i_peak:]) < 0)


def test_loose_sample_hardens_and_contracts(shipped_triaxial_result):
    d = _data(shipped_triaxial_result, "loose").data
    assert np.all(np.diff(d["q"]) > 0)  # monotonic hardening
    assert np.all(np.diff(d["eps_v"]) > 0)  # monotonic contraction
    assert np.all(np.diff(d["void_ratio"]) < 0)


def test_both_head_for_the_same_critical_state(shipped_triaxial_result):
    result = shipped_triaxial_result
    params = result.scene.params
    x_c = critical_density_at_radial_stress(params, 500e3)
    e_c = params.void_ratio(x_c)
    e_dense = _data(result, "dense").data["void_ratio"]
    e_loose = _data(result, "loose").data["void_ratio"]
    assert e_dense[0] < e_c < e_loose[0]
    assert e_dense[-1] < e_c < e_loose[-1]  # approached from either side ...
    assert abs(e_dense[-1] - e_c) < 0.4 * abs(e_dense[0] - e_c)  # ... and much closer
    assert abs(e_loose[-1] - e_c) < 0.4 * abs(e_loose[0] - e_c)
    q_c = critical_state(params, x_c).q_c
    q_dense, q_loose = _data(result, "dense").data["q"], _data(result, "loose").data["q"]
    assert q_loose[-1] < q_c < q_dense[-1]


def test_radial_stress_is_held(shipped_triaxial_result):
    for sample in shipped_triaxial_result.samples:
        st = sample.stages[0]
        for comp in ("sigma_xx", "sigma_yy"):
            dev = np.abs(st.data[comp] / 500e3 - 1.0).max()
            assert dev < 1e-6, (sample.plan.spec.name, comp, dev)
        # the recorded residual is the same measure, at every step, at rtol = 1e-8
        assert st.stats["constraint_residual"] < 1e-6
        assert st.stats["newton_failures"] == 0
