"""The memory-effect scene (protocols/memory_effect.yaml): compaction at held pressure under a
strong ambient temperature on the dense-flow level, and the paper's hidden variable Delta
(Sec. "Compaction", [gc5] and "History Dependence versus Hidden Variables").

At held pressure, with the shear and viscous terms absent,
``P = (1 - alpha) B(rho) Delta^1.5 + g_p(rho) T_g^2`` [gc5]; while ``T_g`` jumps to a new ``T_a``
(nanoseconds) the density moves only elastically, ``dDelta = (1 - alpha) d ln rho`` [2c-7]
(``lambda1 T_g Delta`` relaxes a negligible part in that time). These two relations predict the
jump of ``Delta`` and of the density at the switch; the first-order prediction with the density
fixed is the paper's argument ("mainly a change in Delta").
"""

import math
from functools import cache

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from conftest import scaled_error
from gsh_lab.lab import run_scene
from gsh_lab.material.critical import coefficients
from gsh_lab.models.dense_flow import kinetic_pressure_coefficient
from gsh_lab.protocol.parse import load_protocol
from gsh_lab.scene.build import build_scene


@cache
def result():
    return run_scene(build_scene(load_protocol("memory_effect")))


def stage(sample, name):
    s = next(s for s in result().samples if s.plan.spec.name == sample)
    return next(st for st in s.stages if st.spec.name == name)


def held_P_elastic(params, x, T):
    """``(1 - alpha) B`` and ``P_T = g_p T^2`` at density ``x`` (alpha saturated: T >> T_alpha)."""
    c = coefficients(params, x)
    return (1.0 - c.alpha) * c.B, kinetic_pressure_coefficient(x, params.values)[0] * T * T


def settled(d, T_a, rel=1e-6):
    """First output index at which T_g is within ``rel`` of the new T_a."""
    return int(np.argmax(np.abs(d["T_g"] / T_a - 1.0) < rel))


def test_the_rule_picks_dense_flow_for_the_seismic_pressure_of_T_a():
    r = result()
    assert r.ok and r.scene.level.name == "dense_flow"
    assert "P_T = g_p T_a^2" in r.scene.level_reason
    # the relaxational tapping scene stays relaxational: its T_a gives P_T ~ 2e-17 p0
    assert build_scene(load_protocol("compaction_tapping")).level.name == "relaxational"


def test_both_samples_reach_the_same_density_by_different_histories():
    soft, strong = stage("soft", "same_T_a").data, stage("strong", "same_T_a").data
    assert abs(soft["density_ratio"][0] - 0.93) < 1e-6
    assert abs(strong["density_ratio"][0] - 0.93001) < 1e-6  # the margin of its first stage
    assert stage("soft", "tap_strongly").message.startswith("until condition met: eps_v")
    assert stage("strong", "tap_softly").stats.get("nfev", 0) == 0  # ended at once
    # the same density and pressure, different T_g: different Delta (the hidden variable)
    assert soft["T_g"][0] == pytest.approx(5000, rel=1e-6)
    assert strong["T_g"][0] == pytest.approx(13000, rel=1e-6)
    assert soft["Delta"][0] > 1.6 * strong["Delta"][0]


@pytest.mark.parametrize("sample, sign", [("soft", -1.0), ("strong", 1.0)])
def test_the_jump_of_Delta_and_density_when_T_a_changes(sample, sign):
    """(a): T_a raised ('soft' sample) -> Delta drops, the density dips; T_a lowered ('strong')
    -> Delta rises, extra compaction. Closed forms from holding P [gc5] during the T_g step."""
    r = result()
    params, rtol = r.scene.params, r.scene.rtol
    d = stage(sample, "same_T_a").data
    T_a = stage(sample, "same_T_a").spec.T_a
    P = d["p"][0]
    x0, D0 = d["density_ratio"][0], d["Delta"][0]
    i = settled(d, T_a)
    assert 0 < i < len(d["time"]) // 2
    x1, D1 = d["density_ratio"][i], d["Delta"][i]

    # first order, density fixed (the paper's "mainly a change in Delta")
    K0, PT0 = held_P_elastic(params, x0, T_a)
    D_fixed = ((P - PT0) / K0) ** (2.0 / 3.0)
    # consistent: held P along the elastic path Delta = D0 + (1 - alpha) ln(x/x0) [2c-7]

    def Delta_along(x):
        return D0 + (1.0 - coefficients(params, 0.5 * (x + x0)).alpha) * math.log(x / x0)

    def residual(x):
        K, PT = held_P_elastic(params, x, T_a)
        return K * Delta_along(x) ** 1.5 + PT - P

    lo = x0 * math.exp(-0.9 * D0 / (1.0 - coefficients(params, x0).alpha))  # Delta > 0
    x_pred = brentq(residual, lo, x0 + 0.01, xtol=1e-14)
    D_pred = Delta_along(x_pred)

    jump = D1 - D0
    assert sign * jump > 0.1 * D0  # Delta changes by 15-45 % ...
    assert sign * (x1 - x0) > 0 and abs(x1 - x0) < 3e-3  # ... the density by 0.1-0.2 %
    # the consistent closed form: to 1e-4 of the jump, 1e-3 of the density change (relaxation during the ~1e-10 s step and
    # the held-stress residual are far smaller)
    assert scaled_error(D1, D_pred, 0.0, 1e-4 * abs(jump)) < 1
    assert scaled_error(x1, x_pred, 0.0, 1e-3 * abs(x1 - x0)) < 1
    # first order: the density change shifts Delta by (dDelta/drho) (x1 - x0), some 5-10 %
    assert scaled_error(D1, D_fixed, 0.0, 0.15 * abs(jump)) < 1
    # the held pressure itself, with the settled T_g
    K1, PT1 = held_P_elastic(params, x1, d["T_g"][i])
    assert scaled_error(K1 * D1**1.5 + PT1, P, rtol, r.scene.atol * P) < 10
    # then compaction resumes: the density rises monotonically from the settled state on
    assert np.all(np.diff(d["density_ratio"][i:]) > 0)


def test_memory_the_difference_is_all_Delta():
    """(b): the two samples had the same density and different Delta at the switch (the
    previous test); under the same T_a the one tapped strongly last stays ahead (the Delta
    difference became a density lead through the jump). After the T_g step the state is
    one-dimensional: the 'soft' sample passes through the (rho, Delta) the 'strong' one had
    after its jump and then follows it with a constant delay -- the lead persists as a delay
    (a check that nothing but (rho, Delta) carries the history)."""
    soft, strong = stage("soft", "same_T_a").data, stage("strong", "same_T_a").data
    T_a = stage("soft", "same_T_a").spec.T_a
    ts = soft["time"] - soft["time"][0]
    tg = strong["time"] - strong["time"][0]
    i, j = settled(soft, T_a), settled(strong, T_a)
    # at equal stage time the densities differ: the strong-last sample is ahead
    common = np.linspace(max(ts[i], tg[j]), min(ts[-1], tg[-1]), 50)
    ahead = PchipInterpolator(tg[j:], strong["density_ratio"][j:])(common) - PchipInterpolator(
        ts[i:], soft["density_ratio"][i:])(common)
    jump = strong["density_ratio"][j] - soft["density_ratio"][i]
    assert np.all(ahead > 0.0) and jump > 2e-3
    # the soft sample passes through the strong one's post-jump density ...
    x_star = strong["density_ratio"][j]
    t_soft_of_x = PchipInterpolator(soft["density_ratio"][i:], ts[i:])
    t_strong_of_x = PchipInterpolator(strong["density_ratio"][j:], tg[j:])
    Delta_soft_of_x = PchipInterpolator(soft["density_ratio"][i:], soft["Delta"][i:])
    # ... with the Delta the strong one had there (the same state) ...
    assert scaled_error(Delta_soft_of_x(x_star), strong["Delta"][j], 1e-4, 0.0) < 1
    # ... and from there on is the strong sample's history delayed: a constant lag
    xs = np.linspace(x_star, min(soft["density_ratio"][-1], strong["density_ratio"][-1]), 40)
    lag = t_soft_of_x(xs) - t_strong_of_x(xs)
    assert lag.mean() > 0
    assert np.ptp(lag) < 5e-3 * lag.mean()
    assert scaled_error(Delta_soft_of_x(xs), PchipInterpolator(
        strong["density_ratio"][j:], strong["Delta"][j:])(xs), 1e-3, 0.0).max() < 1


def test_after_Delta_relaxed_the_density_is_the_thermodynamic_one():
    """(c, the part this element shows): once Delta has relaxed, P ~ P_T and each sample ends
    at the density held P gives, g_p(rho) T_a^2 = P - (1 - alpha) B Delta^1.5 (the
    kinetic-pressure coefficient against the run). The two end densities are equal by
    construction (same end condition); checked to show the delay closed up."""
    r = result()
    params = r.scene.params
    ends = []
    for sample in ("soft", "strong"):
        d = stage(sample, "same_T_a").data
        T_a = stage(sample, "same_T_a").spec.T_a
        assert d["Delta"][-1] == pytest.approx(1e-4, rel=1e-3)
        assert d["P_T"][-1] > 0.98 * d["p"][-1]

        def residual(x, D=d["Delta"][-1], P=d["p"][-1], T=T_a):
            K, PT = held_P_elastic(params, x, T)
            return K * D**1.5 + PT - P

        x_end = brentq(residual, 0.93, 0.9999, xtol=1e-14)
        assert scaled_error(d["density_ratio"][-1], x_end, 1e-5, 0.0) < 1
        ends.append(d["density_ratio"][-1])
    assert scaled_error(ends[0], ends[1], 1e-5, 0.0) < 1
    start_gap = abs(stage("strong", "same_T_a").data["density_ratio"][0]
                    - stage("soft", "same_T_a").data["density_ratio"][0])
    assert ends[0] - stage("soft", "same_T_a").data["density_ratio"][0] > 1000 * start_gap


def test_without_the_seismic_pressure_there_is_no_hidden_difference():
    """The relaxational level (no P_T), forced: at the same density and pressure both samples
    have the same Delta (P = (1 - alpha) B Delta^1.5 alone fixes it), a change of T_a makes no
    jump, and compaction runs on towards rho_cp (the stage stops at the window's edge)."""
    r = run_scene(build_scene(load_protocol("memory_effect"), level="relaxational"))
    params = r.scene.params
    starts = []
    for s in r.samples:
        d = next(st for st in s.stages if st.spec.name == "same_T_a").data
        K, _ = held_P_elastic(params, d["density_ratio"][0], 0.0)
        D_elastic = (d["p"][0] / K) ** (2.0 / 3.0)
        assert scaled_error(d["Delta"][0], D_elastic, 1e-5, 0.0) < 1
        assert np.all(np.diff(d["density_ratio"]) >= 0)  # no dip: T_a sets only the rate
        starts.append(d["Delta"][0])
    assert scaled_error(starts[0], starts[1], 1e-4, 0.0) < 1
