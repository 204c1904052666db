"""Waves at a state (gsh_lab.material.waves, [ew1]-[ew4]): the stiffness K = d2w/du du of
[2b-2] checked three ways (isotropic closed forms, finite differences of the package's own
elastic stress, the energy exponent switched to linear elasticity), the wave outputs of a
run (units, protocol keys, errors), and the signatures of protocols/bender_elements.yaml."""

from functools import cache
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from conftest import generator_digest, run_text, scaled_error
from gsh_lab.cli import cli
from gsh_lab.errors import InputError
from gsh_lab.lab import run_scene
from gsh_lab.material import waves
from gsh_lab.material.elastic import elastic_stress_principal, shear_stiffness_A, stiffness_B
from gsh_lab.material.parameters import load_parameter_set
from gsh_lab.material.transport import alpha_bar, lambda_f
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.scene.build import build_scene

ROOT = Path(__file__).resolve().parents[1]
RTOL = 1e-9  # generated closed forms against each other: rounding only


def _states(n=6, seed=18, spread=0.6):
    """Random symmetric elastic strains (tension-positive) well inside the convexity
    limit [2b-3], principal axes not aligned with x, y, z: ``(u (n,3,3), B, A)``."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        Delta = 10 ** rng.uniform(-4, -2)
        dev = rng.normal(size=(3, 3))
        dev = 0.5 * (dev + dev.T)
        dev -= np.trace(dev) / 3 * np.eye(3)
        dev *= spread * Delta / np.linalg.norm(dev)  # u_s/Delta = spread < sqrt(2 B/A)
        out.append(dev - Delta / 3 * np.eye(3))
    B = 10 ** rng.uniform(8, 9.5, size=n)
    A = B / rng.uniform(1.2, 8, size=n)
    return np.array(out), B, A


def _project_stress(u, B, A):
    """pi_ij (compression-positive) of a symmetric elastic strain from the package's own
    principal stress [2b-2a] (gsh_lab.material.elastic), rotated back from the principal
    axes of u (pi and u are coaxial)."""
    lam, R = np.linalg.eigh(u)
    Delta = -lam.sum()
    pi = elastic_stress_principal(Delta, list(lam + Delta / 3), B, A)
    return R @ np.diag(pi) @ R.T


# ---------------------------------------------------------------------------- the stiffness


def test_generated_module_is_up_to_date_with_its_generator():
    module = (ROOT / "gsh_lab" / "material" / "_waves_generated.py").read_text()
    assert f"generator sha256: {generator_digest('generate_wave_stiffness.py')}" in module


def test_isotropic_state_against_the_closed_forms():
    """u = -Delta/3 delta: every direction gives c_s twice and c_p, from the eigenvalues of
    the acoustic tensor of the generated K, equal to the closed forms of docs/waves.md;
    also for another exponent k of Delta (2/5 (k + 2)(k + 1) B + 4/3 A)."""
    rng = np.random.default_rng(3)
    for k in (0.5, 0.3):
        for _ in range(5):
            Delta, B = 10 ** rng.uniform(-5, -2), 10 ** rng.uniform(7, 10)
            A, rho = B / rng.uniform(1.1, 9), rng.uniform(1200, 2200)
            K = waves.stiffness_tensor(-Delta / 3 * np.eye(3), B, A, k)
            c_s, c_p = waves.isotropic_speeds(Delta, rho, B, A, k)
            for q in (np.eye(3)[2], np.eye(3)[0], rng.normal(size=3)):
                c, vec = waves.speeds_along(K, rho, q)
                assert scaled_error(c, [c_s, c_s, c_p], RTOL, 0.0).max() < 10
                assert abs(abs(vec[:, 2] @ q) / np.linalg.norm(q) - 1) < 1e-9  # P along q
    # k = 1/2 in the paper's form: mu = A sqrt(Delta), lambda_L = (3/2 B - 2/3 A) sqrt(Delta)
    Delta, B, A, rho = 2e-3, 2e9, 1.2e9, 1500.0
    K = waves.stiffness_tensor(-Delta / 3 * np.eye(3), B, A)
    mu, lam = A * Delta**0.5, (1.5 * B - 2 / 3 * A) * Delta**0.5
    d = np.eye(3)
    iso = (lam * np.einsum("ij,kl->ijkl", d, d)
           + mu * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)))
    assert scaled_error(K, iso, RTOL, RTOL * mu).max() < 10
    c_s, c_p = waves.isotropic_speeds(Delta, rho, B, A)
    assert c_s == pytest.approx((A * Delta**0.5 / rho) ** 0.5, rel=1e-14)
    assert c_p == pytest.approx(((1.5 * B + 4 / 3 * A) * Delta**0.5 / rho) ** 0.5, rel=1e-14)


def test_stiffness_is_the_derivative_of_the_package_stress():
    """K_ijkl = -d pi_ij/d u_kl, by central differences of the principal stress of
    gsh_lab.material.elastic (an independent path: no sympy), at general states whose
    principal axes are not x, y, z; a symmetric increment of u_kl (k != l) changes pi_ij by
    -(K_ijkl + K_ijlk) du = -2 K_ijkl du."""
    u, B, A = _states()
    K = waves.stiffness_tensor(u, B, A)
    worst = 0.0
    for n in range(len(u)):
        h = 1e-6 * (-np.trace(u[n]))
        scale = np.abs(K[n]).max()
        for k in range(3):
            for m in range(k, 3):
                E = np.zeros((3, 3))
                E[k, m] = E[m, k] = h
                dpi = (_project_stress(u[n] + E, B[n], A[n])
                       - _project_stress(u[n] - E, B[n], A[n])) / (2 * h)
                fd = -dpi / (1.0 if k == m else 2.0)
                # FD truncation ~ h^2 K'', rounding ~ eps pi/h: 1e-7 of K bounds both here
                err = scaled_error(K[n][:, :, k, m], fd, 1e-7, 1e-7 * scale).max()
                worst = max(worst, err)
    assert worst < 1.0, worst


def test_symmetries_and_principal_axes():
    u, B, A = _states(n=3)
    K = waves.stiffness_tensor(u, B, A)
    for perm in ("ijkl->jikl", "ijkl->ijlk", "ijkl->klij"):
        assert np.array_equal(K, np.einsum("n" + perm.split("->")[0] + "->n"
                                           + perm.split("->")[1], K))
    # in principal axes: the acoustic tensor along an axis is diagonal; the component
    # form of wave_outputs (principal_stiffness) equals the eigenvalues of Gamma
    lam = np.linalg.eigvalsh(u)
    Kp = waves.stiffness_tensor(np.einsum("ni,ij->nij", lam, np.eye(3)), B, A)
    aaaa, aabb, abab = waves.principal_stiffness(lam, B, A)
    for a in range(3):
        G = waves.acoustic_tensor(Kp, np.eye(3)[a])
        assert np.abs(G - np.einsum("nii->ni", G)[:, :, None] * np.eye(3)).max() == 0.0
        assert np.allclose(G[:, a, a], aaaa[:, a], rtol=1e-14, atol=0)
        for b in range(3):
            if b != a:
                assert np.allclose(G[:, b, b], abab[:, a, b], rtol=1e-14, atol=0)
        assert np.allclose(aabb[:, a, :], Kp[:, a, a, np.arange(3), np.arange(3)], rtol=1e-14)
    # [2b-2]: K_abab = A Delta^k for every pair: the S speeds along the principal axes are
    # equal (independent of u*), the P speeds are not
    Delta = -lam.sum(1)
    assert np.allclose(abab[:, 0, 1], A * Delta**0.5, rtol=1e-13)
    assert np.allclose(abab[:, 0, 2], abab[:, 1, 2], rtol=1e-13)
    assert np.abs(aaaa[:, 0] / aaaa[:, 2] - 1).min() > 1e-3


def test_energy_exponent_two_has_no_stress_induced_anisotropy():
    """[2b-2] with Delta^0 instead of sqrt(Delta) is linear elasticity (energy of degree 2):
    K no longer depends on the strain, so at an anisotropic state the speeds are those of
    the isotropic state, in every direction, and do not change with the stress level; with
    the paper's sqrt(Delta) the same states are anisotropic and stress dependent."""
    u, B, A = _states(n=4, spread=1.2)
    rho = 1600.0
    rng = np.random.default_rng(7)
    dirs = [np.eye(3)[2], np.eye(3)[0], rng.normal(size=3), rng.normal(size=3)]
    for n in range(len(u)):
        K0 = waves.stiffness_tensor(u[n], B[n], A[n], 0.0)
        K0_iso = waves.stiffness_tensor(-np.eye(3) * 1e-4, B[n], A[n], 0.0)
        K0_big = waves.stiffness_tensor(4.0 * u[n], B[n], A[n], 0.0)  # 8 x the stress
        for other in (K0_iso, K0_big):
            assert scaled_error(K0, other, 1e-13, 1e-13 * np.abs(K0).max()).max() < 1
        K = waves.stiffness_tensor(u[n], B[n], A[n])
        spread0, spread = [], []
        for q in dirs:
            c0 = waves.speeds_along(K0, rho, q)[0]
            c = waves.speeds_along(K, rho, q)[0]
            spread0.append(c0)
            spread.append(c)
            assert c0[0] == pytest.approx(c0[1], rel=1e-12)  # S degenerate: isotropic
        spread0, spread = np.array(spread0), np.array(spread)
        assert np.ptp(spread0, axis=0).max() <= 1e-12 * spread0.max()  # same every direction
        assert np.ptp(spread[:, 2]) > 1e-2 * spread[:, 2].mean()  # P speeds: anisotropic
        assert np.ptp(spread[:, :2]) > 1e-3 * spread[:, :2].mean()  # S off the axes too
        big = np.array([waves.speeds_along(waves.stiffness_tensor(4.0 * u[n], B[n], A[n]),
                                           rho, q)[0] for q in dirs])
        assert big / spread == pytest.approx(2.0**0.5, rel=1e-12)  # c ~ Delta^(1/4)
    assert waves.pressure_exponent_at_fixed_density(0.0) == 0.0


def test_pressure_exponent_at_fixed_density_from_the_wave_outputs():
    """c_s ~ p^(1/6) at fixed density [2b-2b]: wave_outputs at one density for isotropic
    states of p = (1 - alpha) B Delta^(3/2) from 50 to 800 kPa."""
    params = load_parameter_set("I")
    x, alpha = 0.95, 0.4
    B = stiffness_B(x, params["B0"], params["rho_bar_over_rho_cp"], params["B_exponent"])
    p = np.geomspace(5e4, 8e5, 9)
    Delta = (p / ((1 - alpha) * B)) ** (2 / 3)
    u = -np.repeat(Delta[:, None], 3, axis=1) / 3
    n = len(p)
    out = waves.wave_outputs(params, u, np.full(n, x), np.full(n, alpha), np.zeros(n), False)
    for name in ("c_s_ar", "c_s_rr", "c_p_a", "c_p_r", "c_s_ar_softened"):
        slope = np.diff(np.log(out[name])) / np.diff(np.log(p))
        assert scaled_error(slope, 1 / 6, 1e-12, 0).max() < 10, name
    assert waves.pressure_exponent_at_fixed_density() == 1 / 6
    assert np.all(out["omega_0"] == 0) and np.all(np.isinf(out["decay_length_s_ar"]))


def test_damping_rates_follow_the_levels_lambda_T_g():
    """omega_0 = lambda T_g [DD]: on the hypoplastic level the lambda f |v_s| of
    gsh_lab.material.transport.lambda_f (T_g = f |v_s| reported in units of f0; a set with
    a_gamma != a_eta, so f depends on the density), on the relaxational level the kernel's
    own lambda T_g; the S decay length 2 c/(lambda T_g), the P one between 2 c/(lambda T_g)
    and 2 c/(lambda1 T_g)."""
    params = load_parameter_set("I").with_overrides({"a_gamma": 0.4, "f0": "2 s"}, "test")
    x, v_s = np.array([0.9, 0.95]), np.array([1e-4, 3e-3])
    pv = params.values
    k_f = 0.5 * (pv["a_gamma"] - pv["a_eta"])
    T_hyp = (1 - x) ** k_f * v_s  # the hypoplastic kernel's T_g output
    lam_hyp = waves.relaxation_rate(params, x, T_hyp, False)
    ref = lambda_f(x, pv["lambda0_sqrt_eta10_over_gamma10"], pv["a_lambda"], pv["a_eta"],
                   pv["a_gamma"]) * v_s
    assert scaled_error(lam_hyp, ref, 1e-13, 0).max() < 10
    from gsh_lab.models.relaxational import RelaxationalLevel

    level = RelaxationalLevel(params)
    for xi, T in ((0.9, 1e-4), (0.95, 3e-6)):
        kern = level.kernel(xi)
        c = kern.prepare([0.0, 0.0, 0.0, -1e-3, -1e-3, -1.2e-3, T])
        got = waves.relaxation_rate(params, xi, T, True)
        assert got == pytest.approx(c[5], rel=1e-13)  # the kernel's lambda T_g
    u = np.array([[-4e-4, -4e-4, -6e-4]] * 2)
    out = waves.wave_outputs(params, u, x, [0.5, 0.5], T_hyp, False)
    assert np.array_equal(out["omega_0"], lam_hyp)
    assert scaled_error(out["decay_length_s_ar"], 2 * out["c_s_ar_softened"] / lam_hyp,
                        1e-14, 0).max() < 10
    lo = 2 * out["c_p_a_softened"] / lam_hyp
    hi = lo * pv["lambda_over_lambda1"]
    assert np.all((lo < out["decay_length_p_a"]) & (out["decay_length_p_a"] < hi))


def test_hardin_richart_reference():
    e, p = 0.765, 1e5  # kPa units in the formula: 6900 (2.17 - e)^2/(1 + e) sqrt(100) kPa
    assert waves.hardin_richart_G(e, p) == pytest.approx(6900e3 * 1.405**2 / 1.765 * 10)
    rho = 2650 / 1.765
    assert waves.hardin_richart_speed(e, p, 2650) == pytest.approx(
        (waves.hardin_richart_G(e, p) / rho) ** 0.5)


def test_grain_density_parameter_and_mass_density():
    params = load_parameter_set("I")
    assert params["grain_density"] == 2650.0
    assert params["rho_g"] == 2650.0  # alias
    assert params.provenance["grain_density"]["origin"] == "project choice"
    e = 0.8
    x = params.density_ratio_from_void_ratio(e)
    assert waves.mass_density(params, x) == pytest.approx(2650 / (1 + e), rel=1e-14)
    other = params.with_overrides({"grain_density": "2.5 g/cm^3"}, "test")
    assert other["grain_density"] == 2500.0
    for name in ("II", "III"):
        assert load_parameter_set(name)["grain_density"] == 2650.0


# ---------------------------------------------------------------------------- in runs


TEXT = """
name: waves_test
material: {{parameter_set: I}}
{top}samples:
  s: {{density: {{void_ratio: 0.8}}, stress: {{isotropic: 300 kPa}}}}
stages:
  - name: compress
    control: {{axial: {{stress_rate: 20 kPa/s}}, radial: {{stress_rate: 20 kPa/s}}}}
    until: [{{variable: p, rises_to: 500 kPa}}]
    output: {{points: 6}}
  - name: shear
    control: {{axial: {{strain_rate: 1e-4 /s}}, radial: {{stress: 500 kPa}}}}
    until: [{{variable: eps_a, rises_to: 3 %}}]
    output: {{points: 11}}
{stage}"""


def test_run_waves_writes_the_outputs_with_units(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(TEXT.format(top="", stage=""))
    out = tmp_path / "out.h5"
    res = CliRunner().invoke(cli, ["run", str(path), "-o", str(out), "--waves", "-q"])
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        for st in ("00_compress", "01_shear"):
            g = f[f"runs/s/stages/{st}"]
            assert g.attrs["outputs"] == '["waves"]'
            for name, (_, unit, description) in waves.WAVE_VARIABLES.items():
                assert g[name].attrs["units"] == unit
                assert g[name].attrs["description"] == description
                assert g[name].shape == g["time"].shape
        assert {f["runs/s/stages/01_shear/c_s_ar"].attrs["units"],
                f["runs/s/stages/01_shear/omega_0"].attrs["units"],
                f["runs/s/stages/01_shear/decay_length_s_ar"].attrs["units"],
                f["runs/s/stages/01_shear/mass_density"].attrs["units"]} == {
            "m/s", "1/s", "m", "kg/m^3"}
        g = f["runs/s/stages/01_shear"]
        assert np.all(g["c_p_a"][1:] > g["c_p_r"][1:])  # axial compression: P faster axially
    csv = tmp_path / "out.csv"
    res = CliRunner().invoke(cli, ["export", str(out), "--csv", str(csv)])
    assert res.exit_code == 0, res.output
    header = csv.read_text().splitlines()
    assert any("c_s_ar [m/s]" in line and "omega_0 [1/s]" in line for line in header)
    # without --waves: none of them
    res = CliRunner().invoke(cli, ["run", str(path), "-o", str(tmp_path / "no.h5"), "-q"])
    with h5py.File(tmp_path / "no.h5") as f:
        assert "c_s_ar" not in f["runs/s/stages/01_shear"]
        assert f["runs/s/stages/01_shear"].attrs["outputs"] == "[]"


def test_wave_outputs_equal_on_the_fast_and_the_general_path():
    """The drained shear runs on the axisymmetric fast path (outputs collected vectorised)
    or, with fast_path: false, on the general element: the wave outputs agree."""
    text = TEXT.format(top="outputs: [waves]\n", stage="")
    fast = run_text(text).samples[0].stages[1]
    general = run_text(text.replace("samples:", "solver: {fast_path: false}\nsamples:")
                       ).samples[0].stages[1]
    assert fast.stats["jacobian"] != general.stats["jacobian"]
    for name in waves.WAVE_VARIABLES:
        a, b = fast.data[name], general.data[name]
        assert scaled_error(a, b, 1e-4, 1e-12 * np.abs(b).max()).max() < 1, name


def test_outputs_key_at_stage_level_and_bad_input(tmp_path):
    text = TEXT.format(top="", stage="").replace(
        "    output: {points: 11}", "    output: {points: 11}\n    outputs: [waves]")
    result = run_text(text)
    compress, shear = result.samples[0].stages
    assert "c_s_ar" not in compress.data and "c_s_ar" in shear.data
    bad = [
        (TEXT.format(top="outputs: [wave]\n", stage=""),
         "test.yaml: outputs[0]: unknown output group 'wave' (did you mean 'waves'?)"),
        (TEXT.format(top="outputs: {waves: true}\n", stage=""),
         "test.yaml: outputs: expected a list of output groups"),
        (TEXT.format(top="", stage="").replace("rises_to: 3 %}", "rises_to: 3 %}, "
                                               "{variable: c_s_ar, rises_to: 300}"),
         "test.yaml: stages[1].until[1].variable: 'c_s_ar' is a wave output"),
    ]
    for text_, message in bad:
        with pytest.raises(InputError) as exc:
            parse_protocol_text(text_, "test.yaml")
        assert exc.value.one_line().startswith(message), exc.value.one_line()
    # a set without grain_density: refused before anything runs, naming file and key path
    p = tmp_path / "nog.yaml"
    head, tail = (ROOT / "parameter_sets" / "I.yaml").read_text().split("  grain_density:")
    p.write_text(head + "  void_ratio_min:" + tail.split("  void_ratio_min:", 1)[1])
    assert load_parameter_set(str(p)).get("grain_density") is None
    proto = tmp_path / "w.yaml"
    proto.write_text(TEXT.format(top="outputs: [waves]\n", stage="").replace(
        "parameter_set: I", f"parameter_set: {p.name}"))
    out = tmp_path / "w.h5"
    res = CliRunner().invoke(cli, ["run", str(proto), "-o", str(out)])
    assert res.exit_code == 2 and not out.exists()
    assert res.output.strip() == (
        "error: w.yaml: stages[0].outputs: wave outputs need the grain density (parameter "
        "'grain_density', e.g. 2650 kg/m^3), which parameter set 'I' lacks: add it to the "
        "set or --set grain_density=2650kg/m^3")
    res = CliRunner().invoke(cli, ["run", str(proto), "-o", str(out), "-q",
                                   "--set", "grain_density=2650kg/m^3"])
    assert res.exit_code == 0, res.output
    # simple shear (the tensor element): wave outputs along the lab axes
    res = CliRunner().invoke(cli, ["run", "simple_shear", "-o", str(tmp_path / "s.h5"),
                                   "--waves", "-q"])
    assert res.exit_code == 0, res.output
    with h5py.File(tmp_path / "s.h5") as f:
        g = f["runs/dense/stages/00_shear"]
        for name, (_, unit, _) in waves.WAVE_VARIABLES.items():
            assert g[name].attrs["units"] == unit and g[name].shape == g["time"].shape


def test_plot_kind_waves(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(TEXT.format(top="outputs: [waves]\n", stage=""))
    out = tmp_path / "out.h5"
    assert CliRunner().invoke(cli, ["run", str(path), "-o", str(out), "-q"]).exit_code == 0
    png = tmp_path / "w.png"
    res = CliRunner().invoke(cli, ["plot", str(out), "--kind", "waves", "-o", str(png)])
    assert res.exit_code == 0, res.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 50_000
    import gsh_lab  # the Python API draws the same kind ("as gsh-lab plot")

    api_png = gsh_lab.open_result(out).plot(tmp_path / "api.png", kind="waves")
    assert api_png.stat().st_size > 50_000
    plain = tmp_path / "plain.h5"
    CliRunner().invoke(cli, ["run", "drained_triaxial", "-o", str(plain), "-q", "--rtol", "1e-3"])
    res = CliRunner().invoke(cli, ["plot", str(plain), "--kind", "waves", "-o",
                                   str(tmp_path / "x.png")])
    assert res.exit_code == 2 and "--kind waves needs the wave outputs" in res.output


# ---------------------------------------------------------------------------- the scene


@cache
def bender():
    return run_scene(build_scene(load_protocol("bender_elements")))


def _stage(sample, name):
    result = bender()
    s = next(s for s in result.samples if s.plan.spec.name == sample)
    return next(st for st in s.stages if st.spec.name == name).data


def _sheared(sample, names):
    """Both shear stages joined (the second without its first point, the first's last)."""
    slow, fast = _stage(sample, "shear"), _stage(sample, "shear_fast")
    return {k: np.concatenate([slow[k], fast[k][1:]]) for k in names}


def test_bender_elements_runs_on_the_hypoplastic_level():
    result = bender()
    assert result.ok and result.scene.level.name == "hypoplastic"
    assert not result.scene.warnings
    assert all("waves" in st.outputs for st in result.scene.stages)


@pytest.mark.parametrize("sample", ["dense", "loose"])
def test_bender_pressure_exponent_at_fixed_density(sample):
    """Isotropic compression 50 -> 800 kPa: the density changes (about 2 %), so the
    exponent of c_s at fixed density is that of the density-reduced speed
    c_s sqrt(rho/A(rho)) = Delta^(1/4) against the reduced pressure p/((1 - alpha) B(rho))
    = Delta^(3/2) [2b-2b]: 1/6, as derived (docs/waves.md). The path exponent (with the
    density change) is reported: within 0.01 of it for set I."""
    d = _stage(sample, "compress")
    params = bender().scene.params
    pv = params.values
    x = d["density_ratio"]
    B = stiffness_B(x, pv["B0"], pv["rho_bar_over_rho_cp"], pv["B_exponent"])
    A = shear_stiffness_A(B, pv["B_over_A"])
    assert np.all(d["q"] == pytest.approx(0.0, abs=1e-9 * d["p"].max()))
    assert d["p"][0] == pytest.approx(5e4) and d["p"][-1] == pytest.approx(8e5, rel=1e-6)
    assert np.ptp(x) > 5e-3  # the density does change: the reduction matters
    reduced_c = d["c_s_ar"] * np.sqrt(d["mass_density"] / A)
    reduced_p = d["p"] / ((1 - d["alpha"]) * B)
    slope = np.diff(np.log(reduced_c)) / np.diff(np.log(reduced_p))
    assert scaled_error(slope, waves.pressure_exponent_at_fixed_density(), 1e-5, 0).max() < 1
    path = np.polyfit(np.log(d["p"]), np.log(d["c_s_ar"]), 1)[0]
    assert abs(path - 1 / 6) < 0.01, path
    # the hypoplastic state: alpha = alpha_bar(rho); the speeds equal the closed form of an
    # isotropic sample consolidated at hypoplastic rates (isotropic_state_speeds)
    assert np.allclose(d["alpha"], alpha_bar(x, pv["alpha_bar0"], pv["a_alpha"]), rtol=1e-12)
    first = waves.isotropic_state_speeds(params, x[0], d["p"][0], d["alpha"][0])
    assert d["c_s_ar"][0] == pytest.approx(first["c_s"], rel=1e-9)
    assert d["c_p_a"][0] == pytest.approx(first["c_p"], rel=1e-9)


def test_bender_anisotropy_grows_with_q():
    """Under drained shear the P speeds split, c_p_a > c_p_r, the more the larger q (where
    q rises: the loose sample throughout, the dense one up to its peak); the S speeds along
    the axes stay equal (K_abab = A sqrt(Delta) for every pair of principal axes)."""
    for sample in ("dense", "loose"):
        d = _sheared(sample, ("q", "c_p_a", "c_p_r", "c_s_ar", "c_s_rr"))
        ratio = d["c_p_a"] / d["c_p_r"]
        assert ratio[0] == pytest.approx(1.0, abs=1e-9)
        peak = int(np.argmax(d["q"]))
        rising = slice(0, peak + 1)
        assert np.all(np.diff(d["q"][rising]) > 0)
        assert np.all(np.diff(ratio[rising]) > 0)
        assert ratio[peak] > 1.15
        assert np.allclose(d["c_s_ar"], d["c_s_rr"], rtol=1e-12, atol=0)
        assert np.all(np.diff(ratio[peak:]) < 0)  # and falls with q after the peak


def test_bender_softening_follows_alpha():
    """c = (1 - alpha) c_qs: after its peak the dense sample dilates, alpha_bar(rho) grows
    and the softened S speed falls, while the quasi-elastic one barely changes; the loose
    sample contracts, alpha falls and the softened speed rises."""
    dense = {k: _stage("dense", "shear_fast")[k] for k in ("alpha", "c_s_ar",
                                                           "c_s_ar_softened", "void_ratio")}
    assert np.all(np.diff(dense["void_ratio"]) > 0) and np.all(np.diff(dense["alpha"]) > 0)
    assert np.all(np.diff(dense["c_s_ar_softened"]) < 0)
    soft = dense["c_s_ar_softened"][-1] / dense["c_s_ar_softened"][0] - 1
    qs = dense["c_s_ar"][-1] / dense["c_s_ar"][0] - 1
    assert soft < -0.08 and abs(qs) < 0.1 * abs(soft)
    loose = _sheared("loose", ("alpha", "c_s_ar_softened", "void_ratio"))
    assert np.all(np.diff(loose["void_ratio"]) < 0) and np.all(np.diff(loose["alpha"]) < 0)
    assert loose["c_s_ar_softened"][-1] > 1.05 * loose["c_s_ar_softened"][0]
    assert np.allclose(dense["c_s_ar_softened"], (1 - dense["alpha"]) * dense["c_s_ar"],
                       rtol=1e-14)


def test_bender_crossover_rises_with_T_g():
    """omega_0 = lambda T_g: zero (to rounding) in the isotropic compression (no shear rate,
    every perturbation propagates); at the rate step 1e-4 -> 1e-3 /s T_g = f |v_s| rises
    tenfold at an unchanged state, and omega_0 with it, the decay lengths fall as much."""
    for sample in ("dense", "loose"):
        comp, slow, fast = (_stage(sample, s) for s in ("compress", "shear", "shear_fast"))
        assert comp["omega_0"].max() < 1e-12 * slow["omega_0"].min()
        jump_T = fast["T_g"][0] / slow["T_g"][-1]
        assert 9.0 < jump_T < 11.0
        assert fast["omega_0"][0] / slow["omega_0"][-1] == pytest.approx(jump_T, rel=1e-6)
        assert slow["c_s_ar_softened"][-1] == pytest.approx(fast["c_s_ar_softened"][0],
                                                            rel=1e-6)
        for name in ("decay_length_s_ar", "decay_length_p_a"):
            assert slow[name][-1] / fast[name][0] == pytest.approx(jump_T, rel=1e-6)
        both = {k: np.concatenate([slow[k], fast[k]]) for k in ("T_g", "omega_0")}
        order = np.argsort(both["T_g"])
        assert np.corrcoef(np.log(both["T_g"][order]),
                           np.log(both["omega_0"][order]))[0, 1] > 0.99


def test_relaxational_level_softening_from_rest():
    """Where T_g is a state: a sample at rest (T_g = 0, alpha = 0) has c = c_qs; sheared
    (isochorically, strain controlled: from rest a held stress cannot follow alpha's rise,
    docs/protocol.md 'Preparation') T_g rises within milliseconds to f0 v_s, alpha to
    alpha_bar, the softened speed falls by the factor 1 - alpha_bar, and omega_0 =
    lambda T_g rises in proportion to T_g (constant density: lambda fixed)."""
    text = """
name: relax_waves
material: {parameter_set: I}
outputs: [waves]
samples:
  s: {density: {density_ratio: 0.92}, stress: {isotropic: 500 kPa}, preparation: at_rest}
stages:
  - name: fast
    control: {axial: {strain_rate: 1e-4 /s}, radial: {volume: hold}}
    until: [{variable: eps_a, rises_to: 0.05 %}]
    output: {points: 31, log_from: 1e-7 s}
"""
    result = run_text(text)
    assert result.ok and result.scene.level.name == "relaxational"
    d = result.samples[0].stages[0].data
    assert d["alpha"][0] < 1e-12 and d["c_s_ar_softened"][0] == pytest.approx(d["c_s_ar"][0], rel=1e-12)
    for name, sign in (("T_g", 1), ("alpha", 1), ("c_s_ar_softened", -1)):  # to the rtol
        assert np.all(sign * np.diff(d[name]) >= -1e-6 * np.abs(d[name]).max()), name
    pv = result.scene.params.values
    ab = alpha_bar(0.92, pv["alpha_bar0"], pv["a_alpha"])
    assert d["alpha"][-1] == pytest.approx(ab, rel=0.02)
    assert d["c_s_ar_softened"][-1] / d["c_s_ar"][-1] == pytest.approx(1 - ab, rel=0.05)
    hot = d["T_g"] > 0
    lam = d["omega_0"][hot] / d["T_g"][hot]
    assert np.ptp(lam) < 1e-6 * lam.mean()  # omega_0 proportional to T_g
    assert d["omega_0"][-1] > 1e3 * d["omega_0"][1]


# ---------------------------------------------------------------- the full-tensor element


def _diagonal_states(n=5, seed=7):
    rng = np.random.default_rng(seed)
    u = np.zeros((n, 3, 3))
    for k in range(n):
        Delta = 10 ** rng.uniform(-4, -2.5)
        dev = rng.normal(size=3)
        dev -= dev.mean()
        dev *= 0.5 * Delta / np.linalg.norm(dev)
        u[k] = np.diag(dev - Delta / 3)
    x = rng.uniform(0.88, 0.97, size=n)
    return u, x, rng.uniform(0.0, 0.8, size=n), rng.uniform(1e-6, 1e-3, size=n)


@pytest.mark.parametrize("T_g_is_state", [False, True])
def test_tensor_wave_outputs_equal_the_principal_ones_on_principal_axes(T_g_is_state):
    """Where x, y, z are principal axes of u, the lab-axis modes of the full-tensor path are
    the principal formulas of wave_outputs: every output to rounding."""
    params = load_parameter_set("I")
    u, x, alpha, T_g = _diagonal_states()
    lab = waves.tensor_wave_outputs(params, u, x, alpha, T_g, T_g_is_state)
    principal = waves.wave_outputs(params, np.einsum("nii->ni", u), x, alpha, T_g,
                                   T_g_is_state)
    assert set(lab) == set(principal) == set(waves.WAVE_VARIABLES)
    for name in principal:
        assert np.allclose(lab[name], principal[name], rtol=1e-11, atol=0), name
    # along principal axes the S wave along y polarised x is the one along x polarised y
    assert np.allclose(principal["c_s_yx"], principal["c_s_rr"], rtol=1e-14, atol=0)


def test_tensor_wave_speeds_are_those_of_the_rotated_principal_stiffness():
    """An independent second path: at a state whose principal axes are rotated, the
    lab-axis speeds of the full-tensor path equal the eigen-speeds of the principal
    stiffness (zero shear components of the generated K) rotated into the lab axes, and
    each named mode is the one polarised nearest its axis."""
    u, B, A = _states(n=6, seed=5)
    rho = 1400.0 * np.ones(len(u))
    K = waves.stiffness_tensor(u, B, A)
    lam, R = np.linalg.eigh(u)
    Kp = waves.stiffness_tensor(np.einsum("ni,ij->nij", lam, np.eye(3)), B, A)
    K_rot = np.einsum("nia,njb,nkc,nld,nabcd->nijkl", R, R, R, R, Kp)
    assert np.allclose(K, K_rot, rtol=0, atol=1e-10 * np.abs(K).max())
    for axis in range(3):
        c, pol = waves.lab_axis_modes(K, rho, axis)
        c_rot = np.sqrt(np.linalg.eigvalsh(waves.acoustic_tensor(K_rot, np.eye(3)[axis]))
                        / rho[:, None])
        assert np.allclose(c, c_rot, rtol=1e-10, atol=0)
        # the quasi-P mode is polarised nearest the propagation, and faster than both S
        k = np.argmax(np.abs(pol[:, axis, :]), axis=-1)
        assert np.all(k == 2)
        assert np.all(np.abs(pol[np.arange(len(k)), axis, k]) > 0.9)


def test_simple_shear_waves_follow_the_sheared_state():
    """protocols/simple_shear.yaml with wave outputs: at the start (x, y, z principal) the
    S wave along y polarised x equals the one along x polarised y; shearing rotates the
    principal axes and they part; the softened speeds are (1 - alpha) c; omega_0 is
    lambda T_g of the level; and the quasi-elastic speeds are those of the full-tensor
    stiffness at each output's elastic strain."""
    text = (ROOT / "protocols" / "simple_shear.yaml").read_text().replace(
        "    output: {points: 301}", "    output: {points: 61}\n    outputs: [waves]")
    result = run_text(text)
    params = result.scene.params
    for sample in result.samples:
        d = sample.stages[0].data
        assert sample.stages[0].status == "completed"
        assert d["c_s_yx"][0] == pytest.approx(d["c_s_rr"][0], rel=1e-12)
        parted = np.abs(d["c_s_yx"] / d["c_s_rr"] - 1.0)
        assert parted.max() > 1e-4, parted.max()  # rounding would be 1e-12
        for name in ("c_p_a", "c_p_r", "c_s_ar", "c_s_rr", "c_s_yx"):
            assert np.allclose(d[f"{name}_softened"], (1.0 - d["alpha"]) * d[name],
                               rtol=1e-14, atol=0)
        lamT = waves.relaxation_rate(params, d["density_ratio"], d["T_g"], False)
        assert np.allclose(d["omega_0"], lamT, rtol=1e-14, atol=0)
        u = -np.asarray(d["elastic_strain"])
        assert np.abs(u[-1] - np.diag(np.diag(u[-1]))).max() > 1e-3 * np.abs(u[-1]).max()
        x = d["density_ratio"]
        pv = params.values
        B = stiffness_B(x, pv["B0"], pv["rho_bar_over_rho_cp"], pv["B_exponent"])
        K = waves.stiffness_tensor(u, B, shear_stiffness_A(B, pv["B_over_A"]))
        c, _ = waves.lab_axis_modes(K, d["mass_density"], 1)
        assert np.all(np.min(np.abs(c - d["c_s_yx"][:, None]), axis=-1)
                      <= 1e-12 * d["c_s_yx"])
