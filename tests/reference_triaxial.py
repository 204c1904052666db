"""Independent reference (oracle) for the hypoplastic GSH drained triaxial test.

This file is a deliberately plain second implementation of the hypoplastic
level of Granular Solid Hydrodynamics (Jiang & Liu), written only from the
paper and docs/gsh-element-model.md.  It shares no code with `gsh_lab` and
imports nothing from it; only numpy and scipy are used.

Formulation (different from the package on purpose):
  * scalar invariants (x = rho/rho_cp, Delta, u_s) instead of tensor components;
    valid for monotonic loading from an isotropic state, where u* stays
    coaxial with v* (so alpha1 u*_ij v*_ij = alpha1 u_s v_s);
  * the compression-positive log axial strain eps_a is the independent
    variable (rate independence), i.e. v_3 = -1 per unit eps_a;
  * the drained constraint sigma_1 = sigma_r is imposed by differentiating
    sigma_1(x, Delta, u_s) analytically: d sigma_1/d eps_a = 0 is linear in
    the unknown radial rate w = v_1 (per unit eps_a), solved in closed form at
    every right-hand-side evaluation (index reduction of the DAE).  No Newton
    iterations, no root finder.
Hypoplastic level: h = 1, alpha = alpha_bar, alpha1 = alpha1_bar, T_g = f|v_s|,
no kinetic pressure, no viscous stress, alpha1 u*_ij P_Delta term dropped.
"""
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

# Parameter set I of the paper (+ rho_cp/rho_g from e_min = 0.677).
DEFAULT_PARAMS = {
    "B0": 2e9,                   # Pa
    "a_B": 0.15,                 # exponent of B(rho)
    "B_over_A": 5.0 / 3.0,
    "xb": 0.615,                 # rho_bar / rho_cp
    "alpha0": 1.04, "a_alpha": 0.15,
    "alpha1_0": 400.0, "a_alpha1": 1.0,
    "lambdaf0": 272.0, "a_lambda": 0.6,   # lambda f = lambdaf0 * r**a_lambda
    "lambda_over_lambda1": 3.8,
    "rho_cp_over_rho_g": 1.0 / (1.0 + 0.677),
}

SQ23 = np.sqrt(2.0 / 3.0)
SQ6 = np.sqrt(6.0)


def _params(params):
    p = dict(DEFAULT_PARAMS)
    if params:
        p.update(params)
    return p


def x_lp(params=None):
    """Lower end of the stability window, rho_lp / rho_cp."""
    return (9.0 * _params(params)["xb"] + 11.0) / 20.0


def x0_from_void_ratio(e0, params=None):
    return 1.0 / ((1.0 + e0) * _params(params)["rho_cp_over_rho_g"])


def coefficients(x, params=None):
    """B, A, alpha, alpha1, lambda f, lambda1 f and dB/dx, dalpha/dx at x."""
    p = _params(params)
    r = 1.0 - x
    B = p["B0"] * ((x - p["xb"]) / r) ** p["a_B"]
    dB = B * p["a_B"] * (1.0 / (x - p["xb"]) + 1.0 / r)
    alpha = p["alpha0"] * r ** p["a_alpha"]
    dalpha = -p["a_alpha"] * p["alpha0"] * r ** (p["a_alpha"] - 1.0)
    alpha1 = p["alpha1_0"] * r ** p["a_alpha1"]
    lf = p["lambdaf0"] * r ** p["a_lambda"]
    return dict(B=B, A=B / p["B_over_A"], alpha=alpha, alpha1=alpha1, lf=lf,
                l1f=lf / p["lambda_over_lambda1"], dB=dB, dalpha=dalpha)


def stresses(x, Delta, u_s, params=None):
    """Compression-positive p, q, sigma_1 (radial) from the scalar state."""
    c = coefficients(x, params)
    sd = np.sqrt(Delta)
    P_Delta = sd * (c["B"] * Delta + c["A"] * u_s ** 2 / (2.0 * Delta))
    pi_s = 2.0 * c["A"] * sd * u_s
    p = (1.0 - c["alpha"]) * P_Delta
    q = np.sqrt(1.5) * (1.0 - c["alpha"]) * pi_s      # sigma_s = sqrt(2/3) q
    return p, q, p - q / 3.0


def critical_state(x, params=None):
    """u_c, Delta_c at density x (closed forms [3b-3a, 3b-4a])."""
    c = coefficients(x, params)
    u_c = (1.0 - c["alpha"]) / c["lf"]
    return u_c, u_c * c["alpha1"] / c["l1f"]


def critical_density(sigma_r, params=None):
    """x_c at which the critical state has radial stress sigma_r (closed form + brentq)."""
    def f(x):
        u_c, D_c = critical_state(x, params)
        return stresses(x, D_c, u_c, params)[2] - sigma_r
    lo, hi = x_lp(params) + 1e-12, 1.0 - 1e-12
    if f(lo) * f(hi) > 0:
        raise ValueError(f"no critical state with sigma_1={sigma_r} in (x_lp, 1)")
    return brentq(f, lo, hi, xtol=1e-15)


def initial_Delta(x0, sigma0, params=None):
    """Isotropic consolidated state: (1-alpha) B Delta^1.5 = sigma0."""
    c = coefficients(x0, params)
    return (sigma0 / ((1.0 - c["alpha"]) * c["B"])) ** (2.0 / 3.0)


def _rates(x, Delta, u_s, params):
    """d(x, Delta, u_s)/d eps_a and the radial rate w = v_1 (v_3 = -1)."""
    c = coefficients(x, params)
    k = _params(params)["B_over_A"]
    one_a = 1.0 - c["alpha"]
    sd = np.sqrt(Delta)
    # sigma_1 = (1-alpha) * B * g(Delta, u_s),  g = sqrt(D)(D + u^2/(2kD) - 2u/(k sqrt6))
    g = sd * (Delta + u_s ** 2 / (2.0 * k * Delta) - 2.0 * u_s / (k * SQ6))
    S_x = (-c["dalpha"] * c["B"] + one_a * c["dB"]) * g
    S_D = one_a * c["B"] * (1.5 * sd - 0.25 * u_s ** 2 / (k * Delta * sd)
                            - u_s / (k * SQ6 * sd))
    S_u = one_a * c["B"] * sd * (u_s / (k * Delta) - 2.0 / (k * SQ6))
    c_u = one_a - c["lf"] * u_s                      # du_s/d eps_s
    c_D = c["alpha1"] * u_s - c["l1f"] * Delta       # shear part of dDelta/d eps_s
    # With v_ll = 2w - 1, v_s = sqrt(2/3)(1 + w) (assumes 1 + w > 0):
    #   dx/de = x(1 - 2w),  du/de = c_u v_s,  dD/de = one_a(1 - 2w) + c_D v_s,
    #   0 = S_x dx/de + S_D dD/de + S_u du/de  -> linear in w.
    shear = SQ23 * (S_u * c_u + S_D * c_D)
    w = -(S_x * x + S_D * one_a + shear) / (-2.0 * S_x * x - 2.0 * S_D * one_a + shear)
    if 1.0 + w <= 0.0:
        raise ValueError("radial rate inconsistent with v_s = sqrt(2/3)(1+w) (1+w<=0)")
    v_s = SQ23 * (1.0 + w)
    return np.array([x * (1.0 - 2.0 * w), one_a * (1.0 - 2.0 * w) + c_D * v_s,
                     c_u * v_s]), w


def run_reference(x0, sigma_r, eps_a, params=None, rtol=1e-10, atol=1e-14):
    """x0: initial rho/rho_cp; sigma_r: radial stress [Pa]; eps_a: increasing
    1-D array of axial (log, compression-positive) strains starting at 0.
    Returns dict of numpy arrays on that grid: 'q', 'p', 'eps_v',
    'void_ratio', 'density_ratio', 'Delta', 'u_s', 'sigma_r' (all
    compression-positive; eps_v = ln(rho/rho0), 'sigma_r' is the radial stress
    recomputed from the returned state)."""
    p = _params(params)
    eps_a = np.asarray(eps_a, dtype=float)
    if eps_a[0] != 0.0 or np.any(np.diff(eps_a) <= 0):
        raise ValueError("eps_a must start at 0 and increase strictly")
    xlo = x_lp(p)
    if not (xlo < x0 < 1.0):
        raise ValueError(f"x0={x0} outside validity window ({xlo:.5f}, 1)")
    y0 = np.array([x0, initial_Delta(x0, sigma_r, p), 0.0])
    # Delta is O(1e-4) and u_s starts at 0: scale atol per component.
    atol_v = atol * np.array([1.0, y0[1] / y0[0], y0[1] / y0[0]])

    def rhs(_, y):
        return _rates(y[0], y[1], y[2], p)[0]

    def leave_window(_, y):   # terminal: x leaves (x_lp, 1), Delta <= 0, or convexity
        conv = np.sqrt(2.0 * p["B_over_A"]) * y[1] - y[2]   # u_s/Delta <= sqrt(2B/A)
        return min(y[0] - xlo, 1.0 - y[0], y[1], conv)
    leave_window.terminal = True

    sol = solve_ivp(rhs, (0.0, eps_a[-1]), y0, method="DOP853", t_eval=eps_a,
                    rtol=rtol, atol=atol_v, events=leave_window)
    if sol.status != 0 or sol.y.shape[1] != eps_a.size:
        e_stop = sol.t_events[0][0] if sol.t_events[0].size else np.nan
        raise ValueError(f"integration stopped at eps_a={e_stop:.4g}: "
                         f"{sol.message} (left x_lp<x<1 / Delta>0 / convexity?)")
    x, Delta, u_s = sol.y
    pp, q, s1 = stresses(x, Delta, u_s, p)
    return {"q": q, "p": pp, "eps_v": np.log(x / x0),
            "void_ratio": 1.0 / (x * p["rho_cp_over_rho_g"]) - 1.0,
            "density_ratio": x, "Delta": Delta, "u_s": u_s, "sigma_r": s1}


# ---------------------------------------------------------------- self-checks
def check_constraint(x0=0.95, sigma_r=500e3, eps_end=0.25, n=101, params=None):
    """Max relative deviation of the recomputed sigma_1 from sigma_r."""
    out = run_reference(x0, sigma_r, np.linspace(0.0, eps_end, n), params)
    return float(np.max(np.abs(out["sigma_r"] / sigma_r - 1.0)))


def check_critical_state(x0=0.95, sigma_r=500e3, eps_end=1.5, params=None):
    """Relative distance of (u_s, Delta) from (u_c, Delta_c) at the final density,
    the final dilatancy d eps_v / d eps_a and x_final - x_c(sigma_r)."""
    out = run_reference(x0, sigma_r, np.linspace(0.0, eps_end, 301), params)
    u_c, D_c = critical_state(out["density_ratio"][-1], params)
    _, w = _rates(out["density_ratio"][-1], out["Delta"][-1], out["u_s"][-1],
                  _params(params))
    return {"u_s/u_c-1": out["u_s"][-1] / u_c - 1.0,
            "Delta/Delta_c-1": out["Delta"][-1] / D_c - 1.0,
            "deps_v/deps_a": 1.0 - 2.0 * w,
            "x_final-x_c": out["density_ratio"][-1] - critical_density(sigma_r, params)}


if __name__ == "__main__":
    sigma_r = 500e3
    grid = np.linspace(0.0, 0.25, 101)
    for label, x0 in (("dense", 0.95), ("loose", 0.86)):
        out = run_reference(x0, sigma_r, grid)
        print(f"\n{label}: x0 = {x0}, e0 = {out['void_ratio'][0]:.4f}, "
              f"sigma_r = {sigma_r:.0f} Pa")
        print(f"{'eps_a':>7} {'q/sigma_r':>10} {'eps_v':>10} {'e':>8}")
        for i in range(0, grid.size, 10):
            print(f"{grid[i]:7.3f} {out['q'][i] / sigma_r:10.4f} "
                  f"{out['eps_v'][i]:10.5f} {out['void_ratio'][i]:8.4f}")
        ipk = int(np.argmax(out["q"]))
        print(f"max q/sigma_r = {out['q'][ipk] / sigma_r:.4f} at eps_a = {grid[ipk]:.4f}; "
              f"max eps_v = {out['eps_v'].max():.5f}")
    xc = critical_density(sigma_r)
    u_c, D_c = critical_state(xc)
    print(f"\ncritical state at sigma_r: x_c = {xc:.6f}, e_c = "
          f"{1.0 / (xc * DEFAULT_PARAMS['rho_cp_over_rho_g']) - 1.0:.4f}, "
          f"q_c/sigma_r = {stresses(xc, D_c, u_c)[1] / sigma_r:.4f}")
    for x0 in (0.95, 0.86):
        print(f"\nx0={x0}: constraint max rel err = {check_constraint(x0):.2e}")
        for eps_end in (1.0, 2.0):
            res = check_critical_state(x0, eps_end=eps_end)
            print(f"  eps_a={eps_end}: " + ", ".join(f"{k} = {v:.2e}" for k, v in res.items()))
