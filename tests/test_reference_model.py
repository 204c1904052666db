"""The package against the independent plain implementation in reference_triaxial.py
(scalar invariants, axial strain as the independent variable, closed-form constraint)."""

import numpy as np
import pytest

import reference_triaxial as ref
from conftest import drained_stage, protocol_text, run_text, sample


@pytest.mark.parametrize("x0, sigma_r", [(0.95, 500e3), (0.86, 500e3), (0.92, 300e3),
                                         (0.90, 1000e3)])
def test_drained_triaxial_agrees_with_the_reference(x0, sigma_r):
    text = protocol_text(sample(x0=x0, stress=f"{sigma_r / 1e3:g} kPa"),
                         drained_stage("25 %", points=126), solver="rtol: 1e-9")
    st = run_text(text).samples[0].stages[0]
    assert st.status == "completed", st.message
    d = st.data
    r = ref.run_reference(x0, sigma_r, d["eps_a"])
    for key in ("q", "eps_v", "void_ratio"):
        scale = np.max(np.abs(r[key]))
        rel = np.max(np.abs(d[key] - r[key])) / scale
        assert rel < 1e-5, (key, rel)
    # the oracle holds sigma_r too, and the two agree on the state itself
    assert np.allclose(d["Delta"], r["Delta"], rtol=1e-5)
    assert np.allclose(d["u_s"], r["u_s"], rtol=1e-5, atol=1e-5 * r["u_s"].max())
