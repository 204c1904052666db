"""--compare-levels: what the next richer level changes, and what it costs."""

import json

import h5py
from click.testing import CliRunner

from gsh_lab.cli import cli
from gsh_lab.compare import compare_levels
from gsh_lab.protocol.parse import load_protocol
from gsh_lab.scene.build import build_scene


def test_hypoplastic_against_relaxational_on_the_shipped_triaxial():
    cmp = compare_levels(build_scene(load_protocol("drained_triaxial")))
    assert (cmp.lean, cmp.rich) == ("hypoplastic", "relaxational")
    assert cmp.rich_result.ok
    q = [cmp.differences[(s, "shear", "q")][1] for s in ("dense", "loose")]
    assert all(0 < d < 0.05 for d in q)  # the hypoplastic level is within 5 % at 1e-4 /s
    assert cmp.nfev_ratio > 1.0 and cmp.wall_ratio > 1.0  # and cheaper
    assert "hypoplastic -> relaxational" in cmp.table()


def test_the_two_levels_agree_where_both_apply():
    """alpha saturated, h = 1, no compressional heating, fast T_g: the relaxational level is
    an independent second path to the hypoplastic result."""
    overrides = {"T_alpha": "0", "gamma0_over_gamma1": "0", "zeta1_over_eta1": "0",
                 "R_T0": "1e9 /s"}
    scene = build_scene(load_protocol("drained_triaxial"), overrides=overrides, rtol=1e-8)
    cmp = compare_levels(scene, overrides=overrides, rtol=1e-8)
    for (sample, _stage, var), (_absd, rel) in cmp.differences.items():
        if var in ("q", "p", "eps_v", "void_ratio"):
            assert rel < 2e-4, (sample, var, rel)


def test_creep_compares_with_dense_flow_and_dense_flow_is_the_richest():
    scene = build_scene(load_protocol("creep"))
    cmp = compare_levels(scene)
    assert cmp.lean == "relaxational" and cmp.rich == "dense_flow"
    assert cmp.differences and cmp.wall_ratio > 0
    rich = build_scene(load_protocol("creep"), level="dense_flow")
    top = compare_levels(rich)
    assert top.rich is None and "richest level" in top.table()


def test_cli_stores_the_comparison(tmp_path):
    out = tmp_path / "o.h5"
    res = CliRunner().invoke(cli, ["run", "drained_triaxial", "-o", str(out), "--compare-levels"])
    assert res.exit_code == 0, res.output
    assert "hypoplastic -> relaxational" in res.output
    with h5py.File(out) as f:
        g = f["comparison"]
        assert g.attrs["rich_level"] == "relaxational"
        rows = json.loads(g.attrs["differences"])
        assert {r["variable"] for r in rows} >= {"q", "eps_v", "void_ratio"}


def test_a_richer_level_that_cannot_describe_the_scene_is_reported_not_fatal(tmp_path):
    """shear_jamming's 'unjammed' preparation exists on the hypoplastic level only: the run
    is still written, and the comparison says why there is none."""
    out = tmp_path / "o.h5"
    res = CliRunner().invoke(cli, ["run", "shear_jamming", "-o", str(out), "--compare-levels"])
    assert res.exit_code == 0, res.output
    assert "the relaxational level cannot describe this scene" in res.output
    with h5py.File(out) as f:
        assert "cannot describe" in f["comparison"].attrs["note"]


def test_stages_are_compared_from_their_own_start():
    """Vibration: stages end on stationarity, a little earlier or later on each level. The
    kinetic pressure is negligible there (T_a ~ 1e-4: P_T ~ 1e-17 p0), so q must agree
    closely stage by stage; on absolute times the 'quiet' stage's transient would be
    compared out of step (a spurious difference of ~16 % was seen that way)."""
    cmp = compare_levels(build_scene(load_protocol("vibration_critical_state")))
    assert (cmp.lean, cmp.rich) == ("relaxational", "dense_flow")
    q = {stage: rel for (_s, stage, var), (_a, rel) in cmp.differences.items() if var == "q"}
    assert set(q) >= {"vibrate", "faster", "quiet"}
    assert max(q.values()) < 1e-2, q
