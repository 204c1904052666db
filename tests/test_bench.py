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
    res = CliRunner().invoke(cli, ["bench", "-o", str(tmp_path), "--quick"])
    assert res.exit_code == 0, res.output
    for stem in ("work_precision", "stability_map"):
        for ext in ("csv", "json", "png"):
            assert (tmp_path / f"{stem}.{ext}").stat().st_size > 0
