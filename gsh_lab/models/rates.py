"""Closed-form rate solves of mixed control: the unknown strain rates without Newton.

Mixed control (:mod:`gsh_lab.models.element`, :mod:`gsh_lab.models.tensor`) holds, for every
stress-controlled row ``n`` (weights ``W_n``; a spring row also ``-K v_i``),

    W_n . sdot(y, v) [- K_n v_i(n)] = g_n,      v = b + A xi

(``b, A`` the affine set the strain-rate drives leave, ``xi`` the unknowns; ``g`` the goal:
the prescribed stress rate, ``K`` times the device rate on a spring row, and the pull of a
target ``(kappa + k) (target - W sigma)``; :meth:`RateSolver.goal`). On every level whose
stress rate has the structure

    sdot(y, v) = s0(y) + L(y) v + N(y) phi(v)                                   (*)

this is solved in closed form (:meth:`RateSolver.solve`): with
``M = (W L - K_sel) A`` (m x m), ``p = M^-1 (g - W s0 - (W L - K_sel) b)``,
``q = M^-1 W N`` the rates are ``v = a - c phi`` (``a = b + A p``, ``c = A q``) and
``phi`` is the root of one scalar equation:

* **hypoplastic** ``phi = v_s = |v*|`` [TgVs] (``T_g = f |v_s|``: ``d Delta/dt``,
  ``du*/dt`` [2c-7, 2c-8] have a term ``v_s`` times a function of the state, the rest is
  linear in ``v``; ``s0 = 0``, rate independence): ``s = |a* - s c*|`` gives

      (1 - |c*|^2) s^2 + 2 (a* . c*) s - |a*|^2 = 0,    s >= 0.

  For ``|c*| < 1`` it has exactly one root ``s >= 0`` (the product of the roots is
  ``<= 0``). Otherwise it has none or two: the held stresses then do not fix the rates
  (none: they cannot be held; two: at one root ``F(s) = |a* - s c*| - s`` falls through
  zero, at the other it rises, so ``1 + grad(phi) . c`` -- and with it the control
  determinant below -- has opposite signs at the two. The root taken is the one whose
  control determinant has the sign it had at the stage's first solve, its start state:
  the branch the stage is on, which it leaves only through the fold where the two roots
  meet and the determinant vanishes -- the peak at which the stage's
  ``stress_target_singular`` event stops it. A function of the state and of the stage's
  start, not of the solves in between) -- the piecewise-linear structure of
  ``L v + N |v_s|`` the axisymmetric fast path uses per branch
  (:mod:`gsh_lab.models.axisymmetric`), here in any mode.
* **relaxational, dense flow without viscosity** ``phi = theta = v_s^2 + (zeta1/eta1)
  v_ll^2`` (``T_g`` a state: [2c-7, 2c-8] are linear in ``v``; ``v`` enters ``sdot`` beyond
  that only through ``dT_g/dt`` [Tg2], whose ``T_c^2`` is ``f^2 theta``, times
  ``d sigma/d T_g``, which ``alpha(T_g)`` [2c-3] and ``P_T`` [2b-5] give): with ``T_alpha
  = 0`` and no ``P_T`` it vanishes (``N = 0``) and the solve is linear, else
  ``theta = Q(a - c theta)`` is the quadratic

      Q(c) theta^2 - (1 + 2 B(a, c)) theta + Q(a) = 0

  of which the root that tends to ``Q(a)`` as ``c -> 0`` is taken (the other one grows
  like ``1/Q(c)``: a far-away, spurious solution).

The dense-flow level with a viscous stress (``eta1 > 0``: ``d(eta1 T_g)/dt`` times the
viscous direction adds terms cubic in ``v``) has the structure at a given scalar ``mu =
d(eta1 T_g)/dt = G0 + G1 v_ll + G2 theta``, with ``L + mu P`` for ``L``
(:meth:`~gsh_lab.models.dense_flow.DenseFlowKernel.viscous_structure`): the principal-axes
element solves it so and finds ``mu`` by secant steps
(:meth:`~gsh_lab.models.element.ElementSystem._closed_viscous`, on the kernel's path: the
generated right-hand sides leave the viscous stress out). Newton's method
(:class:`~gsh_lab.models.element.ElementSystem`) remains the checked fallback there and
wherever a state lies outside the structured equations' domain; those solves are counted
per stage (``newton_fallbacks``). The tensor element's dense-flow stages with a viscous
stress and held stresses still take Newton's method.

The control determinant ``det(d(W sdot - K_sel v)/d xi)`` (a peak: the targets can no
longer be held) comes with the solve, by the matrix determinant lemma
``det(M + W N grad(phi)^T A) = det(M) (1 + grad(phi) . c)``.

Plain arithmetic, complex-safe (the complex-step Jacobian passes complex states through
it): comparisons use real parts, square roots ``** 0.5`` of a real part that is not
negative. :meth:`RateSolver.solve_batch` is the same solve over many states at once
(numpy arrays; the outputs and events on an output grid).
"""

from __future__ import annotations

import numpy as np

#: the structure kinds of (*): phi = v_s (hypoplastic) or theta = v_s^2 + z v_ll^2
V_S = "v_s"
THETA = "theta"
#: Newton corrections of a closed-form solve at most (each one squares the relative error;
#: made only where v = a - c phi cancels digits: |c_j phi| / |v_j| > 100 for some j)
MAX_CORRECTIONS = 3


def _inverse(M):
    """``(inverse, det)`` of a small (1 x 1 to 3 x 3) matrix by its adjugate; ``(None, det)``
    if singular. Works on floats, complex numbers and numpy arrays (elementwise)."""
    n = len(M)
    if n == 1:
        d = M[0][0]
        return ([[1.0 / d]] if _nonzero(d) else None), d
    if n == 2:
        (a, b), (c, e) = M
        d = a * e - b * c
        if not _nonzero(d):
            return None, d
        r = 1.0 / d
        return [[e * r, -b * r], [-c * r, a * r]], d
    (a, b, c), (d_, e, f), (g, h, i) = M
    A_ = e * i - f * h
    B_ = f * g - d_ * i
    C_ = d_ * h - e * g
    det = a * A_ + b * B_ + c * C_
    if not _nonzero(det):
        return None, det
    r = 1.0 / det
    return [[A_ * r, (c * h - b * i) * r, (b * f - c * e) * r],
            [B_ * r, (a * i - c * g) * r, (c * d_ - a * f) * r],
            [C_ * r, (b * g - a * h) * r, (a * e - b * d_) * r]], det


def _nonzero(d) -> bool:
    if isinstance(d, np.ndarray):
        return True  # elementwise: a zero gives inf/nan there, masked by the caller
    return d != 0.0


class RateSolver:
    """The closed-form solve of one stage's mixed control (module docstring).

    Parameters
    ----------
    n : int
        Rate components: 3 (principal axes) or 6 (Voigt, the tensor element).
    S : list[int]
        The stress-controlled drives (rows), in order.
    W : list[tuple]
        Each row's stress weights (``n`` entries).
    A, b : list
        The affine set ``v = b + A xi`` of the strain-rate drives (``A`` as ``n`` rows of
        ``m`` entries; tension-positive ``b``).
    springs : list[tuple]
        ``(row, component, K)`` of spring rows (their row gains ``-K v_component``).
    kind : str
        :data:`V_S` or :data:`THETA` (the level's structure), ``z`` the factor of ``v_ll^2``
        in ``theta`` (``zeta1/eta1``).
    mult : tuple
        Multiplicity of each component in ``v*_ij v*_ij`` (1 on the diagonal, 2 for an
        off-diagonal Voigt component), ``diag`` 1 for the diagonal components.
    """

    def __init__(self, n, S, W, A, b, springs, kind, z=0.0, mult=None, diag=None):
        self.n, self.m = n, len(S)
        self.S = list(S)
        self.W = [list(map(float, w)) for w in W]
        self.A = [list(map(float, row)) for row in A]
        self.b = [float(a) for a in b]
        self.springs = list(springs)
        self.kind, self.z = kind, float(z)
        self.mult = list(mult or (1.0,) * n)
        self.diag = list(diag or (1.0,) * n)
        #: principal axes (3 components, unit multiplicities, all on the diagonal): the
        #: helpers below take their written-out forms
        self._p3 = n == 3 and self.mult == [1.0] * 3 and self.diag == [1.0] * 3
        # row n of W is the unit vector of the component S[n], and A selects the S columns:
        # the common case (held stresses of components of their own), indexed directly
        unit = [[1.0 if k == i else 0.0 for k in range(n)] for i in self.S]
        self.own = self.W == unit and [list(col) for col in zip(*self.A)] == unit
        self.phi = 0.0  # the last solve's phi (read by the callers of the closures)
        #: sign of the control determinant at the stage's first solve (its start state): the
        #: branch a two-root solve keeps (module docstring); None until then
        self.ref_sign = None
        self.det = 1.0  # the last solve's control determinant
        self.ok = True  # did the last solve find admissible rates?
        self.corrections = 0  # solves that needed the one correction step
        self.sigma = None  # the stress the generated path's last solve saw

    # -- the goal of each row ------------------------------------------------------
    def goal(self, rates, pull=0.0, targets=None, held=None):
        """``g_n = rates_n + pull (targets_n - held_n)`` (module docstring); ``rates`` the
        rows' prescribed stress rates (``K`` times the device rate on a spring row)."""
        if not pull:
            return list(rates)
        return [g + pull * (tg - h) for g, tg, h in zip(rates, targets, held)]

    # -- one state ---------------------------------------------------------------------
    def solve(self, s0, L, N, g):
        """Rates ``v`` (``n``, tension-positive) holding every row at the goal ``g`` (``m``),
        for ``sdot = s0 + L v + N phi(v)``; None where no admissible root exists (``ok``
        False then) or ``M`` is singular. Sets ``phi``, ``det``, ``ok``."""
        n, m, S, b, A = self.n, self.m, self.S, self.b, self.A
        if self.own:  # W rows and A columns: the components S
            M = [[L[i][j] for j in S] for i in S]
            for r, _i, K in self.springs:
                M[r][r] -= K
            r_ = [g[r] - s0[i] - sum(L[i][j] * b[j] for j in range(n)) for r, i in enumerate(S)]
            nv = [N[i] for i in S]
        else:
            W = self.W
            WL = [[sum(W[r][a] * L[a][j] for a in range(n)) for j in range(n)]
                  for r in range(m)]
            for r, i, K in self.springs:
                WL[r][i] -= K
            M = [[sum(WL[r][j] * A[j][k] for j in range(n)) for k in range(m)] for r in range(m)]
            r_ = [g[r] - sum(W[r][a] * s0[a] for a in range(n))
                  - sum(WL[r][j] * b[j] for j in range(n)) for r in range(m)]
            nv = [sum(W[r][a] * N[a] for a in range(n)) for r in range(m)]
        inv, det = _inverse(M)
        if inv is None:
            self.ok, self.det = False, 0.0
            return None
        p = [sum(inv[r][k] * r_[k] for k in range(m)) for r in range(m)]
        q = [sum(inv[r][k] * nv[k] for k in range(m)) for r in range(m)]
        if self.own:
            a = list(b)
            c = [0.0] * n
            for r, i in enumerate(S):
                a[i] = p[r]
                c[i] = q[r]
        else:
            a = [b[j] + sum(A[j][k] * p[k] for k in range(m)) for j in range(n)]
            c = [sum(A[j][k] * q[k] for k in range(m)) for j in range(n)]
        phi = self._phi(a, c, det)
        if phi is None:
            self.ok, self.det = False, det
            return None
        v = [a[j] - c[j] * phi for j in range(n)]
        gd = self._grad_dot(v, phi, c)
        # one correction: where c phi is much larger than v (a strong coupling through phi),
        # v = a - c phi loses digits to cancellation; a Newton step on the rows, by
        # Sherman-Morrison with the solve's own pieces (M^-1, q, grad(phi) . c), restores them
        vmax = max(abs(x) for x in v)
        # digits lost to cancellation in v = a - c phi: |c_j phi| / |v_j| (phi itself is
        # the root of a quadratic, to a few ulp)
        lost = max((abs(c[j] * phi) / (abs(v[j]) + 1e-300 * vmax) for j in range(n) if c[j]),
                   default=0.0) if vmax else 0.0
        converged = lost <= 1e2
        for _ in range(MAX_CORRECTIONS if not converged else 0):
            res = self._residual(v, s0, L, N, g)
            u = [sum(inv[r][k] * res[k] for k in range(m)) for r in range(m)]
            if self.own:
                Au = [0.0] * n
                for r, i in enumerate(S):
                    Au[i] = u[r]
            else:
                Au = [sum(A[j][k] * u[k] for k in range(m)) for j in range(n)]
            f = self._grad_dot(v, phi, Au) / (1.0 + gd)
            step = [Au[j] - c[j] * f for j in range(n)]
            v = [v[j] - step[j] for j in range(n)]
            phi = self._phi_of(v)
            gd = self._grad_dot(v, phi, c)
            self.corrections += 1
            if max(abs(x) for x in step) <= 1e-13 * vmax:
                converged = True
                break
        if not converged:  # the steps did not fall below 1e-13: accepted only if v holds
            res = self._residual(v, s0, L, N, g)  # the rows to 1e-10 of their terms
            scale = max([abs(L[i][j] * v[j]) for i in range(n) for j in range(n)]
                        + [abs(N[i] * phi) for i in range(n)] + [abs(x) for x in g] + [1e-300])
            if max(abs(x) for x in res) > 1e-10 * scale:  # Newton's method decides (counted)
                self.phi, self.ok, self.det = phi, False, det * (1.0 + gd)
                return None
        self.phi, self.ok = phi, True
        self.det = det * (1.0 + gd)
        self.keep_sign(self.det)
        return v

    def keep_sign(self, det) -> None:
        """Record the sign of the first solve's control determinant (:attr:`ref_sign`)."""
        if self.ref_sign is None and det.real != 0.0:
            self.ref_sign = 1.0 if det.real > 0.0 else -1.0

    def _residual(self, v, s0, L, N, g):
        """Each row's ``W sdot - K v_i - g`` at ``v`` (with ``phi(v)``)."""
        n = self.n
        phi = self._phi_of(v)
        if self._p3:  # (written out: the principal axes)
            v1, v2, v3 = v
            sd = [s0[i] + N[i] * phi + (L[i][0] * v1 + L[i][1] * v2 + L[i][2] * v3)
                  for i in range(3)]
            res = [(w[0] * sd[0] + w[1] * sd[1] + w[2] * sd[2]) - g_
                   for w, g_ in zip(self.W, g)]
        else:
            sd = [s0[i] + N[i] * phi + sum(L[i][j] * v[j] for j in range(n)) for i in range(n)]
            res = [sum(w[a] * sd[a] for a in range(n)) - g_ for w, g_ in zip(self.W, g)]
        for r, i, K in self.springs:
            res[r] -= K * v[i]
        return res

    def _phi_of(self, v):
        dv, tv = self._dev(v)
        if self._p3:
            q = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]
        else:
            q = sum(self.mult[j] * dv[j] * dv[j] for j in range(self.n))
        if self.kind == V_S:
            return q**0.5 if q.real > 0.0 else 0.0 * q
        return q + self.z * tv * tv

    def _dev(self, x):
        if self._p3:  # (the principal axes: every component on the diagonal)
            t = (x[0] + x[1] + x[2]) / 3.0
            return [x[0] - t, x[1] - t, x[2] - t], 3.0 * t
        t = sum(x[j] * self.diag[j] for j in range(self.n)) / 3.0
        return [x[j] - t * self.diag[j] for j in range(self.n)], 3.0 * t

    def _phi(self, a, c, det=1.0):
        """The admissible root ``phi`` of ``phi = phi(a - c phi)`` (module docstring; ``det``
        is ``det(M)``, the factor of the control determinant that decides between two)."""
        mult = self.mult
        if self.kind == V_S:
            da, _ = self._dev(a)
            dc, _ = self._dev(c)
            al = 1.0 - sum(mult[j] * dc[j] * dc[j] for j in range(self.n))
            be = sum(mult[j] * da[j] * dc[j] for j in range(self.n))
            ga = sum(mult[j] * da[j] * da[j] for j in range(self.n))
            disc = be * be + al * ga
            if disc.real < 0.0:
                return None
            sq = disc**0.5
            if al.real > 0.0:  # one root >= 0; the form without cancellation
                return ga / (be + sq) if be.real > 0.0 else (sq - be) / al
            if al == 0.0:
                return ga / (2.0 * be) if be.real > 0.0 else None
            roots = sorted((r for r in ((-be + sq) / al, (-be - sq) / al) if r.real >= 0.0),
                           key=lambda r: r.real)
            if len(roots) < 2:
                return roots[0] if roots else None
            # two: the one whose control determinant det (1 + grad(phi) . c) keeps the
            # stage's sign (module docstring); before any solve, the smaller (F falls there)
            want = self.ref_sign
            if want is None:
                return roots[0]
            for r in roots:
                v = [a[j] - c[j] * r for j in range(self.n)]
                if (det * (1.0 + self._grad_dot(v, r, c))).real * want > 0.0:
                    return r
            return None
        z = self.z
        da, ta = self._dev(a)
        dc, tc = self._dev(c)
        if self._p3:
            Qa = da[0] * da[0] + da[1] * da[1] + da[2] * da[2] + z * ta * ta
            Qc = dc[0] * dc[0] + dc[1] * dc[1] + dc[2] * dc[2] + z * tc * tc
            B = da[0] * dc[0] + da[1] * dc[1] + da[2] * dc[2] + z * ta * tc
        else:
            Qa = sum(mult[j] * da[j] * da[j] for j in range(self.n)) + z * ta * ta
            Qc = sum(mult[j] * dc[j] * dc[j] for j in range(self.n)) + z * tc * tc
            B = sum(mult[j] * da[j] * dc[j] for j in range(self.n)) + z * ta * tc
        h = 1.0 + 2.0 * B
        disc = h * h - 4.0 * Qc * Qa
        if h.real <= 0.0 or disc.real < 0.0:
            return None
        return 2.0 * Qa / (h + disc**0.5)

    def _grad_dot(self, v, phi, c):
        """``grad(phi)(v) . c`` (``d v_s/d v = mult v*/v_s``, 0 at ``v_s = 0``; ``d theta/dv
        = 2 mult v* + 2 z v_ll diag``)."""
        dv, tv = self._dev(v)
        mult = self.mult
        if self._p3:
            dot = dv[0] * c[0] + dv[1] * c[1] + dv[2] * c[2]
        else:
            dot = sum(mult[j] * dv[j] * c[j] for j in range(self.n))
        if self.kind == V_S:
            if phi.real <= 0.0:
                return 0.0
            return dot / phi
        trace_c = (c[0] + c[1] + c[2]) if self._p3 else sum(
            self.diag[j] * c[j] for j in range(self.n))
        return 2.0 * (dot + self.z * tv * trace_c)

    # -- many states -------------------------------------------------------------------
    def solve_batch(self, s0, L, N, g):
        """:meth:`solve` over arrays (every argument's entries arrays over the states, ``g``
        a list of ``m`` arrays or scalars): ``(v, phi, det, ok)`` with ``v`` an ``(n, k)``
        array. Where two roots are admissible (``v_s`` kind, ``|c*| >= 1``) the states are
        marked not ``ok``: the caller solves them one by one (:meth:`solve`). Where ``v = a -
        c phi`` cancels digits (a component near zero, e.g. the volume rate at the critical
        state) ``v`` is kept as it is: exact to rounding of ``|c phi|`` in absolute terms,
        which is what the outputs need; :meth:`solve` corrects the relative digits for the
        right-hand side."""
        n, m, S, b, A = self.n, self.m, self.S, self.b, self.A
        with np.errstate(all="ignore"):
            if self.own:
                M = [[L[i][j] for j in S] for i in S]
                for r, _i, K in self.springs:
                    M[r][r] = M[r][r] - K
                r_ = [g[r] - s0[i] - sum(L[i][j] * b[j] for j in range(n) if b[j])
                      for r, i in enumerate(S)]
                nv = [N[i] for i in S]
            else:
                W = self.W
                WL = [[sum(W[r][a] * L[a][j] for a in range(n) if W[r][a]) for j in range(n)]
                      for r in range(m)]
                for r, i, K in self.springs:
                    WL[r][i] = WL[r][i] - K
                M = [[sum(WL[r][j] * A[j][k] for j in range(n) if A[j][k]) for k in range(m)]
                     for r in range(m)]
                r_ = [g[r] - sum(W[r][a] * s0[a] for a in range(n) if W[r][a])
                      - sum(WL[r][j] * b[j] for j in range(n) if b[j]) for r in range(m)]
                nv = [sum(W[r][a] * N[a] for a in range(n) if W[r][a]) for r in range(m)]
            inv, det = _inverse(M)
            p = [sum(inv[r][k] * r_[k] for k in range(m)) for r in range(m)]
            q = [sum(inv[r][k] * nv[k] for k in range(m)) for r in range(m)]
            zero = 0.0 * det
            a = [b[j] + zero + sum(A[j][k] * p[k] for k in range(m) if A[j][k])
                 for j in range(n)]
            c = [zero + sum(A[j][k] * q[k] for k in range(m) if A[j][k]) for j in range(n)]
            mult, diag = self.mult, self.diag

            def dev(x):
                t = sum(x[j] * diag[j] for j in range(n)) / 3.0
                return [x[j] - t * diag[j] for j in range(n)], 3.0 * t

            da, ta = dev(a)
            dc, tc = dev(c)
            Qa = sum(mult[j] * da[j] * da[j] for j in range(n))
            Qc = sum(mult[j] * dc[j] * dc[j] for j in range(n))
            B = sum(mult[j] * da[j] * dc[j] for j in range(n))
            if self.kind == V_S:
                al = 1.0 - Qc
                disc = B * B + al * Qa
                sq = np.sqrt(np.maximum(disc, 0.0))
                phi = np.where(B > 0.0, Qa / (B + sq), (sq - B) / al)
                ok = (al > 0.0) & (disc >= 0.0)
            else:
                z = self.z
                Qa = Qa + z * ta * ta
                Qc = Qc + z * tc * tc
                B = B + z * ta * tc
                h = 1.0 + 2.0 * B
                disc = h * h - 4.0 * Qc * Qa
                phi = 2.0 * Qa / (h + np.sqrt(np.maximum(disc, 0.0)))
                ok = (h > 0.0) & (disc >= 0.0)
            v = np.array([a[j] - c[j] * phi for j in range(n)], dtype=float)
            dv, tv = dev(list(v))
            if self.kind == V_S:
                gd = np.where(phi > 0.0, sum(mult[j] * dv[j] * c[j] for j in range(n))
                              / np.where(phi > 0.0, phi, 1.0), 0.0)
            else:
                gd = 2.0 * (sum(mult[j] * dv[j] * c[j] for j in range(n))
                            + self.z * tv * sum(diag[j] * c[j] for j in range(n)))
            det_full = det * (1.0 + gd)
            ok = ok & np.isfinite(v).all(axis=0) & np.isfinite(det_full) & (det != 0.0)
        return v, phi, det_full, ok


def principal_solver(system, kind, z=0.0) -> RateSolver:
    """The :class:`RateSolver` of a principal-axes :class:`~gsh_lab.models.element.ElementSystem`
    (its rows, weights, affine set and springs)."""
    if system._general:
        A = np.asarray(system._A, dtype=float).tolist()
    else:
        A = [[1.0 if j == i else 0.0 for i in system.S] for j in range(3)]
    return RateSolver(3, system.S, system.W, A, system._v_known, system._springs, kind, z)



def principal_closure(solver: RateSolver, goal_rates, target=None, pull0=0.0, pull1=0.0):
    """The stage's solve as the callback of the generated right-hand sides
    (:mod:`gsh_lab.models._rates_generated`, principal axes):
    ``solve(t, y, s0_1..3, L_11..L_33, N_1..3, sigma_1..3, lamT) -> (v_1, v_2, v_3, phi)``
    or None (no admissible root: the caller takes the kernel's path, Newton's method).

    ``goal_rates``: each row's prescribed rate (``K`` times the device rate on a spring
    row); ``target(t, y)``: the rows' targets, with the pull ``pull0 + pull1 lamT``
    (``kappa`` and the dense-flow level's ``held_stress_pull``; ``lamT > 0``) of
    :meth:`RateSolver.goal`. The linear algebra is written out for 3 components: held
    stresses of components of their own (1, 2 or 3 rows, indexed directly) and any
    combination (``W``, ``A``, ``b``); the two-root case of ``v_s`` and solves that lose
    digits to cancellation go through :meth:`RateSolver.solve` (which decides and
    corrects them)."""
    S, m, b = solver.S, solver.m, solver.b
    W, A = solver.W, solver.A
    rates = list(goal_rates)
    Ks = [0.0] * m
    for r, _i, K in solver.springs:
        Ks[r] = K
    theta = solver.kind == THETA
    z = solver.z
    own = solver.own
    unit_A = m == 3 and all(A[j][k] == (1.0 if j == k else 0.0) for j in range(3)
                            for k in range(3))
    springs = solver.springs
    pulls = bool(pull0 or pull1)
    i0 = S[0]
    i1 = S[1] if m > 1 else None
    known = [j for j in range(3) if j not in S]
    k0 = known[0] if len(known) == 1 else None
    b1, b2, b3 = b
    nb = [j for j in range(3) if b[j]]  # the nonzero entries of b

    def goal(t, y, sig, lamT):
        pull = pull0 + (pull1 * lamT if pull1 and lamT > 0.0 else 0.0)
        if not pull:
            return rates
        held = [w[0] * sig[0] + w[1] * sig[1] + w[2] * sig[2] for w in W]
        return [g + pull * (tg - h) for g, tg, h in zip(rates, target(t, y), held)]

    def general(t, y, s1, s2, s3, l11, l12, l13, l21, l22, l23, l31, l32, l33, n1, n2, n3,
                g1, g2, g3, lamT):
        v = solver.solve((s1, s2, s3), ((l11, l12, l13), (l21, l22, l23), (l31, l32, l33)),
                         (n1, n2, n3), goal(t, y, (g1, g2, g3), lamT))
        if v is None:
            return None
        return v[0], v[1], v[2], solver.phi

    def solve(t, y, s1, s2, s3, l11, l12, l13, l21, l22, l23, l31, l32, l33, n1, n2, n3,
              g1, g2, g3, lamT):
        g = goal(t, y, (g1, g2, g3), lamT) if pulls else rates
        solver.sigma = (g1, g2, g3)  # the state stress: the residual of the checks reads it
        # a = b + A p, c = A q (module docstring)
        if own:
            L = ((l11, l12, l13), (l21, l22, l23), (l31, l32, l33))
            N = (n1, n2, n3)
            s0 = (s1, s2, s3)
            a = [b1, b2, b3]
            c = [0.0, 0.0, 0.0]
            if m == 1:
                Li = L[i0]
                M = Li[i0] - Ks[0]
                if M == 0.0:
                    solver.ok, solver.det = False, 0.0
                    return None
                a[i0] = (g[0] - s0[i0] - sum(Li[j] * b[j] for j in nb)) / M
                c[i0] = N[i0] / M
                det = M
            elif m == 2:
                L0, L1 = L[i0], L[i1]
                m00, m01, m10, m11 = L0[i0] - Ks[0], L0[i1], L1[i0], L1[i1] - Ks[1]
                det = m00 * m11 - m01 * m10
                if det == 0.0:
                    solver.ok, solver.det = False, 0.0
                    return None
                bk = b[k0]
                r0 = g[0] - s0[i0] - L0[k0] * bk
                r1 = g[1] - s0[i1] - L1[k0] * bk
                inv = 1.0 / det
                a[i0] = (m11 * r0 - m01 * r1) * inv
                a[i1] = (m00 * r1 - m10 * r0) * inv
                c[i0] = (m11 * N[i0] - m01 * N[i1]) * inv
                c[i1] = (m00 * N[i1] - m10 * N[i0]) * inv
            else:  # every component held: the 3 x 3 system by its adjugate
                m11, m22, m33 = l11 - Ks[0], l22 - Ks[1], l33 - Ks[2]
                A1 = m22 * m33 - l23 * l32
                A2 = l23 * l31 - l21 * m33
                A3 = l21 * l32 - m22 * l31
                det = m11 * A1 + l12 * A2 + l13 * A3
                if det == 0.0:
                    solver.ok, solver.det = False, 0.0
                    return None
                i = 1.0 / det
                r1, r2, r3 = g[0] - s1, g[1] - s2, g[2] - s3
                B1, B2, B3 = l13 * l32 - l12 * m33, m11 * m33 - l13 * l31, l12 * l31 - m11 * l32
                C1, C2, C3 = l12 * l23 - l13 * m22, l13 * l21 - m11 * l23, m11 * m22 - l12 * l21
                a = [(A1 * r1 + B1 * r2 + C1 * r3) * i, (A2 * r1 + B2 * r2 + C2 * r3) * i,
                     (A3 * r1 + B3 * r2 + C3 * r3) * i]
                c = [(A1 * n1 + B1 * n2 + C1 * n3) * i, (A2 * n1 + B2 * n2 + C2 * n3) * i,
                     (A3 * n1 + B3 * n2 + C3 * n3) * i]
        else:  # combinations: M = W L A (m x m), r = g - W s0 - W L b, W N
            WL = [[w[0] * l11 + w[1] * l21 + w[2] * l31, w[0] * l12 + w[1] * l22 + w[2] * l32,
                   w[0] * l13 + w[1] * l23 + w[2] * l33] for w in W]
            for r_, i_, K in springs:
                WL[r_][i_] -= K
            M = WL if unit_A else [[row[0] * A[0][k] + row[1] * A[1][k] + row[2] * A[2][k]
                                    for k in range(m)] for row in WL]
            inv, det = _inverse(M)
            if inv is None:
                solver.ok, solver.det = False, 0.0
                return None
            r = [g[n] - (w[0] * s1 + w[1] * s2 + w[2] * s3)
                 - (row[0] * b1 + row[1] * b2 + row[2] * b3)
                 for n, (w, row) in enumerate(zip(W, WL))]
            nv = [w[0] * n1 + w[1] * n2 + w[2] * n3 for w in W]
            if m == 3:
                (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = inv
                p = [i00 * r[0] + i01 * r[1] + i02 * r[2], i10 * r[0] + i11 * r[1] + i12 * r[2],
                     i20 * r[0] + i21 * r[1] + i22 * r[2]]
                q = [i00 * nv[0] + i01 * nv[1] + i02 * nv[2],
                     i10 * nv[0] + i11 * nv[1] + i12 * nv[2],
                     i20 * nv[0] + i21 * nv[1] + i22 * nv[2]]
            else:
                p = [sum(inv[n][k] * r[k] for k in range(m)) for n in range(m)]
                q = [sum(inv[n][k] * nv[k] for k in range(m)) for n in range(m)]
            if unit_A:  # every component stress-controlled: v = xi
                a, c = p, q
            else:
                a = [b[j] + sum(A[j][k] * p[k] for k in range(m)) for j in range(3)]
                c = [sum(A[j][k] * q[k] for k in range(m)) for j in range(3)]
        a1, a2, a3 = a
        c1, c2, c3 = c
        ma = (a1 + a2 + a3) / 3.0
        da1, da2, da3 = a1 - ma, a2 - ma, a3 - ma
        Qa = da1 * da1 + da2 * da2 + da3 * da3
        if theta and not (c1 or c2 or c3):  # sdot does not depend on theta (T_alpha = 0)
            phi = Qa + 9.0 * z * ma * ma
            solver.phi, solver.ok, solver.det = phi, True, det
            if solver.ref_sign is None:
                solver.keep_sign(det)
            return a1, a2, a3, phi
        mc = (c1 + c2 + c3) / 3.0
        dc1, dc2, dc3 = c1 - mc, c2 - mc, c3 - mc
        Qc = dc1 * dc1 + dc2 * dc2 + dc3 * dc3
        B = da1 * dc1 + da2 * dc2 + da3 * dc3
        if theta:
            Qa += 9.0 * z * ma * ma
            Qc += 9.0 * z * mc * mc
            B += 9.0 * z * ma * mc
            h = 1.0 + 2.0 * B
            disc = h * h - 4.0 * Qc * Qa
            if h <= 0.0 or disc < 0.0:
                solver.ok = False
                return None
            phi = 2.0 * Qa / (h + disc**0.5)
        else:
            al = 1.0 - Qc
            disc = B * B + al * Qa
            if al <= 0.0 or disc < 0.0:  # no root, or two: the general solve decides
                return general(t, y, s1, s2, s3, l11, l12, l13, l21, l22, l23, l31, l32, l33,
                               n1, n2, n3, g1, g2, g3, lamT)
            sq = disc**0.5
            phi = Qa / (B + sq) if B > 0.0 else (sq - B) / al
        v1, v2, v3 = a1 - c1 * phi, a2 - c2 * phi, a3 - c3 * phi
        # digits lost to cancellation in v = a - c phi (|c_j phi| > 100 |v_j|): corrected
        # by the general solve
        if phi and ((c1 and abs(c1 * phi) > 1e2 * abs(v1)) or (c2 and abs(c2 * phi) > 1e2
                                                                 * abs(v2))
                    or (c3 and abs(c3 * phi) > 1e2 * abs(v3))):
            return general(t, y, s1, s2, s3, l11, l12, l13, l21, l22, l23, l31, l32, l33,
                           n1, n2, n3, g1, g2, g3, lamT)
        mv = (v1 + v2 + v3) / 3.0
        gc = (v1 - mv) * dc1 + (v2 - mv) * dc2 + (v3 - mv) * dc3
        if theta:
            gd = 2.0 * (gc + 3.0 * z * mv * (c1 + c2 + c3))
        else:
            gd = gc / phi if phi > 0.0 else 0.0
        solver.phi, solver.ok, solver.det = phi, True, det * (1.0 + gd)
        if solver.ref_sign is None:
            solver.keep_sign(solver.det)
        return v1, v2, v3, phi

    return solve


def single_row_closure(solver: RateSolver, goal_rate: float, target=None, pull0=0.0):
    """The callback of the generated simple-shear right-hand sides
    (:mod:`gsh_lab.models._tensor_rates_generated`): one held component ``i`` of its own
    (``solver.S == [i]``), ``n`` components (Voigt), the others strain-rate driven:
    ``solve(t, y, s0_i, L_i1..L_in, N_i, sigma_i) -> (v_i, phi)`` or None (no admissible
    root; the caller takes the kernel's path). ``pull0``: the drift correction ``kappa``
    towards ``target(t, y)[0]``."""
    n, (i,) = solver.n, solver.S
    b, mult, diag = solver.b, solver.mult, solver.diag
    theta, z = solver.kind == THETA, solver.z
    others = [j for j in range(n) if j != i and b[j]]
    tb = sum(b[j] * diag[j] for j in range(n))

    def fallback(t, y, s0, L, N, sig):
        Lfull = [[0.0] * n for _ in range(n)]
        Lfull[i] = list(L)
        s0f, Nf = [0.0] * n, [0.0] * n
        s0f[i], Nf[i] = s0, N
        goal = [goal_rate + (pull0 * (target(t, y)[0] - sig) if pull0 else 0.0)]
        v = solver.solve(s0f, Lfull, Nf, goal)
        return None if v is None else (v[i], solver.phi)

    def solve(t, y, s0, *rest):
        L, N, sig = rest[:n], rest[n], rest[n + 1]
        M = L[i]
        if M == 0.0:
            solver.ok, solver.det = False, 0.0
            return None
        g = goal_rate + (pull0 * (target(t, y)[0] - sig) if pull0 else 0.0)
        ai = (g - s0 - sum(L[j] * b[j] for j in others)) / M
        ci = N / M
        # a = b with a_i, c = ci e_i; their deviators (Voigt, with multiplicities)
        ta = (tb + ai * diag[i]) / 3.0
        tc = ci * diag[i] / 3.0
        Qa = Qc = B = 0.0
        for j in range(n):
            aj = (ai if j == i else b[j]) - ta * diag[j]
            cj = (ci if j == i else 0.0) - tc * diag[j]
            Qa += mult[j] * aj * aj
            Qc += mult[j] * cj * cj
            B += mult[j] * aj * cj
        if theta:
            Qa += 9.0 * z * ta * ta
            Qc += 9.0 * z * tc * tc
            B += 9.0 * z * ta * tc
            h = 1.0 + 2.0 * B
            disc = h * h - 4.0 * Qc * Qa
            if h <= 0.0 or disc < 0.0:
                solver.ok = False
                return None
            phi = 2.0 * Qa / (h + disc**0.5)
        else:
            al = 1.0 - Qc
            disc = B * B + al * Qa
            if al <= 0.0 or disc < 0.0:
                return fallback(t, y, s0, L, N, sig)
            sq = disc**0.5
            phi = Qa / (B + sq) if B > 0.0 else (sq - B) / al
        vi = ai - ci * phi
        if ci and abs(ci * phi) > 1e2 * abs(vi):
            return fallback(t, y, s0, L, N, sig)  # digits lost: corrected there
        # grad(phi) . c (c = ci e_i): the v-deviator's i component
        tv = (tb + vi * diag[i]) / 3.0
        dvi = vi - tv * diag[i]
        if theta:
            gd = 2.0 * (mult[i] * dvi * ci + z * 3.0 * tv * ci * diag[i])
        else:
            gd = mult[i] * dvi * ci / phi if phi > 0.0 else 0.0
        solver.phi, solver.ok, solver.det = phi, True, M * (1.0 + gd)
        if solver.ref_sign is None:
            solver.keep_sign(solver.det)
        return vi, phi

    return solve
