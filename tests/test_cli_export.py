"""gsh-lab export --csv: the CSV round-trips the HDF5 values, units and provenance in the
header, one file or one per stage, overwrite rule, bad input."""

import csv

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from conftest import drained_stage, protocol_text, run_text, sample
from gsh_lab import __version__
from gsh_lab.cli import cli
from gsh_lab.observables import VARIABLES
from gsh_lab.result.hdf5 import write_result

TWO_STAGES = drained_stage(eps="2 %", points=21) + drained_stage(eps="4 %", points=11).replace(
    "name: shear", "name: more")


@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    # "dense" breaks down in its first stage (set I, 100 kPa) and skips its second
    text = protocol_text(sample("dense", x0=0.95, stress="100 kPa")
                         + sample("loose", e0=0.95, stress="500 kPa"), TWO_STAGES,
                         solver="rtol: 1e-4").replace("name: test", "name: export_test")
    path = tmp_path_factory.mktemp("export") / "r.h5"
    write_result(path, run_text(text), command=["gsh-lab", "run", "export_test"])
    return path


def _export(*args):
    return CliRunner().invoke(cli, ["export", *map(str, args)], catch_exceptions=False)


def _read_csv(path):
    lines = path.read_text().splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    rows = list(csv.reader(ln for ln in lines if not ln.startswith("#")))
    return comments, rows[0], rows[1:]


def _h5_stages(path):
    with h5py.File(path) as f:
        out = {}
        for sample_name, rg in f["runs"].items():
            for name, st in rg["stages"].items():
                out[(sample_name, name)] = {k: st[k][()] for k in st if st[k].ndim == 1}
        return out


def _compare(header, rows, stages):
    """Every value of every row equals the HDF5 value bit for bit."""
    names = [h.split(" [")[0] for h in header[2:]]
    by_stage = {}
    for row in rows:
        by_stage.setdefault((row[0], row[1]), []).append(row[2:])
    assert set(by_stage) == {k for k, v in stages.items() if len(v.get("time", ()))}
    for key, values in by_stage.items():
        table = np.array(values, dtype=float)
        data = stages[key]
        assert table.shape == (len(data["time"]), len(names))
        for j, name in enumerate(names):
            np.testing.assert_array_equal(table[:, j], data[name], err_msg=f"{key} {name}")
        assert set(names) == set(data)  # every scalar dataset is a column


def test_one_csv_round_trips_the_hdf5_values(result_file, tmp_path):
    out = tmp_path / "r.csv"
    res = _export(result_file, "--csv", out)
    assert res.exit_code == 0, res.output
    comments, header, rows = _read_csv(out)
    assert header[:2] == ["sample", "stage"]
    for col in header[2:]:
        name, unit = col[:-1].split(" [")
        assert unit == VARIABLES[name][1], col
    assert "p [Pa]" in header and "eps_a [1]" in header and "time [s]" in header
    _compare(header, rows, _h5_stages(result_file))
    # compression-positive as the file: drained compression, q > 0 after the start
    q = np.array([float(r[header.index("q [Pa]")]) for r in rows if r[0] == "loose"])
    assert np.all(q[1:] > 0)
    text = "\n".join(comments)
    assert f"gsh-lab export {__version__}" in text
    assert "protocol: export_test" in text and "parameter set: I" in text
    assert "B0=" in text and "model level: hypoplastic" in text
    assert "stage dense/01_more: skipped" in text and "stage dense/00_shear: stopped" in text


def test_folder_one_csv_per_stage(result_file, tmp_path):
    out = tmp_path / "csv"
    res = _export(result_file, "--csv", out)
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir())
    # the skipped stage produced no output, so no file
    assert names == ["dense__00_shear.csv", "loose__00_shear.csv", "loose__01_more.csv"]
    stages = _h5_stages(result_file)
    for name in names:
        _, header, rows = _read_csv(out / name)
        sample, stage = name[:-4].split("__")
        _compare(header, rows, {(sample, stage): stages[(sample, stage)]})


def test_refuses_to_overwrite_without_flag(result_file, tmp_path):
    out = tmp_path / "r.csv"
    out.write_text("precious")
    res = _export(result_file, "--csv", out)
    assert res.exit_code == 2 and "exists; pass --overwrite" in res.output
    assert out.read_text() == "precious"
    folder = tmp_path / "f"
    folder.mkdir()
    (folder / "loose__01_more.csv").write_text("precious")
    res = _export(result_file, "--csv", folder)
    assert res.exit_code == 2 and "loose__01_more.csv: CSV exists" in res.output
    assert sorted(p.name for p in folder.iterdir()) == ["loose__01_more.csv"]  # nothing written
    assert _export(result_file, "--csv", out, "--overwrite").exit_code == 0
    assert out.read_text().startswith("# gsh-lab export")
    assert _export(result_file, "--csv", folder, "--overwrite").exit_code == 0
    assert len(list(folder.iterdir())) == 3


@pytest.mark.parametrize("content, expected", [
    (None, "r.h5: no such file"),
    ("text", "r.h5: not an HDF5 file"),
])
def test_bad_input_one_line_exit_2(tmp_path, content, expected):
    src = tmp_path / "r.h5"
    if content is not None:
        src.write_text(content)
    res = _export(src, "--csv", tmp_path / "o.csv")
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and expected in lines[0]
    assert not (tmp_path / "o.csv").exists()


def test_missing_output_folder(result_file, tmp_path):
    res = _export(result_file, "--csv", tmp_path / "no" / "r.csv")
    assert res.exit_code == 2 and "does not exist" in res.output


@pytest.mark.parametrize("layout", ["per-run", "packed"])
def test_a_sweep_run_round_trips_its_values(mixed_sweep_files, tmp_path, layout):
    from gsh_lab.sweep import read_run

    out = tmp_path / "run.csv"
    res = _export(mixed_sweep_files[layout], "--run", "1", "--csv", out)
    assert res.exit_code == 0, res.output
    comments, header, rows = _read_csv(out)
    assert comments[0].startswith(f"# gsh-lab export {__version__} of {layout}.h5, sweep run 0001 ")
    assert "# protocol: drained_triaxial (drained_triaxial.yaml)" in comments
    assert any(c.startswith("# parameters (SI): ") and "B0=" in c for c in comments)
    assert any(c.startswith("# stage dense/00_shear: stopped") for c in comments)  # broke down
    run = read_run(mixed_sweep_files[layout], 1).result()
    stages = {("dense", name): {k: v for k, v in data.items() if np.ndim(v) == 1}
              for name, _, data in run["dense"]}
    _compare(header, rows, stages)
    assert len(rows) == 7  # the run's own 7 output points


def test_the_two_layouts_export_the_same_rows(mixed_sweep_files, tmp_path):
    tables = []
    for layout in ("per-run", "packed"):
        out = tmp_path / f"{layout}.csv"
        assert _export(mixed_sweep_files[layout], "--run", "0002", "--csv", out).exit_code == 0
        tables.append(_read_csv(out)[1:])
    assert tables[0] == tables[1]


def test_a_sweep_file_without_run_is_refused(mixed_sweep_files, tmp_path):
    res = _export(mixed_sweep_files["packed"], "--csv", tmp_path / "o.csv")
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "a sweep file of 3 runs: name the run with --run ID" in lines[0]
    assert list(tmp_path.iterdir()) == []
