"""gsh-lab envelope: output file, plot, exit codes, located errors, nothing half-written."""

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from gsh_lab.cli import cli

PROTOCOL = """\
name: env
material: {parameter_set: I}
solver: {method: LSODA}
samples:
  a:
    density: {density_ratio: 0.92}
    stress: {isotropic: 500 kPa}
  b:
    density: {density_ratio: 0.88}
    stress: {isotropic: 500 kPa}
stages:
  - name: shear
    control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
    until: [{variable: eps_a, rises_to: 1 %}]
"""


@pytest.fixture
def protocol(tmp_path):
    p = tmp_path / "env.yaml"
    p.write_text(PROTOCOL)
    return p


def _run(*args):
    return CliRunner().invoke(cli, ["envelope", *map(str, args)], catch_exceptions=False)


def test_envelope_writes_hdf5_and_plot(tmp_path, protocol):
    out, png = tmp_path / "e.h5", tmp_path / "e.png"
    res = _run(protocol, "--after", "shear", "--directions", 12, "--size", "1e-5", "-o", out,
               "--plot", png)
    assert res.exit_code == 0, res.output
    assert "after stage shear" in res.output and "fit residual" in res.output
    assert png.stat().st_size > 10_000
    with h5py.File(out) as f:
        assert f.attrs["format"] == "gsh-lab envelope" and f.attrs["level"] == "hypoplastic"
        assert set(f["envelopes"]) == {"a", "b"}
        e = f["envelopes/a"]
        assert e.attrs["after_stage"] == "shear" and e.attrs["space"] == "strain"
        assert e["response_axial"].shape == (12,) and e["response_axial"].attrs["units"] == "Pa"
        norm = np.hypot(e["probe_axial"][()], np.sqrt(2) * e["probe_radial"][()])
        assert np.allclose(norm, 1e-5)
        assert e.attrs["ellipse_semi_axes"][0] >= e.attrs["ellipse_semi_axes"][1] > 0


def test_stress_probes_of_one_sample(protocol):
    res = _run(protocol, "--space", "stress", "--size", "5 kPa", "--sample", "b",
               "--directions", 8)
    assert res.exit_code == 0, res.output
    assert "stress probes of size 5 kPa" in res.output  # (with its unit)
    assert "  b:" in res.output and "  a:" not in res.output


@pytest.mark.parametrize("args, message", [
    (["--after", "nope"], "command line: --after: no stage named 'nope'"),
    (["--sample", "c"], "command line: --sample: no sample named 'c'"),
    (["--directions", "3"], "command line: --directions: need at least 5 directions"),
    (["--size", "5 kPa"], "--size"),
    (["--space", "stress", "--rate", "5 kPa"], "--rate: expected a stress rate"),
])
def test_bad_options_exit_2_and_write_nothing(tmp_path, protocol, args, message):
    out = tmp_path / "e.h5"
    res = _run(protocol, *args, "-o", out)
    assert res.exit_code == 2, res.output
    assert message in res.output and len(res.output.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.glob(".e.h5*"))


def test_refuses_to_overwrite(tmp_path, protocol):
    out = tmp_path / "e.h5"
    out.write_text("precious")
    res = _run(protocol, "-o", out)
    assert res.exit_code == 2 and "exists; pass --overwrite" in res.output
    assert out.read_text() == "precious"


def test_unreachable_state_exits_1(tmp_path):
    p = tmp_path / "p.yaml"
    # set I at 100 kPa has no stable critical state: the shear stops (density at rho_lp)
    p.write_text(PROTOCOL.replace("500 kPa", "100 kPa").replace("rises_to: 1 %", "rises_to: 60 %"))
    out = tmp_path / "e.h5"
    res = _run(p, "--after", "shear", "--sample", "a", "-o", out)
    assert res.exit_code == 1, res.output
    assert "nothing written" in res.output and not out.exists()


@pytest.mark.parametrize("which, extra", [("file", ["--level", "dense_flow"]),
                                          ("dense_flow_rheology", [])])
def test_dense_flow_level_is_refused_with_one_line(tmp_path, protocol, which, extra):
    # forced on the command line, or chosen by the level rule (the shipped rheology scene):
    # the probes would miss the viscous stress; refused before anything runs
    out = tmp_path / "e.h5"
    res = _run(protocol if which == "file" else which, *extra, "-o", out)
    assert res.exit_code == 2, res.output
    where = "command line: --level" if which == "file" else "dense_flow_rheology.yaml: model.level"
    assert res.output.startswith(f"error: {where}: response envelopes are not available on the "
                                 "dense-flow level"), res.output
    if which != "file":  # the user did not pass --level: say that the level rule chose it
        assert "the level rule chose dense flow (the kinetic pressure" in res.output
    assert len(res.output.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.glob(".e.h5*"))
