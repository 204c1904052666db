"""The result file: layout, provenance for reproducibility, atomic writing."""

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from gsh_lab import __version__
from gsh_lab.lab import run_scene
from gsh_lab.protocol.parse import load_protocol
from gsh_lab.result.hdf5 import read_result, write_result
from gsh_lab.result.layout import LAYOUT
from gsh_lab.scene.build import build_scene

REQUIRED_1D = ["time", "void_ratio", "density_ratio", "T_g", "p", "q", "eps_a", "eps_v", "eps_q"]
REQUIRED_3x3 = ["strain", "stress", "elastic_strain"]


@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("h5") / "r.h5"
    result = run_scene(build_scene(load_protocol("drained_triaxial")))
    write_result(path, result, command=["gsh-lab", "run", "drained_triaxial"])
    return path


def test_layout_datasets(result_file):
    with h5py.File(result_file) as f:
        st = f["runs/dense/stages/00_shear"]
        n = st["time"].shape[0]
        assert n == 251
        for k in REQUIRED_1D:
            assert st[k].shape == (n,), k
            assert "units" in st[k].attrs
        for k in REQUIRED_3x3:
            assert st[k].shape == (n, 3, 3), k
        # compression-positive, principal axes: the tensors hold the scalars on the diagonal
        assert np.allclose(st["stress"][:, 0, 0], 5e5, rtol=1e-5)
        assert np.allclose(st["strain"][:, 2, 2], st["eps_a"][()])
        assert st["eps_a"][-1] == pytest.approx(0.25)
        assert np.allclose(st["q"][()], st["stress"][:, 2, 2] - st["stress"][:, 0, 0])
        assert np.allclose(st["eps_v"][()], np.trace(st["strain"][()], axis1=1, axis2=2))
        assert np.allclose(st["elastic_strain"][:, 0, 1], 0.0)


def test_provenance_attributes(result_file):
    with h5py.File(result_file) as f:
        a = f.attrs
        assert a["gsh_lab_version"] == __version__
        assert "stages:" in a["protocol_text"] and a["protocol_file"] == "drained_triaxial.yaml"
        assert a["status"] == "ok"
        p = f["parameters"].attrs
        assert p["B0"] == 2e9 and p["B_over_A"] == pytest.approx(5 / 3)
        assert json.loads(p["provenance"])["rho_cp_over_rho_g"]["origin"] == "project choice"
        assert json.loads(p["units"])["B0"] == "Pa"
        assert f["model"].attrs["level"] == "hypoplastic"
        assert json.loads(f["model"].attrs["options"]) == {"alpha1_stress_term": False}
        s = f["solver"].attrs
        assert s["method"] == "odeint" and s["rtol"] == 1e-6 and s["atol"] == pytest.approx(1e-9)
        assert s["integrator_rtol"] == pytest.approx(1e-7)
        st = f["runs/loose/stages/00_shear"].attrs
        for key in ("status", "message", "nfev", "njev", "wall_time", "constraint_residual",
                    "n_steps"):
            assert key in st, key
        assert st["nfev"] > 0 and st["constraint_residual"] < 1e-5


def test_read_back(result_file):
    runs = read_result(result_file)
    assert list(runs) == ["dense", "loose"]
    name, attrs, data = runs["dense"][0]
    assert name == "00_shear" and attrs["status"] == "completed" and "q" in data


def test_interrupted_write_leaves_nothing(tmp_path, monkeypatch):
    result = run_scene(build_scene(load_protocol("drained_triaxial")))
    import gsh_lab.result.hdf5 as mod

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(mod, "_stage_attrs", boom)
    with pytest.raises(KeyboardInterrupt):
        write_result(tmp_path / "x.h5", result)
    assert list(tmp_path.iterdir()) == []


def test_layout_text_is_the_documented_one():
    doc = (Path(__file__).resolve().parent.parent / "docs" / "hdf5-layout.md").read_text()
    assert LAYOUT.strip() in doc


@pytest.mark.parametrize("name, fast", [("drained_triaxial", True), ("creep", False)])
def test_principal_axes_tensors_have_positive_zero_off_diagonals(name, fast):
    """In fixed principal axes (the axisymmetric fast path and the general element) the
    four tensors are diagonal with +0.0 off the diagonal, bit for bit (no -0.0 from a
    sign change): a sweep's packed file then stores their diagonals only."""
    result = run_scene(build_scene(load_protocol(name)))
    stage = result.samples[0].stages[0]
    assert ("jacobian_exact" not in stage.stats) == fast  # only the general path has it
    for key in ("strain", "stress", "elastic_strain", "strain_rate"):
        t = stage.data[key]
        assert t.ndim == 3 and t.shape[1:] == (3, 3)
        off = t.reshape(len(t), 9)[:, [1, 2, 3, 5, 6, 7]]
        assert not off.view(np.uint64).any(), key
        assert np.count_nonzero(np.diagonal(t, axis1=1, axis2=2)) > 0, key
