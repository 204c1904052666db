"""gsh-lab plot: every kind draws, arbitrary --x/--y, breakdowns marked, auto kind, bad input."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from conftest import drained_stage, protocol_text, run_text, sample
from gsh_lab.cli import cli
from gsh_lab.result import plot as rplot
from gsh_lab.result.hdf5 import read_result, write_result

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# one sample breaks down (set I, dense, 100 kPa: yield surface near 1.3 %; its second stage is
# then skipped), the other completes both stages
TWO_STAGES = drained_stage(eps="2 %", points=21) + drained_stage(eps="4 %", points=21).replace(
    "name: shear", "name: more")


@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    text = protocol_text(sample("dense", x0=0.95, stress="100 kPa")
                         + sample("loose", e0=0.95, stress="500 kPa"), TWO_STAGES,
                         solver="rtol: 1e-4")
    result = run_text(text)
    statuses = {s.plan.spec.name: [st.status for st in s.stages] for s in result.samples}
    assert statuses == {"dense": ["stopped", "skipped"], "loose": ["completed", "completed"]}
    path = tmp_path_factory.mktemp("plot") / "r.h5"
    write_result(path, result, command=["test"])
    return path


def _plot(*args):
    return CliRunner().invoke(cli, ["plot", *map(str, args)], catch_exceptions=False)


def _one_line_error(res, expected):
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and expected in lines[0], res.output


@pytest.mark.parametrize("kind", ["auto", "triaxial", "stress-path", "cyclic", "creep", "time"])
def test_every_kind_writes_a_png(result_file, tmp_path, kind):
    out = tmp_path / f"{kind}.png"
    res = _plot(result_file, "-o", out, "--kind", kind)
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == PNG_MAGIC and out.stat().st_size > 20_000


def test_default_output_name_and_overwrite_rule(result_file, tmp_path):
    h5 = tmp_path / "copy.h5"
    h5.write_bytes(result_file.read_bytes())
    res = _plot(h5)
    assert res.exit_code == 0, res.output
    png = tmp_path / "copy.png"
    assert png.read_bytes()[:8] == PNG_MAGIC
    png.write_text("precious")
    _one_line_error(_plot(h5), "exists; pass --overwrite")
    assert png.read_text() == "precious"
    assert _plot(h5, "--overwrite").exit_code == 0
    assert png.read_bytes()[:8] == PNG_MAGIC


def test_x_y_any_dataset_and_derived(result_file, tmp_path):
    for x, y, extra in [("eps_a", "convexity_margin", []), (None, "q", ["--logx"]),
                        ("p", "phi_mob", []), ("eps_s", "u_s_signed", [])]:
        out = tmp_path / f"{y}.png"
        args = [result_file, "-o", out, "--y", y, *extra] + (["--x", x] if x else [])
        res = _plot(*args)
        assert res.exit_code == 0, res.output
        assert out.read_bytes()[:8] == PNG_MAGIC


@pytest.mark.parametrize("args, expected", [
    (["--y", "qq"], "command line: --y: unknown variable 'qq'; valid: "),
    (["--x", "eps_aa", "--y", "q"], "command line: --x: unknown variable 'eps_aa'"),
    (["--x", "eps_a"], "--x needs --y"),
    (["-o", "out.txt"], "needs a .png, .pdf or .svg file name"),
    (["--kind", "shear", "-o", "out.png"], "--kind: --kind shear needs a simple-shear result"),
])
def test_bad_options_one_line_exit_2_nothing_written(result_file, tmp_path, args, expected):
    args = [str(tmp_path / a) if a in ("out.txt", "out.png") else a for a in args]
    _one_line_error(_plot(result_file, *args), expected)
    assert list(tmp_path.iterdir()) == []
    assert not result_file.with_suffix(".png").exists()


def test_missing_and_foreign_files(tmp_path):
    _one_line_error(_plot(tmp_path / "nope.h5"), f"{tmp_path / 'nope.h5'}: no such file")
    bad = tmp_path / "bad.h5"
    bad.write_text("not hdf5")
    _one_line_error(_plot(bad), "not an HDF5 file")
    import h5py

    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = [1.0]
    _one_line_error(_plot(other), "not a readable gsh-lab result file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.h5", "other.h5"]


def test_breakdown_marked_at_its_last_point_with_reason(result_file):
    plt = rplot._pyplot()
    runs = read_result(result_file)
    canvas = rplot._Canvas(runs)
    fig, ax = plt.subplots()
    canvas.draw(ax, "eps_a", "q", legend=True)
    dense = rplot.ran_stages(runs["dense"])
    assert [s[1]["status"] for s in dense] == ["stopped"]  # the skipped stage has no data
    crosses = [ln for ln in ax.lines if ln.get_marker() == "x"]
    assert len(crosses) == 1
    assert crosses[0].get_xdata()[0] == pytest.approx(100 * dense[0][2]["eps_a"][-1])
    assert crosses[0].get_ydata()[0] == pytest.approx(dense[0][2]["q"][-1] / 1e3)
    assert "stopped (yield_surface)" in crosses[0].get_label()
    assert len(canvas.notes) == 1 and "yield (convexity) surface" in canvas.notes[0]
    plt.close(fig)


def test_friction_angle_against_the_paper_formula(result_file):
    # sin phi_m = q/(2 sigma_r + q), the paper's triaxial figure; and the q/p axis mapping
    st = rplot.ran_stages(read_result(result_file)["loose"])[1]
    d = st[2]
    phi = rplot.values(st, "phi_mob")
    ref = np.degrees(np.arcsin(d["q"] / (2 * d["sigma_r"] + d["q"])))
    assert np.allclose(phi, ref, rtol=1e-10, atol=1e-10)
    eta = d["q"] / d["p"]
    assert np.allclose(np.sin(np.radians(phi)), 3 * eta / (6 + eta), rtol=1e-12)


def test_signed_shear_strain_is_the_deviator_norm(result_file):
    st = rplot.ran_stages(read_result(result_file)["loose"])[0]
    strain = st[2]["strain"]
    dev = strain - np.einsum("nii->n", strain)[:, None, None] / 3 * np.eye(3)
    norm = np.sqrt(np.einsum("nij,nij->n", dev, dev))
    assert np.allclose(np.abs(rplot.values(st, "eps_s")), norm, rtol=1e-12, atol=1e-15)
    assert np.all(rplot.values(st, "eps_s")[1:] > 0)  # compression: eps_a > eps_r


def _stage(controls, t_a=0.0):
    return ("00_x", {"controls": json.dumps(controls), "T_a": t_a}, {})


RATE = {"kind": "strain_rate", "value": 1e-4}
BACK = {"kind": "strain_rate", "value": -1e-4}
HOLD = {"kind": "stress", "value": None}
VOL = {"kind": "volume", "value": None}


@pytest.mark.parametrize("stages, kind", [
    ([_stage({"x": HOLD, "y": HOLD, "z": RATE})], "triaxial"),
    ([_stage({"x": VOL, "y": VOL, "z": RATE}), _stage({"x": VOL, "y": VOL, "z": BACK})], "cyclic"),
    ([_stage({"x": HOLD, "y": HOLD, "z": RATE}), _stage({"x": HOLD, "y": HOLD, "z": HOLD})],
     "creep"),
    ([_stage({"x": HOLD, "y": HOLD, "z": HOLD}, t_a=1e-4)], "time"),
    ([_stage({"x": VOL, "y": VOL, "z": RATE}, t_a=1e-4)], "time"),
])
def test_auto_kind_follows_the_controls(stages, kind):
    assert rplot.auto_kind({"s": stages})[0] == kind


def test_plot_triaxial_still_draws(result_file, tmp_path):
    out = rplot.plot_triaxial(result_file, tmp_path / "t.png", title="t")
    assert out.read_bytes()[:8] == PNG_MAGIC


SIMPLE_SHEAR = """
- name: shear
  control:
    simple_shear: {rate: 1e-3 /s, normal_stress: hold}
  until:
    - {variable: gamma_xy, rises_to: 2 %}
  output: {points: 21}
"""


def test_run_plot_of_simple_shear_draws_shear_panels(tmp_path):
    # gsh-lab run --plot (kind auto) on a simple-shear result: tau, tau/sigma_n, eps_v, ...
    # against gamma_xy, not the triaxial panels
    proto = tmp_path / "ss.yaml"
    proto.write_text(protocol_text(
        "s:\n  density: {density_ratio: 0.9}\n  stress: {xx: 300 kPa, yy: 500 kPa, zz: 300 kPa}",
        SIMPLE_SHEAR, solver="rtol: 1e-4"))
    out, png = tmp_path / "ss.h5", tmp_path / "ss.png"
    res = CliRunner().invoke(cli, ["run", str(proto), "-o", str(out), "--plot", str(png)],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 20_000
    runs = read_result(out)
    assert rplot.auto_kind(runs) == ("shear", "simple shear (the result has gamma_xy)")
    (_, _), panels = rplot._panels("shear", runs)
    assert {x for x, _, _ in panels} == {"gamma_xy"}
    assert [y for _, y, _ in panels][:3] == ["sigma_xy", "tau_over_sigma_n", "eps_v"]
    assert {y for _, y, _ in panels} <= set(rplot.variables_in(runs))


def test_shear_kind_refuses_a_result_without_gamma_xy(result_file):
    runs = read_result(result_file)
    assert rplot.auto_kind(runs)[0] != "shear"
    with pytest.raises(ValueError, match="needs a simple-shear result"):
        rplot._panels("shear", runs)


# --- one run of a sweep file (--run) ----------------------------------------------------------

@pytest.mark.parametrize("layout", ["per-run", "packed"])
def test_a_sweep_run_plots_by_id_or_index(mixed_sweep_files, tmp_path, layout):
    from gsh_lab.cli.plot import read_result_file
    from gsh_lab.sweep import read_run

    sweep = tmp_path / "s.h5"
    sweep.write_bytes(mixed_sweep_files[layout].read_bytes())
    for run in ("2", "0002"):
        runs, info = read_result_file(sweep, run)
        assert info["run_id"] == "0002" and info["protocol_name"] == "drained_triaxial"
        assert info["set_name"] == "I" and info["level"] == "hypoplastic"
        expected = read_run(sweep, 2).result()
        ((name, _, data),) = runs["dense"]
        ((name_b, _, data_b),) = expected["dense"]
        assert name == name_b and data.keys() == data_b.keys()
        assert all(np.array_equal(data[k], data_b[k]) for k in data)
    res = _plot(sweep, "--run", "2")
    assert res.exit_code == 0, res.output
    png = tmp_path / "s_run0002.png"
    assert png.read_bytes()[:8] == PNG_MAGIC
    # the run that broke down draws too, its stage marked as for a result file
    res = _plot(sweep, "--run", "0001", "-o", tmp_path / "b.png")
    assert res.exit_code == 0 and (tmp_path / "b.png").read_bytes()[:8] == PNG_MAGIC


@pytest.mark.parametrize("args, expected", [
    ((), "s.h5: a sweep file of 3 runs: name the run with --run ID"),
    (("--run", "7"), "s.h5: --run: no run '7' in the sweep: its runs are 0000 to 0002"),
    (("--run", "x1"), "no run 'x1' in the sweep"),
    (("--run", "0"), "s.h5: --run: run 0000 has no result (invalid: "),
])
def test_a_sweep_file_needs_a_run_that_has_a_result(mixed_sweep_files, tmp_path, args,
                                                    expected):
    sweep = tmp_path / "s.h5"
    sweep.write_bytes(mixed_sweep_files["packed"].read_bytes())
    res = _plot(sweep, *args)
    _one_line_error(res, expected)
    if args == ("--run", "0"):
        assert "outside the elastic window" in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.h5"]


def test_run_option_refused_for_a_result_file(result_file, tmp_path):
    _one_line_error(_plot(result_file, "--run", "1", "-o", tmp_path / "o.png"),
                    "--run: only a sweep file (gsh-lab sweep) has runs to choose from; "
                    "this is not one")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("run", [".", "/", "runs", "0001/runs"])
def test_a_run_id_is_not_a_path_in_the_per_run_layout(mixed_sweep_files, tmp_path, run):
    sweep = tmp_path / "s.h5"
    sweep.write_bytes(mixed_sweep_files["per-run"].read_bytes())
    _one_line_error(_plot(sweep, "--run", run), f"s.h5: --run: no run {run!r} in the sweep")
