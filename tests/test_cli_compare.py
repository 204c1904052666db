"""gsh-lab compare: metrics on curves with a known misfit, matching, the command's files."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from gsh_lab.cli import cli
from gsh_lab.errors import InputError
from gsh_lab.experiments.data import LabTest, read_dataset
from gsh_lab.experiments.metrics import (
    SimulatedCurve,
    compare_curves,
    curves_from_result,
    match_samples,
    overall,
)
from gsh_lab.result.hdf5 import read_result


def _measured(eps_a, q, eps_v, name="T1"):
    eps_a = np.asarray(eps_a, float)
    return LabTest(name, 100e3, 0.8, eps_a, np.asarray(q, float), np.asarray(eps_v, float),
                   np.full(eps_a.size, 100e3))


def _simulated(eps_a, q, eps_v, name="s", status="completed"):
    eps_a = np.asarray(eps_a, float)
    q = np.asarray(q, float)
    return SimulatedCurve(name, "shear", eps_a, q, np.asarray(eps_v, float), 100e3 + q / 3,
                          status)


def test_known_offset_gives_rmse_equal_to_offset():
    """measured = simulated + offset on a different, non-uniform strain grid: with curves
    linear between the measured points the interpolation is exact, so the RMSE is the offset
    to rounding."""
    rng = np.random.default_rng(1)
    eps_m = np.sort(np.concatenate([[0.0, 0.2], rng.uniform(0, 0.2, 40)]))
    q_m = 800e3 * eps_m / (0.02 + eps_m)  # any curve: the simulation interpolates it exactly
    v_m = 0.5 * eps_m - 3 * eps_m ** 2
    eps_s = np.union1d(eps_m, np.linspace(0, 0.2, 77))  # contains the measured points
    q_off, v_off = 37.5e3, -2.5e-3
    sim = _simulated(eps_s, np.interp(eps_s, eps_m, q_m) - q_off,
                     np.interp(eps_s, eps_m, v_m) - v_off)
    m = compare_curves(_measured(eps_m, q_m, v_m), sim, n_grid=301)
    assert abs(m.rmse_q - q_off) / (1e-9 * q_off) < 1
    assert abs(m.rmse_eps_v - abs(v_off)) / (1e-9 * abs(v_off)) < 1
    assert m.coverage == pytest.approx(1.0) and m.grid_points == 301
    assert m.final_eps_v_simulated - m.final_eps_v_measured == pytest.approx(-v_off)
    assert m.peak_q_measured == pytest.approx(q_m.max())
    assert m.peak_q_simulated == pytest.approx(q_m.max() - q_off)
    assert m.eps_a_at_peak_measured == pytest.approx(0.2)


def test_grid_is_the_overlap_and_pooled_rmse():
    eps = np.linspace(0, 0.2, 201)
    meas = _measured(eps, 1e6 * eps, 0 * eps)
    short = _simulated(eps[:51], 1e6 * eps[:51] + 10e3, 0 * eps[:51], status="stopped")
    m1 = compare_curves(meas, short, n_grid=11)
    assert (m1.grid_start, m1.grid_end) == (0.0, pytest.approx(0.05))
    assert m1.coverage == pytest.approx(0.25)
    assert m1.rmse_q == pytest.approx(10e3, rel=1e-12) and m1.simulation_status == "stopped"
    m2 = compare_curves(meas, _simulated(eps, 1e6 * eps - 20e3, 0 * eps), n_grid=33)
    summary = overall([m1, m2])
    assert summary["rmse_q"] == pytest.approx(np.sqrt((11 * 10e3 ** 2 + 33 * 20e3 ** 2) / 44))
    assert summary["max_rmse_q"] == pytest.approx(20e3)
    assert summary["min_coverage"] == pytest.approx(0.25)


def test_matching_by_name_and_explicit():
    assert match_samples(["TMD2", "x"], ["TMD2", "TMD3"]) == [("TMD2", "TMD2")]
    assert match_samples(["a", "TMD2"], ["TMD2", "TMD3"], {"a": "TMD3"}) == [
        ("a", "TMD3"), ("TMD2", "TMD2")]
    with pytest.raises(InputError, match="no sample of the result matches"):
        match_samples(["dense"], ["TMD2"])
    with pytest.raises(InputError, match="no test 'TMD9x'"):
        match_samples(["dense"], ["TMD2"], {"dense": "TMD9x"})


def _invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def karlsruhe_run(tmp_path_factory):
    """--make-protocol for two tests, then gsh-lab run on it (set I)."""
    tmp = tmp_path_factory.mktemp("compare")
    protocol, result = tmp / "p.yaml", tmp / "r.h5"
    res = _invoke("compare", "--make-protocol", "karlsruhe_fine_sand_drained",
                  "--tests", "TMD4,TMD9", "-o", protocol)
    assert res.exit_code == 0, res.output
    res = _invoke("run", protocol, "-o", result, "-q")
    assert res.exit_code == 0, res.output
    return tmp, protocol, result


def test_make_protocol_carries_the_initial_states(karlsruhe_run):
    from gsh_lab.protocol.parse import load_protocol

    _, protocol, _ = karlsruhe_run
    prot = load_protocol(protocol)
    data = read_dataset("karlsruhe_fine_sand_drained")
    assert [s.name for s in prot.samples] == ["TMD4", "TMD9"]
    for s in prot.samples:
        t = data.test(s.name)
        assert s.density.kind == "void_ratio" and s.density.value == t.void_ratio0
        assert s.stress == pytest.approx((t.sigma_r0,) * 3, rel=1e-12)
    shear = prot.stages[0]
    assert shear.controls[0].kind == "stress" and shear.controls[2].kind == "strain_rate"
    assert shear.until[0].variable == "eps_a"
    assert shear.until[0].value == pytest.approx(data.test("TMD4").eps_a[-1], rel=1e-9)


def test_compare_writes_json_and_plot(karlsruhe_run):
    tmp, _, result = karlsruhe_run
    js, png = tmp / "m.json", tmp / "m.png"
    res = _invoke("compare", result, "karlsruhe_fine_sand_drained", "--json", js, "--plot", png)
    assert res.exit_code == 0, res.output
    assert "TMD4" in res.output and "overall" in res.output
    report = json.loads(js.read_text())
    assert [p["test"] for p in report["pairs"]] == ["TMD4", "TMD9"]
    assert png.stat().st_size > 10_000
    # the file's numbers are those of the library on the same inputs
    curves = curves_from_result(read_result(result))
    data = read_dataset("karlsruhe_fine_sand_drained")
    for entry in report["tests"]:
        m = compare_curves(data.test(entry["test_id"]), curves[entry["sample"]])
        assert entry["rmse_q"] == pytest.approx(m.rmse_q, rel=1e-12)
        assert entry["coverage"] == pytest.approx(1.0)
        assert entry["peak_q_measured"] == pytest.approx(data.test(entry["test_id"]).q.max())
    assert report["overall"]["tests"] == 2
    # existing outputs are not replaced silently
    res = _invoke("compare", result, "karlsruhe_fine_sand_drained", "--json", js)
    assert res.exit_code == 2 and "exists; pass --overwrite" in res.output


def test_compare_explicit_match_and_bad_inputs(karlsruhe_run, tmp_path):
    _, _, result = karlsruhe_run
    res = _invoke("compare", result, "karlsruhe_fine_sand_drained", "--match", "TMD4=TMD3", "-q",
                  "--json", tmp_path / "m.json")
    assert res.exit_code == 0, res.output
    report = json.loads((tmp_path / "m.json").read_text())
    assert {(p["sample"], p["test"]) for p in report["pairs"]} == {("TMD4", "TMD3"),
                                                                   ("TMD9", "TMD9")}
    res = _invoke("compare", result, "karlsruhe_fine_sand_drained", "--match", "TMD4")
    assert res.exit_code == 2 and "expected SAMPLE=TEST" in res.output
    not_h5 = tmp_path / "x.h5"
    not_h5.write_text("nope")
    res = _invoke("compare", not_h5, "karlsruhe_fine_sand_drained")
    assert res.exit_code == 2 and res.output.startswith(f"error: {not_h5}: not an HDF5 file")
    res = _invoke("compare", tmp_path / "none.h5", "karlsruhe_fine_sand_drained")
    assert res.exit_code == 2 and res.output.startswith(f"error: {tmp_path / 'none.h5'}: no such")
    res = _invoke("compare", result)
    assert res.exit_code == 2


def test_compare_one_run_of_a_sweep_file(mixed_sweep_files, tmp_path):
    """--run ID compares one run of a sweep file (either layout) as a result file's
    samples; a sweep file without --run is refused."""
    from gsh_lab.sweep import read_run

    data = read_dataset("karlsruhe_fine_sand_drained")
    for layout, path in mixed_sweep_files.items():
        js = tmp_path / f"{layout}.json"
        res = _invoke("compare", path, "karlsruhe_fine_sand_drained", "--run", "2",
                      "--match", "dense=TMD4", "--json", js)
        assert res.exit_code == 0, res.output
        assert res.output.startswith(f"{layout}.h5 (sweep run 0002) against ")
        report = json.loads(js.read_text())
        assert report["run"] == "0002" and report["pairs"] == [{"sample": "dense",
                                                                "test": "TMD4"}]
        curves = curves_from_result(read_run(path, 2).result())
        m = compare_curves(data.test("TMD4"), curves["dense"])
        assert report["tests"][0]["rmse_q"] == pytest.approx(m.rmse_q, rel=1e-12)
    res = _invoke("compare", mixed_sweep_files["packed"], "karlsruhe_fine_sand_drained")
    assert res.exit_code == 2 and "name the run with --run ID" in res.output
