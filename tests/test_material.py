"""Material core functions against values computed by hand from the formulas,
and against each other (stress = -dw/du, convexity = sign of the Hessian)."""

import math

import numpy as np
import pytest

from gsh_lab.material import elastic, transport
from gsh_lab.material.parameters import load_parameter_set

# Set I at rho/rho_cp = 0.9 (r = 0.1), Delta = 4e-3, u_s = 2e-3, computed by hand:
#   B = 2e9 * (0.285/0.1)^0.15 = 2.340220205e9 Pa, A = B * 3/5
#   P_Delta = sqrt(0.004) (B 0.004 + A 0.002^2/(2*0.004)) = 636436.64 Pa
#   pi_s = 2 A sqrt(0.004) 0.002 = 355220.45 Pa
#   w = sqrt(0.004) (0.4 B 0.004^2 + A 0.002^2) = 1302.4750 J/m^3
B_HAND = 2340220205.1383867
A_HAND = 1404132123.0830321


def test_stiffness_by_hand():
    assert elastic.stiffness_B(0.9, 2e9, 0.615) == pytest.approx(B_HAND, rel=1e-14)
    assert elastic.shear_stiffness_A(B_HAND, 5 / 3) == pytest.approx(A_HAND, rel=1e-14)


def test_elastic_stress_by_hand():
    assert elastic.elastic_pressure(0.004, 0.002, B_HAND, A_HAND) == pytest.approx(
        636436.6424142052, rel=1e-13)
    assert elastic.elastic_shear_stress(0.004, 0.002, A_HAND) == pytest.approx(
        355220.4515800216, rel=1e-13)
    assert elastic.elastic_energy(0.004, 0.002, B_HAND, A_HAND) == pytest.approx(
        1302.4749891267456, rel=1e-13)


def test_transport_by_hand():
    # r = 0.1: alpha = 1.04 * 0.1^0.15, alpha1 = 400 * 0.1, lambda f = 272 * 0.1^0.6
    assert transport.alpha_bar(0.9, 1.04, 0.15) == pytest.approx(0.7362636157595035, rel=1e-14)
    assert transport.alpha1_bar(0.9, 400, 1.0) == pytest.approx(40.0, rel=1e-14)
    assert transport.lambda_f(0.9, 272, 0.6, 0.0, 0.0) == pytest.approx(68.32331093706058,
                                                                        rel=1e-14)
    # a_gamma - a_eta enters lambda f through f = sqrt(eta1/gamma1)
    assert transport.lambda_f(0.9, 272, 0.6, 0.0, 1.0) == pytest.approx(
        68.32331093706058 * 0.1**0.5, rel=1e-14)
    assert transport.h_squared(2.0, 1.0) == 1.5
    assert transport.temperature_saturation(1.0, 1.0) == 0.5


def test_density_window_by_hand():
    assert elastic.rho_lp_ratio(0.615) == pytest.approx(0.82675, rel=1e-15)
    assert elastic.rho_bar_ratio_from_lp(0.82675) == pytest.approx(0.615, rel=1e-14)


def test_angle_of_stability():
    # tan(phi_st) = sqrt(A/B) = sqrt(3/5) for B/A = 5/3
    assert math.degrees(elastic.angle_of_stability(5 / 3)) == pytest.approx(37.76124390703504)


def _energy_of_principal(u, B, A):
    D = -sum(u)
    dev = [ui + D / 3 for ui in u]
    us = math.sqrt(sum(d * d for d in dev))
    return elastic.elastic_energy(D, us, B, A)


def test_stress_is_minus_energy_gradient():
    """pi_ij = -dw/du_ij [2-2]: the closed-form stress [2b-2a] from the energy [2b-2]."""
    u = [-0.0020, -0.0015, -0.0031]  # tension-positive principal elastic strain
    D = -sum(u)
    dev = [ui + D / 3 for ui in u]
    pi = elastic.elastic_stress_principal(D, dev, B_HAND, A_HAND)
    h = 1e-9
    for i in range(3):
        up, um = list(u), list(u)
        up[i] += h
        um[i] -= h
        grad = (_energy_of_principal(up, B_HAND, A_HAND) - _energy_of_principal(um, B_HAND, A_HAND))
        assert -grad / (2 * h) == pytest.approx(pi[i], rel=1e-6)


def test_stress_ratio_relation_2b1():
    D, us = 0.004, 0.0013
    ratio = elastic.elastic_shear_stress(D, us, A_HAND) / elastic.elastic_pressure(
        D, us, B_HAND, A_HAND)
    assert elastic.stress_ratio_from_strain_ratio(D / us, 5 / 3) == pytest.approx(ratio, rel=1e-13)


@pytest.mark.parametrize("side", [-1, 1])
def test_convexity_limit_is_where_the_hessian_changes_sign(side):
    """The energy is convex in (Delta, u_s) exactly for u_s/Delta < sqrt(2B/A) [2b-3]."""
    B, A = B_HAND, A_HAND
    limit = elastic.convexity_limit(B / A)
    D = 0.004
    us = D * limit * (1 + side * 1e-4)
    h = 1e-8
    w = elastic.elastic_energy
    f_dd = (w(D + h, us, B, A) - 2 * w(D, us, B, A) + w(D - h, us, B, A)) / h**2
    f_uu = (w(D, us + h, B, A) - 2 * w(D, us, B, A) + w(D, us - h, B, A)) / h**2
    f_du = (w(D + h, us + h, B, A) - w(D + h, us - h, B, A) - w(D - h, us + h, B, A)
            + w(D - h, us - h, B, A)) / (4 * h**2)
    det = f_dd * f_uu - f_du**2
    assert np.sign(det) == -side
    assert np.sign(elastic.convexity_margin(D, us, B / A)) == -side


def test_critical_state_closed_forms_consistent():
    from gsh_lab.material.critical import critical_state

    ps = load_parameter_set("I")
    cs = critical_state(ps, 0.9)
    # [3b-3cA]: P_Delta/pi_s = (B/2A) Delta_c/u_c + u_c/(4 Delta_c)
    ratio = (5 / 3) / 2 * cs.Delta_c / cs.u_c + cs.u_c / (4 * cs.Delta_c)
    assert cs.P_c / cs.sigma_c == pytest.approx(ratio, rel=1e-13)
    # by hand: u_c = (1 - alpha)/(lambda f), Delta_c = u_c alpha1 / (lambda1 f)
    u_c = (1 - 0.7362636157595035) / 68.32331093706058
    assert cs.u_c == pytest.approx(u_c, rel=1e-13)
    assert cs.Delta_c == pytest.approx(u_c * 40.0 / (68.32331093706058 / 3.8), rel=1e-13)


@pytest.mark.parametrize("name", ["I", "II", "III"])
def test_angle_of_repose_is_below_the_angle_of_stability(name):
    """tan(phi_re) = sigma_c/(sqrt 2 P_c) < tan(phi_st) = sqrt(A/B) at every density: the
    critical state is an elastic (convex) solution."""
    from gsh_lab.material.critical import angle_of_repose, critical_state

    ps = load_parameter_set(name)
    phi_st = math.degrees(elastic.angle_of_stability(ps["B_over_A"]))
    for x in np.linspace(ps.rho_lp_ratio + 1e-3, 0.999, 25):
        phi_re = angle_of_repose(ps, x)
        assert 0 < phi_re < phi_st
        cs = critical_state(ps, x)
        assert math.tan(math.radians(phi_re)) == pytest.approx(
            cs.sigma_c / (math.sqrt(2) * cs.P_c), rel=1e-12)


@pytest.mark.parametrize("name, alpha1", [("I", False), ("II", False), ("III", False),
                                          ("I", True), ("III", True), ("II", True)])
def test_critical_state_reachable_agrees_with_the_root(name, alpha1):
    """The scene builder's end-point check says a critical state with that radial stress
    exists exactly where the root search finds one (which then has that radial stress),
    over stresses from far below to far above the window's range; where the check
    cannot be made (a critical radial stress <= 0), both raise ValueError, which the
    builder reports as a warning."""
    from gsh_lab.material.critical import (
        critical_density_at_radial_stress,
        critical_state,
        critical_state_reachable,
    )

    ps = load_parameter_set(name)
    found = 0
    for sigma_r in np.geomspace(1e2, 1e9, 40):
        try:
            x = critical_density_at_radial_stress(ps, sigma_r, alpha1)
        except ValueError:  # sigma_r_c <= 0 at an end of the window (set II, alpha1 term)
            with pytest.raises(ValueError):
                critical_state_reachable(ps, sigma_r, alpha1)
            continue
        assert critical_state_reachable(ps, sigma_r, alpha1) == (x is not None)
        if x is not None:
            found += 1
            cs = critical_state(ps, x, alpha1)
            assert cs.sigma_r_c == pytest.approx(sigma_r, rel=1e-9)
    if (name, alpha1) == ("II", True):  # sigma_r_c < 0 at rho_cp: never decided
        assert found == 0
    else:
        assert 0 < found < 40  # both answers occur
