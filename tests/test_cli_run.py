"""gsh-lab run: outputs, exit codes, refusal to overwrite, bad input writes nothing."""

import h5py
import pytest
from click.testing import CliRunner

from gsh_lab.cli import cli
from gsh_lab.resources import shipped_files

SHIPPED = shipped_files("protocols")["drained_triaxial"].read_text()


def _write(tmp_path, text, name="p.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _run(*args):
    return CliRunner().invoke(cli, ["run", *map(str, args)], catch_exceptions=False)


def test_run_shipped_protocol_writes_hdf5_and_plot(tmp_path):
    out, png = tmp_path / "out.h5", tmp_path / "out.png"
    res = _run("drained_triaxial", "-o", out, "--plot", png)
    assert res.exit_code == 0, res.output
    assert out.exists() and png.stat().st_size > 10_000
    with h5py.File(out) as f:
        assert set(f["runs"]) == {"dense", "loose"}
        assert f["runs/dense/stages/00_shear"].attrs["status"] == "completed"


def test_refuses_to_overwrite_without_flag(tmp_path):
    out = tmp_path / "out.h5"
    out.write_text("precious")
    res = _run("drained_triaxial", "-o", out)
    assert res.exit_code == 2
    assert "exists; pass --overwrite" in res.output
    assert out.read_text() == "precious"
    res = _run("drained_triaxial", "-o", out, "--overwrite", "-q")
    assert res.exit_code == 0, res.output
    assert h5py.is_hdf5(out)


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ("    stress: {isotropic: 500 kPa}\n    preparation: consolidated\n  loose",
         "    stress: {isotropic: 500 kPa}\n    preparation: consolidated\n    colour: red\n  loose",
         "p.yaml: samples.dense.colour: unknown key 'colour'"),
        ("radial: {stress: hold}", "radial: {stress: 500 kpa}",
         "p.yaml: stages[0].control.radial.stress: unknown unit 'kpa'"),
        ("stress: {isotropic: 500 kPa}", "stress: {isotropic: -500 kPa}",
         "p.yaml: samples.dense.stress.isotropic: stress must be positive"),
        ("density: {void_ratio: 0.765}", "density: {void_ratio: 1.2}",
         "p.yaml: samples.dense.density.void_ratio: initial density rho/rho_cp = 0.762"),
        ("parameter_set: I", "parameter_set: IV",
         "p.yaml: material.parameter_set: unknown parameter set 'IV'; valid: I, II, III"),
    ],
)
def test_bad_input_exit_2_one_line_nothing_written(tmp_path, old, new, expected):
    assert old in SHIPPED
    p = _write(tmp_path, SHIPPED.replace(old, new, 1))
    out = tmp_path / "out.h5"
    res = _run(p, "-o", out)
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: " + expected), res.output
    assert list(tmp_path.iterdir()) == [p]  # no output, no temporary file


def test_bad_set_option(tmp_path):
    res = _run("drained_triaxial", "-o", tmp_path / "o.h5", "--set", "B0=1.5gpa")
    assert res.exit_code == 2
    assert "error: command line: B0: unknown unit 'gpa'" in res.output
    res = _run("drained_triaxial", "-o", tmp_path / "o.h5", "--set", "B0")
    assert res.exit_code == 2 and "expected KEY=VALUE" in res.output


def test_set_option_changes_the_result(tmp_path):
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    assert _run("drained_triaxial", "-o", a, "-q").exit_code == 0
    assert _run("drained_triaxial", "-o", b, "-q", "--set", "B0=1.5GPa").exit_code == 0
    with h5py.File(a) as fa, h5py.File(b) as fb:
        assert fb["parameters"].attrs["B0"] == 1.5e9
        qa = fa["runs/dense/stages/00_shear/q"][-1]
        qb = fb["runs/dense/stages/00_shear/q"][-1]
        assert qa != pytest.approx(qb, rel=1e-3)


def test_breakdown_exit_1_results_kept_and_marked(tmp_path):
    p = _write(tmp_path, SHIPPED.replace("500 kPa", "100 kPa"))
    out = tmp_path / "out.h5"
    res = _run(p, "-o", out)
    assert res.exit_code == 1
    assert "warning:" in res.output and "yield (convexity) surface breached" in res.output
    with h5py.File(out) as f:
        assert f.attrs["status"] == "breakdown"
        st = f["runs/dense/stages/00_shear"]
        assert st.attrs["status"] == "stopped" and st.attrs["event"] == "yield_surface"
        assert len(st["q"]) > 10


def test_python_dash_m_works(tmp_path):
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "-m", "gsh_lab", "--version"], capture_output=True,
                         text=True, check=True)
    assert "gsh-lab" in res.stdout


def test_run_warns_of_an_until_condition_met_at_the_stage_start(tmp_path):
    """A one-word slip (falls_to on a compression stage): the stage completes at once with
    no data; run says so on stderr (the exit code stays 0: a condition already met is a
    legitimate end, e.g. an unload to a q the sample is already below)."""
    text = SHIPPED.replace("rises_to: 25 %", "falls_to: 25 %")
    assert text != SHIPPED
    res = _run(_write(tmp_path, text), "-o", tmp_path / "o.h5")
    assert res.exit_code == 0, res.output
    assert "dense / shear: its until condition held at the stage start" in res.stderr
    assert "check rises_to / falls_to" in res.stderr
    res = _run("drained_triaxial", "-o", tmp_path / "ok.h5")
    assert "until condition held at the stage start" not in res.stderr


def test_run_prints_the_predictions_validate_prints(tmp_path):
    """A hold after which T_g has decayed: run warns as validate does (stage and fix)."""
    text = SHIPPED.replace("stages:", """stages:
  - name: hold
    control: {axial: {stress: hold}, radial: {stress: hold}}
    duration: 1 s""", 1)
    res = CliRunner().invoke(cli, ["validate", str(_write(tmp_path, text))])
    said = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: ")]
    assert said and "stages[0] (hold) starts with T_g = 0 and has no T_a" in said[0]
    res = _run(_write(tmp_path, text), "-o", tmp_path / "o.h5")
    assert all(ln in res.stderr for ln in said)
