"""Outputs on the generated path (gsh_lab/models/outputs.py, ElementSystem.collect_batch,
TensorElementSystem.collect_batch): vectorised and one by one, against the kernels' own
observe and stress at the same states and rates."""

import numpy as np
import pytest

from conftest import protocol_text, run_text
from gsh_lab.lab import PrincipalElement
from gsh_lab.models.tensor import TensorElement

STRESSES = ("sigma_xx", "sigma_yy", "sigma_zz", "sigma_a", "sigma_r", "p", "q", "sigma_s",
            "sigma_xy", "P_T", "viscous_shear_stress", "viscous_pressure")
RATIOS = ("stress_ratio", "q_over_sigma_r", "tau_over_sigma_n", "principal_stress_angle",
          "convexity_margin")


def _scale(name, value, row):
    """The size an output's rounding is measured against: the mean stress for stresses,
    Delta for the elastic strains, 1 for ratios (near-zero values are noise of these)."""
    if name in STRESSES:
        return abs(row["p"])
    if name in ("u_s", "Delta"):
        return abs(row["Delta"])
    if name in RATIOS:
        return max(abs(value), 1.0)
    return abs(value)


def _close(name, got, want, scale):
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, name
    assert np.all(np.abs(got - want) <= 1e-9 * scale + 1e-300), (name, got, want)


def _check_principal(result, points_min):
    scene = result.scene
    compared = 0
    for sample in result.samples:
        element = PrincipalElement(scene, sample.plan)
        for st in sample.stages:
            d = st.data
            n = len(d.get("time", ()))
            if n < points_min:
                continue
            element.use(st.stats["level"])
            relax = len(element.level.state_names) == 7
            Y = np.concatenate([
                -np.stack([np.diagonal(d["strain"][k]) for k in range(n)]).T,
                -np.stack([np.diagonal(d["elastic_strain"][k]) for k in range(n)]).T,
            ] + ([np.maximum(d["T_g"], 1e-300)[None, :]] if relax else []))
            stress0 = [d["sigma_xx"][0], d["sigma_yy"][0], d["sigma_zz"][0]]
            system = element.system(st.spec, Y[:, 0], float(d["time"][0]), stress0)
            system.fast_path = False  # the general element's own path
            got = system.collect_batch(scene.params, d["time"], Y)
            assert got is not None
            ref = element.system(st.spec, Y[:, 0], float(d["time"][0]), stress0)
            ref.fast_path = False
            for i in range(n):
                yl = [float(a) for a in Y[:, i]]
                v = ref.solve_rates(float(d["time"][i]), yl)[0]
                row = ref._observe_kernel(scene.params, float(d["time"][i]), yl, v)
                p = abs(row["p"])
                for name, value in row.items():
                    _close(name, got[name][i], value, _scale(name, value, row))
                _close("strain_rate", got["strain_rate"][i].diagonal(),
                       [-float(a.real) for a in v], max(abs(a) for a in v))
                _close("stress", got["stress"][i].diagonal(),
                       [row["sigma_xx"], row["sigma_yy"], row["sigma_zz"]], p)
            compared += 1
    assert compared


def test_principal_outputs_hypoplastic_and_relaxational():
    """Drained and stress-ramped stages (hypoplastic), held stresses with T_alpha > 0
    (relaxational, the theta structure), on large and small output grids."""
    stages = ("- name: shear\n  control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}\n"
              "  until: [{variable: eps_a, rises_to: 1 %}]\n  output: {points: 41}\n"
              "- name: ramp\n  control: {axial: {stress_rate: 5 kPa/s}, radial: {p: hold}}\n"
              "  duration: 4 s\n  output: {points: 6}\n")
    sample = "s:\n  density: {density_ratio: 0.92}\n  stress: {isotropic: 500 kPa}\n"
    _check_principal(run_text(protocol_text(sample, stages, model="level: hypoplastic")), 6)
    stages_r = ("- name: load\n  control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}\n"
                "  until: [{variable: eps_a, rises_to: 0.5 %}]\n  output: {points: 31}\n"
                "- name: creep\n  control: {axial: {stress: hold}, radial: {stress: hold}}\n"
                "  duration: 10 s\n  output: {points: 5}\n")
    sample_r = ("s:\n  density: {density_ratio: 0.92}\n  T_g0: 1.2e-4\n"
                "  stress: {isotropic: 500 kPa}\n")
    _check_principal(run_text(protocol_text(sample_r, stages_r,
                                            model="level: relaxational")), 5)


def test_principal_outputs_dense_flow():
    """A strain-driven stage with the viscous stress (the outputs add it) and held stresses
    without it (memory_effect's eta1 = 0)."""
    stages = ("- name: flow\n  control: {xx: {strain_rate: 1e3 /s}, yy: {strain_rate: -1e3 /s},"
              " zz: {strain_rate: 0 /s}}\n  until: [{variable: eps_xx, rises_to: 20 %}]\n"
              "  output: {points: 31}\n")
    sample = "s:\n  density: {density_ratio: 0.9134}\n  stress: {isotropic: 500 kPa}\n"
    _check_principal(run_text(protocol_text(sample, stages, model="level: dense_flow")), 5)
    stages_h = ("- name: tap\n  T_a: 13000\n  control: {axial: {stress: hold}, radial: {stress: "
                "hold}}\n  duration: 1e-4 s\n  output: {points: 11}\n")
    sample_h = ("s:\n  density: {density_ratio: 0.86}\n  stress: {isotropic: 100 kPa}\n"
                "  T_g0: 13000\n")
    overrides = "zeta1_over_eta1: 0\neta10_over_b0_rho_cp: 0 s"
    _check_principal(run_text(protocol_text(sample_h, stages_h, model="level: dense_flow",
                                            overrides=overrides)), 5)


@pytest.mark.parametrize("level", ["hypoplastic", "relaxational"])
def test_tensor_outputs_simple_shear(level):
    stages = ("- name: shear\n  control: {simple_shear: {rate: 1e-3 /s, normal_stress: hold}}\n"
              "  until: [{variable: gamma_xy, rises_to: 5 %}]\n  output: {points: 21}\n")
    sample = ("s:\n  density: {density_ratio: 0.92}\n  stress: {xx: 300 kPa, yy: 500 kPa, "
              "zz: 300 kPa}\n" + ("  T_g0: 1e-3\n" if level == "relaxational" else ""))
    result = run_text(protocol_text(sample, stages, model=f"level: {level}"))
    st = result.samples[0].stages[0]
    assert st.ok, st.message
    d = st.data
    element = TensorElement(result.scene, result.samples[0].plan)
    ij = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
    n = len(d["time"])
    Y = np.array([[-d["strain"][k][i, j] for i, j in ij] + [-d["elastic_strain"][k][i, j]
                  for i, j in ij] + ([d["T_g"][k]] if level == "relaxational" else [])
                  for k in range(n)]).T
    s0 = [d["sigma_xx"][0], d["sigma_yy"][0], d["sigma_zz"][0], 0.0, 0.0, d["sigma_xy"][0]]
    system = element.system(st.spec, Y[:, 0], 0.0, s0)
    got = system.collect_batch(result.scene.params, d["time"], Y)
    assert got is not None
    ref = element.system(st.spec, Y[:, 0], 0.0, s0)
    ref._fast_built, ref._fast, ref._state = True, None, None  # the kernel's path
    for i in range(n):
        row = ref.observe(result.scene.params, float(d["time"][i]), Y[:, i])
        p = abs(row["p"])
        for name, value in row.items():
            if not name.startswith("_"):
                _close(name, got[name][i], value, _scale(name, value, row))
        _close("stress", got["stress"][i], row["_stress"], p)
        _close("strain_rate", got["strain_rate"][i], row["_v"], np.abs(row["_v"]).max())
