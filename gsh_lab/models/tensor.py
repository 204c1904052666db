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
the tensor counterpart of :class:`gsh_lab.models.element.ElementSystem`, solved by
Newton's method on the analytic ``d sigmadot/d v`` in the same way). Simple shear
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
:func:`gsh_lab.lab.run_sample` picks it when :func:`uses_tensor_element`.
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
        s = [a.real for a in self.kernel.stress(self.kernel.prepare(y, self.Ta2))]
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
        self.solve_rates(t, list(y), guess=self._v_cache)
        return self.converged

    def rhs(self, t, y):
        try:
            v, ydot, _, _ = self.solve_rates(t, y.tolist())
        except (OverflowError, ZeroDivisionError):
            return np.full(len(y), np.nan)
        self._v_cache = v
        return np.array(ydot)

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
        _, _, _, J = self.solve_rates(t, list(y), guess=self._v_cache, need_J=True)
        rows = [[sum(w[a] * J[a][j] for a in range(6)) for j in self.S] for w in self.W]
        return float(np.linalg.det(np.array(rows, dtype=complex)).real)

    # -- outputs -------------------------------------------------------------
    def observe(self, params, t, y, rates=True) -> dict:
        """All scalar outputs at one state (compression-positive, SI); see
        :mod:`gsh_lab.observables`. Triaxial scalars are formed from the diagonal
        components like on the principal-axes path (``zz`` axial)."""
        k = self.kernel
        y = [float(a) for a in y]
        c = k.prepare(y, self.Ta2)
        if rates:
            v = self.solve_rates(t, y, c, guess=self._v_cache)[0]
        else:
            v = self._v_cache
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
    ``strain_rate`` are full symmetric 3 x 3 tensors (compression-positive)."""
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
        out.append(BreakdownEvent(b.name, f, b.reason))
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
    (:func:`gsh_lab.lab._drives`), the shear components ``yz, xz, xy`` at rate 0.
    """
    sh = getattr(stage, "shear", None)
    if sh is not None:
        drives = [Drive(STRAIN_RATE, rate=0.0)] * 6
        drives[5] = Drive(STRAIN_RATE, rate=0.5 * sh.rate)
        if sh.normal == "stress":
            target = stress_now[1] if sh.normal_stress is None else sh.normal_stress
            drives[1] = Drive(STRESS, rate=0.0, target=target)
        return drives
    from gsh_lab.lab import _drives

    out = []
    for dr in _drives(stage, list(stress_now[:3])):
        if dr.weights is not None:
            dr = Drive(dr.kind, dr.rate, dr.target, tuple(dr.weights) + (0.0, 0.0, 0.0))
        out.append(dr)
    return out + [Drive(STRAIN_RATE, rate=0.0)] * 3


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
        from gsh_lab.lab import MAX_STAGE_DURATION
        from gsh_lab.solver.methods import METHODS
        from gsh_lab.solver.stage import integrate_stage

        scene = self.scene
        if stage.duration is not None:
            t_bound, end_msg = t + stage.duration, "reached the stage duration"
        else:
            t_bound, end_msg = t + MAX_STAGE_DURATION, "reached the time bound"
        method, why = scene.method, None
        if METHODS[method].grid:  # no grid path (planned end, vectorised events) here yet
            method, why = METHODS[method].fallback, (
                f"{METHODS[scene.method].fallback} (the tensor element runs {scene.method}'s "
                "fallback: it has no grid path)")
        integ = integrate_stage(
            system, y, t, t_bound, method, scene.rtol, scene.atol, events,
            max_steps=scene.protocol.solver.max_steps, stop_message=end_msg,
            residual_limit=max(1e-3, 10.0 * scene.rtol),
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
