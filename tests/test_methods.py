"""The method registry (gsh_lab.solver.methods): Radau and BDF with LAPACK's getrf/getrs
called directly take the stock scipy solvers' steps bit for bit, count their LU
factorisations the same, and still refuse a non-finite matrix."""

import numpy as np
import pytest
from scipy import integrate

from gsh_lab.bench import WORK_SCENES, _run
from gsh_lab.solver import methods
from gsh_lab.solver.methods import METHODS, _lapack_lu


def _robertson(t, y):
    """The stiff Robertson kinetics (a standard implicit-solver test problem)."""
    return np.array([-0.04 * y[0] + 1e4 * y[1] * y[2],
                     0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2,
                     3e7 * y[1] ** 2])


def _walk(solver, n_max=5000):
    ts, ys = [], []
    while solver.status == "running" and len(ts) < n_max:
        solver.step()
        ts.append(solver.t)
        ys.append(solver.y.copy())
    return np.array(ts), np.array(ys)


@pytest.mark.parametrize("name", ["Radau", "BDF"])
@pytest.mark.parametrize("jac", [False, True])
def test_lapack_lu_takes_the_stock_steps_bit_for_bit(name, jac):
    cls = getattr(integrate, name)
    kw = {"rtol": 1e-8, "atol": 1e-12}
    if jac:
        kw["jac"] = lambda t, y: np.array(
            [[-0.04, 1e4 * y[2], 1e4 * y[1]],
             [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]],
             [0.0, 6e7 * y[1], 0.0]])
    stock = cls(_robertson, 0.0, np.array([1.0, 0.0, 0.0]), 1e5, **kw)
    fast = cls(_robertson, 0.0, np.array([1.0, 0.0, 0.0]), 1e5, **kw)
    _lapack_lu(fast)
    assert "_lapack_lu" in fast.lu.__qualname__ and "_lapack_lu" in fast.solve_lu.__qualname__
    assert "_lapack_lu" not in stock.lu.__qualname__
    t_s, y_s = _walk(stock)
    t_f, y_f = _walk(fast)
    assert stock.status == fast.status == "finished"
    assert len(t_s) > 50  # a stiff run with many LU factorisations, not a trivial one
    assert stock.nlu > 10
    np.testing.assert_array_equal(t_f, t_s)
    np.testing.assert_array_equal(y_f, y_s)
    assert (fast.nfev, fast.njev, fast.nlu) == (stock.nfev, stock.njev, stock.nlu)


@pytest.mark.parametrize("method", ["Radau", "BDF"])
def test_registry_solvers_give_the_stock_results_on_a_scene(method, monkeypatch):
    """A whole work-precision scene (creep with gamma0, relaxational level) through the
    registry, with and without the LAPACK hook: identical outputs and counters."""
    text_fn, _ = WORK_SCENES["creep_gamma0_3b10"]
    hooked = []

    def spy(solver):
        _lapack_lu(solver)
        hooked.append(solver.solve_lu.__qualname__)

    monkeypatch.setattr(methods, "_lapack_lu", spy)
    _, fast = _run(text_fn(1e-8, method))
    assert hooked and all("_lapack_lu" in q for q in hooked)  # the registry's solvers use it
    monkeypatch.setattr(methods, "_lapack_lu", lambda solver: None)
    _, stock = _run(text_fn(1e-8, method))
    for a, b in zip(fast.samples[0].stages, stock.samples[0].stages, strict=True):
        assert a.ok and b.ok
        assert a.stats["nlu"] == b.stats["nlu"] > 0
        assert a.stats["nfev"] == b.stats["nfev"]
        for key in ("time", "T_g", "q", "eps_v"):
            np.testing.assert_array_equal(a.data[key], b.data[key])


@pytest.mark.parametrize("name", ["Radau", "BDF"])
def test_lapack_lu_refuses_non_finite_input(name):
    solver = METHODS[name].factory(lambda t, y: -y, 0.0, np.array([1.0, 2.0]), 1.0,
                                   1e-6, 1e-9, None)
    assert "_lapack_lu" in solver.lu.__qualname__
    with pytest.raises(ValueError, match="infs or NaNs"):
        solver.lu(np.array([[1.0, np.nan], [0.0, 1.0]]))
    LU = solver.lu(np.array([[2.0, 0.0], [0.0, 4.0]]))
    np.testing.assert_allclose(solver.solve_lu(LU, np.array([2.0, 4.0])), [1.0, 1.0])
    with pytest.raises(ValueError, match="infs or NaNs"):
        solver.solve_lu(LU, np.array([np.inf, 1.0]))
