"""Protocol -> scene: everything resolved and checked before anything is solved.

A :class:`Scene` holds the resolved parameter set, the model level chosen for
each stage (and why), the solver settings, and for every sample its initial
state. Building it is where physics-aware input checks happen (initial density
inside ``(rho_lp, rho_cp)``, initial stress inside the yield surface,
``alpha < 1``), so a bad protocol fails with exit code 2 before any output.

Model-level rule ("model no more than a scene needs"), per stage
-----------------------------------------------------------------
``model: auto`` picks for **each stage** the least level that covers it
(:func:`choose_stage_levels`); ``Scene.level`` is the richest of them, the one
that would cover the whole protocol at once. A stage runs on:

* **hypoplastic** -- it is driven by a strain rate or a stress rate on at
  least one component, has no ambient temperature ``T_a``, and shears in the
  hypoplastic range: ``f0 rate >= 100 max(T_alpha, gamma0/gamma1)`` (where
  ``alpha`` is saturated to 1 % and ``h = 1`` to 1 %; 1e-8 /s with the
  illustrative values), or ``rate >= 1e-5 /s`` for a set without those values.
  The rate is that of ``T_c``, ``sqrt(v_s^2 + (zeta1/eta1) v_ll^2)``, where all
  components are strain controlled (so isotropic compression counts as slow);
  the largest imposed strain rate where some are (a measure's volume rate
  included); and ``|stress rate|/K`` (``K`` the initial tangent modulus) for
  stages driven by stress rates only. The first stage also needs the samples
  to start without a granular temperature of their own (``T_g0``,
  ``at_rest``: states of the relaxational level).
* **relaxational** -- otherwise: a held stress with no driving rate (creep,
  relaxation), any ``T_a`` (vibration, tapping), a sample's ``T_g0`` or ``at_rest``
  (first stage), rates below the hypoplastic range (the quasi-elastic regime),
  or a loading device (soft spring, step motor: the paper's point is the
  ``T_g`` they excite; forcing hypoplastic then only warns). ``T_g`` then has its
  own dynamics [Tg2]. Also a stage the rule would put on the hypoplastic level
  whose incoming ``T_g`` (:func:`predicted_temperatures`: after a long hold, or
  a slow stage) is too low for alpha to be saturated (``T_g < 49 T_alpha``, see
  "Level changes"): it runs relaxational as a whole, so that alpha's
  re-saturation at its start is followed.
* **dense_flow** -- it shears so fast, or is agitated so strongly, that the
  kinetic pressure matters: ``e_p(rho_0) rate^2 >= DENSE_FLOW_FRACTION p_0`` (1e-3)
  or ``g_p(rho_0) T_a^2 >= DENSE_FLOW_FRACTION p_0`` for some sample (initial
  density ``rho_0`` and mean stress ``p_0``; ``e_p = g_p f^2`` of [3b-17], ``rate``
  as above; ``P_T = g_p T_g^2`` [2b-5, gc5] with ``T_g = T_a``). With the shipped
  illustrative values that is about 1e3 /s at 500 kPa (set I), or ``T_a`` about
  500 to 1000 (in units of ``f0`` /s; rho/rho_cp 0.93 to 0.80) at 100 kPa --
  tapping at the agitation of rapid dense flow; the ``T_a`` of the relaxational
  tapping and vibration scenes (1e-4) gives ``P_T`` some 1e-17 of ``p_0``. Needs the
  set's dense-flow parameters (``b0_rho_cp, b1_rho_cp, a_b1, eta10_over_b0_rho_cp``);
  without them the row does not apply. It covers everything the relaxational level does.

A stage may name its own level (``level:``), the protocol one for every stage
(``model.level``), and ``--level`` forces every stage (it takes precedence over
both). Forcing ``hypoplastic`` on a stage that needs ``T_g`` dynamics (held
stress without a driving rate, ``T_a``, ``T_g0`` on the first stage) is refused;
forcing it at low rates is allowed with a warning. The full-tensor element
(simple shear) runs every stage on one level, the richest any stage needs. Each
stage's level and why is stored in the result file (stage attributes ``level``,
``level_reason``; ``/model`` ``levels``).

Level changes: how the state crosses from one stage's level to the next
------------------------------------------------------------------------
The state of each level is the strain, the elastic strain and (relaxational,
dense flow) ``T_g``. At a change (:func:`gsh_lab.lab.transfer_state`):

* strain and density are carried unchanged;
* ``T_g``: hypoplastic -> relaxational or dense flow starts from ``T_g = f|v_s|``
  of the rates at the end of the stage before (what the hypoplastic level says
  ``T_g`` is), so ``T_g`` does not jump; it then settles within ``1/(R_T T_g)``
  onto the relaxational ``T_c`` (``h`` and the ``zeta1 v_ll^2`` source, ~1 %).
  Relaxational or dense flow -> hypoplastic drops ``T_g`` (algebraic there) and
  takes alpha at its saturated value ``alpha_bar``. Relaxational <-> dense flow
  carry ``T_g``;
* the stress is kept: alpha changes from ``alpha(T_g)`` to ``alpha_bar`` (or
  back), and ``P_T`` appears or vanishes on dense flow, so the elastic strain is
  solved anew on the new level for the same stress -- where alpha alone changes
  it is scaled by ``k^(2/3)``, ``k = (1 - alpha_old)/(1 - alpha_new)`` (the elastic
  stress [2b-2a] is homogeneous of degree 3/2 in it at fixed density), its
  direction and ``u_s/Delta`` kept. Held stresses thus hold across the change
  (a stage after it holds what the stage before ended with).
* **Tolerance**: a change is refused -- the stage stops with the reason and the
  fix, exit 1 -- where alpha would change by more than
  :data:`TRANSFER_ALPHA_TOLERANCE` (2 %) of ``alpha_bar``, i.e. ``T_g < 49
  T_alpha`` (the elastic strain would then jump by more than about 1.3 %
  alpha_bar/(1 - alpha): a sudden strain the levels do not model), or where
  ``P_T`` would change by more than ``DENSE_FLOW_FRACTION p``. 2 % is twice the
  1 % saturation the rule trusts the hypoplastic level with, because the rule's
  rate is only a scale of ``T_c/f`` (``v_s`` is 0.82 of the axial rate in
  oedometric compression). Each stage records ``level_transfer``,
  ``alpha_change``, ``elastic_strain_change`` and ``stress_jump``.

Why a stage whose incoming alpha is not saturated runs relaxational as a whole
(rather than switching levels inside it, or refusing): a stage's record holds
one level, and the cost is that of one relaxational stage. Switching to the
hypoplastic level once alpha has re-saturated would need a run-time criterion
and two levels in one stage's output; refusing would stop a protocol the
relaxational level can follow (under strain control).

Which of the two a rule-chosen stage after a ``T_g`` stage runs (``T_alpha >
0``) is decided at its start, on the ``T_g`` the sample actually has
(:attr:`StageLevel.at_start`; the stage's ``level_reason`` says so): hypoplastic
where alpha is within the tolerance of saturation, else relaxational. The
prediction of the incoming ``T_g`` (:func:`predicted_temperatures`) uses the
fastest decay a held stress allows (``r_T <= R_T``, [3b-9]), a lower bound: a
creeping sample feeds ``T_g`` through its own creep rate (a 1 h creep hold of set
I after loading at 1e-4 /s ends at ``T_g = 1.3e-8``, 57 times the predicted
2.3e-10). Decided on the prediction, such a stage ran relaxational and, holding a
stress, stopped at its first step, where the hypoplastic level runs it to the end.
``gsh-lab validate`` prints the predicted level ("decided at the stage start") and
warns on the prediction; ``/model`` records the planned levels and each stage the
one it ran. Where a forced level meets an unsaturated alpha, the run-time check
above still refuses a change beyond the tolerance. Under held stresses with
``T_alpha > 0`` the relaxational level cannot follow the re-saturation either
(alpha rises within ``1/(R_T T_c)`` faster than any strain rate can compensate:
the stage stops at its first step); :func:`predicted_problems` warns of that, and
of holds in which ``T_g`` falls below ``T_alpha`` -- the paper's creep [3b-10]
keeps alpha saturated (``T_alpha = 0``), which avoids both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.material.parameters import ParameterSet, load_parameter_set
from gsh_lab.models import LEVELS
from gsh_lab.models.base import ModelLevel
from gsh_lab.protocol.schema import Protocol, SampleSpec, StageSpec
from gsh_lab.solver.methods import DEFAULT_METHOD, METHODS


@dataclass(frozen=True)
class StageLevel:
    """The model level one stage runs on: ``name``, ``reason`` (why), and ``forced`` (asked
    for by ``--level``, the protocol's ``model.level`` or the stage's ``level:``, rather
    than chosen by the rule)."""

    name: str
    reason: str
    forced: bool = False
    #: chosen by the rule after a stage with T_g dynamics, and needing no more than the
    #: hypoplastic level itself: the run decides at the stage start, on the T_g the sample
    #: actually has, between hypoplastic (alpha saturated) and relaxational (module
    #: docstring, "Level changes"); ``name`` is the rule's prediction
    at_start: bool = False


@dataclass
class SamplePlan:
    spec: SampleSpec
    x0: float  # rho/rho_cp at the start
    void_ratio0: float
    y0: np.ndarray  # initial state of the model level


@dataclass
class Scene:
    protocol: Protocol
    params: ParameterSet
    level: ModelLevel
    level_reason: str
    method: str
    method_reason: str
    rtol: float
    atol: float
    samples: list[SamplePlan]
    stages: tuple[StageSpec, ...]
    warnings: list[str] = field(default_factory=list)
    #: the level of each stage (protocol order) and why; ``level`` above is the richest of
    #: them, ``level_reason`` the summary
    stage_levels: list[StageLevel] = field(default_factory=list)
    #: the level objects by name, one per level some stage runs on
    levels: dict[str, ModelLevel] = field(default_factory=dict)
    #: the method was chosen automatically: the default grid method runs the stages whose end
    #: is known in advance (a duration, or an until condition on time or on a driven strain,
    #: and no other until condition); other stages use its fallback, whose stepping loop
    #: locates an end per step
    auto_method: bool = False

    @property
    def solver_settings(self) -> dict:
        s = self.protocol.solver
        return {
            "method": self.method,
            "method_reason": self.method_reason,
            "rtol": self.rtol,
            "atol": self.atol,
            "tolerance_safety": METHODS[self.method].safety,
            "integrator_rtol": METHODS[self.method].safety * self.rtol,
            "integrator_atol": METHODS[self.method].safety * self.atol,
            "max_steps": s.max_steps,
            "constraint_stabilization": s.constraint_stabilization,
            "jacobian": "symbolic (generated) on the axisymmetric fast path; elsewhere exact "
            "by the implicit function theorem on generated partials (complex step where a "
            "kernel floor is active); per stage in its 'jacobian' attribute"
            if METHODS[self.method].uses_jacobian else "not used",
            "fast_path": s.fast_path,
            "stiffness_check": (s.stiffness_check if METHODS[self.method].stiffness_limit
                                else "not used (an implicit or stiff method)"),
            "pace_check": s.pace_check,
        }


def stage_is_driven(stage: StageSpec) -> bool:
    """True if some component (or measure) has a non-zero strain rate or stress rate."""
    return any(
        c.kind in ("strain_rate", "stress_rate", "spring") and c.value not in (None, 0.0)
        for c in (*stage.controls, *(m.control for m in stage.measures))
    )


HYPOPLASTIC_MARGIN = 100.0
QUASI_STATIC_RATE = 1e-5  # 1/s: the paper's guess for the top of the quasi-elastic regime


def hypoplastic_min_rate(params: ParameterSet) -> float:
    """Smallest strain rate [1/s] the hypoplastic level is trusted at (module docstring)."""
    Ta, g, f0 = params.get("T_alpha"), params.get("gamma0_over_gamma1"), params.get("f0")
    if Ta is None or g is None or f0 is None:
        return QUASI_STATIC_RATE
    return HYPOPLASTIC_MARGIN * max(Ta, g) / f0


def _stage_shear_rate(stage: StageSpec, params: ParameterSet, moduli: list[float]) -> float | None:
    """A shear-rate scale [1/s] of a stage, to compare with the hypoplastic range.

    All components strain controlled: ``sqrt(v_s^2 + (zeta1/eta1) v_ll^2)`` of the imposed
    rates (what sets ``T_c``). Some strain controlled: the largest imposed rate. Driven by
    stress rates only: ``|stress rate| / K``, ``K`` the smallest initial tangent modulus of
    the samples (an estimate). None if nothing drives the stage.
    """
    xx, yy, zz = stage.controls
    if xx.kind == "volume":
        rates = [-zz.value / 2.0, -zz.value / 2.0, zz.value]
    else:
        rates = [c.value if c.kind == "strain_rate" else None for c in stage.controls]
    known = [r for r in rates if r is not None]
    if len(known) == 3:
        vll = sum(known)
        vs2 = sum((r - vll / 3.0) ** 2 for r in known)
        return math.sqrt(vs2 + (params.get("zeta1_over_eta1") or 0.0) * vll**2)
    known += [m.control.value for m in stage.measures if m.measure == "volume"]  # imposed too
    if any(known):
        return max(abs(r) for r in known)
    stress_rates = [abs(c.value) for c in (*stage.controls, *(m.control for m in stage.measures))
                    if c.kind == "stress_rate" and c.value]
    if stress_rates and moduli:
        return max(stress_rates) / min(moduli)
    return None


def _initial_moduli(protocol: Protocol, params: ParameterSet) -> list[float]:
    """``dP/dDelta = 1.5 (1 - alpha_bar) B sqrt(Delta0)`` of each sample at its start."""
    from gsh_lab.material.critical import coefficients

    out = []
    for spec in protocol.samples:
        try:
            x0 = _initial_density(spec, params, "")
            c = coefficients(params, x0)
            p0 = sum(spec.stress) / 3.0
            if not p0 > 0.0:
                continue  # an unjammed sample (Delta0 = 0): no initial modulus to scale by
            D0 = (p0 / ((1.0 - c.alpha) * c.B)) ** (2.0 / 3.0)
            out.append(1.5 * (1.0 - c.alpha) * c.B * math.sqrt(D0))
        except (InputError, ArithmeticError, ValueError, TypeError):
            continue  # the sample's own checks report it
    return out


#: the dense-flow level is needed where the kinetic pressure reaches this fraction of p_0
DENSE_FLOW_FRACTION = 1e-3


def dense_flow_requirements(protocol: Protocol, params: ParameterSet) -> list[tuple[str, str]]:
    """Stages fast enough that ``P_T = e_p rate^2`` -- or agitated enough that
    ``P_T = g_p T_a^2`` -- reaches :data:`DENSE_FLOW_FRACTION` of a sample's initial mean
    stress: ``(path, reason)`` (module docstring)."""
    return [r for per_stage in _dense_flow_by_stage(protocol, params) for r in per_stage]


def _dense_flow_by_stage(protocol: Protocol, params: ParameterSet) -> list[list[tuple[str, str]]]:
    """:func:`dense_flow_requirements`, one list per stage."""
    from gsh_lab.models.dense_flow import (
        DENSE_FLOW_PARAMETERS,
        dense_flow_coefficients,
        kinetic_pressure_coefficient,
    )

    needed = DENSE_FLOW_PARAMETERS + ("f0", "a_b")
    if any(params.get(name) is None for name in needed):
        return [[] for _ in protocol.stages]
    starts = []
    for spec in protocol.samples:
        try:
            x0 = _initial_density(spec, params, "")
        except InputError:
            continue  # the sample's own checks report it
        if params.rho_lp_ratio < x0 < 1.0:  # outside the window: build_scene reports it
            p0 = sum(spec.stress) / 3.0
            if not p0 > 0.0:  # unjammed (no stress yet): compare with the critical P_c it jams to
                from gsh_lab.material.critical import critical_state

                try:
                    p0 = critical_state(params, x0).P_c
                except (ArithmeticError, ValueError, TypeError):
                    continue  # e.g. alpha_bar >= 1: build_scene reports it
                if not p0 > 0.0:
                    continue
            starts.append((x0, p0))
    moduli = _initial_moduli(protocol, params)
    out = []
    for stage in protocol.stages:
        here: list[tuple[str, str]] = []
        out.append(here)
        rate = _stage_shear_rate(stage, params, moduli)
        if rate:
            for x0, p0 in starts:
                ratio = dense_flow_coefficients(x0, params.values)[0] * rate**2 / p0
                if ratio >= DENSE_FLOW_FRACTION:
                    here.append((f"{stage.path}.control", f"{stage.path} ({stage.name}) shears "
                                 f"at about {rate:.3g} /s, where P_T = e_p rate^2 reaches "
                                 f"{ratio:.2g} of p0 (>= {DENSE_FLOW_FRACTION:g})"))
                    break
        if stage.T_a > 0.0:  # an agitation strong enough for its seismic pressure [gc5]
            for x0, p0 in starts:
                ratio = kinetic_pressure_coefficient(x0, params.values)[0] * stage.T_a**2 / p0
                if ratio >= DENSE_FLOW_FRACTION:
                    here.append((f"{stage.path}.T_a", f"{stage.path} ({stage.name}) has "
                                 f"T_a = {stage.T_a:.3g}, whose P_T = g_p T_a^2 reaches "
                                 f"{ratio:.2g} of p0 (>= {DENSE_FLOW_FRACTION:g})"))
                    break
    return out


def stage_requirements(protocol: Protocol, params: ParameterSet
                       ) -> list[list[tuple[str, str, bool, str]]]:
    """Why each stage needs more than the hypoplastic level, one list per stage (protocol
    order): ``(path, reason, hard, level)``, ``level`` the one the reason asks for
    (``relaxational`` or ``dense_flow``). ``hard`` requirements cannot be represented on
    the hypoplastic level at all. A sample's own ``T_g0`` (or ``at_rest``) is a state of
    the relaxational level: it belongs to the first stage, where the sample starts."""
    v_min = hypoplastic_min_rate(params)
    moduli = _initial_moduli(protocol, params)
    dense = _dense_flow_by_stage(protocol, params)
    out = []
    for i, stage in enumerate(protocol.stages):
        here = []
        where = f"{stage.path} ({stage.name})"
        if not stage_is_driven(stage):
            here.append((f"{stage.path}.control", f"{where} has no driving rate: a held stress "
                         "relaxes through T_g (creep)", True, "relaxational"))
        if stage.T_a > 0.0:
            here.append((f"{stage.path}.T_a", f"{where} has an ambient temperature T_a", True,
                         "relaxational"))
        if stage.device:  # soft spring / step motor: the T_g they excite matters
            here.append((f"{stage.path}.control", f"{where} has a loading device "
                         f"({stage.device.replace('_', ' ')}): its T_g history matters", False,
                         "relaxational"))
        rate = _stage_shear_rate(stage, params, moduli)
        if rate is not None and rate < v_min:
            here.append((f"{stage.path}.control", f"{where} shears at about {rate:.3g} /s, "
                         f"below the hypoplastic range (>= {v_min:g} /s)", False,
                         "relaxational"))
        if i == 0:
            for sample in protocol.samples:
                if sample.preparation == "at_rest" or sample.T_g0:
                    what = "at rest" if sample.preparation == "at_rest" else "with its own T_g0"
                    here.append((f"samples.{sample.name}", f"sample '{sample.name}' starts "
                                 f"{what} (a state of the relaxational level)", True,
                                 "relaxational"))
        here.extend((path, why, False, "dense_flow") for path, why in dense[i])
        out.append(here)
    return out


def level_requirements(protocol: Protocol, params: ParameterSet) -> list[tuple[str, str, bool]]:
    """Why a scene needs more than the hypoplastic level: ``(path, reason, hard)``, every
    stage's :func:`stage_requirements` in one list."""
    return [(path, why, hard) for here in stage_requirements(protocol, params)
            for path, why, hard, _ in here]


def _summarise(reasons: list[str], keep: int = 3) -> str:
    """Join reasons, listing at most ``keep`` of those that differ only in their stage
    (e.g. the 40 pause stages of a step motor) and counting the rest."""
    import re

    groups: dict[str, list[str]] = {}
    for r in reasons:
        groups.setdefault(re.sub(r"stages\[\d+\] \([^)]*\) ", "", r), []).append(r)
    out = []
    for members in groups.values():
        out.extend(members[:keep])
        if len(members) > keep:
            out.append(f"... and {len(members) - keep} more stage(s) alike")
    return "; ".join(out)


HYPOPLASTIC_REASON = ("driven at hypoplastic rates, with no ambient temperature and no "
                      "initial T_g: the rate-independent hypoplastic level covers it")


def _level_from(needs: list[tuple[str, str, bool, str]]) -> tuple[str, str]:
    """The least level a list of requirements asks for, and why."""
    dense = [(path, why) for path, why, _, level in needs if level == "dense_flow"]
    if dense:
        sheared = any(path.endswith(".control") for path, _ in dense)
        what = ("the kinetic pressure and the viscous stress matter" if sheared
                else "the kinetic pressure matters")
        return "dense_flow", f"{what}: " + "; ".join(r for _, r in dense)
    if needs:
        return "relaxational", "T_g dynamics needed: " + _summarise([r for _, r, _, _ in needs])
    return "hypoplastic", HYPOPLASTIC_REASON


#: the level rule takes alpha as saturated where alpha/alpha_bar = T_g/(T_alpha + T_g) is
#: within this fraction of 1 (T_g >= 49 T_alpha); a level change beyond it is refused
TRANSFER_ALPHA_TOLERANCE = 2.0 / HYPOPLASTIC_MARGIN


def _decayed(T0: float, rate: float, g: float, duration: float | None) -> float:
    """``T_g`` after ``duration`` [s] of free decay ``dT/dt = -rate (T^2 + g T)`` ([Tg2] at
    ``T_c = T_a = 0``; with ``rate = R_T/h^2`` the fastest decay a held stress allows: [3b-9]
    has ``r_T = R_T (1 - u_s^2/u_c^2) <= R_T``): ``T0/(1 + rate T0 t)`` [3b-10] for ``g = 0``,
    else ``g / ((1 + g/T0) exp(rate g t) - 1)``. No duration (an until condition): 0."""
    if duration is None or T0 <= 0.0:
        return 0.0
    if math.isinf(T0):
        T0 = 1e300
    if g <= 0.0:
        return T0 / (1.0 + rate * T0 * duration)
    z = rate * g * duration
    return 0.0 if z > 700.0 else g / ((1.0 + g / T0) * math.exp(z) - 1.0)


def predicted_temperatures(protocol: Protocol, params: ParameterSet,
                           first_level: str) -> list[float]:
    """The ``T_g`` [units of f0/s] each stage starts with, as the protocol lets one predict
    it (the smallest over the samples; ``inf``: alpha saturated, a consolidated sample that
    starts on the hypoplastic level). A sample starts with its ``T_g0`` (0 at rest, or when
    its first stage runs relaxational without one); a driven stage ends near its ``T_c =
    sqrt((f rate)^2 + T_a^2)`` (``rate`` as the level rule reads it; ``T_g`` reaches it
    within ``1/(R_T T_c)``); a stage without a driving rate lets ``T_g`` decay as
    :func:`_decayed` (towards ``T_a`` if it has one). Without the relaxational parameters:
    ``inf`` throughout."""
    n = len(protocol.stages)
    names = ("f0", "R_T0", "a_b", "gamma0_over_gamma1", "T_alpha")
    if any(params.get(k) is None for k in names):
        return [math.inf] * n
    p = params.values
    moduli = _initial_moduli(protocol, params)
    worst = [math.inf] * n
    for spec in protocol.samples:
        try:
            x0 = _initial_density(spec, params, "")
        except InputError:
            continue
        if not 0.0 < x0 < 1.0:
            continue
        r = 1.0 - x0
        f = p["f0"] * r ** (0.5 * (p["a_gamma"] - p["a_eta"]))
        Rr = p["R_T0"] * r ** (-(p["a_gamma"] + p["a_b"])) / x0  # R_T/h^2 of [Tg2]
        g = p["gamma0_over_gamma1"]
        if spec.preparation == "at_rest":
            T = 0.0
        elif spec.T_g0 is not None:
            T = spec.T_g0
        else:
            T = math.inf if first_level == "hypoplastic" else 0.0
        for i, stage in enumerate(protocol.stages):
            worst[i] = min(worst[i], T)
            rate = _stage_shear_rate(stage, params, moduli) if stage_is_driven(stage) else None
            if rate:
                v = f * rate
                T = math.sqrt((-0.5 * g + math.sqrt(0.25 * g * g + v * v)) ** 2 + stage.T_a**2)
            elif stage.T_a > 0.0:
                T = max(stage.T_a, _decayed(T, Rr, g, stage.duration))
            else:
                T = _decayed(T, Rr, g, stage.duration)
    return worst


def unsaturated(T: float, params: ParameterSet) -> bool:
    """Is alpha at ``T_g = T`` further from alpha_bar than :data:`TRANSFER_ALPHA_TOLERANCE`?"""
    Ta = params.get("T_alpha") or 0.0
    return Ta > 0.0 and Ta / (Ta + T) > TRANSFER_ALPHA_TOLERANCE


def choose_stage_levels(protocol: Protocol, params: ParameterSet) -> list[tuple[str, str]]:
    """The model-level rule per stage (module docstring): ``(level, reason)`` for each stage
    of the protocol, the least level that stage needs -- the incoming state included: a
    stage the rule would put on the hypoplastic level runs relaxational where it starts
    with a ``T_g`` (:func:`predicted_temperatures`) too low for alpha to be saturated."""
    out = [_level_from(needs) for needs in stage_requirements(protocol, params)]
    T_in = predicted_temperatures(protocol, params, out[0][0] if out else "hypoplastic")
    for i, (level, _) in enumerate(out):
        if level == "hypoplastic" and i > 0 and unsaturated(T_in[i], params):
            before = protocol.stages[i - 1]
            st = protocol.stages[i]
            out[i] = ("relaxational", (
                f"T_g dynamics needed: {st.path} ({st.name}) starts with T_g of about "
                f"{T_in[i]:.2g} (after {before.name}), below {1 / TRANSFER_ALPHA_TOLERANCE - 1:g} "
                "T_alpha: alpha is not saturated at its start and re-saturates in it"))
    return out


def choose_level(protocol: Protocol, params: ParameterSet) -> tuple[str, str]:
    """The least level that covers every stage at once (the richest of
    :func:`choose_stage_levels`), and why: ``(level, reason)``."""
    level, reason = _level_from([r for here in stage_requirements(protocol, params)
                                 for r in here])
    if level == "hypoplastic":
        reason = "every stage is " + HYPOPLASTIC_REASON
    return level, reason


def _initial_density(spec: SampleSpec, params: ParameterSet, path: str) -> float:
    kind, value = spec.density.kind, spec.density.value
    if kind == "density_ratio":
        return value
    if kind == "void_ratio":
        return params.density_ratio_from_void_ratio(value)
    e_min, e_max = params.get("void_ratio_min"), params.get("void_ratio_max")
    if e_min is None or e_max is None:
        raise InputError(
            f"relative density needs void_ratio_min and void_ratio_max in parameter set "
            f"'{params.name}'; give void_ratio or density_ratio instead",
            path=path,
        )
    return params.density_ratio_from_void_ratio(e_max - value * (e_max - e_min))


def _resolve_stage_levels(protocol: Protocol, params: ParameterSet, level: str | None,
                          names: list[str] | None) -> tuple[list[StageLevel], list[str]]:
    """Each stage's level: ``--level`` (``level``) for every stage, else ``names`` (one per
    stage), else the stage's own ``level:``, else the protocol's ``model.level``, else the
    rule (:func:`choose_stage_levels`). Forcing ``hypoplastic`` where a stage needs ``T_g``
    dynamics is refused, at low rates it warns. On the full-tensor element every stage
    runs the richest of these levels."""
    from gsh_lab.models.tensor import uses_tensor_element

    src = protocol.source
    auto = choose_stage_levels(protocol, params)
    needs = stage_requirements(protocol, params)
    if level is not None and level != "auto" and level not in LEVELS:
        raise InputError(f"unknown model level '{level}'; known: auto, {', '.join(LEVELS)}",
                         "command line", "--level")
    if level is None and protocol.model.level != "auto" and protocol.model.level not in LEVELS:
        raise InputError(f"unknown model level '{protocol.model.level}'; known: auto, "
                         f"{', '.join(LEVELS)}", src, "model.level")
    out, warnings = [], []
    for i, stage in enumerate(protocol.stages):
        if level is not None and level != "auto":
            name, where = level, "on the command line (--level)"
        elif names is not None:
            name, where = names[i], "by the level comparison"
        elif stage.level is not None and level is None:
            name, where = stage.level, f"by the stage ({stage.path}.level)"
        elif protocol.model.level != "auto" and level is None:
            name, where = protocol.model.level, "in the protocol (model.level)"
        else:
            prev = out[-1] if out else None  # (its level, or one decided at its start)
            decide = (prev is not None and (prev.name != "hypoplastic" or prev.at_start)
                      and bool(params.get("T_alpha"))
                      and _level_from(needs[i])[0] == "hypoplastic")
            out.append(StageLevel(*auto[i], at_start=decide))
            continue
        if name == "hypoplastic":
            for path, why, hard, _ in needs[i]:
                if hard:
                    fix = (" -- without --level (or model.level) every stage runs on the "
                           "least level it needs" if "stage" not in where else "")
                    raise InputError(f"{why}: the hypoplastic level cannot describe it (use "
                                     f"the relaxational level){fix}", src, path)
                warnings.append(f"{why}; the hypoplastic level is used as requested")
        out.append(StageLevel(name, f"requested explicitly {where}", True))
    if uses_tensor_element(protocol.stages) and len({sl.name for sl in out}) > 1:
        richest = max((sl.name for sl in out), key=list(LEVELS).index)
        out = [StageLevel(richest, f"{sl.reason} (the full-tensor element runs every stage on "
                          f"one level, the richest any stage needs: {richest})", sl.forced)
               if sl.name != richest else StageLevel(sl.name, sl.reason, sl.forced)
               for sl in out]  # (one level for every stage: none decided at its start)
    return out, warnings


def _level_instances(protocol: Protocol, params: ParameterSet,
                     stage_levels: list[StageLevel]) -> dict[str, ModelLevel]:
    """One level object per level some stage runs on. ``model.options`` are checked against
    the richest of them (each richer level knows its leaner ones' options); each level gets
    the options it declares."""
    names = {sl.name for sl in stage_levels}
    if any(sl.at_start for sl in stage_levels):  # (both candidates of a stage start)
        names |= {"hypoplastic", "relaxational"}
    names = sorted(names, key=list(LEVELS).index)
    options = protocol.model.options
    out = {}
    for name in reversed(names):  # the richest first: it refuses unknown options
        cls = LEVELS[name]
        mine = options if name == names[-1] else {k: v for k, v in options.items()
                                                    if k in cls.OPTIONS}
        try:
            out[name] = cls(params, mine)
        except InputError as exc:
            raise InputError(exc.message, protocol.source, exc.path) from None
    return {name: out[name] for name in names}


def _scene_reason(protocol: Protocol, stage_levels: list[StageLevel]) -> str:
    """The file-level summary: why the richest level is needed (the reasons of every stage
    on a richer level than hypoplastic, each said once), then which stage runs on which
    level where they differ."""
    names = sorted({sl.name for sl in stage_levels}, key=list(LEVELS).index)
    reasons = list(dict.fromkeys(sl.reason for sl in stage_levels
                                 if sl.reason != HYPOPLASTIC_REASON))
    if not reasons:
        return "every stage is " + HYPOPLASTIC_REASON
    heads, parts = [], []
    for r in reasons:
        head, sep, rest = r.partition(": ")
        if sep and head in ("T_g dynamics needed", "the kinetic pressure matters",
                            "the kinetic pressure and the viscous stress matter"):
            heads.append(head)
            parts.extend(rest.split("; "))
        else:
            parts.append(r)
    head = max(heads, key=len) + ": " if heads else ""
    text = head + _summarise(list(dict.fromkeys(parts)))
    if len(names) == 1:
        return text
    by_level: dict[str, list[str]] = {}
    for st, sl in zip(protocol.stages, stage_levels):
        by_level.setdefault(sl.name, []).append(st.name)
    listed = []
    for name in names:
        stages = by_level[name]
        shown = ", ".join(stages[:6]) + (f" and {len(stages) - 6} more" if len(stages) > 6
                                         else "")
        listed.append(f"{name} for {shown}")
    how = ("per stage" if any(sl.forced for sl in stage_levels)
           else "per stage, the least level each needs")
    return f"{text}; {how}: {'; '.join(listed)}"


def build_scene(
    protocol: Protocol,
    parameter_set: str | ParameterSet | None = None,
    overrides: dict[str, str] | None = None,
    level: str | None = None,
    method: str | None = None,
    rtol: float | None = None,
    stage_level_names: list[str] | None = None,
) -> Scene:
    """Resolve a protocol into a runnable scene; raises InputError on any bad input.

    ``parameter_set``, ``overrides``, ``level``, ``method`` and ``rtol`` come
    from the command line and take precedence over the protocol (``level`` forces every
    stage). ``parameter_set`` may also be an already loaded :class:`ParameterSet` (used
    instead of the protocol's; its overrides still apply). ``stage_level_names`` (one
    level name per stage) forces each stage's level, as ``--compare-levels`` does.
    """
    src = protocol.source
    try:
        if isinstance(parameter_set, ParameterSet):  # pre-loaded (e.g. once per sweep worker)
            params = parameter_set
        else:
            params = load_parameter_set(
                parameter_set or protocol.material.parameter_set, protocol.material.base_dir
            )
    except InputError as exc:
        if exc.source:
            raise
        where = "command line: --params" if parameter_set else None
        raise InputError(exc.message, where or src, None if parameter_set else
                         "material.parameter_set") from None
    if protocol.material.overrides:
        try:
            params = params.with_overrides(protocol.material.overrides, src)
        except InputError as exc:
            where = f"material.overrides.{exc.path or ''}".rstrip(".")
            raise InputError(exc.message, src, where) from None
    if overrides:
        params = params.with_overrides(overrides, "command line")
    from gsh_lab.material.waves import check_wave_request

    check_wave_request(protocol, params)  # outputs: [waves] needs grain_density, fixed axes

    stage_levels, forced_warnings = _resolve_stage_levels(protocol, params, level,
                                                          stage_level_names)
    levels = _level_instances(protocol, params, stage_levels)
    order = list(LEVELS)
    richest = max((sl.name for sl in stage_levels), key=order.index)
    model = levels[richest]
    reason = _scene_reason(protocol, stage_levels)

    meth = method or protocol.solver.method
    if meth == "auto":
        meth, method_reason = DEFAULT_METHOD, (
            f"default: {DEFAULT_METHOD} (LSODA's Adams/BDF switching, stepping in Fortran) on "
            "stages whose end is known in advance, LSODA's stepping loop otherwise (per "
            "stage: 'method_used')"
        )
    elif meth not in METHODS:
        raise InputError(
            f"unknown method '{meth}'; known: auto, {', '.join(METHODS)}",
            "command line" if method else src, "--method" if method else "solver.method",
        )
    else:
        method_reason = "requested explicitly"
    rt = rtol if rtol is not None else protocol.solver.rtol
    if not (1e-14 <= rt < 1.0):  # NaN fails too
        raise InputError(f"rtol must lie in [1e-14, 1), got {rt:g}", "command line", "--rtol")
    at = protocol.solver.atol if protocol.solver.atol is not None else rt * 1e-3

    x_lp = params.rho_lp_ratio
    samples = []
    for spec in protocol.samples:
        path = f"samples.{spec.name}"
        dpath = f"{path}.density.{spec.density.kind}"
        try:
            x0 = _initial_density(spec, params, dpath)
        except InputError as exc:
            raise InputError(exc.message, src, exc.path) from None
        from gsh_lab.material.transport import alpha_bar

        a0 = alpha_bar(x0, params["alpha_bar0"], params["a_alpha"]) if x0 < 1.0 else 0.0
        if x_lp < x0 < 1.0 and not a0 < 1.0:
            raise InputError(
                f"alpha_bar = {a0:.4g} >= 1 at rho/rho_cp = {x0:.6g}: the stress (1 - alpha) pi "
                "would not be compressive; GSH needs alpha < 1 [DD]",
                src, dpath,
            )
        if not x_lp < x0 < 1.0:
            raise InputError(
                f"initial density rho/rho_cp = {x0:.6g} (void ratio {params.void_ratio(x0):.4g}) "
                f"lies outside the elastic window (rho_lp, rho_cp) = ({x_lp:.6g}, 1) of set "
                f"'{params.name}' (void ratio {params.void_ratio(1.0):.4g} to "
                f"{params.void_ratio(x_lp):.4g})",
                src, dpath,
            )
        try:  # the state of the level the sample starts on: its first stage's
            y0 = levels[stage_levels[0].name].initial_state(x0, spec.stress, spec.preparation,
                                                            spec.T_g0)
        except InputError as exc:
            raise InputError(exc.message, src, f"{path}.{exc.path}" if exc.path else path) from None
        samples.append(SamplePlan(spec, x0, params.void_ratio(x0), y0))

    measured = next((st for st in protocol.stages if st.measures), None)
    if measured is not None:
        from gsh_lab.models.tensor import uses_tensor_element

        if uses_tensor_element(protocol.stages):
            raise InputError("controls by measures (p, q, sigma_s, volume) are not available "
                             "on the full-tensor element this protocol needs (an until "
                             "condition on a simple-shear variable)", src,
                             f"{measured.path}.control")

    first = protocol.stages[0]
    for spec in protocol.samples:
        xx = first.controls[0]
        if xx.kind == "p" and xx.value is not None:
            have = sum(spec.stress) / 3.0
            if abs(xx.value - have) > 1e-9 * have:
                raise InputError(
                    f"holds p at {xx.value:g} Pa but sample '{spec.name}' starts at p = "
                    f"{have:g} Pa (use 'p: hold', or a stress_rate stage to get there)",
                    src, f"{first.path}.control.radial",
                )
        for m in first.measures:  # a measure held at a value must be the sample's
            if m.control.kind != "stress" or m.control.value is None or m.measure in (
                    "axial", "radial"):
                continue
            sx, sy, sz = spec.stress
            have = {"p": (sx + sy + sz) / 3.0, "q": sz - 0.5 * (sx + sy),
                    "sigma_s": math.sqrt(2.0 / 3.0) * abs(sz - 0.5 * (sx + sy))}[m.measure]
            if abs(m.control.value - have) > 1e-9 * max(abs(have), sum(spec.stress) / 3.0):
                raise InputError(
                    f"holds {m.measure} at {m.control.value:g} Pa but sample '{spec.name}' "
                    f"starts at {m.measure} = {have:g} Pa (use '{m.measure}: hold', or a "
                    "stress_rate stage to get there)", src, f"{first.path}.control.{m.measure}")
        for comp, ctl in enumerate(first.controls):
            if ctl.kind == "stress" and ctl.value is not None:
                have = spec.stress[comp]
                if abs(ctl.value - have) > 1e-9 * have:
                    raise InputError(
                        f"holds {'xyz'[comp] * 2} at {ctl.value:g} Pa but sample "
                        f"'{spec.name}' starts at {have:g} Pa (use 'stress: hold', or a "
                        "stress_rate stage to get there)",
                        src, f"{first.path}.control",
                    )

    scene = Scene(
        protocol, params, model, reason, meth, method_reason, rt, at, samples, protocol.stages,
        stage_levels=stage_levels, levels=levels,
    )
    scene.auto_method = (method or protocol.solver.method) == "auto"
    scene.warnings.extend(forced_warnings)
    scene.warnings.extend(_critical_state_warnings(scene))
    return scene


def holds_stress(stage: StageSpec) -> bool:
    """Does the stage hold or ramp a stress (a component, ``p``, or a stress measure)?"""
    return any(c.kind in ("stress", "stress_rate", "p", "spring")
               for c in (*stage.controls, *(m.control for m in stage.measures)))


#: a relaxational stage that holds a stress while T_g starts below this fraction of its T_c
#: (with T_alpha > 0) stops at once: alpha(T_g) rises faster than any rate can compensate
#: (set III at 300 kPa, 1e-4 /s: T_g0 = 0.93 T_c runs, 0.72 T_c stops in its first step)
FROM_REST_FRACTION = 0.9


def predicted_problems(scene: Scene) -> list[str]:
    """What the level rule and the stage-start checks already know before a run (``gsh-lab
    validate`` prints them as warnings): a stage that will stop at its first step, a
    held stress with no rates to hold it at the start, a sample left frozen (``T_g = 0`` and
    no ``T_a``), a hold in which alpha desaturates. Each names the stage and the fix.
    Predictions use :func:`predicted_temperatures` (an estimate: the fastest decay)."""
    protocol, params = scene.protocol, scene.params
    levels = [sl.name for sl in scene.stage_levels] or [scene.level.name] * len(scene.stages)
    if not scene.stages or "T_g" not in scene.level.state_names:
        return []
    T_in = predicted_temperatures(protocol, params, levels[0])
    Ta = params.get("T_alpha") or 0.0
    f0 = params.get("f0") or 1.0
    moduli = _initial_moduli(protocol, params)
    out: list[str] = []
    for i, (stage, level, sl) in enumerate(zip(scene.stages, levels, scene.stage_levels)):
        if level == "hypoplastic":
            if i > 0 and levels[i - 1] != "hypoplastic" and unsaturated(T_in[i], params):
                out.append(
                    f"{stage.path} ({stage.name}) runs hypoplastic as requested but may start "
                    f"with T_g as low as {T_in[i]:.2g} (after {scene.stages[i - 1].name}; the "
                    f"fastest decay), below {1 / TRANSFER_ALPHA_TOLERANCE - 1:g} T_alpha: the "
                    "level change is then refused at its start (alpha is not saturated). Fix: "
                    "let the level rule choose its level (it decides at the stage start), or "
                    "keep alpha saturated (T_alpha: 0)")
            continue
        where = f"{stage.path} ({stage.name})"
        driven = stage_is_driven(stage)
        rate = _stage_shear_rate(stage, params, moduli) if driven else None
        T0 = T_in[i]
        if not driven and stage.T_a == 0.0 and T0 == 0.0:
            out.append(
                f"{where} starts with T_g = 0 and has no T_a: nothing relaxes, the sample stays "
                "frozen (no creep). Fix: give the sample a T_g0 (about f0 times the rate it was "
                "loaded at)" + (", or load it in a stage before" if i == 0 else "")
                + ", or give the stage a T_a")
        if driven and rate and holds_stress(stage) and Ta > 0.0:
            Tc = f0 * rate
            if T0 < FROM_REST_FRACTION * Tc:
                why = ("the sample starts with T_g = 0 (at rest on this level: no T_g0)"
                       if T0 == 0.0 and i == 0
                       else f"T_g starts at about {T0:.2g}, below the T_c ~ {Tc:.2g} of its rate")
                if sl.forced:
                    fix = "let the level rule choose (no 'level:' / --level): it runs hypoplastic"
                elif i == 0:
                    fix = (f"start from T_g0 near T_c ~ {Tc:.2g}, or omit T_g0 and the at_rest "
                           "preparation (the stage then runs hypoplastic)")
                else:
                    fix = ("keep alpha saturated (T_alpha: 0, as the paper's creep [3b-10]), "
                           "shorten the stage before, or drive this stage under strain control")
                if sl.at_start:
                    out.append(
                        f"{where} may stop at its first step: if its T_g is as low as "
                        f"predicted ({T0:.2g}, the fastest decay, below the T_c ~ {Tc:.2g} of "
                        "its rate), alpha is not saturated there, it runs relaxational, and "
                        "holding a stress it cannot follow alpha's re-saturation (T_alpha = "
                        f"{Ta:g} > 0); the run decides its level at the stage start and runs "
                        f"it hypoplastic if alpha is saturated. Fix, to be sure: {fix}")
                    continue
                out.append(
                    f"{where} will likely stop at its first step: it holds a stress on the "
                    f"{level} level and {why}, so alpha(T_g) rises faster than any strain "
                    f"rate can compensate (T_alpha = {Ta:g} > 0). Fix: {fix}")
        if not driven and Ta > 0.0 and stage.T_a == 0.0 and T0 > 0.0 and stage.duration:
            T_end = predicted_temperatures(
                protocol, params, levels[0])[i + 1] if i + 1 < len(scene.stages) else None
            if T_end is not None and T_end < Ta:
                out.append(
                    f"{where}: T_g may decay below T_alpha = {Ta:g} within the hold (to about "
                    f"{T_end:.2g} at the fastest decay): alpha then desaturates, the sample "
                    "hardens under the held stresses (it swells instead of creeping), and a "
                    "driven stage after it starts unsaturated. Fix: keep alpha saturated "
                    "(T_alpha: 0, as the paper's creep [3b-10]) or shorten the hold")
    out.extend(_first_stage_checks(scene))
    return out


def _first_stage_checks(scene: Scene) -> list[str]:
    """The stage-start checks of the run on each sample's first stage (its start state is
    known exactly): rates that hold its held stresses must exist."""
    from gsh_lab.models.controls import stage_drives as _drives
    from gsh_lab.models.element import ElementSystem
    from gsh_lab.models.tensor import uses_tensor_element

    stage = scene.stages[0]
    if uses_tensor_element(scene.stages) or not holds_stress(stage):
        return []
    level = scene.levels.get(scene.stage_levels[0].name, scene.level) if scene.stage_levels \
        else scene.level
    out = []
    for plan in scene.samples:
        if plan.spec.preparation == "unjammed":
            continue  # refused at the run's stage start with its own message
        try:
            kernel = level.kernel(plan.x0)
            y0 = [float(a) for a in plan.y0]
            stress = [float(a) for a in kernel.stress(kernel.prepare(y0))]
            system = ElementSystem(kernel, _drives(stage, stress, [-a for a in y0[:3]]), 0.0,
                                   scene.protocol.solver.constraint_stabilization, stage.T_a)
            ok = system.rates_ok(0.0, y0)
        except (ArithmeticError, ValueError):
            ok = False
        if not ok:
            out.append(f"{stage.path} ({stage.name}), sample '{plan.spec.name}': no strain rates "
                       "hold its stresses at the start (the rate equations have no solution "
                       "there): the stage will stop at once")
    return out


def _critical_state_warnings(scene: Scene) -> list[str]:
    """Warn where a drained triaxial stage has no elastically stable critical state."""
    out: list[str] = []
    alpha1 = bool(scene.level.options.get("alpha1_stress_term", False))
    try:
        return _critical_state_warnings_unguarded(scene, alpha1, out)
    except (ArithmeticError, ValueError) as exc:  # advisory only: never fail a run on it
        from gsh_lab.solver.stage import numerical_reason

        return out + [f"could not check the critical states of this scene "
                      f"({numerical_reason(exc)})"]


def _critical_state_warnings_unguarded(scene: Scene, alpha1: bool, out: list) -> list[str]:
    """The radial stress a drained triaxial stage shears at is known before the run only
    where every earlier stage left it known: held (the initial stress at the start, or the
    value a stage holds it at), or ramped at a stress rate for a stated duration with no
    ``until`` condition. After a stage that lets it move otherwise (strain-rate or spring
    control, a ramp ended by a condition, a measure, simple shear) a held ``sigma_r`` is
    not checked: its value comes from the run."""
    from gsh_lab.material.critical import critical_state_reachable

    warned: set[str] = set()
    known = {sample.spec.name: sample.spec.stress[0] for sample in scene.samples}
    for stage in scene.stages:
        xx, yy, zz = stage.controls
        plain = stage.shear is None and not stage.measures
        radial_set = plain and xx.kind == yy.kind == "stress"
        ramped = (plain and xx.kind == yy.kind == "stress_rate" and xx.value == yy.value
                  and stage.duration is not None and not stage.until)
        for sample in scene.samples:
            name = sample.spec.name
            if radial_set and xx.value is not None:
                known[name] = xx.value
            elif ramped and known[name] is not None:
                known[name] = known[name] + xx.value * stage.duration
            elif not radial_set:
                known[name] = None  # the radial stress moves in this stage
        if not (radial_set and zz.kind == "strain_rate"):
            continue
        for sample in scene.samples:
            name = sample.spec.name
            s_r = known[name]
            if s_r is None or not s_r > 0.0 or name in warned:
                continue  # unknown before the run, or unjammed: known once it has jammed
            if not critical_state_reachable(scene.params, s_r, alpha1):
                warned.add(name)
                out.append(
                    f"{stage.path} ({stage.name}), sample '{name}': with set "
                    f"'{scene.params.name}' the critical state at sigma_r = {s_r / 1e3:g} kPa "
                    "lies outside (rho_lp, rho_cp); the sample cannot reach it and will stop "
                    "(density at rho_lp or yield surface)"
                )
                break
    return out
