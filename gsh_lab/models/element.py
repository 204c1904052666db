"""A uniform element under mixed control: the closed ODE system a solver integrates.

Each principal component is either *strain-rate controlled* (its rate is
given) or *stress controlled* (its stress follows ``target + rate * tau``,
``tau`` the time since the stage start). The unknown rates of the
stress-controlled components are solved inside the right-hand side so that

    d sigma_i/dt = target_rate_i  [+ kappa (target_i(t) - sigma_i)]   for every stress-controlled i,

in closed form where the level's stress rate has the structure
``s0 + L v + N phi(v)`` (:mod:`gsh_lab.models.rates`: every level; the dense-flow
level with a viscous stress has it at a given scalar ``mu = d(eta1 T_g)/dt``, found
by secant steps, :meth:`ElementSystem._closed_viscous`), by Newton's method on the
level's analytic ``d sigma/dt`` and ``d(d sigma/dt)/dv`` as the checked fallback
(counted per stage: ``rate_solves_closed``, ``newton_fallbacks``).
``kappa`` [1/s] is an optional drift correction, 0 by default: with it off the
constraint residual measures the integration error alone.

The right-hand side the solvers call is generated (:mod:`gsh_lab.models._rates_generated`,
``tools/generate_element_rates.py``: the stress rate's structure, the stage's closed-form
solve as a callback, then ``dy/dt``) wherever the state lies in the physical domain; the
kernel's hand-written equations (with their floors) remain the reference and the path
elsewhere. An axisymmetric stage of the relaxational level with ``T_alpha = 0`` (the radial
components held alike, the axial one strain-rate driven, held or behind a spring) takes a
shorter generated form at axisymmetric states (:meth:`ElementSystem._axisymmetric_fast`,
``tools/generate_axisymmetric_rates.py``; ``solver.fast_path`` switches it off with the
hypoplastic fast path).

One rate solve per checked state (:meth:`ElementSystem.at`) serves the checks after a step
(rates, residual, control determinant) and the outputs there; on an output grid the checks,
events and outputs are vectorised (:meth:`ElementSystem.batch_at`,
:meth:`ElementSystem.collect_batch`; :mod:`gsh_lab.models.outputs`).

The Jacobian handed to implicit solvers (:meth:`ElementSystem.jacobian`) is
exact: the partial derivatives of the level's equations at fixed rates are
generated with sympy (``tools/generate_element_partials.py``, module
:mod:`gsh_lab.models._element_generated`) and the solved rates of mixed control
enter by the implicit function theorem. Where those partials do not describe
the kernel (a floor active) it falls back to a complex-step derivative of the
closed right-hand side (:meth:`ElementSystem.jacobian_complex_step`; exact to
rounding, one complex rate solve per state component).

*Combined controls* (the triaxial measures of ``docs/protocol.md``: ``p``, ``q``,
``sigma_s`` held together with the volume or another component): a stress drive
holds any fixed combination ``sum_k w_k sigma_k`` (its ``weights``), and a
strain-rate drive may prescribe a combination ``sum_k w_k eps_k`` (e.g. the volume,
``w = (1, 1, 1)``, or equal radial rates, ``w = (1, -1, 0)`` at rate 0). Where every
strain-rate drive is a component's own, the unknowns are the rates of the
stress-controlled components (the common case). Otherwise the strain-rate rows
``C v = c`` leave the affine set ``v = b + A xi`` (``A`` an orthonormal basis of the
null space of ``C``, ``b`` its least-norm solution, both fixed for the stage) and the
stress rows are solved for ``xi``; the Jacobian is the same implicit-function-theorem
one with ``d v/d xi = A`` in place of the selection of the unknown components.

A *spring* component (a soft spring between a loading device and the sample,
paper Sec. "Soft Springs versus Step Motors") holds
``d sigma_i/dt = K (v_device - v_i)`` (compression-positive rates) in the same
Newton solve: its row gains ``-K`` on the diagonal, so it stays solvable past a
peak as long as the sample's softening is slower than ``K``.

Sign conventions: this module speaks the paper's language (tension-positive
rates and strains, compression-positive stress). :func:`to_user` is the one
place where strains become compression-positive.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from gsh_lab.models.base import Kernel
from gsh_lab.models.principal import deviator

STRAIN_RATE = "strain_rate"
STRESS = "stress"
#: a soft spring between a loading device and the sample (paper, Sec. "Soft Springs versus
#: Step Motors"): ``d sigma_i/dt = K (v_device - v_i)`` (compression-positive rates)
SPRING = "spring"

_NEWTON_MAXITER = 40
#: secant steps of the viscous dense-flow solve (:meth:`ElementSystem._closed_viscous`)
_VISCOUS_MAXITER = 12
_COMPLEX_STEP = 1e-30


@dataclass(frozen=True)
class Drive:
    """Resolved control of one principal component for one stage.

    kind : ``strain_rate``, ``stress`` or ``spring``
    rate : compression-positive strain rate [1/s] (strain_rate) or stress rate [Pa/s] (stress)
    target : compression-positive stress at the stage start [Pa] (stress only)
    weights : for a stress drive, the combination ``sum_k w_k sigma_k`` it holds (default:
        the component's own stress). ``(1/3, 1/3, 1/3)`` holds the mean stress ``p``;
        ``(1, -1, 0)`` with target 0 keeps ``sigma_xx = sigma_yy``; ``(-1/2, -1/2, 1)``
        holds ``q``. For a strain-rate drive, the combination ``sum_k w_k eps_k``
        (compression-positive) that changes at ``rate``: ``(1, 1, 1)`` is the volume
        ``eps_v``, ``(1, -1, 0)`` at rate 0 keeps the radial rates equal (default: the
        component's own strain). The drives then no longer map one to one onto the
        components (see the module docstring); a spring needs that they do.
    stiffness : spring only: ``K`` [Pa per unit strain] of the spring between the device and
        the sample. For ``kind == "spring"``, ``rate`` is the device's compression-positive
        strain rate [1/s] (device displacement over the sample length), ``target`` the
        component's stress at the stage start and ``strain0`` its compression-positive strain
        there; the stress then follows
        ``sigma = target + K (rate tau - (eps - strain0))``, held in rate form as
        ``d sigma/dt = K (rate - d eps/dt)``.
    """

    kind: str
    rate: float = 0.0
    target: float = 0.0
    weights: tuple[float, float, float] | None = None
    stiffness: float = 0.0
    strain0: float = 0.0
    #: what the drive holds, for the stage statistics (``stress_controlled``): e.g. ``q``;
    #: empty: the component's name
    label: str = ""


def to_user(strain_tension_positive):
    """Internal (tension-positive) strains or rates -> the user's compression-positive ones."""
    return 0.0 - np.asarray(strain_tension_positive)  # 0.0 - x: no negative zeros


def diagonal_tensors(diagonals) -> np.ndarray:
    """Principal values ``(n, 3)`` as tensors ``(n, 3, 3)`` in fixed principal axes, the
    off-diagonal components +0.0 (``d[:, :, None] * eye`` would give -0.0 next to a
    negative value; a sweep's packed file stores a tensor as its diagonal only if every
    off-diagonal component is +0.0)."""
    d = np.asarray(diagonals, dtype=float)
    out = np.zeros((len(d), 3, 3))
    i = np.arange(3)
    out[:, i, i] = d
    return out


def _solve_small(J, F):
    """Solve a small ``J x = F`` (the held-stress rows: up to 3 in principal axes, 6 on the
    tensor element) by Gaussian elimination with pivoting (float or complex, no numpy)."""
    n = len(F)
    if n == 1:
        return [F[0] / J[0][0]]
    A = [list(row) + [F[i]] for i, row in enumerate(J)]
    for k in range(n):
        piv = max(range(k, n), key=lambda i: abs(A[i][k]))
        A[k], A[piv] = A[piv], A[k]
        akk = A[k][k]
        for i in range(k + 1, n):
            f = A[i][k] / akk
            if f != 0.0:
                for j in range(k, n + 1):
                    A[i][j] -= f * A[k][j]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        s = A[i][n]
        for j in range(i + 1, n):
            s -= A[i][j] * x[j]
        x[i] = s / A[i][i]
    return x


def _det_small(J):
    n = len(J)
    if n == 1:
        return J[0][0]
    if n == 2:
        return J[0][0] * J[1][1] - J[0][1] * J[1][0]
    return (
        J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1])
        - J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0])
        + J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0])
    )


def _rate_basis(drives, n_stress: int):
    """``(A, b)`` of the affine set ``v = b + A xi`` that the strain-rate drives allow
    (tension-positive rates; ``A`` 3 x ``n_stress`` with orthonormal columns, ``b`` the
    least-norm solution); ValueError if the prescribed combinations are dependent."""
    rows = [(d.weights or tuple(1.0 if k == i else 0.0 for k in range(3)), -d.rate)
            for i, d in enumerate(drives) if d.kind == STRAIN_RATE]
    C = np.array([w for w, _ in rows], dtype=float).reshape(len(rows), 3)
    c = np.array([r for _, r in rows], dtype=float)
    _, sv, Vt = np.linalg.svd(C)
    if len(rows) + n_stress != 3 or (len(sv) and sv.min() <= 1e-12 * sv.max()):
        raise ValueError("the strain-rate drives prescribe dependent combinations")
    b = np.linalg.lstsq(C, c, rcond=None)[0] if len(rows) else np.zeros(3)
    return Vt[len(rows):].T.copy(), [float(a) for a in b]


#: grids of at most this many states are evaluated state by state (numpy's per-call
#: overhead is larger than the arithmetic there)
SMALL_GRID = 24


def _nearly_axisymmetric(y, tol: float) -> bool:
    """Are the radial components of the state ``y`` equal to ``tol`` of the largest strain
    (the elastic strains: of the largest elastic strain)? The check of the axisymmetric form
    (:meth:`ElementSystem._axisymmetric_fast`) where they are not equal exactly, as after a
    Newton correction with pivoting."""
    return (abs(y[0] - y[1]) <= tol * (max(abs(y[0]), abs(y[2])) or 1.0)
            and abs(y[3] - y[4]) <= tol * max(abs(y[3]), abs(y[5])))


class ElementSystem:
    """Closed right-hand side, Jacobian and control diagnostics for one stage."""

    #: :func:`gsh_lab.lab.observe` hands the outputs over to :meth:`observe`
    computes_outputs = True

    def __init__(self, kernel: Kernel, drives, t_start: float, kappa: float = 0.0,
                 T_a: float = 0.0, fast_path: bool = False):
        if len(drives) != 3:
            raise ValueError("an element needs one drive per principal component")
        self.kernel = kernel
        self.drives = tuple(drives)
        self.t_start = float(t_start)
        self.kappa = float(kappa)
        self.Ta2 = float(T_a) ** 2  # ambient temperature of the stage, squared
        self.S = [i for i, d in enumerate(self.drives) if d.kind in (STRESS, SPRING)]
        # springs: (row of the constraint, component, K); their row holds
        # d sigma_i/dt - K v_i = K v_device (v_i tension-positive, v_device compression-positive)
        self._springs = [(n, i, self.drives[i].stiffness) for n, i in enumerate(self.S)
                         if self.drives[i].kind == SPRING]
        # the stress combination each stress drive holds (rows of the constraint matrix)
        self.W = [
            self.drives[i].weights or tuple(1.0 if k == i else 0.0 for k in range(3))
            for i in self.S
        ]
        # combined strain-rate rows (module docstring): v = b + A xi, else A selects S
        self._general = any(d.kind == STRAIN_RATE and d.weights is not None
                            for d in self.drives)
        if self._general:
            self._A, b = _rate_basis(self.drives, len(self.S))
            if self._springs:
                raise ValueError("a spring needs the other strain-rate drives to be "
                                 "components' own")
            self._Al = self._A.tolist()
            self._v_known = b
        else:  # (self._A: built when needed)
            # internal (tension-positive) rates of the strain-controlled components
            self._v_known = [(-d.rate if d.kind == STRAIN_RATE else 0.0) for d in self.drives]
        self._v_cache = self._initial_guess()
        self._v_at = None  # (t, y bytes, converged) of the last rhs: its v is reused
        # (self._solver: the closed-form solve, built when needed)
        self._goal_rates = [self.drives[i].rate for i in self.S]
        for n, _i, K in self._springs:
            self._goal_rates[n] *= K
        #: may the axisymmetric fast path (gsh_lab.models.axisymmetric) stand in where it
        #: applies (the protocol's solver.fast_path)? Then the checks at an axisymmetric state
        #: use its closed forms (reduced)
        self.fast_path = bool(fast_path)
        self._reduced = False  # the fast system (built on the first reduced call)
        self._fast = None  # the generated right-hand side (built on the first rhs)
        self._fast_built = False
        self._state = None  # the generated state(y) (stress, density, Delta, u_s^2, alpha)
        self._at_last = None  # (t, y, evaluation) of the last state checked (at)
        self._state_last = None  # (y, state(y), y object) of the last state_at
        self.fast_calls = 0  # right-hand sides on the generated path
        self.axisymmetric_calls = 0  # ... of them on its axisymmetric form (_axisymmetric_fast)
        self._axisymmetric = None  # (generated function, its arguments) of that form
        self._last_closed = False  # was the last rate solve the closed-form one?
        self._viscous_closure = None  # the closed-form solve of _closed_viscous, when built
        self.closed_solves = 0  # rate solves in closed form
        self.newton_fallbacks = 0  # ... by Newton's method (no structure, or no root)
        self.newton_failures = 0
        self.newton_iterations = 0
        self.converged = True  # did the last rate solve converge?
        # the generated partials are built on the first Jacobian: the module is large (its
        # import takes ~0.1 s), and a stage on the fast path or an explicit method needs none
        self._partials_built = False
        self._partials_fn = None
        self.jacobian_exact = 0  # Jacobians by the implicit function theorem
        self.jacobian_fallbacks = 0  # ... by complex step (a floor active, rates not solved)

    @functools.cached_property
    def _W(self):
        """The held rows' weights as an (m, 3) array."""
        return np.array(self.W, dtype=float).reshape(len(self.S), 3)

    @functools.cached_property
    def _A(self):
        """The columns of the unknown rates (3, m): the stress-controlled components (an
        affine set's basis in the combined case, set in ``__init__``)."""
        return np.eye(3)[:, self.S]

    @functools.cached_property
    def _solver(self):
        """The closed-form solve (:mod:`gsh_lab.models.rates`) where the level's stress rate
        has the structure ``s0 + L v + N phi(v)``, None otherwise (Newton's method, the
        checked fallback, then solves every state)."""
        kind = getattr(self.kernel, "RATE_STRUCTURE", None)
        if not self.S or kind is None:
            return None
        from gsh_lab.models.rates import principal_solver

        return principal_solver(self, kind, getattr(self.kernel, "z", 0.0))

    def _initial_guess(self):
        """Unknown rates: half the mean known rate, opposite in sign (lateral expansion
        under axial compression, contraction under extension); 1e-6 /s if none is known."""
        v = list(self._v_known)
        if self._general:  # the least-norm rates of the prescribed combinations
            return v
        known = [v[i] for i in range(3) if i not in self.S]
        mean = sum(known) / len(known) if known else 0.0
        guess = -0.5 * mean if mean != 0.0 else 1e-6
        for i in self.S:
            v[i] = guess
        return v

    # -- stress targets ----------------------------------------------------
    def target(self, t, y=None):
        """Stress targets of the stress-controlled components at time ``t``; a spring's
        target depends on the sample's strain, so it needs the state ``y``."""
        tau = t - self.t_start
        out = []
        for i in self.S:
            d = self.drives[i]
            if d.kind == SPRING:
                eps = -y[i]  # compression-positive (complex-safe: the Jacobian sees it)
                out.append(d.target + d.stiffness * (d.rate * tau - (eps - d.strain0)))
            else:
                out.append(d.target + d.rate * tau)
        return out

    def device_strain(self, t, y):
        """Compression-positive device strains: ``strain0 + rate tau`` on spring components,
        the sample's own strain on the others (a stiff device)."""
        tau = t - self.t_start
        return [d.strain0 + d.rate * tau if d.kind == SPRING else -float(y[i])
                for i, d in enumerate(self.drives)]

    def residual(self, t, y):
        """Largest relative deviation of a stress-controlled component from its target."""
        if not self.S:
            return 0.0
        s = self.at(t, y)[4]  # the total stress (dense flow: at the solved rates)
        size = max(abs(a) for a in s)
        worst = 0.0
        for w, tgt in zip(self.W, self.target(t, y)):
            held = w[0] * s[0] + w[1] * s[1] + w[2] * s[2]
            worst = max(worst, abs(held - tgt) / max(abs(tgt), size, 1.0))
        return worst

    # -- rates ---------------------------------------------------------------
    def solve_rates(self, t, y, c=None, guess=None, need_J=False):
        """Principal strain rates (tension-positive) with the stress targets held.

        Returns ``(v, ydot, sdot, J)``; ``J = d sdot/d v`` only if ``need_J`` (else None).
        """
        k = self.kernel
        if c is None:
            c = k.prepare(y, self.Ta2)
        S = self.S
        if self._general:
            return self._solve_combined(t, y, c, guess, need_J)
        v = list(self._v_cache if guess is None else guess)
        for i in range(3):
            if i not in S:
                v[i] = self._v_known[i]
        if not S:
            ydot, sdot, J = k.evaluate(c, v, need_J)
            return v, ydot, sdot, J
        if self._solver is not None:
            got = self._closed(t, y, c, need_J)
            if got is not None:
                return got
        self.newton_fallbacks += 1
        self._last_closed = False
        W = self.W
        goal = list(self._goal_rates)
        kv = k.constraint_rate(c)  # > 0 where the stress depends on v (dense flow)
        if self.kappa and not kv:
            sigma = k.stress(c)
            for n, (w, tgt) in enumerate(zip(W, self.target(t, y))):
                held = w[0] * sigma[0] + w[1] * sigma[1] + w[2] * sigma[2]
                goal[n] += self.kappa * (tgt - held)
        converged = False
        for _ in range(_NEWTON_MAXITER):
            ydot, sdot, J = k.evaluate(c, v)
            self.newton_iterations += 1
            F = [w[0] * sdot[0] + w[1] * sdot[1] + w[2] * sdot[2] - g for w, g in zip(W, goal)]
            Jss = [[w[0] * J[0][j] + w[1] * J[1][j] + w[2] * J[2][j] for j in S] for w in W]
            for n, i, K in self._springs:
                F[n] -= K * v[i]
                Jss[n][n] -= K
            if kv:
                self._pull_to_target(c, v, kv + self.kappa, t, y, F, Jss)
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

    def _closed(self, t, y, c, need_J):
        """The closed-form solve (:mod:`gsh_lab.models.rates`): ``(v, ydot, sdot, J)``, or
        None where the kernel gives no structure here or no admissible root exists."""
        k = self.kernel
        st = k.rate_structure(c)
        if st is None:
            vst = getattr(k, "viscous_structure", None)
            return self._closed_viscous(t, y, c, need_J, vst(c)) if vst is not None else None
        pull = k.constraint_rate(c) + self.kappa  # a held total stress pulled to its target
        if pull:
            sigma = k.stress(c)
            held = [w[0] * sigma[0] + w[1] * sigma[1] + w[2] * sigma[2] for w in self.W]
            goal = self._solver.goal(self._goal_rates, pull, self.target(t, y), held)
        else:
            goal = self._goal_rates
        v = self._solver.solve(st[0], st[1], st[2], goal)
        if v is None:
            return None
        self.closed_solves += 1
        self.converged = self._last_closed = True
        ydot, sdot, J = k.evaluate(c, v, need_J)
        return v, ydot, sdot, J

    def _closed_viscous(self, t, y, c, need_J, vst):
        """:meth:`_closed` for a held total stress with a viscous stress (dense flow,
        ``eta1 > 0``; :meth:`DenseFlowKernel.viscous_structure`): at a given scalar ``mu =
        d(eta1 T_g)/dt`` the held rows are linear in ``v`` up to ``theta`` -- the closed-form
        solve with ``L + (mu + pull eta1 T_g) P`` -- and ``mu = G0 + G1 v_ll + G2 theta`` of
        the rates it gives is a scalar fixed point, found by secant steps from the last
        solve's ``mu``. None (Newton's method decides) where a solve has no admissible
        root or the iteration does not settle in :data:`_VISCOUS_MAXITER` steps. The
        control determinant is then that of ``d sdot/d v`` (``_last_closed`` False), as
        after Newton's method."""
        if vst is None:
            return None
        k, solver = self.kernel, self._solver
        s0, L, N, G0, G1, G2, eta1T = vst
        closure = self._viscous_closure
        if closure is None:
            from gsh_lab.models.rates import principal_closure

            closure = self._viscous_closure = principal_closure(
                solver, self._goal_rates, self.target, self.kappa, float(k.pull))
        lamT = c[5]
        pull = k.constraint_rate(c) + self.kappa
        sig = k.stress(c) if pull else (0.0, 0.0, 0.0)
        zP = k.z - 1.0 / 3.0
        base = pull * eta1T
        (l11, l12, l13), (l21, l22, l23), (l31, l32, l33) = L
        size = max(abs(a) for row in L for a in row) + abs(base)

        real = not isinstance(c[0], complex)  # (the complex-step Jacobian: the general solve)
        if not real:
            held = [w[0] * sig[0] + w[1] * sig[1] + w[2] * sig[2] for w in self.W]
            goal = (solver.goal(self._goal_rates, pull, self.target(t, y), held) if pull
                    else self._goal_rates)

        def rates_at(mu):
            m = base + mu  # sdot + pull sigma_v = ... + (L + m P) v, P = -(delta + z - 1/3)
            d, o = m * (1.0 + zP), m * zP
            Lm = (l11 - d, l12 - o, l13 - o, l21 - o, l22 - d, l23 - o, l31 - o, l32 - o, l33 - d)
            if real:
                got = closure(t, y, *s0, *Lm, *N, *sig, lamT)
                if got is None:
                    return None, None
                v, phi = got[:3], got[3]
            else:
                v = solver.solve(s0, (Lm[:3], Lm[3:6], Lm[6:]), N, goal)
                if v is None:
                    return None, None
                phi = solver.phi
            return v, G0 + G1 * (v[0] + v[1] + v[2]) + G2 * phi - mu

        v0 = [float(a.real) for a in self._v_cache]  # (the start of the iteration only)
        ell0 = v0[0] + v0[1] + v0[2]
        w0 = [a - ell0 / 3.0 for a in v0]
        mu0 = G0 + G1 * ell0 + G2 * (w0[0] ** 2 + w0[1] ** 2 + w0[2] ** 2 + k.z * ell0 ** 2)
        v, h0 = rates_at(mu0)
        if v is None:
            return None
        mu1 = mu0 + h0  # a fixed-point step, then secant steps on h(mu) = G(v(mu)) - mu
        for _ in range(_VISCOUS_MAXITER):
            v1, h1 = rates_at(mu1)
            if v1 is None:
                return None
            step = max(abs(v1[j] - v[j]) for j in range(3))
            vmax = max(abs(a) for a in v1)
            v = v1
            if (step <= 1e-13 * vmax or vmax == 0.0) and abs(h1) <= 1e-12 * (size + abs(mu1)):
                break
            if h1 == h0:
                return None
            mu0, mu1, h0 = mu1, mu1 - h1 * (mu1 - mu0) / (h1 - h0), h1
        else:
            return None
        self.closed_solves += 1
        self.converged = True
        self._last_closed = False  # the determinant: of d sdot/d v, as after Newton's method
        ydot, sdot, J = k.evaluate(c, v, need_J)
        return v, ydot, sdot, J

    def _solve_combined(self, t, y, c, guess, need_J):
        """:meth:`solve_rates` where strain-rate drives prescribe combinations of rates:
        Newton's method on ``xi`` of ``v = b + A xi`` (module docstring)."""
        k = self.kernel
        if self._solver is not None:
            got = self._closed(t, y, c, need_J)
            if got is not None:
                return got
        self.newton_fallbacks += 1
        self._last_closed = False
        A, b, W = self._Al, self._v_known, self.W
        m = len(self.S)
        g0 = self._v_cache if guess is None else guess
        d0 = [g0[j] - b[j] for j in range(3)]  # the guess projected onto the affine set
        xi = [A[0][n] * d0[0] + A[1][n] * d0[1] + A[2][n] * d0[2] for n in range(m)]
        v = [b[j] + sum(A[j][n] * xi[n] for n in range(m)) for j in range(3)]
        goal = [self.drives[i].rate for i in self.S]
        kv = k.constraint_rate(c)
        if self.kappa and not kv:
            sigma = k.stress(c)
            for n, (w, tgt) in enumerate(zip(W, self.target(t, y))):
                goal[n] += self.kappa * (tgt - (w[0] * sigma[0] + w[1] * sigma[1]
                                                + w[2] * sigma[2]))
        converged = False
        for _ in range(_NEWTON_MAXITER):
            ydot, sdot, J = k.evaluate(c, v)
            self.newton_iterations += 1
            F = [w[0] * sdot[0] + w[1] * sdot[1] + w[2] * sdot[2] - g for w, g in zip(W, goal)]
            JA = [[J[a][0] * A[0][n] + J[a][1] * A[1][n] + J[a][2] * A[2][n] for n in range(m)]
                  for a in range(3)]
            Jss = [[w[0] * JA[0][n] + w[1] * JA[1][n] + w[2] * JA[2][n] for n in range(m)]
                   for w in W]
            if kv:
                self._pull_to_target(c, v, kv + self.kappa, t, y, F, Jss)
            try:
                dxi = _solve_small(Jss, F)
            except (ZeroDivisionError, OverflowError):
                break
            for n in range(m):
                xi[n] -= dxi[n]
            step = max(abs(sum(A[j][n] * dxi[n] for n in range(m))) for j in range(3))
            v = [b[j] + sum(A[j][n] * xi[n] for n in range(m)) for j in range(3)]
            vmax = max(abs(a) for a in v)
            if step <= 1e-13 * vmax or vmax == 0.0:
                converged = True
                ydot, sdot, J = k.evaluate(c, v, need_J)
                break
        self.converged = converged
        if not converged:
            self.newton_failures += 1
        return v, ydot, sdot, J

    def _pull_to_target(self, c, v, rate, t, y, F, Jss):
        """``F_n += rate (held total stress - target)``, the viscous stress taken at ``v``:
        a stabilized rate form for a stress that depends on ``v`` (exact once stationary;
        see :mod:`gsh_lab.models.dense_flow`)."""
        sv, M = self.kernel.viscous_stress(c, v)
        s = self.kernel.stress(c)
        A = self._Al if self._general else None
        for n, (w, tgt) in enumerate(zip(self.W, self.target(t, y))):
            F[n] += rate * (sum(w[a] * (s[a] + sv[a]) for a in range(3)) - tgt)
            if A is None:
                for m, j in enumerate(self.S):
                    Jss[n][m] += rate * sum(w[a] * M[a][j] for a in range(3))
            else:
                for m in range(len(self.S)):
                    Jss[n][m] += rate * sum(w[a] * M[a][j] * A[j][m]
                                            for a in range(3) for j in range(3))

    def rates_ok(self, t, y) -> bool:
        """Do rates holding the stress targets exist at this (accepted) state?"""
        if not self.S:
            return True
        return self.at(t, y)[2]

    # -- one evaluation per state: the checks after a step and the outputs there ----------
    def reduced(self, y):
        """The axisymmetric fast system (:func:`gsh_lab.models.axisymmetric.reduce_system`)
        equivalent to this stage at the state ``y``, or None where it does not apply (or
        ``fast_path`` is off); built once per stage, the state's symmetry checked per call."""
        if not self.fast_path:
            return None
        from gsh_lab.models.axisymmetric import is_axisymmetric, reduce_system

        if self._reduced is False:
            self._reduced = reduce_system(self, y)
            return self._reduced
        if self._reduced is None or not is_axisymmetric(y):
            return None
        return self._reduced

    def at(self, t, y):
        """``(state, v, ok, det, sigma)`` at ``(t, y)``: the generated ``state(y)`` (None on the
        kernel's path, or not formed: :meth:`observe` forms it), the solved rates, whether
        they hold the targets, the control determinant and the total stress; ONE rate
        solve, kept for the next call at the same state (the post-step checks -- rates,
        residual, determinant -- and the outputs there share it)."""
        last = self._at_last
        if last is not None and last[3] is y and last[0] == t:  # the same state object
            return last[2]
        yl = [float(a) for a in y]
        if last is not None and last[0] == t and last[1] == yl:
            return last[2]
        res = None
        fast = self.reduced(yl) if self.fast_path else None
        if fast is not None:  # the fast path's closed forms (at an axisymmetric state)
            got = fast.at6(t, yl)
            if got is not None:
                self._at_last = (t, yl, got, y)
                return got
        if not self._fast_built:
            self._fast = self._build_fast()
        if self._fast is not None:
            try:
                if not self.S:
                    st = self._state(yl)
                    if st is not None:
                        res = (st, list(self._v_known), True, 1.0, st[:3])
                else:
                    out = self._solve_only(t, yl)  # the closed-form solve: det, the stress
                    if out is not None:
                        self.closed_solves += 1
                        res = (None, list(out[:3]), True, self._solver.det,
                               self._solver.sigma)
            except (ArithmeticError, ValueError, TypeError):
                res = None
        if res is None:  # the kernel's path: floors, Newton's method
            k = self.kernel
            c = k.prepare(yl, self.Ta2)
            v, _, _, J = self.solve_rates(t, yl, c, guess=self._v_cache, need_J=bool(self.S))
            sigma = [a.real for a in k.stress(c)]
            if k.constraint_rate(c):  # the stress depends on v: at the solved rates
                sigma = [a + b.real for a, b in zip(sigma, k.viscous_stress(c, v)[0])]
            res = (None, v, self.converged or not self.S, self._determinant(J), sigma)
        self._at_last = (t, yl, res, y)
        return res

    # -- many states at once: the events and outputs on an output grid ---------------------
    def batch_at(self, t, Y):
        """:meth:`at` over states ``Y`` (n_state, n) at times ``t`` (n,), vectorised: a dict
        with ``state`` (the generated state's arrays), ``v`` (3, n), ``ok``, ``det``,
        ``sigma`` (3, n). States where the vectorised closed form does not decide (outside
        the physical domain, two admissible roots, a fallback to Newton's method) are
        evaluated one by one (:meth:`at`). Cached for the same states and times."""
        from gsh_lab.models.outputs import cached_batch, fill_one_by_one, store_batch

        hit, tk = cached_batch(self, t, Y)
        if hit is not None:
            return hit  # (the grid's events and the outputs on the same grid)
        t = tk
        n = Y.shape[1]
        if n <= SMALL_GRID:  # a few states: one by one is cheaper than numpy's overhead
            return store_batch(self, Y, self._batch_at_small(t, Y), tk)
        funcs = self.kernel.rates_functions(self.Ta2, arrays=True) if hasattr(
            self.kernel, "rates_functions") else None
        if not self._fast_built:
            self._fast = self._build_fast()
        out = None
        if funcs is not None and self._fast is not None:
            rates, _known, state = funcs
            rows = [Y[i] for i in range(Y.shape[0])]
            with np.errstate(all="ignore"):
                st = [np.asarray(a, dtype=float) * np.ones(n) for a in state(rows, _guard=False)]
                if not self.S:
                    v = np.tile(np.array(self._v_known, dtype=float)[:, None], (1, n))
                    ok = np.ones(n, dtype=bool)
                    det = np.ones(n)
                else:
                    got = {}

                    def solve(t_, y_, *k):
                        s0, L, N = k[0:3], [k[3:6], k[6:9], k[9:12]], k[12:15]
                        sig, lamT = k[15:18], k[18]
                        goal = self._goal_rates
                        pull = self.kappa + (self.kernel.pull * np.where(lamT > 0.0, lamT, 0.0)
                                             if hasattr(self.kernel, "pull") else 0.0)
                        if np.any(pull):
                            tg = self.target(t_, y_)
                            goal = [g + pull * (a - sum(w[j] * sig[j] for j in range(3)))
                                    for g, a, w in zip(goal, tg, self.W)]
                        got["v"], _phi, got["det"], got["ok"] = self._solver.solve_batch(
                            s0, L, N, goal)
                        return got["v"][0], got["v"][1], got["v"][2], _phi

                    rates(t, rows, solve, _guard=False)
                    v, det, ok = got["v"], got["det"], got["ok"]
                    self.closed_solves += int(np.count_nonzero(ok))
                D = st[4]
                x = st[3]
                ok = ok & (x - self.kernel.xb >= 1e-12) & (1.0 - x >= 1e-12) & (D >= 1e-15)
                if Y.shape[0] > 6 and (self.kernel.Talpha or self.Ta2):  # as the generated guard
                    ok &= Y[6] > 1e-300
                ok &= np.isfinite(v).all(axis=0) & np.isfinite(np.array(st)).all(axis=0)
            out = {"state": st, "v": np.array(v, dtype=float), "ok": ok,
                   "det": np.array(det, dtype=float), "sigma": np.array(st[:3])}
        if out is None:
            out = {"state": None, "v": np.zeros((3, n)), "ok": np.zeros(n, dtype=bool),
                   "det": np.ones(n), "sigma": np.zeros((3, n))}
        fill_one_by_one(self, out, t, Y)  # where the batch does not decide
        return store_batch(self, Y, out, tk)

    def _batch_at_small(self, t, Y):
        """:meth:`batch_at` for a few states: :meth:`at` and the generated state per state."""
        n = Y.shape[1]
        if not self._fast_built:
            self._fast = self._build_fast()
        v, det, sigma = np.zeros((3, n)), np.ones(n), np.zeros((3, n))
        rows, scalar = [], []
        for i in range(n):
            yl = [float(a) for a in Y[:, i]]
            st_i, v_i, _ok, det_i, sig_i = self.at(float(t[i]), yl)
            if st_i is None and self._state is not None:
                try:
                    st_i = self._state(yl)
                except (ArithmeticError, ValueError, TypeError):
                    st_i = None
            if st_i is None:
                scalar.append(i)
                st_i = (math.nan,) * (8 if getattr(self.kernel, "eta10", None) is not None
                                      else 7)
            rows.append(st_i)
            v[:, i] = [float(a.real) for a in v_i]
            det[i] = float(np.real(det_i))
            sigma[:, i] = [float(np.real(a)) for a in sig_i]
        out = {"state": [np.array(c, dtype=float) for c in zip(*rows)]
               if self._state is not None else None,
               "v": v, "ok": np.ones(n, dtype=bool), "det": det, "sigma": sigma}
        if scalar:
            out["scalar"] = scalar
        return out

    def batch_residual(self, t, Y):
        """:meth:`residual` over states ``Y`` (n_state, n), vectorised."""
        n = Y.shape[1]
        if not self.S:
            return np.zeros(n)
        b = self.batch_at(t, Y)
        s = b["sigma"]
        size = np.abs(s).max(axis=0)
        t = np.broadcast_to(np.asarray(t, dtype=float), (n,))
        worst = np.zeros(n)
        for w, tgt in zip(self.W, self.target(t, list(Y))):
            held = w[0] * s[0] + w[1] * s[1] + w[2] * s[2]
            worst = np.maximum(worst, np.abs(held - tgt)
                               / np.maximum(np.maximum(np.abs(tgt), size), 1.0))
        return worst

    def batch_control_determinant(self, t, Y):
        """:meth:`control_determinant` over states ``Y`` (n_state, n), vectorised."""
        if not self.S:
            return np.ones(Y.shape[1])
        return self.batch_at(t, Y)["det"].real

    def state_at(self, y):
        """The generated ``state(y)`` (None off the generated path), kept for the next call
        at the same state (the state object itself, or equal values): the events, ``until``
        values and outputs at one state share it."""
        last = self._state_last
        if last is not None and last[2] is y:
            return last[1]
        yl = [float(a) for a in y]
        if last is not None and last[0] == yl:
            return last[1]
        if not self._fast_built:
            self._fast = self._build_fast()
        st = None
        if self._state is not None:
            try:
                st = self._state(yl)
            except (ArithmeticError, ValueError, TypeError):
                st = None
        self._state_last = (yl, st, y)
        return st

    def breakdown_values(self, t, y) -> dict[str, float] | None:
        """The level's breakdown functions (:meth:`batch_breakdown`'s names) at one state,
        from one generated state evaluation (kept for the next call at the same state: the
        stage's events are evaluated one after the other); None off the generated path (the
        level's own functions then)."""
        last = getattr(self, "_breakdown_last", None)
        if last is not None and last[2] is y:  # the same state object (one step's events)
            return last[1]
        yl = [float(a) for a in y]
        if last is not None and last[0] == yl:
            return last[1]
        st = self.state_at(y)
        if st is None:
            self._breakdown_last = (yl, None, y)
            return None
        k = self.kernel
        x, D, us2, alpha = st[3], st[4], st[5], st[6]
        out = {
            "alpha_reached_1": 1.0 - alpha,
            "density_below_rho_lp": x / ((9.0 * k.xb + 11.0) / 20.0) - 1.0,
            "density_at_rho_cp": 1.0 - x,
            "Delta_vanished": -(yl[3] + yl[4] + yl[5]),
            "tension": min(st[0], st[1], st[2]),
            "yield_surface": D * k.convexity - us2**0.5,
        }
        self._breakdown_last = (yl, out, y)
        return out

    #: outputs :meth:`value` forms from the state alone (strains: from ``y`` itself)
    _STATE_VALUES = frozenset({"eps_xx", "eps_yy", "eps_zz", "eps_a", "eps_v", "p", "q",
                               "sigma_xx", "sigma_yy", "sigma_zz", "sigma_a", "sigma_r",
                               "density_ratio", "void_ratio", "Delta", "u_s"})

    def value(self, params, t, y, name: str, rates: bool = True) -> float:
        """One output of :meth:`observe` (the ``until`` conditions' variable), formed alone
        where it is a function of the state (no viscous stress: :data:`_STATE_VALUES`)."""
        if name == "T_g" and len(y) > 6:  # a state (relaxational, dense flow)
            T = float(y[6])
            return T if T > 0.0 else 0.0
        if name in self._STATE_VALUES and not getattr(self.kernel, "viscous", False):
            if name in ("eps_xx", "eps_yy", "eps_zz", "eps_a"):
                return 0.0 - float(y[(0, 1, 2, 2)[("eps_xx", "eps_yy", "eps_zz",
                                                   "eps_a").index(name)]])
            if name == "eps_v":
                return (0.0 - float(y[0])) + (0.0 - float(y[1])) + (0.0 - float(y[2]))
            st = self.state_at(y)
            if st is not None:
                s1, s2, s3 = st[0], st[1], st[2]
                if name == "q":
                    return s3 - 0.5 * (s1 + s2)
                if name == "p":
                    return (s1 + s2 + s3) / 3.0
                got = {"sigma_xx": s1, "sigma_yy": s2, "sigma_zz": s3, "sigma_a": s3,
                       "sigma_r": 0.5 * (s1 + s2), "density_ratio": st[3], "Delta": st[4]}
                if name in got:
                    return got[name]
                if name == "u_s":
                    return st[5] ** 0.5
                return params.void_ratio(st[3])
        return self.observe(params, t, y, rates)[name]

    #: the names :meth:`batch_breakdown` gives
    BREAKDOWN_NAMES = frozenset({"alpha_reached_1", "density_below_rho_lp", "density_at_rho_cp",
                                 "Delta_vanished", "tension", "yield_surface"})

    def batch_breakdown(self, t, Y) -> dict[str, np.ndarray]:
        """The principal-axes levels' breakdown functions (:func:`gsh_lab.models.principal.
        common_events` and ``alpha_reached_1``; same names and values) on states ``Y``
        (n_state, n), vectorised; the stress of ``tension`` is the state's (generated)."""
        k = self.kernel
        with np.errstate(all="ignore"):
            x = k.x0 * np.exp(-(Y[0] + Y[1] + Y[2]))
            r = np.maximum(1.0 - x, 1e-300)
            sat = 1.0
            Talpha = getattr(k, "Talpha", 0.0)
            if Y.shape[0] > 6 and Talpha:
                T = np.maximum(Y[6], 0.0)
                sat = T / (Talpha + T)
            D = -(Y[3] + Y[4] + Y[5])
            m = D / 3.0
            us = np.sqrt((Y[3] + m) ** 2 + (Y[4] + m) ** 2 + (Y[5] + m) ** 2)
            x_lp = (9.0 * k.xb + 11.0) / 20.0
            out = {
                "alpha_reached_1": 1.0 - k.ab0 * r**k.a_alpha * sat,
                "density_below_rho_lp": x / x_lp - 1.0,
                "density_at_rho_cp": 1.0 - x,
                "Delta_vanished": D,
                "yield_surface": D * k.convexity - us,
            }
            b = self.batch_at(t, Y)
            st = b["state"]
            if st is not None:  # the state stress (the kernel's, P_T included)
                tension = np.minimum(np.minimum(st[0], st[1]), st[2])
                scalar = b.get("scalar", [])
            else:
                tension, scalar = np.empty(Y.shape[1]), range(Y.shape[1])
            for i in scalar:  # off the generated path: the kernel's stress (its floors)
                c = k.prepare([float(a) for a in Y[:, i]], self.Ta2)
                tension[i] = min(float(a.real) for a in k.stress(c))
            out["tension"] = tension
        return out

    def collect_batch(self, params, t, Y) -> dict[str, np.ndarray]:
        """Every output of :meth:`observe` at the states ``Y`` (n_state, n), vectorised, and
        the tensors ``strain``, ``stress``, ``elastic_strain``, ``strain_rate`` (n, 3, 3);
        None where some state is not on the generated path (the caller then observes point
        by point)."""
        from gsh_lab.models.outputs import principal_outputs

        b = self.batch_at(t, Y)
        if b["state"] is None:
            return None
        t = np.asarray(t, dtype=float)
        with np.errstate(all="ignore"):
            out = principal_outputs(self, params, t, [Y[i] for i in range(Y.shape[0])],
                                    b["state"], b["v"], arrays=True)
        for i in b.get("scalar", []):  # the states off the generated path, one by one
            row = self.observe(params, float(t[i]), Y[:, i])
            for name, col in out.items():
                col[i] = row[name]
        out["strain"] = diagonal_tensors(np.stack([out["eps_xx"], out["eps_yy"],
                                                   out["eps_zz"]], axis=1))
        out["stress"] = diagonal_tensors(np.stack([out["sigma_xx"], out["sigma_yy"],
                                                   out["sigma_zz"]], axis=1))
        out["elastic_strain"] = diagonal_tensors((0.0 - Y[3:6]).T)
        out["strain_rate"] = diagonal_tensors((0.0 - b["v"]).T)
        return out

    def observe(self, params, t, y, rates: bool = True) -> dict:
        """All scalar outputs at one state (compression-positive, SI), the names of
        :data:`gsh_lab.observables.VARIABLES` (``_v``, ``_u``: the rates and elastic
        strain); with ``rates=False`` the rates are not solved (the cached ones stand in:
        only outputs outside :data:`gsh_lab.lab.RATE_DEPENDENT` are then exact)."""
        from gsh_lab.models.outputs import principal_outputs

        yl = [float(a) for a in y]
        v = self.at(t, y)[1] if rates else self._v_cache
        st = self.state_at(y)
        if st is not None:
            out = principal_outputs(self, params, t, yl, st, v)
        else:
            out = self._observe_kernel(params, t, yl, v)
        out["_v"] = [-float(a.real) for a in v]  # compression-positive strain rates
        out["_u"] = [-float(a) for a in yl[3:6]]  # compression-positive elastic strain
        return out

    def _observe_kernel(self, params, t, y, v) -> dict:
        """:meth:`observe` on the kernel's path (its floors; the viscous stress)."""
        import math

        k = self.kernel
        c = k.prepare(y, self.Ta2)
        s1, s2, s3 = (float(s.real) for s in k.stress(c))
        visc = k.viscous_stress(c, v)
        if visc is not None:  # dense flow: the total stress includes the viscous one at v
            s1, s2, s3 = (a + float(b.real) for a, b in zip((s1, s2, s3), visc[0]))
        e1, e2, e3 = (float(e) for e in to_user(y[:3]))
        obs = {k_: float(val) for k_, val in k.observe(c, v).items()}
        x = obs["density_ratio"]
        p = (s1 + s2 + s3) / 3.0
        sr = 0.5 * (s1 + s2)
        q = s3 - sr
        er = 0.5 * (e1 + e2)
        out = {
            "time": t,
            "eps_xx": e1, "eps_yy": e2, "eps_zz": e3,
            "eps_a": e3, "eps_r": er, "eps_v": e1 + e2 + e3, "eps_q": 2.0 / 3.0 * (e3 - er),
            "eps_a_engineering": -math.expm1(-e3),
            "sigma_xx": s1, "sigma_yy": s2, "sigma_zz": s3, "sigma_a": s3, "sigma_r": sr,
            "p": p, "q": q,
            "sigma_s": math.sqrt((s1 - p) ** 2 + (s2 - p) ** 2 + (s3 - p) ** 2),
            "stress_ratio": q / p,
            "q_over_sigma_r": q / sr,
            "void_ratio": params.void_ratio(x),
            "eps_device": self.device_strain(t, y)[2],
        }
        out.update(obs)
        return out

    # -- the generated path -----------------------------------------------------------
    def _build_fast(self):
        """The generated right-hand side of this stage (:mod:`gsh_lab.models._rates_generated`
        with the closed-form solve of :mod:`gsh_lab.models.rates` as its callback): a
        function ``(t, y list) -> dy/dt list`` or None (outside the physical domain, no
        admissible root); None if the kernel has none for this stage."""
        self._fast_built = True
        k = self.kernel
        make = getattr(k, "rates_functions", None)
        funcs = make(self.Ta2) if make is not None else None
        if funcs is None or (self.S and (self._solver is None or getattr(k, "viscous", False))):
            return None  # (held stresses with a viscous stress: no structure, Newton's method)
        rates, known, state = funcs
        self._state = state
        if not self.S:
            v1, v2, v3 = self._v_known
            vll, w1, w2, w3, vs = deviator(v1, v2, v3)  # as the kernels round it
            phi = vs if k.RATE_STRUCTURE == "v_s" else vs * vs + k.z * vll * vll

            def fast(t, y):
                return known(y, v1, v2, v3, phi)
        else:
            from gsh_lab.models.rates import principal_closure

            pull1 = float(getattr(k, "pull", 0.0))  # dense flow: held_stress_pull lambda T_g
            closure = principal_closure(self._solver, self._goal_rates, self.target,
                                        self.kappa, pull1)

            def fast(t, y):
                return rates(t, y, closure)

            def solve_only(t, y):  # the rates alone (at: the checks after a step)
                return rates(t, y, closure, _ydot=False)

            self._solve_only = solve_only
            axisymmetric = self._axisymmetric_fast(fast)
            if axisymmetric is not None:
                return axisymmetric
        return fast

    def _axisymmetric_fast(self, general):
        """The generated right-hand side of an axisymmetric stage
        (:mod:`gsh_lab.models._axisymmetric_rates_generated`, from
        ``tools/generate_axisymmetric_rates.py``), or None where it does not apply.

        It applies where the radial components ``xx``, ``yy`` hold their stresses at the same
        rate (held or ramped alike), the axial one is strain-rate driven, stress-held or
        behind a spring, without weights and without drift correction, on a level and
        variant generated (the relaxational level with ``T_alpha = 0``; with
        ``T_alpha > 0`` the solve is quadratic in the rates), with ``fast_path`` on. At an
        axisymmetric state the two held radial rows are one, solved in closed form (a
        division, or a 2 x 2 solve with the axial row): about half the arithmetic of the
        general generated right-hand side ``general``. That takes every other state: an
        asymmetry beyond :data:`gsh_lab.models.axisymmetric.SYMMETRY_TOLERANCE` of the
        largest strain (for the elastic strains: of the largest elastic strain), and the
        states the axisymmetric form returns None at (outside the physical domain, a
        vanishing determinant) or fails at."""
        if not self.fast_path or self._general or self.kappa != 0.0:
            return None
        radial_x, radial_y, axial = self.drives
        # (the targets need not be equal bit for bit: the rows hold their rates, the targets
        # enter only through the drift correction and the dense-flow pull, both excluded; a
        # state that is not axisymmetric is caught call by call)
        if (radial_x.kind != STRESS or radial_y.kind != STRESS or radial_x.weights is not None
                or radial_y.weights is not None or axial.weights is not None
                or radial_x.rate != radial_y.rate
                or axial.kind not in (STRAIN_RATE, STRESS, SPRING)
                or getattr(self.kernel, "pull", 0.0)):
            return None
        make = getattr(self.kernel, "axisymmetric_rates_function", None)
        functions = make(self.Ta2) if make is not None else None
        if functions is None:
            return None
        from gsh_lab.models.axisymmetric import SYMMETRY_TOLERANCE as tol

        strain, held = functions
        if axial.kind == STRAIN_RATE:  # the radial row alone
            rates, args = strain, (self._v_known[2], self._goal_rates[0])
        else:  # the axial row held too (a spring's: d sigma_a/dt - K v_a = K v_device)
            rates = held
            args = (self._goal_rates[0], self._goal_rates[2],
                    axial.stiffness if axial.kind == SPRING else 0.0)
        self._axisymmetric = (rates, args)  # (for grid_rhs)

        def fast(t, y):
            e1, u1 = y[0], y[3]
            if not (e1 == y[1] and u1 == y[4] or _nearly_axisymmetric(y, tol)):
                return general(t, y)
            try:
                out = rates(t, y, *args)
            except (OverflowError, ZeroDivisionError, ValueError, TypeError):
                out = None
            if out is None:
                return general(t, y)
            self.axisymmetric_calls += 1
            return out

        return fast

    def grid_rhs(self, t0, bounds, generic, in_a_row):
        """A grid method's right-hand side in stage time ``tau = t - t0`` where the stage has
        the axisymmetric form (:meth:`_axisymmetric_fast`), else None: one function for the
        common case -- the breakdown ``bounds`` (``(i, limit)``: NaN at ``y_i >= limit``), the
        axisymmetric generated solve with the bookkeeping of :meth:`rhs_list` -- instead of
        three nested ones; every other state goes to ``generic`` (the stage driver's wrapper
        of :meth:`rhs_list`: the failed-solve guard, whose count of failures in a row,
        ``in_a_row[0]``, a success here resets and whose give-up it keeps)."""
        if not self._fast_built:
            self._fast = self._build_fast()
        if self._axisymmetric is None:
            return None
        from gsh_lab.models.axisymmetric import SYMMETRY_TOLERANCE as tol
        from gsh_lab.solver.stage import GRID_FAILED_SOLVES

        rates, args = self._axisymmetric
        nan = [math.nan] * 7

        def rhs(tau, y):
            yl = y.tolist()
            for i, limit in bounds:
                if yl[i] >= limit:
                    return nan
            if in_a_row[0] > GRID_FAILED_SOLVES:  # given up: NaN for the rest of the call
                return nan
            e1, u1 = yl[0], yl[3]
            if e1 == yl[1] and u1 == yl[4] or _nearly_axisymmetric(yl, tol):
                t = t0 + tau
                try:
                    out = rates(t, yl, *args)
                except (OverflowError, ZeroDivisionError, ValueError, TypeError):
                    out = None
                if out is not None:  # (as rhs_list does after its generated path)
                    self.fast_calls += 1
                    self.closed_solves += 1
                    self.axisymmetric_calls += 1
                    self._v_cache = out[:3]
                    self._v_at = (t, y.tobytes(), True)
                    self.converged = True
                    in_a_row[0] = 0
                    return out
            return generic(tau, y)

        return rhs

    def rhs_list(self, t, y):
        """:meth:`rhs` as a list (for ``odeint``): on the generated path where it applies."""
        if not self._fast_built:
            self._fast = self._build_fast()
        if self._fast is not None:
            yl = y.tolist()
            try:
                out = self._fast(t, yl)
            except (OverflowError, ZeroDivisionError, ValueError, TypeError):
                out = None  # the kernel's path decides (floors, Newton's method)
            if out is not None:
                self.fast_calls += 1
                if self.S:  # (the closed-form solve inside the generated right-hand side)
                    self.closed_solves += 1
                self._v_cache = out[:3]
                self._v_at = (t, y.tobytes(), True)
                self.converged = True
                return out
        return self.rhs(t, y, False).tolist()

    def rhs(self, t, y, fast=True):
        """``dy/dt`` as a numpy array (the function handed to the ODE solver)."""
        if fast:
            return np.array(self.rhs_list(t, y))
        try:
            v, ydot, _, _ = self.solve_rates(t, y.tolist())  # Python floats: faster; x/0 raises
        except (OverflowError, ZeroDivisionError):
            # a trial state far outside the physics (an explicit method's oversized step):
            # NaN makes the integrator reject the step and retry smaller
            return np.full(len(y), np.nan)
        self._v_cache = v
        self._v_at = (t, y.tobytes(), self.converged)  # the state v was solved at
        return np.array(ydot)

    def jacobian(self, t, y):
        """Exact Jacobian of :meth:`rhs` by the implicit function theorem at the solved rates.

        The held rows (one per stress or spring drive, weights ``W``) are

            F(y, v_S) = W sdot(y, v) - goal(y) [- K v_i on spring rows]
                        [+ (k(y) + kappa) (W sigma(y, v) - target(y)) on dense flow]

        with ``goal = rate [+ kappa (target(y) - W sigma(y))]`` (the drift correction;
        a spring's target depends on the sample strain) and ``k = held_stress_pull
        lambda T_g`` the dense-flow pull (:meth:`_pull_to_target`). Then

            dv_S/dy   = -(dF/dv_S)^-1 dF/dy
            d ydot/dy = d ydot/dy|_v + d ydot/dv_S dv_S/dy

        with every partial at fixed ``v`` from the kernel's generated code
        (:mod:`gsh_lab.models._element_generated`). Where the kernel has none, the
        state is outside their domain (a floor of the kernel active:
        ``r`` or ``x - x_bar`` below ``R_MIN``, ``Delta`` below ``D_MIN``, ``T_g`` at its
        floor) or the rate solve did not converge, the complex-step Jacobian
        (:meth:`jacobian_complex_step`) is returned instead; ``jacobian_exact`` and
        ``jacobian_fallbacks`` count both.
        """
        out = None
        if self._partials is not None:  # (built here, on the first call)
            y = np.asarray(y, dtype=float)
            yl = y.tolist()
            try:
                if self.kernel.in_generated_domain(yl, self.Ta2):
                    if self._v_at == (t, y.tobytes(), True):  # the solver's last rhs
                        v, ok = self._v_cache, True
                    else:
                        v = self.solve_rates(t, yl, guess=self._v_cache)[0]
                        ok = self.converged or not self.S
                    if ok:
                        out = self._implicit_jacobian(t, yl, v)
            except (ArithmeticError, ValueError, np.linalg.LinAlgError):
                out = None
        if out is None or not np.all(np.isfinite(out)):
            self.jacobian_fallbacks += 1
            return self.jacobian_complex_step(t, y)
        self.jacobian_exact += 1
        return out

    @property
    def _partials(self):
        """The kernel's generated ``partials(y, v)`` for this stage's ``T_a``, or None."""
        if not self._partials_built:
            make = getattr(self.kernel, "partials_function", None)
            self._partials_fn = make(self.Ta2) if make is not None else None
            self._partials_built = True
        return self._partials_fn

    def _implicit_jacobian(self, t, y, v):
        """The implicit-function-theorem Jacobian (see :meth:`jacobian`) at solved ``v``."""
        n = len(y)
        p = np.array(self._partials(y, v))
        k = 3 + n
        dyy = p[k:k + n * n].reshape(n, n)
        k += n * n
        if not self.S:
            return dyy
        dyv = p[k:k + 3 * n].reshape(n, 3)
        k += 3 * n
        dsy = p[k:k + 3 * n].reshape(3, n)
        k += 3 * n
        dsv = p[k:k + 9].reshape(3, 3)
        k += 9
        S = self.S
        W = self._W
        cols = (lambda M: M @ self._A) if self._general else (lambda M: M[:, S])
        dF_dy = W @ dsy
        dF_dv = W @ cols(dsv)
        for row, _i, K in self._springs:
            dF_dv[row, row] -= K
        pull = len(p) > k + 12 + 3 * n  # dense flow: lambda T_g and its gradient follow
        if self.kappa or pull:  # the held stress and the targets enter
            dsig_y = p[k + 3:k + 3 + 3 * n].reshape(3, n)
            dtgt = np.zeros((len(S), n))  # a spring's target: K (strain0 + rate tau + y_i)
            for row, i, K in self._springs:
                dtgt[row, i] = K
            lamT = p[k + 12 + 3 * n] if pull else 0.0
            if lamT > 0.0:  # the pull k = held_stress_pull lambda T_g (the kernel's rule)
                rate = self.kernel.pull * lamT + self.kappa
                dsig_v = p[k + 3 + 3 * n:k + 12 + 3 * n].reshape(3, 3)
                dlamT = p[k + 13 + 3 * n:k + 13 + 4 * n]
                gap = W @ p[k:k + 3] - np.array(self.target(t, y))
                dF_dy += np.outer(gap, self.kernel.pull * dlamT) + rate * (W @ dsig_y - dtgt)
                dF_dv += rate * (W @ cols(dsig_v))
            else:
                dF_dy += self.kappa * (W @ dsig_y - dtgt)
        return dyy + cols(dyv) @ -np.linalg.solve(dF_dv, dF_dy)

    def jacobian_description(self, method) -> str:
        """What the stage's Jacobians were, for the stage statistics (``"jacobian"``);
        see :func:`describe_jacobians`."""
        return describe_jacobians(method, self.jacobian_exact, self.jacobian_fallbacks,
                                  "tools/generate_element_partials.py",
                                  "(a kernel floor active, or the rates not solved)")

    def jacobian_complex_step(self, t, y):
        """Complex-step Jacobian of :meth:`rhs` (see :func:`complex_step_jacobian`)."""
        return complex_step_jacobian(self, t, y)

    def control_determinant(self, t, y):
        """Determinant of ``d(d sigma_S/dt)/d v_S``; a sign change means the
        stress targets can no longer be held by any finite rate (a peak)."""
        if not self.S:
            return 1.0
        return self.at(t, y)[3]

    def _determinant(self, J):
        """The control determinant from the last rate solve (its ``J = d sdot/d v``)."""
        if not self.S:
            return 1.0
        if self._last_closed:
            return self._solver.det.real  # of the closed solve (matrix determinant lemma)
        if self._general:  # d(W sdot)/d xi = W J A
            A = self._Al
            return _det_small([[sum(w[a] * J[a][j] * A[j][n] for a in range(3) for j in range(3))
                                for n in range(len(self.S))] for w in self.W]).real
        rows = [[w[0] * J[0][j] + w[1] * J[1][j] + w[2] * J[2][j] for j in self.S] for w in self.W]
        for n, _i, K in self._springs:
            rows[n][n] -= K
        return _det_small(rows).real


def describe_jacobians(method: str, n_exact: int, n_fallback: int, generator: str,
                       why: str) -> str:
    """The stage statistics' ``"jacobian"`` text of an element system.

    Parameters
    ----------
    method : str
        The stage's integration method (a key of :data:`gsh_lab.solver.methods.METHODS`);
        with no Jacobian evaluated, says whether it takes one at all.
    n_exact, n_fallback : int
        Jacobians by the implicit function theorem, and by complex step.
    generator : str
        The script that generated the partials.
    why : str
        When the complex step is used instead.
    """
    from gsh_lab.solver.methods import METHODS

    text = ("exact (implicit function theorem at the solved rates on sympy-generated "
            f"partials, {generator})")
    if not n_exact and not n_fallback:
        m = METHODS.get(method)
        if m is not None and not m.uses_jacobian:
            return f"not used ({method} takes no Jacobian)"
        return f"{text}; none evaluated in this stage"
    if n_fallback and not n_exact:
        return f"complex-step of the closed right-hand side; {n_fallback} evaluated {why}"
    if not n_fallback:
        return f"{text}; {n_exact} evaluated"
    return (f"{text} for {n_exact} of {n_exact + n_fallback} evaluations; complex-step of "
            f"the closed right-hand side for the other {n_fallback} {why}")


def complex_step_jacobian(system, t, y) -> np.ndarray:
    """Complex-step Jacobian of an element system's closed right-hand side, including the
    solved rates: one complex rate solve (``system.solve_rates``) per state component,
    exact to rounding (no finite-difference noise). Shared by :class:`ElementSystem` and
    :class:`gsh_lab.models.tensor.TensorElementSystem` (their fallback and test reference)."""
    n = len(y)
    out = np.empty((n, n))
    yc = [complex(a) for a in y]
    guess = [complex(a) for a in system._v_cache]
    for j in range(n):
        yj = list(yc)
        yj[j] += 1j * _COMPLEX_STEP
        _, ydot, _, _ = system.solve_rates(t, yj, guess=guess)
        for i in range(n):
            out[i, j] = ydot[i].imag / _COMPLEX_STEP
    return out
