"""``gsh-lab summary``: the summary table of a sweep file, both layouts."""

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from gsh_lab.cli import cli
from gsh_lab.result.summary import Summary, _pattern


def _run(*args):
    return CliRunner().invoke(cli, list(map(str, args)), catch_exceptions=False)


@pytest.mark.parametrize("layout", ["per-run", "packed"])
def test_summary_prints_the_table_and_the_failures(mixed_sweep_files, layout):
    res = _run("summary", mixed_sweep_files[layout])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert lines[0].startswith("mixed: 3 runs (1 ok, 1 breakdown, 1 invalid), list over "
                               "samples.dense.density.void_ratio")
    assert f"{layout} layout" in lines[0]
    head = lines[1].split()
    assert head[:3] == ["run", "sample", "status"]
    assert "stress.isotropic" in head and "[kPa]" in head and "peak_q" in head
    rows = {ln.split()[0]: ln.split() for ln in lines[2:5]}
    assert rows["0000"][2] == "invalid" and rows["0001"][2] == "breakdown"
    assert rows["0002"][2] == "ok"
    assert rows["0002"][4] == "500"  # the confining stress, in kPa
    assert rows["0000"][6] == "-"    # an invalid run has no metrics
    assert lines[5] == "2 of 3 runs not ok:"
    assert lines[6].split()[:2] == ["1", "breakdown:"] and "(run 0001)" in lines[6]
    assert lines[7].split()[:2] == ["1", "invalid:"] and "elastic window" in lines[7]


def test_summary_exports_csv_and_json(mixed_sweep_files, tmp_path):
    out_csv, out_json = tmp_path / "s.csv", tmp_path / "s.json"
    res = _run("summary", mixed_sweep_files["packed"], "--csv", out_csv, "--json", out_json,
               "-q")
    assert res.exit_code == 0, res.output
    assert "wrote" not in res.output and "2 of 3 runs not ok:" in res.output
    with open(out_csv, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:5] == ["run_id", "run_index", "sample", "status", "reason"]
    assert "samples.dense.stress.isotropic [Pa]" in rows[0] and "peak_q [Pa]" in rows[0]
    table = Summary.read(mixed_sweep_files["packed"])
    i = rows[0].index("peak_q [Pa]")
    assert float(rows[3][i]) == table["peak_q"][2]  # bit for bit (repr of the double)
    data = json.loads(out_json.read_text())
    assert data["units"]["peak_q"] == "Pa" and data["rows"][0]["peak_q"] is None
    assert [f["status"] for f in data["failures"]] == ["breakdown", "invalid"]
    assert len(data["rows"]) == 3
    # existing outputs are refused without --overwrite
    res = _run("summary", mixed_sweep_files["packed"], "--csv", out_csv)
    assert res.exit_code == 2 and "pass --overwrite" in res.output


def test_summary_plot_and_bad_options(mixed_sweep_files, tmp_path):
    png = tmp_path / "m.png"
    res = _run("summary", mixed_sweep_files["per-run"], "--plot", "peak_q", "-o", png,
               "--rows", "0")
    assert res.exit_code == 0, res.output
    assert png.stat().st_size > 10_000 and f"wrote {png}" in res.output
    assert "run " not in res.output.splitlines()[1]  # --rows 0: no table
    res = _run("summary", mixed_sweep_files["per-run"], "--plot", "peak", "-o", png)
    assert res.exit_code == 2 and "unknown metric 'peak'; metrics: peak_q" in res.output
    res = _run("summary", mixed_sweep_files["per-run"], "-o", png)
    assert res.exit_code == 2 and "-o names the image of --plot" in res.output
    res = _run("summary", tmp_path / "none.h5")
    assert res.exit_code == 2 and "none.h5: no such file" in res.output


def test_summary_of_a_result_file_says_what_it_is(tmp_path):
    out = tmp_path / "r.h5"
    assert _run("run", "drained_triaxial", "-o", out, "-q").exit_code == 0
    res = _run("summary", out)
    assert res.exit_code == 2
    assert "r.h5: a result file (gsh-lab run): read it with open_result" in res.output


def test_failures_group_by_reason_numbers_aside():
    cols = {
        "run_id": np.array(["0", "1", "1", "2", "3"], dtype=object),
        "status": np.array(["invalid", "breakdown", "breakdown", "invalid", "ok"], dtype=object),
        "reason": np.array(["density 0.71 outside (0.75, 1)", "yield [2b-3]", "yield [2b-3]",
                            "density 0.72 outside (0.75, 1)", ""], dtype=object),
        "peak_q": np.array([np.nan, 1.0, 1.0, np.nan, 2.0]),
    }
    groups = Summary(cols, {"peak_q": "Pa"}, {}, []).failures()
    assert [(g.status, g.count, g.runs) for g in groups] == [("invalid", 2, ["0", "2"]),
                                                            ("breakdown", 1, ["1"])]
    assert groups[0].reason == "density <n> outside (<n>, <n>)"
    assert groups[1].reason == "yield [2b-3]"  # one reason: as it is
    assert _pattern("reached sqrt(2B/A) [2b-3] at 1.5e-3") == "reached sqrt(<n>B/A) [2b-3] at <n>"


def test_sweep_closing_line_says_how_many_failed_and_why(tmp_path):
    from conftest import MIXED_SWEEP

    sweep = tmp_path / "m.yaml"
    sweep.write_text(MIXED_SWEEP)
    res = CliRunner().invoke(cli, ["sweep", str(sweep), "-o", str(tmp_path / "m.h5"), "-j",
                                   "1", "-q"])
    assert res.exit_code == 1
    lines = res.output.splitlines()
    i = lines.index("2 of 3 runs not ok:")
    assert lines[i + 1].split()[:2] == ["1", "breakdown:"]
    assert lines[i + 2].split()[:2] == ["1", "invalid:"]
    assert f"(gsh-lab summary {tmp_path / 'm.h5'} prints the table)" in lines


def test_shipped_sweeps_say_why_some_runs_stop():
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    for name in ("grid_drained_triaxial", "lhs_drained_triaxial"):
        header = (root / "sweeps" / f"{name}.yaml").read_text().split("\nname:")[0]
        assert "Why some runs stop" in header and "yield" in header and "exit code 1" in header


@pytest.mark.parametrize("design, panels", [
    ("design: grid\nvary:\n  samples.dense.density.void_ratio: [0.75, 0.85]\n"
     "  samples.dense.stress.isotropic: {from: 300 kPa, to: 900 kPa, num: 2, scale: log}\n",
     "heat map"),
    ("design: random\nruns: 4\nseed: 3\nvary:\n"
     "  samples.dense.density.void_ratio: {from: 0.75, to: 0.85}\n"
     "  samples.dense.stress.isotropic: {from: 300 kPa, to: 900 kPa, scale: log}\n",
     "scatter"),
])
def test_summary_plot_draws_a_grid_as_a_heat_map_else_scatter_and_design_plane(
        tmp_path, monkeypatch, design, panels):
    """--plot METRIC: a 2-D grid is one heat map (a cell per run, labelled with its value);
    another design of two numeric inputs a scatter plot per input and the design plane
    coloured by the metric (its colour bar)."""
    from matplotlib.collections import PathCollection, QuadMesh

    from gsh_lab import fileio
    from gsh_lab.sweep import load_sweep, run_sweep
    from test_sweep import write_sweep

    run_sweep(load_sweep(write_sweep(tmp_path, design)), tmp_path / "s.h5", workers=1)
    figures, save = [], fileio.save_figure

    def keep(fig, path, **kw):
        figures.append(fig)
        return save(fig, path, **{**kw, "close": False})

    monkeypatch.setattr(fileio, "save_figure", keep)
    res = _run("summary", tmp_path / "s.h5", "--plot", "peak_q", "--rows", "0")
    assert res.exit_code == 0, res.output
    assert (tmp_path / "s_peak_q.png").stat().st_size > 10_000
    (fig,) = figures
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    if panels == "heat map":
        (ax,) = axes
        assert sum(isinstance(c, QuadMesh) for c in ax.collections) == 1
        assert len(ax.texts) == 4 and all(t.get_text() != "-" for t in ax.texts)
        assert ax.get_yscale() == "log"  # the stress was varied on a log scale
    else:
        visible = [ax for ax in axes if ax.get_visible()]
        assert len(visible) == 3  # two scatter plots and the design plane
        plane = visible[2]
        assert plane.get_title().startswith("design plane")
        assert any(isinstance(c, PathCollection) and len(c.get_offsets()) == 4
                   for c in plane.collections)
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_swept_moduli_are_shown_in_gpa_stresses_in_kpa():
    """A swept B0 (1e9 Pa) reads 2.2564 GPa, not 2.2564e+06 kPa; a stress stays in kPa."""
    from gsh_lab.result.summary import display_scale

    assert display_scale("parameters.B0", "Pa", [1.2e9, 3e9, float("nan")]) == (1e-9, "GPa")
    assert display_scale("parameters.B0", "Pa", [2e7]) == (1e-6, "MPa")
    assert display_scale("samples.d.stress.isotropic", "Pa", [3e5, 9e5]) == (1e-3, "kPa")
    assert display_scale("peak_q", "Pa") == (1e-3, "kPa")
