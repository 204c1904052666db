"""Elastic waves at a state: sound speeds and their damping (the paper's Sec. "Velocity
and Damping of Elastic Waves", [ew1]-[ew4]).

Everything here is local: a uniform element has at every output point all a wave
needs (elastic strain, density, ``alpha``, ``T_g``).

Stiffness and speeds [ew1]
--------------------------
``K_imkl = d^2 w/du_im du_kl`` of the elastic energy [2b-2],
``w = Delta^k (2/5 B Delta^2 + A u_s^2)`` (``k = 1/2`` in the paper; the exponent is
the argument ``delta_exponent`` so that ``k = 0``, linear elasticity, can be compared),
generated symbolically by ``tools/generate_wave_stiffness.py``
(:mod:`gsh_lab.material._waves_generated`). ``K`` is in Pa (the unit of ``B`` and
``A``). A plane wave along the unit vector ``q`` has the speeds ``c`` of the
eigenvalues ``rho c^2`` of the acoustic tensor ``Gamma_ij = K_imnj q_m q_n`` [after ew1],
``rho`` the mass density in kg/m^3, so ``c`` is in m/s. Along a principal axis of the
elastic strain ``Gamma`` is diagonal: one P wave (polarised along ``q``) and two S
waves (polarised along the other two axes),

    rho c_p^2 = K_aaaa,    rho c_s^2 = K_abab   (a the propagation, b the polarisation).

With [2b-2] ``K_abab = A Delta^k`` for every pair of principal axes: the S speeds
along the principal axes are all ``sqrt(A Delta^k/rho)``, independent of the
polarisation and of ``u*``; the stress-induced anisotropy [2b-2] shows in the P speeds
(``K_aaaa`` contains ``-2 k A Delta^(k-1) u*_a``) and in waves off the principal axes.
Like the paper, ``K`` is taken at fixed density and without the initial-stress terms of
a pre-stressed medium (both of relative order ``Delta``, about 1e-3).

Mass density: ``rho = rho_g/(1 + e) = rho_g (rho_cp/rho_g)(rho/rho_cp)`` with the set's
``grain_density`` ``rho_g`` (a project choice per set, see ``parameter_sets/``).

Softening and damping [ew2]-[ew4]
---------------------------------
The total stress is ``(1 - alpha) pi_ij`` and the elastic strain grows at
``(1 - alpha) v_ij`` [2c-7, 2c-8], so the actual speed is ``c = (1 - alpha) c_qs``, with
``c_qs`` the quasi-elastic one above. The relaxation ``-lambda T_g u*_ij`` makes the
telegraph equation [ew4] ``(d_t^2 + lambda T_g d_t) u = c^2 d_x^2 u``:
``c^2 q^2 = omega^2 + i omega lambda T_g``. Below the crossover frequency
``omega_0 = lambda T_g`` a perturbation diffuses; above it, it propagates and decays
over the length ``2 c/(lambda T_g)``. That holds for the S waves (a traceless strain,
``u*_ij v*_ij`` = 0 along principal axes, so the ``alpha1`` term of [2c-7] plays no
part). A P wave also compresses, and ``Delta`` relaxes at ``lambda1 T_g`` [2c-7]; to
first order in ``lambda T_g/omega`` its damping rate is the stiffness-weighted mean

    Gamma_p,a = lambda T_g + (lambda1 - lambda) T_g (sum_b K_aabb)/(3 K_aaaa)

(``lambda T_g`` for the deviatoric and ``lambda1 T_g`` for the volumetric part of the
wave's strain ``q (x) q``), and its decay length ``2 c_p/Gamma_p``. For P waves the
``alpha1 u*_ij v*_ij`` coupling of [2c-7] (a dilatancy term, of relative size
``alpha1 u_s/(1 - alpha)``) is neglected, as the paper neglects it for its shear waves.

``lambda T_g`` [1/s]: on the hypoplastic level ``T_g = f |v_s|`` and
``lambda T_g = (lambda0 f0) r^a_lambda (T_g/f0)``; on the levels with ``T_g`` as a state
``lambda = (lambda0 f0)/f0 r^a_lambda`` [DD]. With ``T_g = 0`` (no shear rate on the
hypoplastic level, a sample at rest) ``omega_0 = 0`` and the decay lengths are infinite.

Wave outputs
------------
:data:`WAVE_VARIABLES` (registered in :mod:`gsh_lab.observables`): for the triaxial axes
``a`` (axial, ``zz``) and ``r`` (radial, ``xx``), ``c_p_a``, ``c_p_r`` (P waves along
``a``, ``r``), ``c_s_ar`` (along ``a``, polarised along ``r``; equal to ``c_s_ra``, along
``r`` polarised along ``a``, by the symmetry of ``K``), ``c_s_rr`` (along ``xx``,
polarised along ``yy``), their ``_softened`` versions ``(1 - alpha) c``, ``omega_0``,
the four decay lengths and the mass density. :func:`wave_outputs` computes them from
the output arrays of a stage, vectorised over the output points.
"""

from __future__ import annotations

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.material._waves_generated import stiffness_voigt
from gsh_lab.material.elastic import shear_stiffness_A, stiffness_B
from gsh_lab.observables import WAVE_VARIABLES  # noqa: F401  (the outputs' names and units)

#: the exponent k of Delta in the energy [2b-2]: w = Delta^k (2/5 B Delta^2 + A u_s^2)
PAPER_DELTA_EXPONENT = 0.5
#: Voigt order of the symmetric index pairs
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
_VOIGT_INDEX = np.array([[0, 5, 4], [5, 1, 3], [4, 3, 2]])
#: name of the output group a protocol requests with ``outputs: [waves]``
OUTPUT_GROUP = "waves"

# ---------------------------------------------------------------------------- stiffness


def stiffness_tensor(u, B, A, delta_exponent=PAPER_DELTA_EXPONENT) -> np.ndarray:
    """``K_imkl = d^2 w/du_im du_kl`` of [2b-2] (``w = Delta^k (2/5 B Delta^2 + A u_s^2)``).

    Parameters
    ----------
    u : array (..., 3, 3)
        symmetric elastic strain, tension-positive (the paper's ``u_ij``; ``Delta = -u_ll``)
    B, A : float or array (...)
        stiffnesses [Pa] of [2b-4]
    delta_exponent : the exponent ``k`` of ``Delta`` (the paper's 1/2; 0 is linear elasticity)

    Returns
    -------
    array (..., 3, 3, 3, 3) in Pa.
    """
    C = stiffness_voigt_matrix(u, B, A, delta_exponent)
    return C[..., _VOIGT_INDEX[:, :, None, None], _VOIGT_INDEX[None, None, :, :]]


def stiffness_voigt_matrix(u, B, A, delta_exponent=PAPER_DELTA_EXPONENT) -> np.ndarray:
    """The 6 x 6 Voigt matrix ``C_IJ = K_ijkl`` (order 11, 22, 33, 23, 13, 12; no factors
    of 2), shape (..., 6, 6), of :func:`stiffness_tensor`."""
    u = np.asarray(u, dtype=float)
    comps = [u[..., i, j] for i, j in VOIGT]
    with np.errstate(invalid="ignore", divide="ignore"):
        upper = stiffness_voigt(*comps, B, A, delta_exponent)
    shape = np.broadcast_shapes(u.shape[:-2], np.shape(B), np.shape(A))
    C = np.empty(shape + (6, 6))
    n = 0
    for i in range(6):
        for j in range(i, 6):
            C[..., i, j] = C[..., j, i] = upper[n]
            n += 1
    return C


def acoustic_tensor(K, q) -> np.ndarray:
    """``Gamma_ij = K_imnj q_m q_n / q^2`` [after ew1] for the wave vector ``q`` (3,)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q)
    return np.einsum("...imnj,m,n->...ij", K, q, q)


def speeds_along(K, rho, q):
    """Wave speeds along ``q`` for the stiffness ``K`` (..., 3, 3, 3, 3) [Pa] and mass
    density ``rho`` [kg/m^3]: ``(c, polarisations)``, the speeds (..., 3) [m/s] in
    ascending order and the unit polarisation vectors as columns (..., 3, 3); NaN where
    an eigenvalue is not positive (the energy is not convex there [2b-3])."""
    lam, vec = np.linalg.eigh(acoustic_tensor(K, q))
    with np.errstate(invalid="ignore"):
        c = np.sqrt(np.where(lam > 0.0, lam, np.nan) / np.asarray(rho, dtype=float)[..., None])
    return c, vec


# ---------------------------------------------------------------------------- closed forms


def isotropic_speeds(Delta, rho, B, A, delta_exponent=PAPER_DELTA_EXPONENT):
    """``(c_s, c_p)`` [m/s] of an isotropic state ``u_ij = -Delta/3 delta_ij`` (closed form).

    From [2b-2] with ``k = 1/2``: ``K_ijkl = lambda_L delta_ij delta_kl + mu (delta_ik
    delta_jl + delta_il delta_jk)`` with ``mu = A sqrt(Delta)`` and ``lambda_L = (3/2 B -
    2/3 A) sqrt(Delta)``, so ``c_s = sqrt(A sqrt(Delta)/rho)`` and
    ``c_p = sqrt((3/2 B + 4/3 A) sqrt(Delta)/rho)``. For a general exponent ``k``:
    ``rho c_s^2 = A Delta^k`` and ``rho c_p^2 = (2/5 (k + 2)(k + 1) B + 4/3 A) Delta^k``.
    """
    k = delta_exponent
    c_s2 = A * Delta**k / rho
    c_p2 = (0.4 * (k + 2.0) * (k + 1.0) * B + 4.0 / 3.0 * A) * Delta**k / rho
    return np.sqrt(c_s2), np.sqrt(c_p2)


def pressure_exponent_at_fixed_density(delta_exponent=PAPER_DELTA_EXPONENT) -> float:
    """``d ln c_s / d ln P`` at fixed density on an isotropic state.

    ``rho c_s^2 = A Delta^k`` and ``P = (1 - alpha) (2/5)(k + 2) B Delta^(k + 1)`` (the
    isotropic elastic pressure [2b-2b] softened by ``1 - alpha`` [2c-2]); at fixed density
    ``A, B, alpha, rho`` are fixed, so ``c_s ~ Delta^(k/2) ~ P^(k/(2(k + 1)))``: 1/6 for
    the paper's ``k = 1/2`` (``G = rho c_s^2 ~ P^(1/3)``, the Hertzian exponent), 0 for
    linear elasticity. The same holds for ``c_p`` and for the softened speeds.
    """
    k = delta_exponent
    return k / (2.0 * (k + 1.0))


def hardin_richart_G(void_ratio, p):
    """Hardin & Richart's empirical small-strain shear modulus of round-grained sand,
    ``G_max = 6900 (2.17 - e)^2/(1 + e) (p/kPa)^0.5`` kPa; ``p`` and the result in Pa."""
    e = np.asarray(void_ratio, dtype=float)
    return 6900e3 * (2.17 - e) ** 2 / (1.0 + e) * np.sqrt(np.asarray(p, dtype=float) / 1e3)


def hardin_richart_speed(void_ratio, p, grain_density):
    """The S-wave speed ``sqrt(G_max/rho)`` [m/s] of :func:`hardin_richart_G`, with the dry
    mass density ``rho = rho_g/(1 + e)`` [kg/m^3]."""
    e = np.asarray(void_ratio, dtype=float)
    return np.sqrt(hardin_richart_G(e, p) * (1.0 + e) / grain_density)


# ---------------------------------------------------------------------------- at a state


def mass_density(params, x):
    """``rho = rho_g (rho_cp/rho_g) x`` [kg/m^3] for ``x = rho/rho_cp``; InputError if the
    set has no ``grain_density``."""
    rho_g = params.get("grain_density")
    if rho_g is None:
        raise InputError(_MISSING.format(params.name), path="material.parameter_set")
    return rho_g * params["rho_cp_over_rho_g"] * np.asarray(x, dtype=float)


_MISSING = ("wave outputs need the grain density (parameter 'grain_density', e.g. "
            "2650 kg/m^3), which parameter set '{}' lacks: add it to the set or --set "
            "grain_density=2650kg/m^3")


def relaxation_rate(params, x, T_g, T_g_is_state: bool):
    """``lambda T_g`` [1/s] [DD] at density ratios ``x`` for the ``T_g`` outputs of a level.

    ``T_g_is_state``: the level integrates ``T_g`` (relaxational, dense flow), where
    ``lambda = (lambda0 f0)/f0 r^a_lambda``; otherwise (hypoplastic) ``T_g = f |v_s|`` is
    reported in units of ``f0`` and ``lambda T_g = (lambda0 f0) r^a_lambda T_g``.
    """
    r = 1.0 - np.asarray(x, dtype=float)
    lam_f0 = params["lambda0_sqrt_eta10_over_gamma10"] * r ** params["a_lambda"]
    if T_g_is_state:
        lam_f0 = lam_f0 / params["f0"]
    return lam_f0 * np.asarray(T_g, dtype=float)


def principal_stiffness(u_principal, B, A, delta_exponent=PAPER_DELTA_EXPONENT):
    """``(K_aaaa (..., 3), K_aabb (..., 3, 3), K_abab (..., 3, 3))`` for principal elastic
    strains ``u_principal`` (..., 3) (tension-positive); ``K_abab`` has zeros on its
    diagonal. In principal axes ``K`` has no other non-zero components."""
    u = np.asarray(u_principal, dtype=float)
    zero = np.zeros_like(u[..., 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        C = stiffness_voigt(u[..., 0], u[..., 1], u[..., 2], zero, zero, zero, B, A,
                            delta_exponent)
    (C11, C12, C13, _, _, _, C22, C23, _, _, _, C33, _, _, _, C44, _, _, C55, _, C66) = C
    aabb = np.stack([np.stack(np.broadcast_arrays(C11, C12, C13), -1),
                     np.stack(np.broadcast_arrays(C12, C22, C23), -1),
                     np.stack(np.broadcast_arrays(C13, C23, C33), -1)], -2)
    aaaa = np.stack(np.broadcast_arrays(C11, C22, C33), -1)
    z = np.zeros_like(np.broadcast_to(C44, aaaa.shape[:-1]), dtype=float)
    abab = np.stack([np.stack(np.broadcast_arrays(z, C66, C55), -1),
                     np.stack(np.broadcast_arrays(C66, z, C44), -1),
                     np.stack(np.broadcast_arrays(C55, C44, z), -1)], -2)
    return aaaa, aabb, abab


def wave_outputs(params, u_principal, x, alpha, T_g, T_g_is_state: bool,
                 delta_exponent=PAPER_DELTA_EXPONENT) -> dict[str, np.ndarray]:
    """The :data:`WAVE_VARIABLES` at states given by arrays over output points.

    Parameters
    ----------
    params : the scene's :class:`~gsh_lab.material.parameters.ParameterSet`
    u_principal : (n, 3) principal elastic strain ``u_xx, u_yy, u_zz``, tension-positive
    x : (n,) density ratio ``rho/rho_cp``
    alpha : (n,) softening coefficient (the level's ``alpha`` output)
    T_g : (n,) granular temperature (the level's ``T_g`` output)
    T_g_is_state : see :func:`relaxation_rate`
    delta_exponent : the exponent ``k`` of [2b-2] (1/2)

    Returns
    -------
    ``{name: (n,) array}`` in SI units (m/s, 1/s, m, kg/m^3).
    """
    p = params.values
    x = np.asarray(x, dtype=float)
    B = stiffness_B(x, p["B0"], p["rho_bar_over_rho_cp"], p["B_exponent"])
    A = shear_stiffness_A(B, p["B_over_A"])
    rho = mass_density(params, x)
    aaaa, aabb, abab = principal_stiffness(u_principal, B, A, delta_exponent)
    with np.errstate(invalid="ignore", divide="ignore"):
        def speed(K):
            return np.sqrt(np.where(K > 0.0, K, np.nan) / rho)

        c = {"c_p_a": speed(aaaa[..., 2]), "c_p_r": speed(aaaa[..., 0]),
             "c_s_ar": speed(abab[..., 0, 2]), "c_s_rr": speed(abab[..., 0, 1]),
             "c_s_yx": speed(abab[..., 1, 0])}
        soft = 1.0 - np.asarray(alpha, dtype=float)
        out = {"mass_density": rho, **c}
        out.update({f"{k}_softened": soft * v for k, v in c.items()})
        lamT = relaxation_rate(params, x, T_g, T_g_is_state)
        ratio = 1.0 / p["lambda_over_lambda1"] - 1.0  # (lambda1 - lambda)/lambda
        gamma_p = {a: lamT * (1.0 + ratio * aabb[..., i, :].sum(-1) / (3.0 * aaaa[..., i]))
                   for a, i in (("a", 2), ("r", 0))}
        out["omega_0"] = lamT

        def decay(speed_, rate):
            return np.where(rate > 0.0, 2.0 * speed_ / np.where(rate > 0.0, rate, 1.0), np.inf)

        out["decay_length_p_a"] = decay(out["c_p_a_softened"], gamma_p["a"])
        out["decay_length_p_r"] = decay(out["c_p_r_softened"], gamma_p["r"])
        out["decay_length_s_ar"] = decay(out["c_s_ar_softened"], lamT)
        out["decay_length_s_rr"] = decay(out["c_s_rr_softened"], lamT)
        out["decay_length_s_yx"] = decay(out["c_s_yx_softened"], lamT)
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}


def _decay(speed_, rate):
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(rate > 0.0, 2.0 * speed_ / np.where(rate > 0.0, rate, 1.0), np.inf)


def lab_axis_modes(K, rho, axis: int):
    """The three plane waves along the lab axis ``axis`` (0, 1, 2: x, y, z) for the
    stiffness ``K`` (n, 3, 3, 3, 3) [Pa] and mass density ``rho`` (n,) [kg/m^3]:
    ``(c, pol)``, the speeds (n, 3) [m/s] of the eigenvalues ``rho c^2`` of
    ``Gamma_ij = K_i a a j`` [after ew1] and their unit polarisations (n, 3, 3) as columns;
    NaN where an eigenvalue is not positive."""
    return speeds_along(K, rho, np.eye(3)[axis])


def _mode(c, pol, along: int, exclude=None):
    """The speed (n,) of the mode whose polarisation lies nearest the lab axis ``along``
    (among the modes not in ``exclude`` (n,) index array), and its index (n,)."""
    weight = np.abs(pol[:, along, :])  # (n, 3): |component along the axis| of each mode
    if exclude is not None:
        weight = weight.copy()
        weight[np.arange(len(weight)), exclude] = -1.0
    k = np.argmax(weight, axis=-1)
    return c[np.arange(len(k)), k], k


def tensor_wave_outputs(params, u, x, alpha, T_g, T_g_is_state: bool,
                        delta_exponent=PAPER_DELTA_EXPONENT) -> dict[str, np.ndarray]:
    """:data:`WAVE_VARIABLES` at states whose principal axes are not the lab's (the
    full-tensor element: simple shear rotates them), along the fixed lab axes.

    ``u`` (n, 3, 3): the elastic strain, tension-positive, in the lab axes x, y, z (the
    triaxial names' ``a`` = z, ``r`` = x). Along a lab axis that is not principal the
    acoustic tensor ``Gamma_ij = K_i a a j`` is not diagonal: its three eigenvalues give a
    quasi-P wave (the mode polarised nearest the propagation) and two quasi-S waves, named
    by the lab axis nearest their polarisation (``c_s_ar``: along z, polarised nearest x;
    ``c_s_rr``: along x, nearest y; ``c_s_yx``: along y, nearest x -- the bender reading of
    a simple-shear device). The P damping rate takes the stiffness weights of
    :func:`wave_outputs` in lab components, ``K_aall/(3 K_aaaa)``. Where x, y, z are
    principal axes every output equals :func:`wave_outputs`' (tested).
    """
    p = params.values
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    B = stiffness_B(x, p["B0"], p["rho_bar_over_rho_cp"], p["B_exponent"])
    A = shear_stiffness_A(B, p["B_over_A"])
    rho = np.asarray(mass_density(params, x), dtype=float) * np.ones(len(u))
    K = stiffness_tensor(u, B, A, delta_exponent)
    modes = {axis: lab_axis_modes(K, rho, axis) for axis in range(3)}
    c = {}
    c["c_p_a"], p_z = _mode(*modes[2], along=2)
    c["c_s_ar"], _ = _mode(*modes[2], along=0, exclude=p_z)
    c["c_p_r"], p_x = _mode(*modes[0], along=0)
    c["c_s_rr"], _ = _mode(*modes[0], along=1, exclude=p_x)
    _, p_y = _mode(*modes[1], along=1)
    c["c_s_yx"], _ = _mode(*modes[1], along=0, exclude=p_y)
    soft = 1.0 - np.asarray(alpha, dtype=float)
    out = {"mass_density": rho, **c}
    out.update({f"{k}_softened": soft * v for k, v in c.items()})
    lamT = relaxation_rate(params, x, T_g, T_g_is_state)
    ratio = 1.0 / p["lambda_over_lambda1"] - 1.0  # (lambda1 - lambda)/lambda
    with np.errstate(invalid="ignore", divide="ignore"):
        gamma_p = {a: lamT * (1.0 + ratio * np.einsum("nbb->n", K[:, i, i])
                              / (3.0 * K[:, i, i, i, i]))
                   for a, i in (("a", 2), ("r", 0))}
    out["omega_0"] = lamT
    out["decay_length_p_a"] = _decay(out["c_p_a_softened"], gamma_p["a"])
    out["decay_length_p_r"] = _decay(out["c_p_r_softened"], gamma_p["r"])
    for name in ("s_ar", "s_rr", "s_yx"):
        out[f"decay_length_{name}"] = _decay(out[f"c_{name}_softened"], lamT)
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}


def stage_wave_outputs(data: dict, params, level) -> dict[str, np.ndarray]:
    """:func:`wave_outputs` from a stage's output arrays ``data`` (as collected by
    :mod:`gsh_lab.lab`: the compression-positive ``elastic_strain`` (n, 3, 3),
    ``density_ratio``, ``alpha``, ``T_g``) on the model level ``level``."""
    u = -np.asarray(data["elastic_strain"], dtype=float)
    off = u - np.einsum("nii->ni", u)[:, :, None] * np.eye(3)
    if np.any(off != 0.0):  # principal axes other than x, y, z (the full-tensor element)
        return tensor_wave_outputs(params, u, data["density_ratio"], data["alpha"],
                                   data["T_g"], "T_g" in level.state_names)
    return wave_outputs(params, np.einsum("nii->ni", u), data["density_ratio"], data["alpha"],
                        data["T_g"], "T_g" in level.state_names)


def add_wave_outputs(data: dict, scene, stage) -> dict:
    """The lab's hook: ``data`` with the wave columns added if ``stage`` requests them
    (``outputs: [waves]``) and it produced output points; ``data`` itself otherwise."""
    if OUTPUT_GROUP not in getattr(stage, "outputs", ()) or not len(data.get("time", ())):
        return data
    data.update(stage_wave_outputs(data, scene.params, scene.level))
    return data


def check_wave_request(protocol, params) -> None:
    """InputError (naming the protocol file and key path) if a stage requests wave outputs
    the scene cannot give: a set without ``grain_density``."""
    wanted = [st for st in protocol.stages if OUTPUT_GROUP in st.outputs]
    if not wanted:
        return
    where = wanted[0].path + ".outputs"
    if params.get("grain_density") is None:
        raise InputError(_MISSING.format(params.name), protocol.source, where)


def isotropic_state_speeds(params, x, p, alpha=0.0) -> dict[str, float]:
    """Wave speeds of an isotropic sample of density ratio ``x`` holding the mean stress
    ``p`` [Pa] with the softening ``alpha``: ``p = (1 - alpha) B Delta^(3/2)`` [2b-2b, 2c-2]
    gives ``Delta``, then :func:`isotropic_speeds`. ``alpha = 0``: a sample at rest
    (``T_g = 0``; what a bender element reads in a resting cell); ``alpha = alpha_bar``:
    consolidated at hypoplastic rates (the hypoplastic level's ``consolidated`` state).

    Returns ``{Delta, void_ratio, mass_density [kg/m^3], c_s, c_p, c_s_softened,
    c_p_softened [m/s], G [Pa] (= rho c_s^2)}``.
    """
    pv = params.values
    B = float(stiffness_B(x, pv["B0"], pv["rho_bar_over_rho_cp"], pv["B_exponent"]))
    A = float(shear_stiffness_A(B, pv["B_over_A"]))
    Delta = (p / ((1.0 - alpha) * B)) ** (2.0 / 3.0)
    rho = float(mass_density(params, x))
    c_s, c_p = (float(c) for c in isotropic_speeds(Delta, rho, B, A))
    return {"Delta": Delta, "void_ratio": float(params.void_ratio(x)), "mass_density": rho,
            "c_s": c_s, "c_p": c_p, "c_s_softened": (1.0 - alpha) * c_s,
            "c_p_softened": (1.0 - alpha) * c_p, "G": rho * c_s * c_s}
