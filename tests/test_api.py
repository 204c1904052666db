"""The Python API (gsh_lab.run, open_result, sweep, open_sweep; Result, Sweep)."""

import os
import subprocess
import sys

import h5py
import numpy as np
import pytest

import gsh_lab
from gsh_lab.errors import InputError
from gsh_lab.result.reader import MissingExtra, UnitArray

try:
    import pandas  # noqa: F401

    HAS_PANDAS = True
except ImportError:
    HAS_PANDAS = False
try:
    import xarray  # noqa: F401

    HAS_XARRAY = True
except ImportError:
    HAS_XARRAY = False
needs_pandas = pytest.mark.skipif(not HAS_PANDAS, reason="the pandas extra is not installed")
needs_xarray = pytest.mark.skipif(not (HAS_XARRAY and HAS_PANDAS),
                                  reason="the xarray extra is not installed")

SMALL = """
name: small
material: {parameter_set: I}
samples:
  dense: {density: {void_ratio: 0.765}, stress: {isotropic: 500 kPa}}
  loose: {density: {void_ratio: 0.95}, stress: {isotropic: 500 kPa}}
stages:
  - name: shear
    control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
    until: [{variable: eps_a, rises_to: 5 %}]
    output: {points: 21}
  - name: more
    control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
    until: [{variable: eps_a, rises_to: 8 %}]
    output: {points: 11}
"""


@pytest.fixture(scope="module")
def small():
    return gsh_lab.run(SMALL)


def test_run_gives_samples_and_stages_by_name(small):
    res = small
    assert res.status == "ok" and res.ok and res.level == "hypoplastic"
    assert list(res.samples) == ["dense", "loose"] and len(res) == 2
    dense = res["dense"]
    assert dense.stage_names == ["shear", "more"]
    shear = dense["shear"]
    assert shear is dense[0] is dense["00_shear"]
    assert shear.status == "completed" and shear.ok and shear.level == "hypoplastic"
    assert shear.n_points == 21 and dense["more"].n_points == 11
    q = shear["q"]
    assert isinstance(q, UnitArray) and q.units == "Pa" and q.name == "q"
    assert "deviator" in q.description
    assert shear["eps_a"][-1] == pytest.approx(0.05, rel=1e-9)
    assert shear["stress"].shape == (21, 3, 3) and shear["stress"].units == "Pa"
    assert shear.controls["z"]["kind"] == "strain_rate"
    # the scalar series first (time leads), tensors last
    assert shear.variables[0] == "time" and shear.variables[-1] in ("strain_rate", "stress")
    # joined over the stages (the joint point is shared)
    eps = dense.concat("eps_a")
    assert eps.units == "1" and len(eps) == 32 and eps[-1] == pytest.approx(0.08, rel=1e-9)
    assert res.parameters["B0"] == 2e9 and res.parameters.units["B0"] == "Pa"
    assert res.parameters.set_name == "I"
    assert res.attrs["format"] == "gsh-lab result" and res.solver["rtol"] == 1e-6
    with pytest.raises(KeyError, match="has no variable 'qq'; it has: time"):
        shear["qq"]
    with pytest.raises(KeyError, match="no stage 'shaer'; its stages: 00_shear, 01_more"):
        dense["shaer"]
    with pytest.raises(KeyError, match="no sample 'medium'; samples: dense, loose"):
        res["medium"]


def test_unit_arrays_are_arrays_and_drop_the_unit_in_arithmetic(small):
    q = small["dense"]["shear"]["q"]
    assert q[:3].units == "Pa"                          # a slice keeps it
    kpa = q / 1e3
    assert type(kpa) is np.ndarray                       # arithmetic gives a plain array
    assert type(np.sqrt(q)) is np.ndarray
    assert isinstance(q.max(), float) and q.max() == pytest.approx(np.asarray(q).max())
    assert np.array_equal(np.asarray(q), q.view(np.ndarray))
    import pickle

    back = pickle.loads(pickle.dumps(q))
    assert back.units == "Pa" and np.array_equal(back, q)
    assert "units='Pa'" in repr(q)


def test_protocol_as_name_path_text_or_mapping(tmp_path):
    import yaml

    path = tmp_path / "small.yaml"
    path.write_text(SMALL)
    a = gsh_lab.run(path)
    b = gsh_lab.run(yaml.safe_load(SMALL))
    assert a["dense"]["more"]["q"][-1] == pytest.approx(b["dense"]["more"]["q"][-1], rel=1e-12)
    assert a.attrs["protocol_file"] == "small.yaml"
    assert b.attrs["protocol_file"] == "<protocol mapping>"
    assert b.attrs["command"].startswith("gsh-lab run <protocol mapping> -o OUT.h5")
    with pytest.raises(InputError, match="not a shipped protocol"):
        gsh_lab.run("no_such_protocol")
    bad = SMALL.replace("500 kPa}}\n  loose", "500 kpa}}\n  loose")
    with pytest.raises(InputError) as err:
        gsh_lab.run(bad)
    assert str(err.value) == ("<protocol text>: samples.dense.stress.isotropic: unknown unit "
                              "'kpa' (did you mean 'kPa'?); known: " + err.value.message.split(
                                  "known: ")[1])


def test_overrides_as_mapping_or_strings():
    a = gsh_lab.run(SMALL, set={"B0": "1.5 GPa"}, rtol=1e-5)
    b = gsh_lab.run(SMALL, set=["B0=1.5GPa"], rtol=1e-5)
    assert a.parameters["B0"] == b.parameters["B0"] == 1.5e9
    assert a.parameters.provenance["B0"]["origin"] == "override"
    assert "--set B0=1.5 GPa --rtol 1e-05" in a.attrs["command"]
    with pytest.raises(InputError, match="expected KEY=VALUE"):
        gsh_lab.run(SMALL, set=["B0"])


def test_a_breakdown_is_a_status_not_an_exception():
    text = SMALL.replace("void_ratio: 0.765", "void_ratio: 0.70").replace("rises_to: 5 %",
                                                                          "rises_to: 25 %")
    res = gsh_lab.run(text)
    assert res.status == "breakdown" and not res.ok
    st = res["dense"]["shear"]
    assert st.status == "stopped" and st.event == "yield_surface" and "yield" in st.message
    assert res["dense"]["more"].status == "skipped" and res["dense"]["more"].n_points == 0


def _same_files(a, b, skip=("created", "wall_time")):
    """Every group, dataset and attribute of two HDF5 files equal, except ``skip`` attrs."""
    diffs = []
    with h5py.File(a) as fa, h5py.File(b) as fb:
        def walk(ga, gb, path):
            ka, kb = set(ga.attrs) - set(skip), set(gb.attrs) - set(skip)
            if ka != kb:
                diffs.append((path, "attrs", ka ^ kb))
            for k in ka & kb:
                va, vb = ga.attrs[k], gb.attrs[k]
                if not np.array_equal(np.asarray(va), np.asarray(vb), equal_nan=np.asarray(
                        va).dtype.kind == "f"):
                    diffs.append((path, k, va, vb))
            if set(ga) != set(gb):
                diffs.append((path, "members", set(ga) ^ set(gb)))
            for k in set(ga) & set(gb):
                if isinstance(ga[k], h5py.Group):
                    walk(ga[k], gb[k], f"{path}/{k}")
                else:
                    if not np.array_equal(ga[k][()], gb[k][()], equal_nan=True):
                        diffs.append((f"{path}/{k}", "data"))
                    walk_attrs = (set(ga[k].attrs), set(gb[k].attrs))
                    if walk_attrs[0] != walk_attrs[1] or any(
                            ga[k].attrs[x] != gb[k].attrs[x] for x in walk_attrs[0]):
                        diffs.append((f"{path}/{k}", "dataset attrs"))
        walk(fa, fb, "")
    return diffs


def test_run_and_the_cli_write_identical_files(tmp_path, monkeypatch):
    """The same run through ``gsh-lab run`` and ``gsh_lab.run(output=...)``: every dataset
    and attribute equal, but the wall-clock times (``created``, ``wall_time``)."""
    cli_dir, api_dir = tmp_path / "cli", tmp_path / "api"
    cli_dir.mkdir()
    api_dir.mkdir()
    args = ["run", "drained_triaxial", "-o", "out.h5", "--params", "I", "--set",
            "B0=1.5 GPa", "--rtol", "1e-05"]
    res = subprocess.run([sys.executable, "-m", "gsh_lab", *args], cwd=cli_dir,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    monkeypatch.chdir(api_dir)
    out = gsh_lab.run("drained_triaxial", params="I", set={"B0": "1.5 GPa"}, rtol=1e-5,
                      output="out.h5")
    assert out.path.name == "out.h5" and out.status == "ok"
    with h5py.File(cli_dir / "out.h5") as f:
        assert f.attrs["command"] == "gsh-lab " + " ".join(args)
    assert _same_files(cli_dir / "out.h5", api_dir / "out.h5") == []
    # in memory, then saved: the same file too
    mem = gsh_lab.run("drained_triaxial", params="I", set={"B0": "1.5 GPa"}, rtol=1e-5)
    mem.save(api_dir / "saved.h5")
    assert _same_files(api_dir / "out.h5", api_dir / "saved.h5", skip=(
        "created", "wall_time", "command")) == []
    with pytest.raises(InputError, match="exists; pass overwrite=True"):
        mem.save(api_dir / "saved.h5")
    with pytest.raises(InputError, match="output exists"):
        gsh_lab.run("drained_triaxial", output="out.h5")


def test_run_checks_its_output_before_computing(tmp_path, monkeypatch):
    """As ``gsh-lab run``: an output that cannot be written is refused before the run."""
    import gsh_lab.lab

    def never(*args, **kwargs):
        raise AssertionError("computed before the output was checked")

    monkeypatch.setattr(gsh_lab.lab, "run_scene", never)
    with pytest.raises(InputError, match="output is a folder; name a file"):
        gsh_lab.run("drained_triaxial", output=tmp_path, overwrite=True)
    with pytest.raises(InputError, match="does not exist"):
        gsh_lab.run("drained_triaxial", output=tmp_path / "none" / "o.h5")
    assert list(tmp_path.iterdir()) == []


def test_open_result_reads_a_file_or_a_sweep_run(tmp_path, small, mixed_sweep_files):
    small.save(tmp_path / "s.h5")
    back = gsh_lab.open_result(tmp_path / "s.h5")
    assert back.path == tmp_path / "s.h5" and back.run_id is None
    assert np.array_equal(back["loose"]["more"]["void_ratio"], small["loose"]["more"]["void_ratio"])
    runs = {}
    for layout, path in mixed_sweep_files.items():
        r = gsh_lab.open_result(path, run=2)
        assert r.run_id == "0002" and r.status == "ok" and list(r.samples) == ["dense"]
        assert r.sweep_values["samples.dense.stress.isotropic"] == "500 kPa"
        assert gsh_lab.open_result(path, run="0002")["dense"]["shear"].n_points == 11
        runs[layout] = r
        bad = gsh_lab.open_result(path, run=0)           # invalid: no result, its reason
        assert bad.status == "invalid" and len(bad) == 0
        assert "elastic window" in bad.attrs["sweep_reason"]
        with pytest.raises(InputError, match="no run 7 in the sweep: its runs are 0000 to "
                                             "0002"):
            gsh_lab.open_result(path, run=7)
        with pytest.raises(InputError, match="a sweep file of 3 runs: name one with run=ID"):
            gsh_lab.open_result(path)
    a, b = runs["per-run"]["dense"]["shear"], runs["packed"]["dense"]["shear"]
    for name in a.variables:
        assert np.array_equal(a[name], b[name]) and a[name].units == b[name].units
    with pytest.raises(InputError, match="no such file"):
        gsh_lab.open_result(tmp_path / "none.h5")
    (tmp_path / "x.h5").write_text("not hdf5")
    with pytest.raises(InputError, match="not an HDF5 file"):
        gsh_lab.open_result(tmp_path / "x.h5")
    with pytest.raises(InputError, match="only a sweep file has runs"):
        gsh_lab.open_result(tmp_path / "s.h5", run=1)


@needs_pandas
def test_to_dataframe_long_format(small):
    df = small.to_dataframe()
    assert list(df.columns[:4]) == ["sample", "stage", "stage_index", "time"]
    assert len(df) == 2 * (21 + 11)
    assert set(df["stage"]) == {"shear", "more"} and set(df["stage_index"]) == {0, 1}
    assert df.attrs["units"]["q"] == "Pa" and df.attrs["units"]["eps_a"] == "1"
    dense_more = df[(df["sample"] == "dense") & (df["stage"] == "more")]
    assert np.array_equal(dense_more["q"].to_numpy(), small["dense"]["more"]["q"])
    assert "stress" not in df  # tensors: to_xarray
    one = small["loose"]["shear"].to_dataframe()
    assert len(one) == 21 and set(one["sample"]) == {"loose"}


@needs_xarray
def test_to_xarray(small):
    ds = small.to_xarray()
    assert ds.sizes["point"] == 64 and ds["stress"].dims == ("point", "row", "col")
    assert ds["q"].attrs["units"] == "Pa" and ds["time"].attrs["units"] == "s"
    dense = ds.sel(sample="dense")
    assert dense.sizes["point"] == 32
    assert np.array_equal(ds.sel(sample="loose", stage_index=1)["q"].values,
                          small["loose"]["more"]["q"])
    assert ds.attrs["level"] == "hypoplastic" and ds.attrs["parameter_set"] == "I"


def test_missing_extras_say_what_to_install(small, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # as if not installed
    with pytest.raises(MissingExtra) as err:
        small.to_dataframe()
    assert str(err.value) == "pandas is not installed: pip install 'gsh-lab[pandas]'"
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(MissingExtra, match=r"pip install 'gsh-lab\[xarray\]'"):
        small.to_xarray()
    assert isinstance(err.value, ImportError)


def test_sweep_name_is_the_subpackage_and_the_function(tmp_path, mixed_sweep_files):
    import importlib

    import gsh_lab.sweep as sub
    from gsh_lab.sweep import read_run, run_sweep  # noqa: F401 - the subpackage still works

    from conftest import MIXED_SWEEP

    assert gsh_lab.sweep is sub is importlib.import_module("gsh_lab.sweep") and callable(sub)
    sw = gsh_lab.sweep(MIXED_SWEEP, tmp_path / "m.h5", jobs=1)
    assert sw.counts == {"ok": 1, "breakdown": 1, "invalid": 1, "error": 0}
    assert sw.n_runs == 3 and sw.layout == "packed" and sw.run_ids == ["0000", "0001", "0002"]
    s = sw.summary
    assert s.keys == ["samples.dense.density.void_ratio", "samples.dense.stress.isotropic",
                      "stages[0].output.points"]
    assert s["samples.dense.stress.isotropic"].units == "Pa"
    assert np.array_equal(s["samples.dense.stress.isotropic"], [5e5, 1e5, 5e5])
    assert s["peak_q"].units == "Pa" and np.isnan(s["peak_q"][0])  # invalid: no metrics
    groups = s.failures()
    assert [(g.status, g.count, g.runs) for g in groups] == [("breakdown", 1, ["0001"]),
                                                            ("invalid", 1, ["0000"])]
    run = sw.run(2)
    assert run.status == "ok" and run["dense"]["shear"]["q"].units == "Pa"
    # the same table as the session's packed file, and the per-run layout reads alike
    for path in mixed_sweep_files.values():
        other = gsh_lab.open_sweep(path).summary
        for c in ("peak_q", "q_end", "void_ratio_end"):
            assert np.array_equal(other[c], s[c], equal_nan=True)
    gsh_lab.run(SMALL).save(tmp_path / "r.h5")
    with pytest.raises(InputError, match="a result file .gsh-lab run.: read it with "
                                         "open_result"):
        gsh_lab.open_sweep(tmp_path / "r.h5")


@needs_pandas
def test_summary_to_dataframe(mixed_sweep_files):
    df = gsh_lab.open_sweep(mixed_sweep_files["packed"]).summary.to_dataframe()
    assert list(df["status"]) == ["invalid", "breakdown", "ok"]
    assert df.attrs["units"]["peak_q"] == "Pa"


def test_import_gsh_lab_stays_cheap():
    """``import gsh_lab`` (and so ``gsh-lab --help``) loads no numpy; the API loads on use."""
    code = ("import sys, gsh_lab, gsh_lab.cli; "
            "assert 'numpy' not in sys.modules, 'numpy'; "
            "assert 'gsh_lab.cli.run' not in sys.modules; "
            "gsh_lab.cli.cli(['--help'], prog_name='gsh-lab', standalone_mode=False); "
            "assert 'numpy' not in sys.modules and 'gsh_lab.cli.run' not in sys.modules; "
            "gsh_lab.run; assert 'gsh_lab.api' in sys.modules")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert res.returncode == 0, res.stderr
