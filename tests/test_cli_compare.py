"""gsh-lab compare: metrics on curves with a known misfit, matching, the command's files."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from gsh_lab.cli import cli
from gsh_lab.errors import InputError
from gsh_lab.experiments.data import LabTest, read_dataset
from gsh_lab.experiments.metrics import (
    Objective,
    SimulatedCurve,
    StateTolerance,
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
    m = compare_curves(_measured(eps_m, q_m, v_m), sim, Objective(grid_points=301))
    assert abs(m.rmse_q - q_off) / (1e-9 * q_off) < 1
    assert abs(m.rmse_eps_v - abs(v_off)) / (1e-9 * abs(v_off)) < 1
    assert m.coverage == pytest.approx(1.0) and m.grid_points == 301
    assert m.final_eps_v_simulated - m.final_eps_v_measured == pytest.approx(-v_off)
    assert m.rmse_q_reached == pytest.approx(m.rmse_q, rel=1e-12) and m.stop_reason == ""
    assert m.peak_q_measured == pytest.approx(q_m.max())
    assert m.peak_q_simulated == pytest.approx(q_m.max() - q_off)
    assert m.eps_a_at_peak_measured == pytest.approx(0.2)


def test_whole_measured_range_and_pooled_rmse():
    """A run that stops at a quarter of the measured range: the grid still spans the whole
    measured range, the missing part is held and penalised (the rule), and the RMSE over
    the reached part alone is the former overlap measure."""
    eps = np.linspace(0, 0.2, 201)
    meas = _measured(eps, 1e6 * eps, 0 * eps)
    short = _simulated(eps[:51], 1e6 * eps[:51] + 10e3, 0 * eps[:51], status="stopped")
    m1 = compare_curves(meas, short, Objective(grid_points=11))
    assert (m1.grid_start, m1.grid_end) == (0.0, pytest.approx(0.2))
    assert m1.coverage == pytest.approx(0.25)
    assert m1.stop_eps_a == pytest.approx(0.05) and m1.simulation_status == "stopped"
    assert m1.rmse_q_reached == pytest.approx(10e3, rel=1e-12)
    # grid 0, 0.02, ..., 0.2: beyond 0.05 the held q = 60 kPa misses 1e6 eps by the rest
    g = np.linspace(0, 0.2, 11)
    held = np.where(g <= 0.05, 10e3, 1e6 * 0.05 + 10e3 - 1e6 * g)
    expected = np.sqrt(np.mean(held ** 2) + (100e3) ** 2 * 0.75)
    assert m1.rmse_q == pytest.approx(expected, rel=1e-12)
    # eps_v: measured and simulated 0 throughout: only the penalty, 1 % on 75 % of the range
    assert m1.rmse_eps_v == pytest.approx(0.01 * np.sqrt(0.75), rel=1e-12)
    m2 = compare_curves(meas, _simulated(eps, 1e6 * eps - 20e3, 0 * eps), Objective(33))
    assert m2.coverage == 1.0 and m2.rmse_q == pytest.approx(20e3) and m2.stop_reason == ""
    summary = overall([m1, m2])
    assert summary["rmse_q"] == pytest.approx(np.sqrt((11 * m1.rmse_q ** 2 + 33 * 20e3 ** 2)
                                                      / 44))
    assert summary["max_rmse_q"] == pytest.approx(m1.rmse_q)
    assert summary["min_coverage"] == pytest.approx(0.25) and summary["stopped_early"] == 1


def _state_curve(name, sigma_r0, e0):
    eps = np.linspace(0, 0.2, 21)
    c = _simulated(eps, 1e6 * eps, 0 * eps, name=name)
    c.sigma_r0, c.void_ratio0 = sigma_r0, e0
    return c


def test_matching_by_state_and_explicit():
    tests = [LabTest(tid, s, e, np.linspace(0, 0.2, 5), np.zeros(5), np.zeros(5),
                     np.full(5, s)) for tid, s, e in (("TMD2", 100.2e3, 0.9753),
                                                      ("TMD3", 201e3, 0.9751),
                                                      ("TMD24", 300.8e3, 0.697))]
    curves = {"a": _state_curve("a", 100e3, 0.97), "TMD3": _state_curve("TMD3", 201e3, 0.9751),
              "far": _state_curve("far", 500e3, 0.765)}
    pairs, unmatched = match_samples(curves, tests)
    assert [(p.sample, p.test_id, p.how) for p in pairs] == [("a", "TMD2", "state"),
                                                             ("TMD3", "TMD3", "state")]
    assert list(unmatched) == ["far"] and "nearest test TMD24" in unmatched["far"]
    # an explicit pair whose states differ is refused, naming both states
    with pytest.raises(InputError) as info:
        match_samples(curves, tests, {"far": "TMD24"})
    msg = str(info.value)
    assert "--match far=TMD24: the initial states differ" in msg
    assert "sigma_r0 500 kPa, e0 0.765" in msg and "sigma_r0 300.8 kPa, e0 0.697" in msg
    # forced: compared, marked
    pairs, _ = match_samples(curves, tests, {"far": "TMD24"}, force=True)
    assert pairs[0].states_differ and pairs[0].how == "explicit"
    # a narrower tolerance on e0 leaves 'a' (e0 off by 0.0053) without a test
    _, unmatched = match_samples(curves, tests, tol=StateTolerance(0.03, 0.005))
    assert "a" in unmatched
    with pytest.raises(InputError, match="no sample's initial state agrees"):
        match_samples({"far": curves["far"]}, tests)
    with pytest.raises(InputError, match="no test 'TMD9x'"):
        match_samples(curves, tests, {"far": "TMD9x"})


def test_model_limits_named():
    """A measured peak ratio above sqrt(3A/B), and a run stopping at the yield surface
    before the measured peak, are stated."""
    eps = np.linspace(0, 0.2, 201)
    q = 200e3 * (1 - np.exp(-eps / 0.01)) + 150e3 * np.exp(-((eps - 0.06) / 0.03) ** 2)
    meas = _measured(eps, q, 0 * eps)
    assert meas.stress_ratio.max() > np.sqrt(3 * 3 / 5)
    sim = _simulated(eps[:11], q[:11], 0 * eps[:11], status="stopped")
    sim.event = "yield_surface"
    m = compare_curves(meas, sim, B_over_A=5 / 3)
    assert m.peak_above_cap and m.yield_before_peak
    assert m.yield_cap_ratio == pytest.approx(np.sqrt(3 * 3 / 5), rel=1e-12)
    assert any("above the yield cap sqrt(3A/B) = 1.342" in n for n in m.limits)
    assert any("before the measured peak" in n for n in m.limits)
    m = compare_curves(meas, sim, B_over_A=0.5)  # cap 2.45: the peak is within reach
    assert not m.peak_above_cap and m.yield_before_peak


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


def test_compare_figure_draws_the_sets_critical_state_line(karlsruhe_run):
    """The compare figure's q-p panel carries the critical-state line of the run's own
    parameter set (as every q-p plot of the package), over the data's range of p."""
    from gsh_lab.cli.plot import read_result_file
    from gsh_lab.experiments.metrics import comparison_figure
    from gsh_lab.material.critical import admissible_density_range, critical_state
    from gsh_lab.result.plot import parameter_set_of

    _, _, result = karlsruhe_run
    run, info = read_result_file(result, None)
    params = parameter_set_of(info)
    assert params is not None and params.name == "I"
    curves = curves_from_result(run)
    data = read_dataset("karlsruhe_fine_sand_drained")
    pairs = [(data.test(t), curves[t]) for t in ("TMD4", "TMD9")]

    def csl(fig):
        ax_p = fig.axes[3]
        return [ln for ln in ax_p.get_lines() if ln.get_label().startswith("critical state")]

    import matplotlib.pyplot as plt

    fig = comparison_figure(pairs, params=params)
    lines = csl(fig)
    assert len(lines) == 1 and "set I" in lines[0].get_label()
    P, q = (np.asarray(a) for a in lines[0].get_data())
    lo, hi = admissible_density_range(params)
    cs = critical_state(params, 0.5 * (lo + hi))  # a point of the line: a critical state
    order = np.argsort(P)
    assert np.interp(cs.P_c / 1e3, P[order], q[order]) == pytest.approx(cs.q_c / 1e3, rel=1e-3)
    lo, hi = fig.axes[3].get_xlim()
    p_data = np.concatenate([data.test(t).p for t in ("TMD4", "TMD9")]) / 1e3
    assert lo <= p_data.min() and hi >= p_data.max()  # the data still shown whole
    plt.close(fig)
    fig = comparison_figure(pairs)  # no set given: no line
    assert csl(fig) == []
    plt.close(fig)


def test_compare_explicit_match_and_bad_inputs(karlsruhe_run, tmp_path):
    """A --match whose initial states differ is refused (exit 2, one line naming both
    states, nothing written); with --force it is compared and says 'states differ'."""
    _, _, result = karlsruhe_run
    js = tmp_path / "m.json"
    res = _invoke("compare", result, "karlsruhe_fine_sand_drained", "--match", "TMD4=TMD3",
                  "--json", js)
    assert res.exit_code == 2 and not js.exists()
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "--match TMD4=TMD3: the initial states differ" in lines[0]
    assert "sample 'TMD4' sigma_r0 300 kPa, e0 0.97" in lines[0]
    assert "test TMD3 sigma_r0 201 kPa, e0 0.9751" in lines[0]
    res = _invoke("compare", result, "karlsruhe_fine_sand_drained", "--match", "TMD4=TMD3",
                  "--force", "--json", js)
    assert res.exit_code == 0, res.output
    assert "STATES DIFFER" in res.output
    report = json.loads(js.read_text())
    assert report["states_differ"] is True
    pairs = {(p["sample"], p["test"]): p["states_differ"] for p in report["pairs"]}
    assert pairs == {("TMD4", "TMD3"): True, ("TMD9", "TMD9"): False}
    # a wide enough tolerance makes the same pair agree
    res = _invoke("compare", result, "karlsruhe_fine_sand_drained", "--match", "TMD4=TMD3",
                  "--sigma-r0-tol", "60 %", "--e0-tol", "0.01", "-q")
    assert res.exit_code == 0, res.output
    res = _invoke("compare", result, "karlsruhe_fine_sand_drained", "--e0-tol", "-1")
    assert res.exit_code == 2 and "--e0-tol: must be positive" in res.output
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
        assert res.exit_code == 2 and "sample 'dense' sigma_r0 500 kPa, e0 0.8" in res.output
        res = _invoke("compare", path, "karlsruhe_fine_sand_drained", "--run", "2",
                      "--match", "dense=TMD4", "--force", "--json", js)
        assert res.exit_code == 0, res.output
        assert res.output.startswith(f"{layout}.h5 (sweep run 0002) against ")
        report = json.loads(js.read_text())
        assert report["run"] == "0002"
        assert [(p["sample"], p["test"], p["states_differ"]) for p in report["pairs"]] == [
            ("dense", "TMD4", True)]
        curves = curves_from_result(read_run(path, 2).result())
        m = compare_curves(data.test("TMD4"), curves["dense"])
        assert report["tests"][0]["rmse_q"] == pytest.approx(m.rmse_q, rel=1e-12)
    res = _invoke("compare", mixed_sweep_files["packed"], "karlsruhe_fine_sand_drained")
    assert res.exit_code == 2 and "name the run with --run ID" in res.output


def test_readme_compare_example(tmp_path, monkeypatch):
    """README's former example (a 500 kPa, e0 0.765 run against TMD24 at 300.8 kPa, e0 0.697)
    is refused; the README's compare lines, run as written, pass."""
    import shlex
    from pathlib import Path

    monkeypatch.chdir(tmp_path)
    assert _invoke("run", "drained_triaxial", "-o", "out.h5", "-q").exit_code == 0
    res = _invoke("compare", "out.h5", "karlsruhe_fine_sand_drained", "--match", "dense=TMD24")
    assert res.exit_code == 2
    assert "sample 'dense' sigma_r0 500 kPa, e0 0.765; test TMD24 sigma_r0 300.8 kPa" in \
        res.output
    # without --match no sample pairs by state: the one line says how to fix it
    res = _invoke("compare", "out.h5", "karlsruhe_fine_sand_drained")
    assert res.exit_code == 2 and "--make-protocol" in res.output.splitlines()[0]
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    lines = [ln for ln in readme.splitlines() if "tmd9" in ln]
    assert lines and not any("--match dense=TMD24" in ln for ln in readme.splitlines())
    for line in lines:
        for cmd in line.split("#", 1)[0].split("&&"):
            argv = shlex.split(cmd)
            assert argv[0] == "gsh-lab"
            res = _invoke(*argv[1:])
            assert res.exit_code == 0, (cmd, res.output)
    assert "TMD9" in res.output and "1 sample(s) matched" in res.output
    assert Path("cmp.png").stat().st_size > 10_000


def test_match_by_relative_density(karlsruhe_run, tmp_path):
    """--density-from relative_density matches by D_r0 (the result's set's e_min/e_max
    against the file's); set I carries this sand's index void ratios, so the generated
    protocol's samples match."""
    _, _, result = karlsruhe_run
    js = tmp_path / "m.json"
    res = _invoke("compare", result, "karlsruhe_fine_sand_drained", "--density-from",
                  "relative_density", "--json", js, "-q")
    assert res.exit_code == 0, res.output
    report = json.loads(js.read_text())
    assert report["state_tolerance"]["by"] == "relative_density"
    assert report["state_tolerance"]["relative_density0_abs"] == pytest.approx(0.01 / 0.377)
    assert [p["test"] for p in report["pairs"]] == ["TMD4", "TMD9"]
    assert "D_r0" in report["pairs"][0]["sample_state"]
