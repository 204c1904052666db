"""A model level per stage (gsh_lab/scene/build.py): the rule stage by stage, the ways to
force a level, the state crossing a level change (checked against the closed form of the
transfer), its refusal, the warnings validate gives, and --compare-levels stage by stage."""

import math

import numpy as np
import pytest

from conftest import protocol_text, run_text, scaled_error
from gsh_lab.errors import InputError
from gsh_lab.lab import run_scene
from gsh_lab.protocol.parse import parse_protocol_text
from gsh_lab.scene.build import TRANSFER_ALPHA_TOLERANCE, build_scene, predicted_problems

SAMPLE = "s:\n  density: {void_ratio: 0.80}\n  stress: {isotropic: 300 kPa}\n"
LOAD = """
- name: load
  control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
  until: [{variable: eps_a, rises_to: 1 %}]
  output: {points: 11}
"""
HOLD = """
- name: hold
  control: {axial: {stress: hold}, radial: {stress: hold}}
  duration: %s
  output: {points: 31, log_from: 1e-6 s}
"""
RELOAD = """
- name: reload
  control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
  until: [{variable: eps_a, rises_to: 1.5 %%}]
  output: {points: 11}%s
"""


#: set III with T_alpha = gamma0/gamma1 = 1e-10 (sets I and II's illustrative values; set III
#: ships T_alpha = 0, alpha saturated at every T_g): the mechanisms tested here -- alpha
#: desaturating in a hold, re-saturating after it, a start from rest -- need T_alpha > 0
WARM = "T_alpha: 1e-10\ngamma0_over_gamma1: 1e-10"


def _protocol(stages, sample=SAMPLE, overrides=WARM, **kw):
    return parse_protocol_text(protocol_text(sample, stages, parameter_set="III",
                                             solver="rtol: 1e-8", overrides=overrides, **kw),
                               "test.yaml")


def _levels(scene):
    return [sl.name for sl in scene.stage_levels]


def test_each_stage_gets_its_least_level_and_can_be_forced():
    stages = LOAD + HOLD % "0.01 s" + RELOAD % ""
    scene = build_scene(_protocol(stages))
    assert _levels(scene) == ["hypoplastic", "relaxational", "hypoplastic"]
    assert scene.level.name == "relaxational" and set(scene.levels) == {"hypoplastic",
                                                                        "relaxational"}
    assert "per stage, the least level each needs" in scene.level_reason
    # a stage's own level; model.level for the others; --level for all
    own = stages.replace("  output: {points: 11}\n", "  output: {points: 11}\n  level: "
                         "relaxational\n", 1)
    assert _levels(build_scene(_protocol(own))) == ["relaxational", "relaxational",
                                                    "hypoplastic"]
    scene = build_scene(_protocol(own, model="level: dense_flow"))
    assert _levels(scene) == ["relaxational", "dense_flow", "dense_flow"]
    assert all(sl.forced for sl in scene.stage_levels)
    assert _levels(build_scene(_protocol(own), level="dense_flow")) == ["dense_flow"] * 3
    assert _levels(build_scene(_protocol(own, model="level: relaxational"), level="auto")) == [
        "hypoplastic", "relaxational", "hypoplastic"]


def test_forcing_a_stage_onto_a_level_that_cannot_describe_it():
    bad = LOAD + (HOLD % "1 s").replace("  duration", "  level: hypoplastic\n  duration")
    with pytest.raises(InputError) as exc:
        build_scene(_protocol(bad))
    assert str(exc.value).startswith("test.yaml: stages[1].control: stages[1] (hold) has no "
                                     "driving rate")
    assert "without --level" not in str(exc.value)  # the stage asked for it itself
    with pytest.raises(InputError, match=r"test.yaml: stages\[0\].level: unknown model level"):
        _protocol(LOAD.replace("  output", "  level: hypo\n  output"))


def test_a_sample_with_its_own_T_g0_starts_relaxational_then_returns_to_hypoplastic():
    sample = SAMPLE + "  T_g0: 1.1e-4\n"
    scene = build_scene(_protocol(LOAD + RELOAD % "", sample=sample))
    assert _levels(scene) == ["relaxational", "hypoplastic"]
    assert "own T_g0" in scene.stage_levels[0].reason


def _alpha_bar(params, x):
    return params["alpha_bar0"] * (1.0 - x) ** params["a_alpha"]


def test_the_state_crossing_a_level_change_with_alpha_not_quite_saturated():
    """T_alpha = 1e-10 > 0 (:data:`WARM`): hypoplastic -> relaxational starts the
    hold with T_g = f|v_s| and alpha = alpha_bar T_g/(T_alpha + T_g) < alpha_bar; the stress
    is kept and the elastic strain scaled by ((1 - alpha_bar)/(1 - alpha))^(2/3) -- checked
    here against that closed form from the parameters, not the code's own numbers -- and
    back on the reload (relaxational -> hypoplastic) the other way."""
    result = run_text(protocol_text(SAMPLE, LOAD + HOLD % "0.01 s" + RELOAD % "",
                                    parameter_set="III", solver="rtol: 1e-8", overrides=WARM))
    assert result.ok
    load, hold, reload = result.samples[0].stages
    p = result.scene.params
    x = load.data["density_ratio"][-1]
    T = hold.data["T_g"][0]
    assert scaled_error(T, load.data["T_g"][-1], 1e-12, 0.0) <= 1  # f|v_s| of the rates before
    ab = _alpha_bar(p, x)
    alpha = ab * T / (p["T_alpha"] + T)
    assert hold.data["alpha"][0] == pytest.approx(alpha, rel=1e-12)
    assert hold.stats["alpha_change"] == pytest.approx(alpha - ab, rel=1e-9)
    factor = ((1.0 - ab) / (1.0 - alpha)) ** (2.0 / 3.0)
    u_end, u_start = load.data["elastic_strain"][-1], hold.data["elastic_strain"][0]
    assert scaled_error(u_start, factor * u_end, 1e-12, 1e-15).max() <= 1
    assert 0.0 < hold.stats["elastic_strain_change"] < 2.0 / 3.0 * TRANSFER_ALPHA_TOLERANCE
    for a, b in ((load, hold), (hold, reload)):  # the stress and the density are kept
        s_end, s_start = a.data["stress"][-1], b.data["stress"][0]
        assert scaled_error(s_start, s_end, 1e-12, 1e-12 * np.abs(s_end).max()).max() <= 1
        assert b.data["density_ratio"][0] == a.data["density_ratio"][-1]
        assert b.stats["stress_jump"] < 1e-13
    x, T = hold.data["density_ratio"][-1], hold.data["T_g"][-1]
    ab = _alpha_bar(p, x)
    factor = ((1.0 - ab * T / (p["T_alpha"] + T)) / (1.0 - ab)) ** (2.0 / 3.0)
    u_end, u_start = hold.data["elastic_strain"][-1], reload.data["elastic_strain"][0]
    assert scaled_error(u_start, factor * u_end, 1e-12, 1e-15).max() <= 1
    assert reload.stats["level_transfer"].startswith("relaxational -> hypoplastic")


def test_a_change_beyond_the_tolerance_is_refused_and_predicted():
    """A 1e4 s hold (about the end of creep, 1/(R_T gamma0/gamma1)) lets
    T_g fall to ~3e-9 ~ 30 T_alpha: alpha is 3 % short of alpha_bar. The rule runs the
    reload relaxational (validate warns it will stop at its first step under the held
    sigma_r); forced hypoplastic, the change is refused at the reload's start, which
    validate predicts too."""
    auto = build_scene(_protocol(LOAD + HOLD % "1e4 s" + RELOAD % ""))
    assert _levels(auto) == ["hypoplastic", "relaxational", "relaxational"]
    assert "alpha is not saturated at its start" in auto.stage_levels[2].reason
    assert auto.stage_levels[2].at_start and not auto.stage_levels[1].at_start
    assert any("stages[2] (reload) may stop at its first step" in w and "Fix, to be sure:" in w
               for w in predicted_problems(auto)), predicted_problems(auto)
    # the run decides on the T_g it has: not saturated here, so relaxational (and it stops)
    reload = run_scene(auto).samples[0].stages[2]
    assert reload.stats["level"] == "relaxational"
    assert "decided at the stage start" in reload.stats["level_reason"]
    assert "alpha not saturated" in reload.stats["level_reason"]
    forced = build_scene(_protocol(LOAD + HOLD % "1e4 s" + RELOAD % "\n  level: hypoplastic"))
    assert not forced.stage_levels[2].at_start
    assert any("the level change is then refused" in w for w in predicted_problems(forced))
    result = run_scene(forced)
    reload = result.samples[0].stages[2]
    assert reload.status == "stopped" and reload.event == "level_change_refused"
    assert "T_alpha: 0" in reload.message and reload.stats["level"] == "hypoplastic"
    hold = result.samples[0].stages[1]
    assert hold.ok
    ab = _alpha_bar(forced.params, hold.data["density_ratio"][-1])
    T = hold.data["T_g"][-1]
    assert reload.stats["alpha_change"] == pytest.approx(ab * forced.params["T_alpha"]
                                                         / (forced.params["T_alpha"] + T),
                                                         rel=1e-6)
    assert reload.stats["alpha_change"] > TRANSFER_ALPHA_TOLERANCE * ab


def test_a_level_the_rule_predicted_from_a_too_low_T_g_is_decided_at_the_stage_start():
    """Set I's own illustrative values (T_alpha = 1e-10): a 1 h creep hold after loading,
    then a reload under the held radial stress. The prediction of T_g after the hold is the
    fastest decay (2.3e-10, alpha unsaturated: relaxational), but the creeping sample keeps
    T_g at 1.3e-8 (alpha saturated within the tolerance): decided at its start, the reload
    runs hypoplastic to the end. On the prediction alone it ran relaxational and stopped at
    its first step (found by a user; this test failed on that code)."""
    text = protocol_text("s:\n  density: {void_ratio: 0.80}\n  stress: {isotropic: 500 kPa}\n",
                         LOAD.replace("1 %", "3 %") + HOLD % "1 h"
                         + RELOAD.replace("1.5 %%", "10 %%") % "", parameter_set="I")
    scene = build_scene(parse_protocol_text(text, "test.yaml"))
    assert _levels(scene) == ["hypoplastic", "relaxational", "relaxational"]
    assert scene.stage_levels[2].at_start and "hypoplastic" in scene.levels
    result = run_scene(scene)
    assert result.ok, [st.message for st in result.samples[0].stages]
    hold, reload = result.samples[0].stages[1:]
    T_start = hold.data["T_g"][-1]
    assert T_start > 10.0 * 2.3e-10  # well above the prediction
    assert reload.stats["level"] == "hypoplastic"
    assert reload.stats["level_reason"].endswith(
        f"(decided at the stage start: T_g = {T_start:.3g} there, alpha saturated; the rule "
        "predicted relaxational)")
    assert abs(reload.stats["alpha_change"]) <= TRANSFER_ALPHA_TOLERANCE * 0.7
    assert reload.data["eps_a"][-1] == pytest.approx(0.10, rel=1e-9)


def test_a_stage_whose_rates_no_solve_finds_stops_at_once_on_the_grid():
    """The same programme with the reload forced relaxational: alpha re-saturates faster
    than any rate can follow under the held radial stress, no rates hold it, and the stage
    stops at its first step. odeint gives up after GRID_FAILED_SOLVES failed solves (it
    had called the failing solve 4752 times first, 4.9 s, before the stepping loop stopped
    the stage with the same reason)."""
    from gsh_lab.solver.stage import GRID_FAILED_SOLVES

    text = protocol_text("s:\n  density: {void_ratio: 0.80}\n  stress: {isotropic: 500 kPa}\n",
                         LOAD.replace("1 %", "3 %") + HOLD % "1 h"
                         + RELOAD.replace("1.5 %%", "10 %%") % "\n  level: relaxational",
                         parameter_set="I")
    reload = run_scene(build_scene(parse_protocol_text(text, "test.yaml"))).samples[0].stages[2]
    assert reload.status == "stopped" and reload.stats["n_steps"] <= 2, reload.message
    assert "cannot be held" in reload.message
    assert reload.stats["newton_failures"] <= 3 * GRID_FAILED_SOLVES
    assert reload.stats["method_used"].startswith("LSODA (fallback of odeint")


def test_the_full_tensor_element_decides_no_level_at_a_stage_start():
    """Simple shear after a creep hold: the tensor element runs every stage on one level, so
    no stage is decided at its start (it has no level transfer; its T_g is not y[6]) -- a
    reviewer's case that crashed with AttributeError."""
    stages = ("- name: load\n  control: {axial: {strain_rate: 1e-4 /s}, radial: "
              "{strain_rate: 0 /s}}\n  until: [{variable: eps_a, rises_to: 0.5 %}]\n"
              + HOLD % "1 h"
              + "- name: shear\n  control: {simple_shear: {rate: 1e-3 /s, normal_stress: hold}}"
              "\n  duration: 10 s\n  output: {points: 5}\n")
    text = protocol_text("s:\n  density: {void_ratio: 0.80}\n  stress: {isotropic: 500 kPa}\n",
                         stages, parameter_set="I")
    scene = build_scene(parse_protocol_text(text, "test.yaml"))
    assert not any(sl.at_start for sl in scene.stage_levels)
    assert len({sl.name for sl in scene.stage_levels}) == 1
    result = run_scene(scene)
    assert len(result.samples[0].stages) == 3
    assert all(st.stats["level"] == scene.stage_levels[0].name
               for st in result.samples[0].stages)


def test_compare_levels_starts_from_the_levels_that_ran():
    """--compare-levels on the programme whose reload is decided hypoplastic at its start:
    the reload is compared hypoplastic -> relaxational (the level that ran, one richer), not
    relaxational -> dense_flow (the plan's), where it would stop at its first step."""
    from gsh_lab.compare import compare_levels

    text = protocol_text("s:\n  density: {void_ratio: 0.80}\n  stress: {isotropic: 500 kPa}\n",
                         LOAD.replace("1 %", "3 %") + HOLD % "1 h"
                         + RELOAD.replace("1.5 %%", "4 %%") % "", parameter_set="I")
    scene = build_scene(parse_protocol_text(text, "test.yaml"))
    cmp = compare_levels(scene, parameter_set=None)
    assert cmp.stage_levels[2] == ("reload", "hypoplastic", "relaxational"), cmp.stage_levels
    reload = cmp.rich_result.samples[0].stages[2]
    assert reload.stats["level"] == "relaxational"


def test_validate_warns_of_a_frozen_sample_and_a_start_from_rest():
    hold_first = build_scene(_protocol(HOLD % "1 s" + RELOAD % ""))
    assert any(w.startswith("stages[0] (hold) starts with T_g = 0 and has no T_a") and
               "Fix: give the sample a T_g0" in w for w in predicted_problems(hold_first))
    rest = _protocol(LOAD.replace("  output", "  level: relaxational\n  output"))
    scene = build_scene(rest)
    assert any("stages[0] (load) will likely stop at its first step" in w
               for w in predicted_problems(scene)), predicted_problems(scene)
    assert any("sample 's': no strain rates hold its stresses at the start" in w
               for w in predicted_problems(scene))  # the run's own start check, done early
    stage = run_scene(scene).samples[0].stages[0]  # and it does
    assert stage.status == "stopped" and stage.stats["n_steps"] <= 2


def test_no_warning_for_the_shipped_protocols():
    """No false alarms: every shipped protocol runs, so none is predicted to stop."""
    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.resources import shipped_files

    for name in shipped_files("protocols"):
        assert predicted_problems(build_scene(load_protocol(name))) == [], name


def test_the_full_tensor_element_runs_one_level():
    shear = ("- name: shear\n  control: {simple_shear: {rate: 1e-3 /s, height: hold}}\n"
             "  until: [{variable: gamma_xy, rises_to: 1 %}]\n"
             "- name: rest\n  control: {simple_shear: {rate: 0 /s, height: hold}}\n"
             "  duration: 1 s\n")
    scene = build_scene(_protocol(shear, overrides="T_alpha: 0"))
    assert _levels(scene) == ["relaxational", "relaxational"]
    assert "full-tensor element runs every stage on one level" in scene.stage_levels[0].reason


def test_compare_levels_stage_by_stage():
    from gsh_lab.compare import compare_levels

    scene = build_scene(_protocol(LOAD + HOLD % "0.01 s", overrides="T_alpha: 0"))
    cmp = compare_levels(scene, overrides={"T_alpha": "0"})
    assert cmp.stage_levels == [("load", "hypoplastic", "relaxational"),
                                ("hold", "relaxational", "dense_flow")]
    assert (cmp.lean, cmp.rich) == ("relaxational", "dense_flow")
    assert [sl.name for sl in cmp.rich_result.scene.stage_levels] == ["relaxational",
                                                                      "dense_flow"]
    table = cmp.table()
    assert "per stage: load hypoplastic -> relaxational, hold relaxational -> dense_flow" in table
    # the heading names what was compared, not the scene's richest level alone
    assert table.splitlines()[0].startswith("each stage on its next richer level: cost x")
    assert {st for _, st, _ in cmp.differences} == {"load", "hold"}
    assert math.isfinite(cmp.wall_ratio)
