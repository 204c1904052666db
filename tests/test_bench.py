"""The benchmark machinery: convergence with tolerance, explicit methods failing where
the problem is stiff, implicit ones staying flat (small versions of gsh-lab bench)."""

import numpy as np
from click.testing import CliRunner

from gsh_lab import bench
from gsh_lab.cli import cli


def test_error_converges_with_the_tolerance_on_a_closed_form():
    pts = bench.work_precision(rtols=(1e-4, 1e-6, 1e-8), methods=["DOP853", "Radau"],
                               repeats=1, scenes=["approach_3b6"], progress=None)
    for method in ("DOP853", "Radau"):
        errs = [p.error_rel for p in pts if p.method == method]
        assert all(p.finished for p in pts)
        # observed order in the tolerance: error ~ rtol^k with k close to 1
        k = np.polyfit(np.log([1e-4, 1e-6, 1e-8]), np.log(errs), 1)[0]
        assert 0.7 < k < 1.4, (method, errs)
        assert max(p.error_tol_units for p in pts if p.method == method) < 5


def test_explicit_methods_fail_where_implicit_ones_stay_flat(monkeypatch):
    monkeypatch.setattr(bench, "STEP_CAP", 3000)
    rows = bench.stability_map([1e3, 1e6], methods=["RK45", "Radau", "LSODA"], progress=None)
    tri = [r for r in rows if r["scene"] == "rate_controlled_triaxial"]
    assert not any(r["finished"] for r in tri if r["method"] == "RK45")
    for m in ("Radau", "LSODA"):
        nf = [r["nfev"] for r in tri if r["method"] == m]
        assert all(r["finished"] for r in tri if r["method"] == m)
        assert max(nf) < 1.5 * min(nf) and max(nf) < 1000  # flat in the stiffness


def test_bench_cli_quick(tmp_path, monkeypatch):
    monkeypatch.setattr(bench, "work_precision", lambda **kw: [bench.Point(
        "s", "LSODA", 1e-6, True, 0.01, 10, 1, 5, 0.5, 1e-7)])
    monkeypatch.setattr(bench, "stability_map", lambda *a, **kw: [
        {"scene": "s", "stiffness": 1e2, "method": "LSODA", "finished": True, "wall": 0.1,
         "nfev": 10, "njev": 1, "steps": 5, "message": ""}])
    monkeypatch.setattr(bench, "jacobian_study", lambda **kw: [
        {"scene": "s", "method": "Radau", "jacobian": "exact", "finished": True}])
    monkeypatch.setattr(bench, "level_chart", lambda *a, **kw: [
        {"scene": "s", "chosen": "hypoplastic", "level": "hypoplastic", "status": "completed",
         "wall_ratio": 1.0, "nfev_ratio": 1.0, "wall": 0.1, "nfev": 10, "diff_q": 0.0,
         "diff_eps_v": 0.0, "diff_void_ratio": 0.0, "diff_T_g": 0.0, "note": ""}])
    res = CliRunner().invoke(cli, ["bench", "-o", str(tmp_path), "--quick"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "jacobian_study.csv").stat().st_size > 0
    for stem in ("work_precision", "stability_map", "model_levels"):
        for ext in ("csv", "json", "png"):
            assert (tmp_path / f"{stem}.{ext}").stat().st_size > 0


def test_jacobian_study_measures_what_an_inexact_jacobian_costs():
    """Forward differences at a sensible step change the result by far less than the
    tolerance; a badly perturbed Jacobian still converges (the Newton iteration is
    self-correcting) but costs Jacobian evaluations, counted as such."""
    from gsh_lab.bench import jacobian_study

    rows = jacobian_study(methods=("Radau",), scenes=["creep 1e6 /s"], progress=None,
                          modes={"exact": None, "fd h=1e-8": 1e-8, "fd h=1e-16": 1e-16,
                                 "noise": -0.3})
    by = {r["jacobian"]: r for r in rows}
    assert all(r["finished"] for r in rows)
    assert by["exact"]["deviation_tol_units"] == 0.0
    assert by["fd h=1e-8"]["deviation_tol_units"] < 1.0
    assert by["fd h=1e-8"]["fd_rhs_calls"] > 0 and by["exact"]["fd_rhs_calls"] == 0
    # rounding-noise differences make Radau re-evaluate its Jacobian more often
    assert by["fd h=1e-16"]["njev"] > by["exact"]["njev"]


def test_level_chart_covers_every_level_of_a_scene(tmp_path):
    """Each level either runs the scene (cost ratio and differences measured against the
    chosen level) or says why it cannot describe it."""
    from gsh_lab.bench import level_chart, plot_level_chart
    from gsh_lab.models import LEVELS

    rows = level_chart(["drained_triaxial", "creep", "shear_jamming"], rtol=1e-5, progress=None)
    for scene in ("drained_triaxial", "creep", "shear_jamming"):
        mine = {r["level"]: r for r in rows if r["scene"] == scene}
        assert set(mine) == set(LEVELS)
        chosen = mine[mine[next(iter(mine))]["chosen"]]
        assert chosen["wall_ratio"] == 1.0 and chosen["diff_q"] == 0.0
    tri = {r["level"]: r for r in rows if r["scene"] == "drained_triaxial"}
    assert tri["hypoplastic"]["level"] == tri["hypoplastic"]["chosen"]
    # the relaxational level changes q by a few per cent here (issue-3 closing note: 3 %)
    assert 1e-3 < tri["relaxational"]["diff_q"] < 0.2
    creep = {r["level"]: r for r in rows if r["scene"] == "creep"}
    assert creep["hypoplastic"]["status"] == "cannot describe" and creep["hypoplastic"]["note"]
    # a richer level can refuse a scene too ('unjammed' exists on the hypoplastic level only)
    jam = {r["level"]: r for r in rows if r["scene"] == "shear_jamming"}
    assert jam["relaxational"]["status"] == "cannot describe" and "unjammed" in jam[
        "relaxational"]["note"]
    plot_level_chart(rows, tmp_path / "levels.png")
    assert (tmp_path / "levels.png").stat().st_size > 1000
