"""The axisymmetric right-hand side of the relaxational level against the general one.

``ElementSystem._axisymmetric_fast`` (``tools/generate_axisymmetric_rates.py``) solves the
one radial row of an axisymmetric stage (and the axial one where it is held) in closed form;
the general generated right-hand side (``_rates_generated``, the closed-form solve of
``gsh_lab.models.rates``) solves every held row of the three components. At axisymmetric
states both must give the same ``dy/dt`` to rounding; elsewhere the general path must take
over; and whole scenes must agree within tolerance units.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from conftest import generator_digest, scaled_error
from gsh_lab.lab import _drives, run_scene
from gsh_lab.models.element import ElementSystem
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.scene.build import build_scene

ROOT = Path(__file__).resolve().parents[1]

AXIAL = {
    "strain_rate": "{strain_rate: 1e-4 /s}",
    "strain_rate_extension": "{strain_rate: -3e-5 /s}",
    "pause": "{strain_rate: 0 /s}",
    "stress_ramp": "{stress_rate: 2 kPa/s}",
    "spring": "{spring: {stiffness: 5 MPa, rate: 7e-7 /s}}",
}


def _scene(axial, radial="{stress: hold}", T_alpha="0", options="", T_a="", control=None):
    control = control or f"{{axial: {axial}, radial: {radial}}}"
    text = f"""
material: {{parameter_set: I, overrides: {{T_alpha: {T_alpha}}}}}
model: {{level: relaxational{options}}}
samples:
  s: {{density: {{density_ratio: 0.92}}, stress: {{isotropic: 500 kPa}}, T_g0: 1e-5}}
stages:
  - control: {control}
    duration: 10 s{T_a}
"""
    return build_scene(parse_protocol_text(text))


def _systems(scene, fast_path=True, kappa=0.0):
    plan, stage = scene.samples[0], scene.stages[0]
    k = scene.level.kernel(plan.x0)
    s0 = [float(s) for s in k.stress(k.prepare(plan.y0))]
    make = lambda on: ElementSystem(k, _drives(stage, s0), 0.0, kappa, T_a=stage.T_a,  # noqa: E731
                                    fast_path=on)
    return make(fast_path), make(False), np.array(plan.y0, dtype=float)


def _states(y0, n=40, seed=1):
    """Axisymmetric states around ``y0``: strains, elastic strains and ``T_g`` varied."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        y = y0.copy()
        e_r, e_a = rng.uniform(-3e-3, 3e-3, 2)
        y[0] = y[1] = y0[0] + e_r
        y[2] = y0[2] + e_a
        y[3] = y[4] = y0[3] * rng.uniform(0.7, 1.3)
        y[5] = y0[5] * rng.uniform(0.7, 1.3)
        y[6] = 10.0 ** rng.uniform(-12, -3)
        out.append(y)
    return out


@pytest.mark.parametrize("axial", sorted(AXIAL))
@pytest.mark.parametrize("options", ["", ", options: {alpha1_stress_term: true}"])
def test_rhs_matches_the_general_generated_path(axial, options):
    axi, general, y0 = _systems(_scene(AXIAL[axial], options=options))
    n = 0
    for y in _states(y0):
        ref = general.rhs_list(0.5, y)
        got = axi.rhs_list(0.5, y)
        assert got[0] == got[1] and got[3] == got[4]  # the radial components alike
        scale = np.abs(ref[:6]).max()
        err = scaled_error(got, ref, rtol=1e-9, atol=1e-12 * np.r_[[scale] * 6, abs(ref[6])])
        assert err.max() < 1.0, (axial, y, got, ref)
        n += 1
    assert axi.axisymmetric_calls == n and general.axisymmetric_calls == 0
    assert axi.closed_solves == general.closed_solves == n


def test_ambient_temperature_source_matches():
    scene = _scene(AXIAL["strain_rate"], T_a="\n    T_a: 1e-4")
    axi, general, y0 = _systems(scene)
    assert axi.Ta2 > 0.0
    for y in _states(y0, n=10):
        ref, got = general.rhs_list(0.0, y), axi.rhs_list(0.0, y)
        err = scaled_error(got, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
        assert err.max() < 1.0
    assert axi.axisymmetric_calls == 10


def test_asymmetric_states_take_the_general_path():
    axi, general, y0 = _systems(_scene(AXIAL["strain_rate"]))
    y = _states(y0, n=1)[0]
    y[3] *= 1.0 + 1e-6  # u_xx != u_yy beyond the symmetry tolerance
    assert axi.rhs_list(0.0, y) == general.rhs_list(0.0, y)
    assert axi.axisymmetric_calls == 0 and axi.closed_solves == 1
    y = _states(y0, n=1)[0]
    y[0] += 1e-14 * abs(y[3])  # within the tolerance: the axisymmetric form stands in
    axi.rhs_list(0.0, y)
    assert axi.axisymmetric_calls == 1


def test_outside_the_domain_the_kernel_decides():
    axi, general, y0 = _systems(_scene(AXIAL["strain_rate"]))
    y = y0.copy()
    y[3:6] = [1e-4, 1e-4, 1e-4]  # Delta < 0: no generated path
    np.testing.assert_array_equal(axi.rhs_list(0.0, y), general.rhs_list(0.0, y))
    assert axi.axisymmetric_calls == 0


WHERE_NOT = {
    "T_alpha": dict(axial=AXIAL["strain_rate"], T_alpha="1e-6"),  # solve quadratic in v
    "radial_rates": dict(axial=None, control="{xx: {stress_rate: 1 kPa/s}, yy: {stress_rate: "
                                             "2 kPa/s}, zz: {strain_rate: 1e-4 /s}}"),
    "weights": dict(axial=None, control="{radial: {stress: hold}, p: {stress_rate: 1 kPa/s}}"),
    "volume": dict(axial=AXIAL["strain_rate"], radial="{volume: hold}"),  # no held stress
    "fast_path_off": dict(axial=AXIAL["strain_rate"]),
    "kappa": dict(axial=AXIAL["strain_rate"]),
}


@pytest.mark.parametrize("why", sorted(WHERE_NOT))
def test_not_used_where_it_does_not_apply(why):
    axi, general, y0 = _systems(_scene(**WHERE_NOT[why]), fast_path=why != "fast_path_off",
                                kappa=1.0 if why == "kappa" else 0.0)
    assert axi.rhs_list(0.0, y0) is not None
    assert axi.axisymmetric_calls == 0 and axi._axisymmetric is None
    if why == "weights":  # (the p row combines all three components: a weighted drive)
        assert any(d.weights is not None for d in axi.drives)


def test_radial_targets_equal_to_rounding_still_use_it():
    """After a stage on the general path (or Radau's) the radial stresses can end an ulp
    apart; the targets play no part in the solve, so the stage keeps the axisymmetric form."""
    scene = _scene(AXIAL["strain_rate"])
    axi, _, y0 = _systems(scene)
    d0 = axi.drives[0]
    drives = (d0, dataclasses.replace(axi.drives[1], target=np.nextafter(d0.target, np.inf)),
              axi.drives[2])
    s = ElementSystem(axi.kernel, drives, 0.0, fast_path=True)
    s.rhs_list(0.0, y0)
    assert s.axisymmetric_calls == 1


def test_generated_module_is_current():
    module = (ROOT / "gsh_lab" / "models" / "_axisymmetric_rates_generated.py").read_text()
    assert f"generator sha256: {generator_digest('generate_axisymmetric_rates.py')}" in module
    # the equations are those of the general generator's model: a change there shows too
    assert (f"model sha256 (tools/generate_element_rates.py): "
            f"{generator_digest('generate_element_rates.py')}") in module


def test_soft_spring_scene_agrees_with_the_general_path():
    """The shipped scene (spring stages, step-motor pulses and pauses) with the axisymmetric
    right-hand side and without it (``fast_path: false``): the same stages, nfev within a
    few, every output within tolerance units of the run's accuracy."""
    path = ROOT / "protocols" / "soft_spring_vs_step_motor.yaml"
    on = run_scene(build_scene(load_protocol(path)))
    text = path.read_text().replace("solver: {rtol: 1e-6}",
                                    "solver: {rtol: 1e-6, fast_path: false}")
    assert "fast_path: false" in text
    off = run_scene(build_scene(parse_protocol_text(text)))
    names = ("sigma_a", "sigma_r", "eps_a", "eps_r", "T_g")
    scale = {n: max(np.abs(st.data[n]).max() for st in off.samples[0].stages) for n in names}
    used = 0
    for a, b in zip(on.samples[0].stages, off.samples[0].stages, strict=True):
        assert a.status == b.status == "completed"
        assert abs(a.stats["nfev"] - b.stats["nfev"]) <= 0.02 * b.stats["nfev"] + 4
        used += a.stats["rate_solves_axisymmetric"]
        assert b.stats["rate_solves_axisymmetric"] == 0
        for name in names:  # (T_g: of the whole scene's size, as its absolute tolerance)
            x, ref = np.asarray(a.data[name]), np.asarray(b.data[name])
            err = scaled_error(x, ref, rtol=1e-5, atol=1e-6 * scale[name])
            assert err.max() < 1.0, (a.spec.name, name, err.max())
    assert used > 0.9 * sum(s.stats["nfev"] for s in on.samples[0].stages)


def test_grid_rhs_bounds_guard_and_the_general_path():
    """The grid method's lean right-hand side: the bounds give NaN, the failed-solve count of
    the stage driver's wrapper is reset by a success and its give-up kept, asymmetric states
    go to the wrapper, and its ``dy/dt`` is the axisymmetric one."""
    from gsh_lab.solver.stage import GRID_FAILED_SOLVES

    axi, general, y0 = _systems(_scene(AXIAL["strain_rate"]))
    calls, in_a_row = [], [3]

    def generic(tau, y):
        calls.append(tau)
        return general.rhs_list(10.0 + tau, y)

    rhs = axi.grid_rhs(10.0, [(6, 1e-2)], generic, in_a_row)
    y = _states(y0, n=1)[0]
    expected = axi.rhs_list(10.5, y)
    axi._v_at = axi._v_cache = None
    assert rhs(0.5, y) == expected and in_a_row == [0] and not calls
    # the Jacobian reuses these rates: at the protocol time t0 + tau, as its wrapper asks
    assert axi._v_at == (10.5, y.tobytes(), True) and axi._v_cache == expected[:3]
    hot = y.copy()
    hot[6] = 2e-2  # past the bound
    assert all(np.isnan(rhs(0.5, hot)))
    asym = y.copy()
    asym[3] *= 1.0 + 1e-6
    assert rhs(0.25, asym) == general.rhs_list(10.25, asym) and calls == [0.25]
    in_a_row[0] = GRID_FAILED_SOLVES + 1
    assert all(np.isnan(rhs(0.5, y)))
    # where the axisymmetric form does not apply there is no such function
    other, _, _ = _systems(_scene(AXIAL["strain_rate"], T_alpha="1e-6"))
    assert other.grid_rhs(0.0, [], generic, [0]) is None
