"""Registry of integration methods (like scipy's ``integrate._ivp.ivp.METHODS``).

Contract of a method entry
--------------------------
``factory(fun, t0, y0, t_bound, rtol, atol, jac)`` returns an object with the
interface of :class:`scipy.integrate.OdeSolver`: ``step()``, ``status``,
``t``, ``y``, ``t_old``, ``dense_output()``, and the counters ``nfev``,
``njev``, ``nlu``. The stage driver (:mod:`gsh_lab.solver.stage`) owns the
stepping loop, so events, output sampling and partial results on failure work
the same for every method.

``uses_jacobian`` says whether the method takes the analytic (complex-step)
Jacobian; ``stiff`` whether it is meant for stiff problems; ``stiffness_limit``, for the
explicit methods, the stability boundary of Hairer's stiffness test, which stops a stage
that the method could only crawl through (:mod:`gsh_lab.solver.stiffness`; protocol
option ``solver: {stiffness_check: false}``).

Grid methods
------------
An entry with ``grid=True`` has no step-by-step interface: ``odeint`` (the
same ODEPACK LSODA, stepping in Fortran without a Python call per step)
integrates over the stage's output grid in one call. The stage driver checks
every event on that grid and, if one crosses (or the integration fails),
re-integrates the stage with the stepping loop (``fallback``), which locates
the event on the dense output. A grid method therefore needs the stage's end
in advance (its ``duration``, or an ``until`` condition on a driven strain
component or on time, whose crossing time is exact); without one the stage
runs on the fallback method. Both cases are recorded per stage
(``method_used``).

Tolerances mean accuracy of the results
---------------------------------------
The ``rtol``/``atol`` of a protocol are the accuracy asked of the *outputs*
(global error, including interpolation to the output points), not the local
error per step that ODE codes control. Each method's integrator therefore runs
at ``safety * rtol`` and ``safety * atol``; ``safety`` is calibrated on the
closed form [3b-6] so that the outputs meet the request to within a few
tolerance units (``tests/test_closed_forms.py`` checks every method, at
``rtol`` 1e-6 and 1e-8). Measured worst errors at ``safety = 1``, in
tolerance units: LSODA 15, BDF 56, DOP853 6.5, RK45 4.1, Radau 1.2.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gsh_lab.solver.stiffness import STABILITY_LIMITS


@dataclass(frozen=True)
class Method:
    name: str
    description: str
    stiff: bool
    uses_jacobian: bool
    factory: Callable | None
    safety: float = 1.0  # integrator tolerance = safety * requested tolerance
    grid: bool = False  # integrates over an output grid in one call (see "Grid methods")
    fallback: str | None = None  # stepping method used where the grid method cannot be
    #: h |lambda| of the stability boundary for the stiffness test (explicit methods;
    #: :mod:`gsh_lab.solver.stiffness`), None: not tested
    stiffness_limit: float | None = None
    #: LU decompositions ``nlu`` counts per factorisation of the iteration matrix (Radau: a
    #: real and a complex one), for the pace check (:mod:`gsh_lab.solver.pace`)
    lu_per_factorisation: int = 1
    #: whether failing Newton iterations show in ``njev``/``nlu`` (Radau re-evaluates its
    #: Jacobian after every slowly converging step): the pace check runs only then
    newton_evidence: bool = False


def _lapack_lu(solver) -> None:
    """Give scipy's Radau or BDF ``solver`` LAPACK's ``getrf``/``getrs`` directly for its
    dense LU factorisations and solves.

    They are the routines ``scipy.linalg.lu_factor``/``lu_solve`` call, on the same
    arrays with the same flags, so the steps are bit for bit those of the stock solver
    (``tests/test_methods.py``); what is skipped is the wrappers' batching and
    array-API layer, which cost more than the LAPACK call on a 7 x 7 matrix (about a
    quarter of a Radau step at tight tolerances, ``benchmarks/bench_lapack_lu.py``).
    The finiteness checks are kept: a NaN or inf still raises ``ValueError`` (the stage
    then fails with a stated reason). Sparse Jacobians keep scipy's own routines."""
    if not callable(getattr(solver, "solve_lu", None)) or not hasattr(solver, "I"):
        return
    if not isinstance(solver.I, np.ndarray):  # sparse: scipy's splu
        return
    from scipy.linalg import LinAlgWarning
    from scipy.linalg.lapack import get_lapack_funcs

    real = get_lapack_funcs(("getrf", "getrs"), dtype=np.float64)
    cplx = get_lapack_funcs(("getrf", "getrs"), dtype=np.complex128)
    isfinite = np.isfinite

    def lu(A):
        solver.nlu += 1
        if not isfinite(A).all():
            raise ValueError("array must not contain infs or NaNs")
        getrf = cplx[0] if A.dtype.kind == "c" else real[0]
        LU, piv, info = getrf(A, overwrite_a=True)
        if info < 0:
            raise ValueError(f"illegal value in {-info}th argument of internal getrf")
        if info > 0:
            warnings.warn(f"Diagonal number {info} is exactly zero. Singular matrix.",
                          LinAlgWarning, stacklevel=2)
        return LU, piv

    def solve_lu(LU_piv, b):
        LU, piv = LU_piv
        if not isfinite(b).all():
            raise ValueError("array must not contain infs or NaNs")
        getrs = cplx[1] if LU.dtype.kind == "c" or b.dtype.kind == "c" else real[1]
        x, info = getrs(LU, piv, b, trans=0, overwrite_b=True)
        if info != 0:
            raise ValueError(f"illegal value in {-info}th argument of internal getrs")
        return x

    solver.lu = lu
    solver.solve_lu = solve_lu


def _scipy(name: str):
    def factory(fun, t0, y0, t_bound, rtol, atol, jac):
        from scipy import integrate

        cls = getattr(integrate, name)
        kwargs = {"rtol": rtol, "atol": atol}
        if jac is not None:
            kwargs["jac"] = jac
        solver = cls(fun, t0, y0, t_bound, **kwargs)
        if name in ("Radau", "BDF"):
            _lapack_lu(solver)
        return solver

    return factory


METHODS: dict[str, Method] = {
    m.name: m
    for m in [
        Method("odeint", "scipy odeint: ODEPACK LSODA stepping in Fortran over the output grid",
               True, True, None, safety=0.1, grid=True, fallback="LSODA"),
        Method("LSODA", "scipy LSODA: Adams/BDF switching (ODEPACK)", True, True,
               _scipy("LSODA"), safety=0.1),
        Method("Radau", "scipy Radau IIA, order 5, implicit", True, True, _scipy("Radau"),
               safety=0.5, lu_per_factorisation=2, newton_evidence=True),
        Method("BDF", "scipy BDF, variable order 1-5, implicit", True, True, _scipy("BDF"),
               safety=0.03),
        Method("RK45", "scipy Dormand-Prince 5(4), explicit", False, False, _scipy("RK45"),
               safety=0.2, stiffness_limit=STABILITY_LIMITS["RK45"]),
        Method("DOP853", "scipy Dormand-Prince 8(5,3), explicit", False, False,
               _scipy("DOP853"), safety=0.1, stiffness_limit=STABILITY_LIMITS["DOP853"]),
    ]
}

#: the method used when a protocol says ``method: auto``: the fastest that meets the
#: requested tolerance on the shipped scenes (``docs/bench``); stages whose end is not
#: known in advance run on its fallback, LSODA
DEFAULT_METHOD = "odeint"


def get_method(name: str) -> Method:
    try:
        return METHODS[name]
    except KeyError:
        raise KeyError(f"unknown method '{name}'; known: {', '.join(METHODS)}") from None
