"""The axisymmetric fast path against the general element system (an independent second path).

The general path solves the held radial stress by Newton's method and differentiates
with complex steps; the fast path has the rate in closed form and a sympy-generated
Jacobian. Both must agree to rounding on the right-hand side, Jacobian and control
determinant, and whole stages must agree within tolerance units.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from conftest import generator_digest, scaled_error
from gsh_lab.lab import _drives, run_scene
from gsh_lab.models.axisymmetric import AxisymmetricSystem, reduce_system
from gsh_lab.models.element import ElementSystem
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.scene.build import build_scene

ROOT = Path(__file__).resolve().parents[1]
# maps the reduced state (eps_a, eps_r, u_a, u_r) to (xx, yy, zz) x (eps, u) and back
E = np.zeros((6, 4))
E[[0, 1, 2, 3, 4, 5], [1, 1, 0, 3, 3, 2]] = 1.0
P = np.zeros((4, 6))
P[0, 2] = P[2, 5] = 1.0
P[1, 0] = P[1, 1] = P[3, 3] = P[3, 4] = 0.5


def _systems(set_name="I", void_ratio=0.765, radial_rate=None, stress="500 kPa", axial=1e-4):
    radial = "{stress: hold}" if radial_rate is None else f"{{stress_rate: {radial_rate}}}"
    text = f"""
material: {{parameter_set: {set_name}}}
samples:
  s: {{density: {{void_ratio: {void_ratio}}}, stress: {{isotropic: {stress}}}}}
stages:
  - control: {{axial: {{strain_rate: {axial} /s}}, radial: {radial}}}
    duration: 1000 s
"""
    scene = build_scene(parse_protocol_text(text))
    plan = scene.samples[0]
    k = scene.level.kernel(plan.x0)
    s0 = [float(s) for s in k.stress(k.prepare(plan.y0))]
    general = ElementSystem(k, _drives(scene.stages[0], s0), 0.0)
    return general, reduce_system(general, plan.y0), np.array(plan.y0)


def _path_states(general, y0, n=6, dt=300.0):
    """States along the general path (explicit Euler is fine: any valid states will do)."""
    y, out = y0.copy(), []
    for _ in range(n):
        for _ in range(20):
            y = y + dt / 20 * general.rhs(0.0, y)
        out.append(y.copy())
    return out


CASES = [
    ("I", 0.765, None, 1e-4),  # dense, held radial stress
    ("I", 0.95, None, 1e-4),  # loose
    ("II", 0.65, "-0.1 kPa/s", 1e-4),  # radial stress ramped down
    ("III", 0.72, "0.2 kPa/s", 2e-4),
    ("I", 0.80, None, -1e-4),  # triaxial extension: the other branch
]


@pytest.mark.parametrize("case", CASES)
def test_rhs_jacobian_determinant_match_the_general_path(case):
    set_name, e0, ramp, rate = case
    general, fast, y0 = _systems(set_name, e0, ramp, axial=rate)
    assert isinstance(fast, AxisymmetricSystem)
    for y6 in _path_states(general, y0):
        if not general.rates_ok(0.0, y6):
            break
        y4 = fast.reduce(y6)
        t = 0.0
        d6 = general.rhs(t, y6)
        d4 = fast.rhs(t, y4)
        np.testing.assert_allclose(fast.expand(d4), d6, rtol=1e-11, atol=1e-12 * np.abs(d6).max())
        # the symbolic Jacobian equals the general complex-step one projected on the
        # axisymmetric states, and central differences of the fast right-hand side
        J_general = P @ general.jacobian(t, y6) @ E
        J = fast.jacobian(t, y4)
        scale = np.abs(J_general).max()
        assert np.abs(J - J_general).max() < 1e-11 * scale
        h = 1e-7 * np.maximum(np.abs(y4), 1e-6)
        J_fd = np.column_stack([
            (fast.rhs(t, y4 + h[j] * np.eye(4)[j]) - fast.rhs(t, y4 - h[j] * np.eye(4)[j]))
            / (2 * h[j]) for j in range(4)])
        assert np.abs(J - J_fd).max() < 1e-5 * scale
        det_g = general.control_determinant(t, y6)
        assert fast.control_determinant(t, y4) == pytest.approx(det_g, rel=1e-10)
        assert fast.residual(t, y4) == pytest.approx(general.residual(t, y6), rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("case", CASES[:3])
def test_batch_functions_equal_the_scalar_ones(case):
    general, fast, y0 = _systems(*case[:3])
    states = [fast.reduce(y) for y in _path_states(general, y0, n=4)]
    Y = np.array(states).T
    t = np.linspace(0.0, 1000.0, Y.shape[1])
    det = fast.batch_control_determinant(t, Y)
    res = fast.batch_residual(t, Y)
    g = fast.batch_breakdown(Y)
    kernel = general.kernel
    from gsh_lab.models.hypoplastic import HypoplasticLevel  # noqa: F401 (level of the kernel)

    level_events = {b.name: b.function for b in
                    build_scene(load_protocol("drained_triaxial")).level.breakdown_events(kernel)}
    assert set(g) == set(level_events)
    for i, y4 in enumerate(states):
        assert det[i] == pytest.approx(fast.control_determinant(t[i], y4), rel=1e-10)
        assert res[i] == pytest.approx(fast.residual(t[i], y4), rel=1e-9, abs=1e-15)
        for name, fn in level_events.items():
            assert g[name][i] == pytest.approx(fn(list(fast.expand(y4))), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("method", ["odeint", "LSODA", "Radau"])
def test_whole_stages_agree_with_the_general_path(method):
    """Fast and general paths on the shipped drained triaxial, same method: within a few
    tolerance units of each other (each is within its tolerance of the truth)."""
    protocol = load_protocol("drained_triaxial")
    slow = dataclasses.replace(protocol, solver=dataclasses.replace(protocol.solver,
                                                                    fast_path=False))
    a = run_scene(build_scene(protocol, method=method))
    b = run_scene(build_scene(slow, method=method))
    for sa, sb in zip(a.samples, b.samples):
        ta, tb = sa.stages[0], sb.stages[0]
        assert ta.ok and tb.ok
        assert ta.stats["method_used"] == tb.stats["method_used"] == method  # no fallback
        assert ta.stats["jacobian"].startswith("symbolic")
        assert tb.stats["jacobian"].startswith(("exact", "not used"))
        for key in ("q", "eps_v", "void_ratio", "sigma_r"):
            err = scaled_error(ta.data[key], tb.data[key], a.scene.rtol, a.scene.atol).max()
            assert err < 5.0, (method, key, err)


def test_fast_path_is_refused_where_it_does_not_apply():
    general, fast, y0 = _systems()
    assert fast is not None
    k = general.kernel
    # asymmetric state
    y = y0.copy()
    y[3] *= 1.0 + 1e-6
    assert reduce_system(general, y) is None
    # drift correction on
    assert reduce_system(ElementSystem(k, general.drives, 0.0, kappa=1.0), y0) is None
    # the radial components held differently (p control, or only one held)
    p_stage = parse_protocol_text("""
material: {parameter_set: I}
samples: {s: {density: {void_ratio: 0.8}, stress: {isotropic: 500 kPa}}}
stages:
  - control: {axial: {strain_rate: 1e-4 /s}, radial: {p: hold}}
    duration: 10 s
""").stages[0]
    s0 = [5e5] * 3
    assert reduce_system(ElementSystem(k, _drives(p_stage, s0), 0.0), y0) is None
    # the alpha1 stress term changes the equations: the general path is used
    text = """
material: {parameter_set: I}
model: {options: {alpha1_stress_term: true}}
samples: {s: {density: {void_ratio: 0.8}, stress: {isotropic: 500 kPa}}}
stages:
  - control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
    duration: 10 s
"""
    r = run_scene(build_scene(parse_protocol_text(text)))
    assert r.samples[0].stages[0].stats["jacobian"].startswith("exact")


def test_generated_code_is_up_to_date_with_its_generator():
    """The generated module records the hash of the generator that wrote it."""
    module = (ROOT / "gsh_lab" / "models" / "_axisymmetric_generated.py").read_text()
    assert f"generator sha256: {generator_digest('generate_axisymmetric.py')}" in module


def test_vectorised_outputs_equal_the_general_ones():
    """The fast path's outputs (collected vectorised) equal the general path's observe()
    at the same states, variable by variable."""
    from gsh_lab.lab import _collect

    general, fast, y0 = _systems("I", 0.765)
    states = np.array([y0] + _path_states(general, y0, n=5)).T
    t = np.linspace(0.0, 1800.0, states.shape[1])
    slow = _collect(general, general_params(), t, states)
    quick = fast.collect_batch(general_params(), t, states)  # what _collect uses if complete
    assert set(slow) == set(quick)
    for name in slow:
        np.testing.assert_allclose(quick[name], slow[name], rtol=1e-9,
                                   atol=1e-12 * max(np.abs(slow[name]).max(), 1e-300),
                                   err_msg=name)


def general_params():
    from gsh_lab.material.parameters import load_parameter_set

    return load_parameter_set("I")


def test_rhs_grid_gives_up_after_failed_rate_solves_in_a_row():
    """The fast path's grid right-hand side guards its own delegations to the general
    system (the stage driver does not wrap it): once GRID_FAILED_SOLVES of them in a row
    fail to solve the rates, it returns NaN from then on, even where the closed form would
    solve, so odeint stops at once; a solve in between, by the general system or in closed
    form, resets the count. The Newton counters it reports are the general system's."""
    from gsh_lab.solver.stage import GRID_FAILED_SOLVES

    general, fast, y0 = _systems()
    assert fast.grid_guards_failed_solves
    y4 = fast.reduce(y0)
    assert np.all(np.isfinite(fast.rhs_grid(0.0, y4)))

    def invalid(*args):
        raise ZeroDivisionError

    closed = fast._rhs
    fast._rhs = {-1: invalid, 1: invalid}  # no closed-form branch: every call delegates
    solve = general.rhs
    fails = [True]

    def failing(t, y):
        out = solve(t, y)
        if fails[0]:
            general.newton_failures += 1  # as a rate solve that did not converge
        return out

    general.rhs = failing
    outs = [fast.rhs_grid(0.0, y4) for _ in range(GRID_FAILED_SOLVES + 1)]
    assert all(np.all(np.isfinite(o)) for o in outs)
    assert np.all(np.isnan(fast.rhs_grid(0.0, y4)))  # given up
    assert fast.newton_failures == general.newton_failures == GRID_FAILED_SOLVES + 1
    fast._rhs = closed
    assert np.all(np.isnan(fast.rhs_grid(0.0, y4)))  # given up for good, closed form or not
    fast._rhs = {-1: invalid, 1: invalid}
    fast._grid_failed = 0
    for k in range(3 * GRID_FAILED_SOLVES):  # a general solve every tenth call: goes on
        fails[0] = k % 10 != 9
        assert np.all(np.isfinite(fast.rhs_grid(0.0, y4)))
    fast._grid_failed, fails[0] = 0, True
    for k in range(3 * GRID_FAILED_SOLVES):  # a closed-form solve every tenth call: goes on
        fast._rhs = closed if k % 10 == 9 else {-1: invalid, 1: invalid}
        assert np.all(np.isfinite(fast.rhs_grid(0.0, y4)))
