"""The full-tensor element: GSH for a uniform sample whose principal axes may rotate.

The principal-axes kernels (:mod:`~gsh_lab.models.hypoplastic`,
:mod:`~gsh_lab.models.relaxational`) integrate three strain and three elastic
strain components in fixed axes. Simple shear rotates the principal axes, so
this module integrates the full symmetric tensors: six components of the total
strain ``eps_ij`` (the time integral of ``v_ij``) and six of the elastic strain
``u_ij``, plus ``T_g`` on the relaxational level. The physics, the parameters
and the model options are those of the principal-axes level the scene chose;
a :class:`TensorKernel` wraps that level's kernel and reads its constants.

Equations (tension-positive ``v_ij``, ``u_ij``; compression-positive stress)
-----------------------------------------------------------------------------
* [2c-7]  ``dDelta/dt = -(1-alpha) v_ll + alpha1 u*_ij v*_ij - lambda1 T_g Delta``
* [2c-8]  ``du*_ij/dt = (1-alpha) v*_ij - lambda T_g u*_ij``
* [Tg2]   relaxational level: ``dT_g/dt = -R_T (T_g^2 - T_c^2 - T_a^2)`` exactly as
  in :mod:`~gsh_lab.models.relaxational`; hypoplastic level: ``T_g = f |v_s|``
* [2b-2a, 2c-2a]  ``sigma_ij = (1-alpha) pi_ij [- alpha1 u*_ij P_Delta]``
* mass    ``rho = rho_0 exp(-eps_ll)``

with ``v_s = sqrt(v*_ij v*_ij)`` and ``u_s = sqrt(u*_ij u*_ij)`` summed over all
nine components (each off-diagonal component counts twice).

**Objective derivative dropped (a stated choice).** ``d/dt`` above is the plain
time derivative, and ``v_ij`` is the symmetric part of the velocity gradient;
the rotation (spin) terms of the objective derivative of ``u_ij`` are left out,
as the paper does under [2c-6a]: "the change in the elastic one ``u_ij`` remains
small, rendering the additional terms irrelevant". In simple shear the spin is
``v_xy`` itself, so the neglected terms are of order ``u v_xy``, i.e. relative
order ``u ~ 1e-3`` of the retained ones. The total strain ``eps_ij`` is the
integral of ``v_ij`` (no rotation either); for simple shear this is exact for
the shear component (``gamma_xy = 2 eps_xy`` is the displacement over the
height) and for the volume (``eps_ll = ln(rho_0/rho)``).

State vector (Voigt order ``xx, yy, zz, yz, xz, xy``; tensor components, not
engineering shears): ``eps_xx .. eps_xy`` (6), ``u_xx .. u_xy`` (6), ``[T_g]``.

Controls
--------
Every component is strain-rate or stress controlled (:class:`TensorElementSystem`,
the tensor counterpart of :class:`gsh_lab.models.element.ElementSystem`: the held
stresses' rates in closed form on the structure ``s0 + L v + N phi(v)`` of
:meth:`TensorKernel.rate_structure` (:mod:`gsh_lab.models.rates`, Voigt components with
their multiplicities), Newton's method on the analytic ``d sigmadot/d v`` as the
fallback). Simple shear runs on a generated right-hand side
(:mod:`gsh_lab.models._tensor_rates_generated`) with ``odeint`` over its output grid
(the end is known: ``gamma_xy`` is driven), events and outputs vectorised there. Simple shear
(:func:`tensor_drives`) drives ``eps_xy`` at half the engineering shear rate
``dgamma_xy/dt`` the protocol gives, keeps ``eps_xx``, ``eps_zz``, ``eps_yz``,
``eps_xz`` at rate 0, and holds either ``sigma_yy`` (the normal stress) or the
height (``eps_yy`` rate 0).

Jacobian
--------
:meth:`TensorElementSystem.jacobian` is exact: the partial derivatives at fixed rates
(``dydot/dy``, ``dydot/dv``, ``dsdot/dy``, ``dsdot/dv``, ``dsigma/dy``) are generated
with sympy by ``tools/generate_tensor_partials.py`` into
:mod:`gsh_lab.models._tensor_generated`, and the unknown rates of the held stresses are
closed by the implicit function theorem at the solved rates. Where a floor of
:meth:`TensorKernel.prepare` is active (or ``v_s = 0`` on the hypoplastic level) the
complex-step Jacobian through the rate solve is used instead, and counted; the stage
statistics (``jacobian``) say which.

:class:`TensorElement` runs a sample's stages on this element through the stage loop
shared with the principal-axes element (:func:`gsh_lab.lab.run_stages`);
:func:`gsh_lab.lab.run_sample` picks it when :func:`uses_tensor_element`. (This module
does not import :mod:`gsh_lab.lab`: the drives of a stage are in
:mod:`gsh_lab.models.controls`.)
"""

from __future__ import annotations

import math

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.models.base import BreakdownEvent
from gsh_lab.models.element import (
    STRAIN_RATE,
    STRESS,
    Drive,
    _solve_small,
    complex_step_jacobian,
    describe_jacobians,
    to_user,
)
from gsh_lab.models.principal import D_MIN, R_MIN, density_and_stiffness

#: Voigt order of the six independent components
COMPONENTS = ("xx", "yy", "zz", "yz", "xz", "xy")
#: multiplicity of each Voigt component in a double contraction a_ij b_ij
MULT = (1.0, 1.0, 1.0, 2.0, 2.0, 2.0)
_DIAG = (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
#: (i, j) index of each Voigt component
_IJ = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
#: output variables only the tensor element computes (a scene asking for them runs on it)
TENSOR_VARIABLES = frozenset(
    {"eps_xy", "gamma_xy", "sigma_xy", "tau_over_sigma_n", "principal_stress_angle"}
)

_NEWTON_MAXITER = 40
_T_FLOOR = 1e-300
_T_REG = 1e-3


def to_matrix(voigt):
    """Six Voigt components -> symmetric 3 x 3 numpy array."""
    a = np.empty((3, 3), dtype=np.result_type(*[np.asarray(c) for c in voigt]))
    for k, (i, j) in enumerate(_IJ):
        a[i, j] = a[j, i] = voigt[k]
    return a


def to_voigt(m):
    """Symmetric 3 x 3 array -> its six Voigt components (a list)."""
    return [m[i][j] for i, j in _IJ]


class TensorKernel:
    """Hot path of the tensor element: the equations of the wrapped principal-axes kernel
    for symmetric tensors. Plain float arithmetic, complex-safe.

    ``base`` is a :class:`~gsh_lab.models.hypoplastic.HypoplasticKernel` or a
    :class:`~gsh_lab.models.relaxational.RelaxationalKernel`; its constants
    (resolved from the parameter set and the level's options) are used as they are.
    """

    def __init__(self, base):
        from gsh_lab.models.hypoplastic import HypoplasticKernel
        from gsh_lab.models.relaxational import RelaxationalKernel

        if type(base) not in (HypoplasticKernel, RelaxationalKernel):  # exact: no subclasses
            raise InputError(
                f"the full-tensor element (simple shear) covers the hypoplastic and the "
                f"relaxational level, not the kernel {type(base).__name__}; choose one of "
                "those with model.level", path="model.level")
        self.base = base
        self.relaxational = type(base) is RelaxationalKernel
        self.n_state = 13 if self.relaxational else 12
        self._generated = {}

    def generated(self, Ta2=0.0):
        """``(partials, stress_partials)`` of :mod:`gsh_lab.models._tensor_generated` over
        this kernel's constants (written by ``tools/generate_tensor_partials.py``):
        ``partials(y, v) -> ydot, sdot, dydot/dy, dydot/dv, dsdot/dy, dsdot/dv`` at fixed
        rates ``v``, ``stress_partials(y) -> sigma, dsigma/dy``; physical domain only
        (no floors)."""
        key = float(Ta2)
        if key not in self._generated:
            from gsh_lab.models._tensor_generated import build

            k = self.base

            def g(name):
                return float(getattr(k, name, 0.0))  # constants of the other level: unused

            self._generated[key] = build(
                k.x0, k.B0, k.xb, k.nB, k.inv_BA, k.ab0, k.a_alpha, k.a10, k.a_alpha1,
                k.inv_ratio, 1.0 if k.alpha1_term else 0.0, g("lf0"), g("k_lf"), g("L0"),
                g("k_l"), g("F0"), g("k_f2"), g("RT0"), g("k_R"), g("g01"), g("Talpha"),
                g("z"), key, self.relaxational)
        return self._generated[key]

    @property
    def RATE_STRUCTURE(self) -> str:  # noqa: N802 (the kernels' class attribute)
        """``phi`` of the stress rate's structure (:mod:`gsh_lab.models.rates`)."""
        return "theta" if self.relaxational else "v_s"

    @property
    def z(self) -> float:
        return float(getattr(self.base, "z", 0.0))

    def rate_structure(self, c):
        """``sdot = s0 + L v + N phi(v)`` (Voigt, 6 x 6) of :meth:`evaluate`: its linear part
        and the coefficient of ``phi`` (``v_s`` on the hypoplastic level, ``theta = v_s^2 +
        (zeta1/eta1) v_ll^2`` on the relaxational; see :mod:`gsh_lab.models.rates`)."""
        x, _r, oma, _alpha, alpha1, D, d, us2, Aq, _s, cD, wt, diag, cx, rates, _T = c
        dD = [-oma * _DIAG[b] + alpha1 * MULT[b] * d[b] for b in range(6)]
        dS = [Aq * oma * MULT[b] * d[b] for b in range(6)]
        L = []
        for a in range(6):
            ca, wa, xa = cD[a], wt[a], cx[a] * x
            row = [ca * dD[b] + wa * dS[b] - diag * oma * _DIAG[a] * _DIAG[b] / 3.0
                   - xa * _DIAG[b] for b in range(6)]
            row[a] += diag * oma
            L.append(row)
        if self.relaxational:
            lamT, lam1T, cT, Tdot0, RrF = rates
            D0, S0 = -lam1T * D, -Aq * lamT * us2
            s0 = [cD[a] * D0 + wt[a] * S0 - diag * lamT * d[a] + cT[a] * Tdot0 for a in range(6)]
            return s0, L, [cT[a] * RrF for a in range(6)]
        lf, l1f = rates
        nD, nS = -l1f * D, -Aq * lf * us2
        return [0.0] * 6, L, [cD[a] * nD + wt[a] * nS - diag * lf * d[a] for a in range(6)]

    def rates_functions(self, Ta2=0.0, known_rates=(0.0,) * 6, arrays=False):
        """``(rates, known, state)`` of :mod:`gsh_lab.models._tensor_rates_generated` (simple
        shear: every component strain-rate driven at ``known_rates`` -- Voigt,
        tension-positive -- but, if held, ``sigma_yy``), over the wrapped kernel's constants;
        ``arrays``: on numpy's functions (call them with ``_guard=False``)."""
        from gsh_lab.models.principal import build_generated

        k = self.base
        key = (float(Ta2), tuple(float(a) for a in known_rates), arrays)
        if key not in self._generated:
            stem = f"{'relaxational' if self.relaxational else 'hypoplastic'}_a{int(k.alpha1_term)}"
            if self.relaxational:
                stem += f"_t{int(bool(k.Talpha))}"
            extra = dict(_exp=np.exp, _sqrt=np.sqrt, _max=np.maximum) if arrays else {}
            self._generated[key] = build_generated(
                "gsh_lab.models._tensor_rates_generated", f"build_{stem}",
                k.generated_constants(Ta2), known_rates=key[1], **extra)
        return self._generated[key]

    def in_generated_domain(self, y, v, Ta2=0.0) -> bool:
        """True where the generated partials describe the kernel: no floor of
        :meth:`prepare` active (``r``, ``x - x_bar`` >= ``R_MIN``, ``Delta`` >= ``D_MIN``,
        ``T_g`` above its floor and, with ``T_a``, above ``_T_REG T_a``) and, on the
        hypoplastic level, ``v_s > 0`` (``T_g = f |v_s|`` is not differentiable at 0)."""
        k = self.base
        x = k.x0 * math.exp(-(y[0] + y[1] + y[2]))
        if 1.0 - x < R_MIN or x - k.xb < R_MIN or -(y[6] + y[7] + y[8]) < D_MIN:
            return False
        if self.relaxational:
            T = y[12]
            return T > _T_FLOOR and not (Ta2 and T <= _T_REG * Ta2**0.5)
        t3 = (v[0] + v[1] + v[2]) / 3.0
        return sum(MULT[a] * (v[a] - t3 * _DIAG[a]) ** 2 for a in range(6)) > 0.0

    # -- state-only part -------------------------------------------------
    def prepare(self, y, Ta2=0.0):
        k = self.base
        x, r, B, dlnB, A = density_and_stiffness(
            k.x0, y[0] + y[1] + y[2], k.xb, k.nB, k.B0, k.inv_BA
        )
        D = -(y[6] + y[7] + y[8])
        if D.real < D_MIN:
            D = D_MIN
        m = D / 3.0
        d = [y[6] + m, y[7] + m, y[8] + m, y[9], y[10], y[11]]  # u*_ij
        us2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + 2.0 * (
            d[3] * d[3] + d[4] * d[4] + d[5] * d[5])
        ab = k.ab0 * r**k.a_alpha
        a1b = k.a10 * r**k.a_alpha1
        if self.relaxational:
            T = y[12]
            Tf = T if T.real > _T_FLOOR else _T_FLOOR
            if k.Talpha:
                sat = Tf / (k.Talpha + Tf)  # [2c-3]
                dsat = k.Talpha / (k.Talpha + Tf) ** 2
            else:
                sat, dsat = 1.0, 0.0
        else:
            T, sat, dsat = 0.0, 1.0, 0.0
        alpha, alpha1 = ab * sat, a1b * sat
        dalpha_dx = -k.a_alpha * alpha / r
        dalpha1_dx = -k.a_alpha1 * alpha1 / r
        oma = 1.0 - alpha
        # stress [2b-2a, 2b-2b, 2c-2a] and the coefficients of its time derivative
        sq = D**0.5
        PD = sq * (B * D + A * us2 / (2.0 * D))
        tAs = 2.0 * A * sq
        dPD_dD = 1.5 * B * sq - A * us2 / (4.0 * D * sq)
        Aq = A / sq
        phi = [PD * _DIAG[a] - tAs * d[a] for a in range(6)]
        cxf = oma * dlnB - dalpha_dx
        sigma = [oma * p for p in phi]
        cD = [oma * (dPD_dD * _DIAG[a] - Aq * d[a]) for a in range(6)]
        wt = [oma * _DIAG[a] for a in range(6)]
        diag = -oma * tAs
        cx = [p * cxf for p in phi]
        if k.alpha1_term:
            g = PD * (dalpha1_dx + alpha1 * dlnB)
            for a in range(6):
                sigma[a] -= alpha1 * d[a] * PD
                cD[a] -= alpha1 * d[a] * dPD_dD
                wt[a] -= alpha1 * d[a]
                cx[a] -= d[a] * g
            diag -= alpha1 * PD
        if self.relaxational:
            dalpha_dT = ab * dsat
            cT = [-dalpha_dT * p for p in phi]
            if k.alpha1_term:
                g = a1b * dsat * PD
                cT = [cT[a] - g * d[a] for a in range(6)]
            lam = k.L0 * r**k.k_l
            Rr = k.RT0 * r**k.k_R / x
            RrF = Rr * k.F0 * r**k.k_f2
            Tdot0 = -Rr * (T * T + k.g01 * T)
            if Ta2:
                Treg = _T_REG * Ta2**0.5
                Tdot0 += Rr * Ta2 * (1.0 + k.g01 / (Tf if Tf.real > Treg else Treg))
            rates = (lam * T, lam * T * k.inv_ratio, cT, Tdot0, RrF)
        else:
            lf = k.lf0 * r**k.k_lf
            rates = (lf, lf * k.inv_ratio)
        return (x, r, oma, alpha, alpha1, D, d, us2, Aq, sigma, cD, wt, diag, cx, rates, T)

    def stress(self, c):
        """Compression-positive total stress, six Voigt components [Pa]."""
        return c[9]

    # -- rate-dependent part ---------------------------------------------
    def evaluate(self, c, v, need_J=True):
        """``(ydot, sdot, J)`` for the tension-positive rates ``v`` (six Voigt components);
        ``J[a][b] = d sdot_a / d v_b`` (analytic) if ``need_J``."""
        x, _r, oma, _alpha, alpha1, D, d, us2, Aq, _s, cD, wt, diag, cx, rates, _T = c
        vll = v[0] + v[1] + v[2]
        t3 = vll / 3.0
        w = [v[0] - t3, v[1] - t3, v[2] - t3, v[3], v[4], v[5]]  # v*_ij
        vs2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + 2.0 * (
            w[3] * w[3] + w[4] * w[4] + w[5] * w[5])
        vs = vs2**0.5
        if self.relaxational:
            lamT, lam1T, cT, Tdot0, RrF = rates
        else:
            lamT, lam1T = rates[0] * vs, rates[1] * vs  # T_g = f |v_s| [TgVs]
        ud = sum(MULT[a] * d[a] * w[a] for a in range(6))
        Ddot = -oma * vll + alpha1 * ud - lam1T * D  # [2c-7]
        dd = [oma * w[a] - lamT * d[a] for a in range(6)]  # [2c-8]
        D3 = Ddot / 3.0
        xdot = -x * vll
        ydot = list(v[:6]) + [dd[a] - D3 * _DIAG[a] for a in range(6)]
        S = Aq * sum(MULT[a] * d[a] * dd[a] for a in range(6))
        sdot = [cD[a] * Ddot + wt[a] * S + diag * dd[a] + cx[a] * xdot for a in range(6)]
        if self.relaxational:
            Tdot = Tdot0 + RrF * (vs2 + self.base.z * vll * vll)  # [Tg2]
            ydot.append(Tdot)
            sdot = [sdot[a] + cT[a] * Tdot for a in range(6)]
        if not need_J:
            return ydot, sdot, None
        # derivatives with respect to the Voigt rate components v_b (d vs/d v_b = m_b w_b/vs)
        if self.relaxational:
            g = [0.0] * 6
            lf = l1f = 0.0
            eT = [2.0 * RrF * (MULT[b] * w[b] + self.base.z * vll * _DIAG[b]) for b in range(6)]
        else:
            lf, l1f = rates
            g = [MULT[b] * w[b] / vs for b in range(6)] if vs.real > 0.0 else [0.0] * 6
        dD = [-oma * _DIAG[b] + alpha1 * MULT[b] * d[b] - l1f * D * g[b] for b in range(6)]
        dS = [Aq * (oma * MULT[b] * d[b] - lf * us2 * g[b]) for b in range(6)]
        J = []
        for a in range(6):
            row = []
            for b in range(6):
                ddd = oma * ((a == b) - _DIAG[a] * _DIAG[b] / 3.0) - lf * d[a] * g[b]  # du*_a/dv_b
                e = cD[a] * dD[b] + wt[a] * dS[b] + diag * ddd - cx[a] * x * _DIAG[b]
                if self.relaxational:
                    e += cT[a] * eT[b]
                row.append(e)
            J.append(row)
        return ydot, sdot, J

    def observe(self, c, v):
        x, r, _oma, alpha, D, us2, T = c[0], c[1], c[2], c[3], c[5], c[7], c[15]
        if self.relaxational:
            T_g = T if T > 0.0 else 0.0
        else:
            t3 = (v[0] + v[1] + v[2]) / 3.0
            w = [v[0] - t3, v[1] - t3, v[2] - t3, v[3], v[4], v[5]]
            vs = math.sqrt(sum(MULT[a] * w[a] * w[a] for a in range(6)))
            T_g = r**self.base.k_f * vs
        u_s = us2**0.5
        return {
            "T_g": T_g, "alpha": alpha, "density_ratio": x, "Delta": D, "u_s": u_s,
            "convexity_margin": 1.0 - u_s / (D * self.base.convexity),
        }


def embed_principal_state(y_principal):
    """A principal-axes state ``[eps_1..3, u_1..3, (T_g)]`` as a tensor state (diagonal)."""
    y = [float(a) for a in y_principal]
    return np.array(y[:3] + [0.0] * 3 + y[3:6] + [0.0] * 3 + y[6:], dtype=float)


def rotate_state(y, R):
    """The tensor state in axes rotated by ``R`` (``a' = R a R^T`` for eps and u)."""
    R = np.asarray(R, dtype=float)
    y = np.asarray(y, dtype=float)
    e = R @ to_matrix(y[:6]) @ R.T
    u = R @ to_matrix(y[6:12]) @ R.T
    return np.array(to_voigt(e) + to_voigt(u) + list(y[12:]), dtype=float)


class TensorElementSystem:
    """Closed right-hand side of the tensor element under mixed control, for one stage.

    ``drives``: six :class:`~gsh_lab.models.element.Drive` in Voigt order (a strain-rate
    drive of an off-diagonal component gives the rate of the tensor component
    ``eps_ij``, compression-positive like every user rate; a stress drive's
    ``weights``, if given, has six entries). Interface as
    :class:`~gsh_lab.models.element.ElementSystem`: ``rhs``, ``jacobian`` (exact: the
    implicit function theorem on sympy-generated partials, see :meth:`jacobian`),
    ``jacobian_complex_step`` (through the rate solve), ``residual``, ``rates_ok``,
    ``control_determinant``, plus :meth:`observe` (the outputs).
    """

    #: :func:`gsh_lab.lab.observe` hands the outputs over to :meth:`observe`
    computes_outputs = True

    def __init__(self, kernel: TensorKernel, drives, t_start: float, kappa: float = 0.0,
                 T_a: float = 0.0):
        if len(drives) != 6:
            raise ValueError("a tensor element needs one drive per Voigt component (six)")
        self.kernel = kernel
        self.drives = tuple(drives)
        self.t_start = float(t_start)
        self.kappa = float(kappa)
        self.Ta2 = float(T_a) ** 2
        self.S = [i for i, dr in enumerate(self.drives) if dr.kind == STRESS]
        self.W = [
            tuple(self.drives[i].weights or tuple(1.0 if k == i else 0.0 for k in range(6)))
            for i in self.S
        ]
        self._v_known = [(-dr.rate if dr.kind == STRAIN_RATE else 0.0) for dr in self.drives]
        self._v_cache = list(self._v_known)
        # the closed-form solve (gsh_lab.models.rates); Newton's method as the fallback
        from gsh_lab.models.rates import RateSolver

        self._solver = None
        if self.S:
            A = [[1.0 if j == i else 0.0 for i in self.S] for j in range(6)]
            self._solver = RateSolver(6, self.S, self.W, A, self._v_known, [],
                                      kernel.RATE_STRUCTURE, kernel.z, MULT, _DIAG)
        self._goal_rates = [self.drives[i].rate for i in self.S]
        self._fast, self._fast_built, self._state = None, False, None
        self._at_last = None
        self.fast_calls = 0
        self.closed_solves = 0
        self.newton_fallbacks = 0
        self.newton_failures = 0
        self.newton_iterations = 0
        self.converged = True
        self.jacobian_exact = 0  # Jacobians by the implicit function theorem
        self.jacobian_fallbacks = 0  # ... by complex step (floors active, v_s = 0, no rates)

    def target(self, t):
        tau = t - self.t_start
        return [self.drives[i].target + self.drives[i].rate * tau for i in self.S]

    def _held(self, w, s):
        return sum(w[k] * s[k] for k in range(6))

    def residual(self, t, y):
        """Largest relative deviation of a stress-controlled combination from its target."""
        if not self.S:
            return 0.0
        s = self.at(t, y)[4]
        size = max(abs(a) for a in s)
        return max(abs(self._held(w, s) - tgt) / max(abs(tgt), size, 1.0)
                   for w, tgt in zip(self.W, self.target(t)))

    def solve_rates(self, t, y, c=None, guess=None, need_J=False):
        """Tension-positive rates (six) with the stress targets held: ``(v, ydot, sdot, J)``."""
        k = self.kernel
        if c is None:
            c = k.prepare(y, self.Ta2)
        S = self.S
        v = list(self._v_cache if guess is None else guess)
        for i in range(6):
            if i not in S:
                v[i] = self._v_known[i]
        if not S:
            ydot, sdot, J = k.evaluate(c, v, need_J)
            return v, ydot, sdot, J
        st = k.rate_structure(c)
        goal = list(self._goal_rates)
        if self.kappa:
            sigma = k.stress(c)
            goal = self._solver.goal(goal, self.kappa, self.target(t),
                                     [self._held(w, sigma) for w in self.W])
        vc = self._solver.solve(*st, goal)
        if vc is not None:  # closed form (gsh_lab.models.rates)
            self.closed_solves += 1
            self.converged = self._last_closed = True
            ydot, sdot, J = k.evaluate(c, vc, need_J)
            return vc, ydot, sdot, J
        self.newton_fallbacks += 1
        self._last_closed = False
        goal = [self.drives[i].rate for i in S]
        if self.kappa:
            sigma = k.stress(c)
            for n, (w, tgt) in enumerate(zip(self.W, self.target(t))):
                goal[n] += self.kappa * (tgt - self._held(w, sigma))
        converged = False
        for _ in range(_NEWTON_MAXITER):
            ydot, sdot, J = k.evaluate(c, v)
            self.newton_iterations += 1
            F = [self._held(w, sdot) - g_ for w, g_ in zip(self.W, goal)]
            Jss = [[sum(w[a] * J[a][j] for a in range(6)) for j in S] for w in self.W]
            try:
                dv = _solve_small(Jss, F)
            except (ZeroDivisionError, OverflowError):
                break
            step = 0.0
            for n, i in enumerate(S):
                v[i] -= dv[n]
                step = max(step, abs(dv[n]))
            vmax = max(abs(a) for a in v)
            if step <= 1e-13 * vmax or vmax == 0.0:
                converged = True
                ydot, sdot, J = k.evaluate(c, v, need_J)
                break
        self.converged = converged
        if not converged:
            self.newton_failures += 1
        return v, ydot, sdot, J

    def rates_ok(self, t, y) -> bool:
        if not self.S:
            return True
        return self.at(t, y)[2]

    # -- the generated path (simple shear) ----------------------------------------------
    def _build_fast(self):
        """The generated right-hand side (:mod:`gsh_lab.models._tensor_rates_generated`)
        where the stage is simple shear's: every component strain-rate driven but, if
        held, ``sigma_yy`` alone; None otherwise."""
        self._fast_built = True
        if self.S not in ([], [1]) or any(d.weights is not None for d in self.drives):
            return None
        rates, known, state = self.kernel.rates_functions(self.Ta2, self._v_known)
        self._state = state
        if not self.S:
            v = list(self._v_known)
            t3 = (v[0] + v[1] + v[2]) / 3.0
            vs2 = sum(MULT[a] * (v[a] - t3 * _DIAG[a]) ** 2 for a in range(6))
            phi = vs2 + self.kernel.z * 9.0 * t3 * t3 if self.kernel.relaxational \
                else vs2**0.5

            def fast(t, y):
                return known(y, *v, phi)
        else:
            from gsh_lab.models.rates import single_row_closure

            closure = single_row_closure(self._solver, self._goal_rates[0], self.target_of,
                                         self.kappa)

            def fast(t, y):
                return rates(t, y, closure)
        return fast

    def on_generated_path(self) -> bool:
        """Does this stage have the generated right-hand side (simple shear)?"""
        if not self._fast_built:
            self._fast = self._build_fast()
        return self._fast is not None

    def target_of(self, t, y):
        return self.target(t)

    def rhs_list(self, t, y):
        """:meth:`rhs` as a list (for ``odeint``): on the generated path where it applies."""
        if not self._fast_built:
            self._fast = self._build_fast()
        if self._fast is not None:
            yl = y.tolist()
            try:
                out = self._fast(t, yl)
            except (OverflowError, ZeroDivisionError, ValueError, TypeError):
                out = None
            if out is not None:
                self.fast_calls += 1
                if self.S:  # (the closed-form solve inside the generated right-hand side)
                    self.closed_solves += 1
                self._v_cache = out[:6]
                self.converged = True
                return out
        return self.rhs(t, y, False).tolist()

    def rhs(self, t, y, fast=True):
        if fast:
            return np.array(self.rhs_list(t, y))
        try:
            v, ydot, _, _ = self.solve_rates(t, y.tolist())
        except (OverflowError, ZeroDivisionError):
            return np.full(len(y), np.nan)
        self._v_cache = v
        return np.array(ydot)

    def at(self, t, y):
        """``(state, v, ok, det, sigma)`` at ``(t, y)`` with ONE rate solve, kept for the next
        call at the same state (as :meth:`gsh_lab.models.element.ElementSystem.at`)."""
        yl = [float(a) for a in y]
        last = self._at_last
        if last is not None and last[0] == t and last[1] == yl:
            return last[2]
        if not self._fast_built:
            self._fast = self._build_fast()
        res = None
        if self._fast is not None:
            try:
                st = self._state(yl)
                if st is not None:
                    out = self._fast(t, yl)
                    if out is not None:
                        if self.S:
                            self.closed_solves += 1
                        res = (st, out[:6], True, self._solver.det if self.S else 1.0, st[:6])
            except (ArithmeticError, ValueError, TypeError):
                res = None
        if res is None:
            c = self.kernel.prepare(yl, self.Ta2)
            v, _, _, J = self.solve_rates(t, yl, c, guess=self._v_cache, need_J=bool(self.S))
            det = 1.0
            if self.S:
                if getattr(self, "_last_closed", False):
                    det = self._solver.det.real
                else:
                    rows = [[sum(w[a] * J[a][j] for a in range(6)) for j in self.S]
                            for w in self.W]
                    det = float(np.linalg.det(np.array(rows, dtype=complex)).real)
            res = (None, v, self.converged or not self.S, det,
                   [a.real for a in self.kernel.stress(c)])
        self._at_last = (t, yl, res)
        return res

    def jacobian(self, t, y):
        """Exact Jacobian of :meth:`rhs` by the implicit function theorem at the solved rates.

        With the held-stress equations ``F(y, v_S) = W sdot(y, v) - goal(y) = 0``,
        ``goal = rate + kappa (target - W sigma(y))`` (the drift correction),

            dv_S/dy = -(W dsdot/dv_S)^-1 (W dsdot/dy + kappa W dsigma/dy)
            d ydot/dy = dydot/dy|_v + dydot/dv_S dv_S/dy

        with the partials at fixed ``v`` generated with sympy
        (:meth:`TensorKernel.generated`). Where those do not describe the kernel
        (:meth:`TensorKernel.in_generated_domain` false: a floor active, or ``v_s = 0``
        on the hypoplastic level) or the rate solve did not converge, the
        complex-step Jacobian (:meth:`jacobian_complex_step`) is returned instead;
        ``jacobian_exact`` and ``jacobian_fallbacks`` count both.
        """
        yl = [float(a) for a in y]
        out = None
        try:
            v = self.solve_rates(t, yl, guess=self._v_cache)[0]
            if self.converged and self.kernel.in_generated_domain(yl, v, self.Ta2):
                out = self._implicit_jacobian(yl, v)
        except (ArithmeticError, ValueError, np.linalg.LinAlgError):
            out = None
        if out is None or not np.all(np.isfinite(out)):
            self.jacobian_fallbacks += 1
            return self.jacobian_complex_step(t, y)
        self.jacobian_exact += 1
        return out

    def _implicit_jacobian(self, y, v):
        """The implicit-function-theorem Jacobian (see :meth:`jacobian`) at solved ``v``."""
        partials, stress_partials = self.kernel.generated(self.Ta2)
        _, _, dyy, dyv, dsy, dsv = partials(y, v)
        out = np.array(dyy)
        if self.S:
            W = np.array(self.W)
            dF_dv = W @ np.array(dsv)[:, self.S]
            dF_dy = W @ np.array(dsy)
            if self.kappa:
                dF_dy += self.kappa * (W @ np.array(stress_partials(y)[1]))
            out += np.array(dyv)[:, self.S] @ -np.linalg.solve(dF_dv, dF_dy)
        return out

    def jacobian_description(self, method) -> str:
        """What the stage's Jacobians were, for the stage statistics (``"jacobian"``)."""
        return describe_jacobians(method, self.jacobian_exact, self.jacobian_fallbacks,
                                  "tools/generate_tensor_partials.py",
                                  "(a kernel floor active, v_s = 0, or the rates not solved)")

    def jacobian_complex_step(self, t, y):
        """Complex-step Jacobian of :meth:`rhs` (see :func:`complex_step_jacobian`)."""
        return complex_step_jacobian(self, t, y)

    def control_determinant(self, t, y):
        """Determinant of ``d(W sigmadot)/d v_S``; a sign change: the targets cannot be held."""
        if not self.S:
            return 1.0
        return float(self.at(t, y)[3].real)

    # -- outputs -------------------------------------------------------------
    # -- many states at once: the events and outputs on an output grid ---------------------
    def batch_at(self, t, Y):
        """:meth:`at` over states ``Y`` (n_state, n), vectorised where the generated path
        applies (simple shear), one by one elsewhere: a dict with ``state``, ``v`` (6, n),
        ``det``, ``sigma`` (6, n) and ``scalar`` (the states done one by one)."""
        from gsh_lab.models.outputs import cached_batch, fill_one_by_one, store_batch

        hit, tk = cached_batch(self, t, Y)
        if hit is not None:
            return hit
        n = Y.shape[1]
        t = tk
        if not self._fast_built:
            self._fast = self._build_fast()
        out = {"state": None, "v": np.zeros((6, n)), "det": np.ones(n),
               "sigma": np.zeros((6, n)), "ok": np.zeros(n, dtype=bool)}
        if self._fast is not None:
            rates, _known, state = self.kernel.rates_functions(self.Ta2, self._v_known, True)
            rows = [Y[i] for i in range(Y.shape[0])]
            with np.errstate(all="ignore"):
                st = [np.asarray(a, dtype=float) * np.ones(n) for a in state(rows, _guard=False)]
                v = np.tile(np.array(self._v_known, dtype=float)[:, None], (1, n))
                det, ok = np.ones(n), np.ones(n, dtype=bool)
                if self.S:
                    got = {}

                    def solve(t_, y_, s0, *rest):
                        z6 = np.zeros(n)
                        L = [[z6] * 6 for _ in range(6)]
                        L[1] = list(rest[:6])
                        s0f, Nf = [z6] * 6, [z6] * 6
                        s0f[1], Nf[1] = s0, rest[6]
                        goal = list(self._goal_rates)
                        if self.kappa:
                            goal = [goal[0] + self.kappa * (self.target(t_)[0] - rest[7])]
                        got["v"], phi, got["det"], got["ok"] = self._solver.solve_batch(
                            s0f, L, Nf, goal)
                        return got["v"][1], phi

                    rates(t, rows, solve, _guard=False)
                    v, det, ok = got["v"], got["det"], got["ok"]
                    self.closed_solves += int(np.count_nonzero(ok))
                x, D = st[6], st[7]
                k = self.kernel.base
                ok = ok & (x - k.xb >= 1e-12) & (1.0 - x >= 1e-12) & (D >= 1e-15)
                if self.kernel.relaxational and (k.Talpha or self.Ta2):
                    ok &= Y[12] > 1e-300
                ok &= np.isfinite(v).all(axis=0) & np.isfinite(np.array(st)).all(axis=0)
            out = {"state": st, "v": np.array(v, dtype=float), "ok": ok,
                   "det": np.array(det, dtype=float), "sigma": np.array(st[:6])}
        fill_one_by_one(self, out, t, Y)
        return store_batch(self, Y, out, tk)

    def batch_residual(self, t, Y):
        n = Y.shape[1]
        if not self.S:
            return np.zeros(n)
        s = self.batch_at(t, Y)["sigma"]
        size = np.abs(s).max(axis=0)
        t = np.broadcast_to(np.asarray(t, dtype=float), (n,))
        worst = np.zeros(n)
        for w, tgt in zip(self.W, self.target(t)):
            held = sum(w[a] * s[a] for a in range(6))
            worst = np.maximum(worst, np.abs(held - tgt)
                               / np.maximum(np.maximum(np.abs(tgt), size), 1.0))
        return worst

    def batch_control_determinant(self, t, Y):
        if not self.S:
            return np.ones(Y.shape[1])
        return self.batch_at(t, Y)["det"].real

    #: the names :meth:`batch_breakdown` gives
    BREAKDOWN_NAMES = frozenset({"alpha_reached_1", "density_below_rho_lp", "density_at_rho_cp",
                                 "Delta_vanished", "tension", "yield_surface"})

    def batch_breakdown(self, t, Y) -> dict[str, np.ndarray]:
        """The tensor element's breakdown functions (:func:`breakdown_events`; same names
        and values) on states ``Y``, vectorised."""
        k = self.kernel.base
        with np.errstate(all="ignore"):
            x = k.x0 * np.exp(-(Y[0] + Y[1] + Y[2]))
            r = np.maximum(1.0 - x, 1e-300)
            sat = 1.0
            if self.kernel.relaxational and k.Talpha:
                T = np.maximum(Y[12], 0.0)
                sat = T / (k.Talpha + T)
            D = -(Y[6] + Y[7] + Y[8])
            m = D / 3.0
            us2 = (Y[6] + m) ** 2 + (Y[7] + m) ** 2 + (Y[8] + m) ** 2 + 2.0 * (
                Y[9] ** 2 + Y[10] ** 2 + Y[11] ** 2)
            b = self.batch_at(t, Y)
            s = b["sigma"] if b["state"] is None else np.array(b["state"][:6])
            mats = np.empty((Y.shape[1], 3, 3))
            for a, (i, j) in enumerate(_IJ):
                mats[:, i, j] = mats[:, j, i] = s[a]
            finite = np.isfinite(mats).all(axis=(1, 2))
            tension = np.full(Y.shape[1], np.nan)
            if finite.any():
                tension[finite] = np.linalg.eigvalsh(mats[finite])[:, 0]
            x_lp = (9.0 * k.xb + 11.0) / 20.0
            return {
                "alpha_reached_1": 1.0 - k.ab0 * r**k.a_alpha * sat,
                "density_below_rho_lp": x / x_lp - 1.0,
                "density_at_rho_cp": 1.0 - x,
                "Delta_vanished": D,
                "tension": tension,
                "yield_surface": D * k.convexity - np.sqrt(us2),
            }

    def collect_batch(self, params, t, Y) -> dict[str, np.ndarray]:
        """Every output of :meth:`observe` at states ``Y``, vectorised, with the full
        symmetric tensors; None off the generated path (point by point then)."""
        from gsh_lab.models.outputs import tensor_outputs

        b = self.batch_at(t, Y)
        if b["state"] is None:
            return None
        t = np.asarray(t, dtype=float)
        with np.errstate(all="ignore"):
            out = tensor_outputs(self, params, t, [Y[i] for i in range(Y.shape[0])],
                                 b["state"], b["v"], arrays=True)
        for i in b.get("scalar", []):
            row = self.observe(params, float(t[i]), Y[:, i])
            for name, col in out.items():
                col[i] = row[name]

        def tensors(voigt):
            m = np.zeros((Y.shape[1], 3, 3))
            for a, (i, j) in enumerate(_IJ):
                m[:, i, j] = m[:, j, i] = voigt[a]
            return m

        out["strain"] = tensors(0.0 - Y[:6])
        out["stress"] = tensors(b["sigma"])
        out["elastic_strain"] = tensors(-Y[6:12])
        out["strain_rate"] = tensors(-b["v"])
        return out

    def observe(self, params, t, y, rates=True) -> dict:
        """All scalar outputs at one state (compression-positive, SI); see
        :mod:`gsh_lab.observables`. Triaxial scalars are formed from the diagonal
        components like on the principal-axes path (``zz`` axial)."""
        k = self.kernel
        y = [float(a) for a in y]
        st = None
        if rates:
            st, v = self.at(t, y)[:2]
        else:
            v = self._v_cache
            if not self._fast_built:
                self._fast = self._build_fast()
            if self._state is not None:
                try:
                    st = self._state(y)
                except (ArithmeticError, ValueError, TypeError):
                    st = None
        if st is not None:  # the generated state (gsh_lab.models.outputs)
            from gsh_lab.models.outputs import tensor_outputs

            out = tensor_outputs(self, params, t, y, st, v)
            out["_strain"] = to_matrix([0.0 - a for a in y[:6]])
            out["_stress"] = to_matrix(list(st[:6]))
            out["_u"] = to_matrix([-a for a in y[6:12]])
            out["_v"] = to_matrix([-float(a.real) for a in v])
            return out
        c = k.prepare(y, self.Ta2)
        s = [float(a.real) for a in k.stress(c)]
        e = [float(a) for a in to_user(y[:6])]
        obs = {n: float(val) for n, val in k.observe(c, v).items()}
        s1, s2, s3 = s[:3]
        e1, e2, e3 = e[:3]
        p = (s1 + s2 + s3) / 3.0
        sr, er = 0.5 * (s1 + s2), 0.5 * (e1 + e2)
        q = s3 - sr
        sigma_s = math.sqrt(sum(MULT[a] * (s[a] - p * _DIAG[a]) ** 2 for a in range(6)))
        out = {
            "time": t,
            "eps_xx": e1, "eps_yy": e2, "eps_zz": e3,
            "eps_a": e3, "eps_r": er, "eps_v": e1 + e2 + e3, "eps_q": 2.0 / 3.0 * (e3 - er),
            "eps_a_engineering": -math.expm1(-e3),
            "eps_xy": e[5], "gamma_xy": 2.0 * e[5],
            "sigma_xx": s1, "sigma_yy": s2, "sigma_zz": s3, "sigma_a": s3, "sigma_r": sr,
            "sigma_xy": s[5], "tau_over_sigma_n": s[5] / s2,
            # major principal stress direction in the xy plane, from y towards x
            "principal_stress_angle": 0.5 * math.degrees(math.atan2(2.0 * s[5], s2 - s1)),
            "p": p, "q": q, "sigma_s": sigma_s, "stress_ratio": q / p, "q_over_sigma_r": q / sr,
            "void_ratio": params.void_ratio(obs["density_ratio"]),
        }
        out.update(obs)
        out["_strain"] = to_matrix(e)
        out["_stress"] = to_matrix(s)
        out["_u"] = to_matrix([-a for a in y[6:12]])
        out["_v"] = to_matrix([-float(a.real) for a in v])
        return out


def collect(system: TensorElementSystem, params, t_out, y_out) -> dict[str, np.ndarray]:
    """Outputs at the sampled states; ``strain``, ``stress``, ``elastic_strain`` and
    ``strain_rate`` are full symmetric 3 x 3 tensors (compression-positive); vectorised
    where the stage is on the generated path (:meth:`TensorElementSystem.collect_batch`)."""
    batch = getattr(system, "collect_batch", None)
    data = batch(params, t_out, y_out) if batch is not None else None
    if data is not None:
        return data
    rows = [system.observe(params, float(t), y_out[:, i]) for i, t in enumerate(t_out)]
    data = {n: np.array([r[n] for r in rows]) for n in rows[0] if not n.startswith("_")}
    for name, key in (("strain", "_strain"), ("stress", "_stress"),
                      ("elastic_strain", "_u"), ("strain_rate", "_v")):
        data[name] = np.array([r[key] for r in rows])
    return data


# -- breakdown events ------------------------------------------------------------------
def breakdown_events(level, kernel: TensorKernel) -> list[BreakdownEvent]:
    """The principal-axes level's breakdown events, for the tensor state: ``alpha``
    reaches 1, density window, ``Delta`` vanishes, tension (smallest principal
    stress), yield surface [2b-3] with the full ``u_s``."""
    base = kernel.base
    x0, xb, conv = base.x0, base.xb, base.convexity
    x_lp = (9.0 * xb + 11.0) / 20.0
    ab0, a_alpha = base.ab0, base.a_alpha
    Talpha = getattr(base, "Talpha", 0.0)
    relax = kernel.relaxational

    def density(y):
        return x0 * math.exp(-(y[0] + y[1] + y[2]))

    def alpha_limit(y):
        r = max(1.0 - density(y), 1e-300)
        sat = 1.0
        if relax and Talpha:
            T = max(y[12], 0.0)
            sat = T / (Talpha + T)
        return 1.0 - ab0 * r**a_alpha * sat

    def compression(y):
        s = kernel.stress(kernel.prepare(y))
        return float(np.linalg.eigvalsh(to_matrix([float(a.real) for a in s]))[0])

    def convexity(y):
        D = -(y[6] + y[7] + y[8])
        m = D / 3.0
        us2 = (y[6] + m) ** 2 + (y[7] + m) ** 2 + (y[8] + m) ** 2 + 2.0 * (
            y[9] ** 2 + y[10] ** 2 + y[11] ** 2)
        return D * conv - math.sqrt(us2)

    by_name = {b.name: b for b in level.breakdown_events(base)}  # the level's own reasons

    def event(name, function):
        return BreakdownEvent(name, function, by_name[name].reason)

    return [
        event("alpha_reached_1", alpha_limit),
        event("density_below_rho_lp", lambda y: density(y) / x_lp - 1.0),
        event("density_at_rho_cp", lambda y: 1.0 - density(y)),
        event("Delta_vanished", lambda y: -(y[6] + y[7] + y[8])),
        event("tension", compression),
        event("yield_surface", convexity),
    ]


def stage_events(level, kernel: TensorKernel, y0, rate_scale, T_a) -> list[BreakdownEvent]:
    """The level's stage events (``T_g`` runaway on the relaxational level), for the
    tensor state (``T_g`` is component 12 here, 6 in the principal-axes state)."""
    if not kernel.relaxational:
        return []
    y0 = list(map(float, y0))
    principal = y0[:3] + y0[6:9] + [y0[12]]  # only T_g (index 6) is read there
    out = []
    for b in level.stage_events(kernel.base, principal, rate_scale, T_a):
        def f(y, fn=b.function):
            return fn([0.0] * 6 + [y[12]])
        bound = None if b.bound is None else (12 if b.bound[0] == 6 else b.bound[0], b.bound[1])
        out.append(BreakdownEvent(b.name, f, b.reason, bound))
    return out


# -- controls and the run loop -----------------------------------------------------------
def uses_tensor_element(stages) -> bool:
    """Does a scene with these stages need the tensor element (a simple-shear stage, or an
    until condition on a variable only the tensor element computes)?"""
    for st in stages:
        if getattr(st, "shear", None) is not None:
            return True
        if any(c.variable in TENSOR_VARIABLES or set(c.variables) & TENSOR_VARIABLES
               for c in st.until):
            return True
    return False


def tensor_drives(stage, stress_now) -> list[Drive]:
    """Six drives for a stage; ``stress_now`` is the Voigt stress at the stage start.

    Simple shear (``stage.shear``): ``eps_xy`` at rate ``rate/2`` (``rate`` is the
    engineering ``dgamma_xy/dt``), ``sigma_yy`` held (``normal: stress``) or ``eps_yy``
    at rate 0 (``normal: height``); the other four components at rate 0. Any other
    stage: its ``xx, yy, zz`` controls as on the principal-axes path
    (:func:`gsh_lab.models.controls.stage_drives`), the shear components ``yz, xz, xy`` at
    rate 0.
    """
    sh = getattr(stage, "shear", None)
    if sh is not None:
        drives = [Drive(STRAIN_RATE, rate=0.0)] * 6
        drives[5] = Drive(STRAIN_RATE, rate=0.5 * sh.rate)
        if sh.normal == "stress":
            target = stress_now[1] if sh.normal_stress is None else sh.normal_stress
            drives[1] = Drive(STRESS, rate=0.0, target=target)
        return drives
    from gsh_lab.models.controls import stage_drives as _drives

    out = []
    for dr in _drives(stage, list(stress_now[:3])):
        if dr.weights is not None:
            dr = Drive(dr.kind, dr.rate, dr.target, tuple(dr.weights) + (0.0, 0.0, 0.0))
        out.append(dr)
    return out + [Drive(STRAIN_RATE, rate=0.0)] * 3


def planned_end(stage, system, y, t: float, events):
    """:func:`gsh_lab.models.controls.planned_end` with the strains of the strain-rate
    driven components: ``eps_xx``.. ``eps_zz``, ``eps_a``, ``eps_xy``, ``gamma_xy``."""
    from gsh_lab.models.controls import planned_end as _planned_end

    now = [0.0 - float(a) for a in y[:6]]  # compression-positive
    driven = {}
    for i, name in ((0, "eps_xx"), (1, "eps_yy"), (2, "eps_zz"), (5, "eps_xy")):
        d = system.drives[i]
        if d.kind == STRAIN_RATE and d.weights is None:
            driven[name] = (d.rate, now[i])
    if "eps_zz" in driven:
        driven["eps_a"] = driven["eps_zz"]
    if "eps_xy" in driven:
        driven["gamma_xy"] = (2.0 * driven["eps_xy"][0], 2.0 * driven["eps_xy"][1])
    return _planned_end(stage, driven, t, events)


class TensorElement:
    """The full-tensor element for :func:`gsh_lab.lab.run_stages` (the contract is written
    at :class:`gsh_lab.lab.PrincipalElement`): :class:`TensorElementSystem` per stage, its
    breakdown and stability events, a stepping method (a grid method runs its fallback:
    this element has no grid path), outputs by :func:`collect`.

    Raises :class:`~gsh_lab.errors.InputError` for an ``unjammed`` sample (jamming is
    tracked in principal axes only) and for a level this element does not cover.
    """

    components = COMPONENTS
    mismatch_note = ", Voigt order xx, yy, zz, yz, xz, xy"

    def __init__(self, scene, plan):
        if plan.spec.preparation == "unjammed":
            raise InputError("an unjammed sample cannot be run on the tensor element (simple "
                             "shear); shear it in principal axes (e.g. isochoric triaxial) until "
                             "it jams", scene.protocol.source,
                             f"samples.{plan.spec.name}.preparation")
        self.scene, self.level = scene, scene.level
        try:
            self.kernel = TensorKernel(self.level.kernel(plan.x0))
        except InputError as exc:
            raise InputError(exc.message, scene.protocol.source, exc.path) from None
        self.breakdown = breakdown_events(self.level, self.kernel)
        self.y0 = embed_principal_state(plan.y0)

    def stress(self, y):
        return [float(s.real) for s in self.kernel.stress(self.kernel.prepare(list(y)))]

    def system(self, stage, y, t, stress_now):
        return TensorElementSystem(self.kernel, tensor_drives(stage, stress_now), t,
                                   self.scene.protocol.solver.constraint_stabilization,
                                   stage.T_a)

    def refuse(self, system):
        return None

    @staticmethod
    def shear_rate(v):
        t3 = sum(v[:3]) / 3.0
        return math.sqrt(sum(MULT[a] * (v[a] - t3 * _DIAG[a]) ** 2 for a in range(6)))

    def events(self, y, rate_scale, stage):
        return self.breakdown + stage_events(self.level, self.kernel, y, rate_scale, stage.T_a)

    def integrate(self, stage, system, y, t, events):
        from gsh_lab.models.controls import MAX_STAGE_DURATION, batched_events
        from gsh_lab.solver.methods import METHODS
        from gsh_lab.solver.stage import exact_end, integrate_stage

        scene = self.scene
        if stage.duration is not None:
            t_bound, end_msg = t + stage.duration, "reached the stage duration"
        else:
            t_bound, end_msg = t + MAX_STAGE_DURATION, "reached the time bound"
        method, why = scene.method, None
        planned = planned_end(stage, system, y, t, events)
        if METHODS[method].grid and (exact_end(planned, events) is None
                                     or not system.on_generated_path()):
            method, why = METHODS[method].fallback, (
                f"{METHODS[scene.method].fallback} (fallback of {scene.method}: the stage's "
                "end is not known in advance, or it is not simple shear)")
        if METHODS[method].grid:  # the events vectorised on the output grid
            events = batched_events(system, t, y, events)
        integ = integrate_stage(
            system, y, t, t_bound, method, scene.rtol, scene.atol, events,
            max_steps=scene.protocol.solver.max_steps, stop_message=end_msg,
            stiffness_check=scene.protocol.solver.stiffness_check,
            pace_check=scene.protocol.solver.pace_check,
            residual_limit=max(1e-3, 10.0 * scene.rtol), planned=planned,
            output=(stage.output.points, stage.output.every, stage.output.log_from),
        )
        if why:
            integ.stats["method_used"] = why
        integ.stats["jacobian"] = system.jacobian_description(method)
        integ.stats["jacobian_exact"] = system.jacobian_exact
        integ.stats["jacobian_fallbacks"] = system.jacobian_fallbacks
        return integ

    def collect(self, system, integ, t_out, y_out):
        return collect(system, self.scene.params, t_out, y_out)

    def hint(self, stage, integ, y, t):
        return ""

    def after(self, system, integ, t_out):
        return {}


# -- closed forms used as oracles ---------------------------------------------------------
def critical_density_at_pressure(params, pressure: float, alpha1_stress_term: bool = False):
    """Density ``x`` whose critical state [3b-3a, 3b-4a] has the mean stress ``pressure``
    (in simple shear at the critical state ``sigma_xx = sigma_yy = sigma_zz = P_c``, so
    this is the critical density at normal stress ``sigma_yy``); None outside the window."""
    from scipy.optimize import brentq

    from gsh_lab.material.critical import admissible_density_range, critical_state

    lo, hi = admissible_density_range(params)

    def f(x):
        return math.log(critical_state(params, x, alpha1_stress_term).P_c / pressure)

    if lo >= hi or f(lo) * f(hi) > 0.0:
        return None
    return brentq(f, lo, hi, xtol=1e-14)
