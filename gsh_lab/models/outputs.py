"""The element's outputs from the generated state functions, for one state or many.

:func:`principal_outputs` forms every scalar output of a principal-axes stage
(:data:`gsh_lab.observables.VARIABLES`: strains, stresses, ``p, q, sigma_s``, void ratio,
device strain, and the level's own: ``T_g``, ``alpha``, ``Delta``, ``u_s``, convexity
margin, ``P_T``, viscous stresses) from the state ``y``, the generated ``state(y)``
(:mod:`gsh_lab.models._rates_generated`: stress, density, ``Delta``, ``u_s^2``, ``alpha``
[, ``P_T``]) and the strain rates ``v``. The same arithmetic serves floats (one state:
:meth:`gsh_lab.models.element.ElementSystem.observe`, the stage's ``until`` events) and
arrays (the output grid: :meth:`~gsh_lab.models.element.ElementSystem.collect_batch`,
vectorised as the drained-triaxial fast path's ``collect_batch``), so both agree to the
last bit; ``tests/test_outputs.py`` checks them against the kernels' ``observe`` and
``stress``.

Compression-positive, SI (the conversion of strains is :func:`gsh_lab.models.element.to_user`'s
``0.0 - x``).
"""

from __future__ import annotations

import math

import numpy as np


def _ops(arrays: bool):
    if arrays:
        return np.sqrt, np.expm1, (lambda a: np.where(a > 0.0, a, 0.0))
    return math.sqrt, math.expm1, (lambda a: a if a > 0.0 else 0.0)


def principal_outputs(system, params, t, y, st, v, arrays: bool = False) -> dict:
    """Every scalar output at the state(s) ``y`` (rows: 6 or 7 floats or arrays), the
    generated ``st = state(y)`` and the tension-positive rates ``v`` (3 floats or arrays):
    the names and order of :func:`gsh_lab.lab.observe`."""
    sqrt, expm1, positive = _ops(arrays)
    k = system.kernel
    s1, s2, s3 = st[0], st[1], st[2]
    x, D, us2, alpha = st[3], st[4], st[5], st[6]
    v1, v2, v3 = v[0], v[1], v[2]
    tv = (v1 + v2 + v3) / 3.0
    r = 1.0 - x
    if len(st) > 7:  # dense flow: the viscous stress -eta1 T_g (zeta1/eta1 v_ll + v*_i)
        eta1T = k.eta10 * r ** (-k.k_eta) * y[6]
        vll = v1 + v2 + v3
        if getattr(k, "viscous", False):
            s1 = s1 - eta1T * (k.z * vll + (v1 - tv))
            s2 = s2 - eta1T * (k.z * vll + (v2 - tv))
            s3 = s3 - eta1T * (k.z * vll + (v3 - tv))
    e1, e2, e3 = 0.0 - y[0], 0.0 - y[1], 0.0 - y[2]
    p = (s1 + s2 + s3) / 3.0
    sr = 0.5 * (s1 + s2)
    q = s3 - sr
    er = 0.5 * (e1 + e2)
    d = system.drives[2]
    if d.kind == "spring":
        device = d.strain0 + d.rate * (t - system.t_start)
    else:
        device = e3 if not arrays else e3.copy()
    out = {
        "time": t,
        "eps_xx": e1, "eps_yy": e2, "eps_zz": e3,
        "eps_a": e3, "eps_r": er, "eps_v": e1 + e2 + e3, "eps_q": 2.0 / 3.0 * (e3 - er),
        "eps_a_engineering": -expm1(-e3),
        "sigma_xx": s1, "sigma_yy": s2, "sigma_zz": s3, "sigma_a": s3, "sigma_r": sr,
        "p": p, "q": q,
        "sigma_s": sqrt((s1 - p) ** 2 + (s2 - p) ** 2 + (s3 - p) ** 2),
        "stress_ratio": q / p,
        "q_over_sigma_r": q / sr,
        "void_ratio": params.void_ratio(x),
        "eps_device": device,
    }
    vs = sqrt((v1 - tv) ** 2 + (v2 - tv) ** 2 + (v3 - tv) ** 2)
    if len(y) == 6:  # hypoplastic: T_c = f |v_s|, in units of f0
        T_g = r**k.k_f * vs
    else:
        T_g = positive(y[6])  # the integrator may leave it a few atol below 0
    u_s = sqrt(us2)
    out.update({"T_g": T_g, "alpha": alpha, "density_ratio": x, "Delta": D, "u_s": u_s,
                "convexity_margin": 1.0 - u_s / (D * k.convexity)})
    if len(st) > 7:
        out["P_T"] = st[7]
        out["viscous_shear_stress"] = eta1T * vs
        out["viscous_pressure"] = -k.z * eta1T * vll
    if arrays:  # every output its own array (aliases would be written twice the same)
        n = len(np.atleast_1d(x))
        out = {name: _own_array(val, n) for name, val in out.items()}
    return out


def _own_array(val, n: int) -> np.ndarray:
    """``val`` as a new float array of shape ``(n,)`` (a copy; a scalar repeated): what
    ``np.array(np.broadcast_to(val, (n,)), dtype=float)`` gives, without its cost (about
    5 us a call, some 30 calls a stage) where ``val`` already has that shape."""
    a = np.asarray(val, dtype=float)
    if a.shape == (n,):
        return a.copy() if a is val else a
    return np.array(np.broadcast_to(a, (n,)), dtype=float)


def tensor_outputs(system, params, t, y, st, v, arrays: bool = False) -> dict:
    """Every scalar output of the tensor element (:meth:`gsh_lab.models.tensor.
    TensorElementSystem.observe`'s names and order) at the state(s) ``y`` (12 or 13 rows),
    the generated ``st = state(y)`` (``sigma_1..6, x, Delta, u_s^2, alpha``) and the rates
    ``v`` (6, Voigt, tension-positive)."""
    from gsh_lab.models.tensor import _DIAG, MULT

    sqrt, expm1, positive = _ops(arrays)
    atan2, degrees = (np.arctan2, np.degrees) if arrays else (math.atan2, math.degrees)
    k = system.kernel
    s = st[:6]
    x, D, us2, alpha = st[6], st[7], st[8], st[9]
    e = [0.0 - y[a] for a in range(6)]
    s1, s2, s3 = s[0], s[1], s[2]
    e1, e2, e3 = e[0], e[1], e[2]
    p = (s1 + s2 + s3) / 3.0
    sr, er = 0.5 * (s1 + s2), 0.5 * (e1 + e2)
    q = s3 - sr
    sigma_s = sqrt(sum(MULT[a] * (s[a] - p * _DIAG[a]) ** 2 for a in range(6)))
    out = {
        "time": t,
        "eps_xx": e1, "eps_yy": e2, "eps_zz": e3,
        "eps_a": e3, "eps_r": er, "eps_v": e1 + e2 + e3, "eps_q": 2.0 / 3.0 * (e3 - er),
        "eps_a_engineering": -expm1(-e3),
        "eps_xy": e[5], "gamma_xy": 2.0 * e[5],
        "sigma_xx": s1, "sigma_yy": s2, "sigma_zz": s3, "sigma_a": s3, "sigma_r": sr,
        "sigma_xy": s[5], "tau_over_sigma_n": s[5] / s2,
        "principal_stress_angle": 0.5 * degrees(atan2(2.0 * s[5], s2 - s1)),
        "p": p, "q": q, "sigma_s": sigma_s, "stress_ratio": q / p, "q_over_sigma_r": q / sr,
        "void_ratio": params.void_ratio(x),
    }
    if k.relaxational:
        T_g = positive(y[12])
    else:
        t3 = (v[0] + v[1] + v[2]) / 3.0
        vs = sqrt(sum(MULT[a] * (v[a] - t3 * _DIAG[a]) ** 2 for a in range(6)))
        T_g = (1.0 - x) ** k.base.k_f * vs
    u_s = sqrt(us2)
    out.update({"T_g": T_g, "alpha": alpha, "density_ratio": x, "Delta": D, "u_s": u_s,
                "convexity_margin": 1.0 - u_s / (D * k.base.convexity)})
    if arrays:
        n = len(np.atleast_1d(x))
        out = {name: _own_array(val, n) for name, val in out.items()}
    return out


# -------------------------------------------------- the elements' batch evaluations, shared


def cached_batch(system, t, Y):
    """``(out, tk)``: the element's last :meth:`batch_at` result if it was for the same
    states ``Y`` and times (``out`` None otherwise), and the times as an array ``tk`` (n,)
    to store with a new result (:func:`store_batch`). The times belong in the key: a held
    stress's goal may depend on them (the drift correction's pull to a ramped target)."""
    tk = np.array(np.broadcast_to(np.asarray(t, dtype=float), (Y.shape[1],)))
    cache = getattr(system, "_batch_cache", None)
    if cache is not None and (cache[0] is Y or (cache[0].shape == Y.shape
                                                and np.array_equal(cache[0], Y))) \
            and np.array_equal(cache[2], tk):
        return cache[1], tk
    return None, tk


def store_batch(system, Y, out: dict, tk) -> dict:
    """Keep ``out`` as the element's batch result for ``Y`` at the times ``tk``."""
    system._batch_cache = (np.array(Y, dtype=float), out, tk)
    return out


def fill_one_by_one(system, out: dict, t, Y) -> None:
    """Where the vectorised solve did not decide (``out["ok"]`` False), the element's own
    :meth:`at` per state; their indices listed in ``out["scalar"]``."""
    for i in np.flatnonzero(~out["ok"]):
        _st, v_i, _ok, det_i, sig_i = system.at(float(t[i]), Y[:, i])
        out["v"][:, i] = [float(a.real) for a in v_i]
        out["det"][i] = float(np.real(det_i))
        out["sigma"][:, i] = sig_i
        out.setdefault("scalar", []).append(i)
