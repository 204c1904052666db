"""Run a scene: every sample through every stage, collecting outputs and statistics.

This is the pipeline the CLI and :func:`gsh_lab.run` (:mod:`gsh_lab.api`, the public
Python API) call::

    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.scene.build import build_scene
    from gsh_lab.lab import run_scene
    from gsh_lab.result.hdf5 import write_result

    protocol = load_protocol("protocols/drained_triaxial.yaml")
    scene = build_scene(protocol)
    result = run_scene(scene)          # a RunResult (in memory)
    write_result("out.h5", result)

For reading results use :func:`gsh_lab.open_result` (a
:class:`gsh_lab.result.reader.Result`: samples and stages by name, arrays with units).

A stage that breaks down (status ``stopped`` or ``failed``) keeps its output
up to the breakdown; later stages of that sample are ``skipped``; other
samples still run.

Each stage runs on its own model level (``scene.stage_levels``, chosen in
:mod:`gsh_lab.scene.build`); where it differs from the stage before, the state
crosses by :func:`transfer_state` (the rules: ``gsh_lab/scene/build.py``, "Level
changes"), and the stage records its level, why, and what crossed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from gsh_lab.interrupt import check as check_interrupt
from gsh_lab.material.waves import add_wave_outputs
from gsh_lab.models.axisymmetric import reduce_system
from gsh_lab.models.base import Kernel
from gsh_lab.models.controls import (  # noqa: F401 (_drives: the name tests and callers use)
    MAX_STAGE_DURATION,
    SINGULAR_STIFFNESS_RATIO,
    batched_events,
    planned_end,
)
from gsh_lab.models.controls import stage_drives as _drives
from gsh_lab.models.element import (
    STRAIN_RATE,
    ElementSystem,
    diagonal_tensors,
    to_user,
)
from gsh_lab.observables import VARIABLES
from gsh_lab.protocol.schema import Condition, StageSpec
from gsh_lab.scene.build import (
    DENSE_FLOW_FRACTION,
    HYPOPLASTIC_REASON,
    TRANSFER_ALPHA_TOLERANCE,
    SamplePlan,
    Scene,
    StageLevel,
    unsaturated,
)
from gsh_lab.solver.methods import METHODS
from gsh_lab.solver.stage import (
    COMPLETED,
    FAILED,
    SKIPPED,
    STOPPED,
    Event,
    exact_end,
    integrate_stage,
    numerical_reason,
)
from gsh_lab.units import format_quantity

INCOMPLETE = "incomplete"  # ran to its time bound without meeting its until condition
#: stability events suspended while an ``unjammed`` sample has not jammed yet (it starts on,
#: and at first moves outside, the yield surface [2b-3]: that is how it jams)
UNJAMMED_SUSPENDED = frozenset({"yield_surface", "Delta_vanished", "tension"})
UNJAMMED_STRESS_CONTROL = ("an unjammed sample holds no stress: it cannot be stress-controlled "
                           "before it jams")


@dataclass
class StageResult:
    spec: StageSpec
    index: int
    status: str
    message: str
    event: str | None
    data: dict[str, np.ndarray] = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == COMPLETED


@dataclass
class SampleResult:
    plan: SamplePlan
    stages: list[StageResult]

    @property
    def ok(self) -> bool:
        return all(s.ok for s in self.stages)


@dataclass
class RunResult:
    scene: Scene
    samples: list[SampleResult]
    wall_time: float

    @property
    def ok(self) -> bool:
        return all(s.ok for s in self.samples)


#: dimensionless outputs made of stresses (rate-dependent where the stress is viscous)
STRESS_RATIOS = frozenset({"stress_ratio", "q_over_sigma_r", "tau_over_sigma_n",
                           "principal_stress_angle"})
#: outputs that need the solved strain rates (the rest are functions of the state alone)
RATE_DEPENDENT = frozenset({"T_g", "viscous_shear_stress", "viscous_pressure"})


def observe(system: ElementSystem, params, t: float, y, rates: bool = True) -> dict[str, float]:
    """All scalar outputs at one state (compression-positive, SI): the element's own
    (:meth:`gsh_lab.models.element.ElementSystem.observe`,
    :meth:`gsh_lab.models.tensor.TensorElementSystem.observe`). With ``rates=False`` the
    strain rates are not solved (the cached ones stand in): only outputs outside
    :data:`RATE_DEPENDENT` are then exact."""
    return system.observe(params, t, y, rates)


def _stationary_event(cond: Condition, system, params) -> Event:
    """|dX/d(per)| / |X| below ``cond.value`` for every X: the derivative is taken along the
    solution, X(y + h dy/dt) - X(y) over the same for ``per``, with h a small time step."""
    names = cond.variables

    value = getattr(system, "value", None)
    wanted = [cond.variable, *names]

    def g(t, y):
        ydot = system.rhs(t, y)
        scale = np.abs(ydot[:6]).max()
        h = 1e-7 / scale if scale > 0.0 else 1.0
        if value is not None:  # the variables alone (the element's value)
            y2 = y + h * ydot
            a = {n: value(params, t, y, n) for n in wanted}
            b = {n: value(params, t + h, y2, n) for n in wanted}
        else:
            a = observe(system, params, t, y)
            b = observe(system, params, t + h, y + h * ydot)
        dper = b[cond.variable] - a[cond.variable]
        if dper == 0.0:
            return 1.0
        worst = max(abs((b[n] - a[n]) / dper) / max(abs(a[n]), 1e-300) for n in names)
        return worst / cond.value - 1.0

    return Event(
        "until_stationary", g, -1, "until",
        f"until condition met: {', '.join(names)} stationary (relative change per unit "
        f"{cond.variable} below {cond.value:g})",
    )


def _condition_event(cond: Condition, system, params) -> Event:
    if cond.kind == "stationary":
        return _stationary_event(cond, system, params)
    direction = {"rises_to": +1, "falls_to": -1, "reaches": 0}[cond.kind]
    shown = format_quantity(cond.value, VARIABLES[cond.variable][0])
    if cond.variable == "time":
        def g(t, y):
            return t - cond.value
    else:
        # with a viscous stress (dense flow) every stress output depends on the rates too
        needs_rates = cond.variable in RATE_DEPENDENT or (
            getattr(type(system.kernel), "viscous_stress", Kernel.viscous_stress)
            is not Kernel.viscous_stress
            and (VARIABLES[cond.variable][0] == "pressure" or cond.variable in STRESS_RATIOS))

        value = getattr(system, "value", None)
        if value is not None:  # the variable alone (the element's value)
            def g(t, y):
                return value(params, t, y, cond.variable, needs_rates) - cond.value
        else:
            def g(t, y):
                return observe(system, params, t, y, needs_rates)[cond.variable] - cond.value
    verb = cond.kind.replace("_", " ")
    return Event(
        f"until_{cond.variable}", g, direction, "until",
        f"until condition met: {cond.variable} {verb} {shown}",
    )


def run_sample(scene: Scene, plan: SamplePlan) -> SampleResult:
    """Run one sample through every stage of the scene.

    The stage loop (:func:`run_stages`) is shared by both elements: fixed principal axes
    (:class:`PrincipalElement`, this module) and the full tensor
    (:class:`gsh_lab.models.tensor.TensorElement`, simple shear: the principal axes
    rotate), each supplying its systems, events, integration and outputs.
    """
    from gsh_lab.models.tensor import TensorElement, uses_tensor_element

    if uses_tensor_element(scene.stages):
        return run_stages(scene, plan, TensorElement(scene, plan))
    return run_stages(scene, plan, PrincipalElement(scene, plan))


class PrincipalElement:
    """The element in fixed principal axes for :func:`run_stages`: mixed control by
    :class:`~gsh_lab.models.element.ElementSystem`, the axisymmetric fast path where it
    applies (:func:`_integrate`), and the jamming of an ``unjammed`` sample.

    The contract :func:`run_stages` relies on (the tensor element fulfils it too):
    ``y0``, ``breakdown`` (the level's breakdown events), ``components`` (names of the
    stress-controlled components), ``stress(y)``, ``system(stage, y, t, stress_now)``,
    ``refuse(system)`` (a reason the stage cannot run, or None), ``mismatch_note``,
    ``shear_rate(v)``, ``events(y, rate_scale, stage)``,
    ``integrate(stage, system, y, t, events)``, ``collect(system, integ, t_out, y_out)``,
    ``hint(stage, integ, y, t)`` (a remark added to a stopped stage's message),
    ``after(system, integ, t_out)`` (statistics added to the stage's) and, where stages
    run on different levels, ``transfer(level_name, y, t, system_before)`` (the tensor
    element runs one level for every stage and needs none).
    """

    components = ("xx", "yy", "zz")
    mismatch_note = ""

    def __init__(self, scene: Scene, plan: SamplePlan):
        self.scene, self.x0 = scene, plan.x0
        self._levels: dict = {}  # level name -> (level, kernel, breakdown events)
        self.use(scene.stage_levels[0].name if scene.stage_levels else scene.level.name)
        self.y0 = np.array(plan.y0, dtype=float)
        # an unjammed sample suspends the stability events until it jams
        self.jammed, self.eps_s = plan.spec.preparation != "unjammed", 0.0

    def use(self, name: str) -> None:
        """Run the following stages on the level ``name`` (its kernel and events)."""
        got = self._levels.get(name)
        if got is None:
            level = self.scene.levels.get(name, self.scene.level)
            kernel = level.kernel(self.x0)
            got = self._levels[name] = (level, kernel, level.breakdown_events(kernel))
        self.level, self.kernel, self.breakdown = got

    def transfer(self, new: str, y, t: float, before):
        """Carry the state ``y`` across a change to the level ``new`` by the rules of
        :mod:`gsh_lab.scene.build` ("Level changes"); ``before`` is the previous stage's
        system (its rates at ``y`` give ``T_g = f|v_s|``). Returns ``(y, stats, refusal)``,
        ``refusal`` a message where the change would make alpha jump beyond the rule's
        trust margin (or ``P_T`` beyond the dense-flow threshold), else None."""
        old_level, old_kernel = self.level, self.kernel
        self.use(new)
        return transfer_state(old_level, old_kernel, self.level, self.kernel, y, t, before,
                              self.scene.params)

    def stress(self, y):
        return [float(s) for s in self.kernel.stress(self.kernel.prepare(y))]

    def system(self, stage, y, t, stress_now):
        drives = _drives(stage, stress_now, [-float(a) for a in y[:3]])
        solver = self.scene.protocol.solver
        return ElementSystem(self.kernel, drives, t, solver.constraint_stabilization,
                             stage.T_a, fast_path=solver.fast_path)

    def refuse(self, system):
        if not self.jammed and system.S:
            return UNJAMMED_STRESS_CONTROL, "unjammed_stress_control"
        return None

    @staticmethod
    def shear_rate(v):
        return max(abs(a - sum(v) / 3.0) for a in v)

    def events(self, y, rate_scale, stage):
        every = self.breakdown + self.level.stage_events(self.kernel, y, rate_scale, stage.T_a)
        return [b for b in every if self.jammed or b.name not in UNJAMMED_SUSPENDED]

    def integrate(self, stage, system, y, t, events):
        return _integrate(self.scene, stage, system, y, t, events)

    def collect(self, system, integ, t_out, y_out):
        return _collect(system, self.scene.params, t_out, y_out,
                        getattr(integ, "fast_system", None))

    def hint(self, stage, integ, y, t):
        level = self.level
        if (integ.event in ("stress_target_unsolvable", "stress_target_singular")
                and "T_g" in level.state_names and y[6] < 1e-3 * level.params["T_alpha"]
                and integ.t_end - t < 1e-3 * max(stage.duration or 1.0, 1.0)):
            if stage is not self.scene.stages[0]:
                return (
                    " -- T_g had decayed to ~0 (quasi-elastic: alpha ~ 0) in the stage before: "
                    "alpha(T_g) rises from 0 faster than any strain rate can compensate under "
                    "held stresses; keep alpha saturated (T_alpha: 0), shorten the stage "
                    "before, or drive this stage under strain control")
            return (
                " -- the sample started from rest (T_g ~ 0): alpha(T_g) rises from 0 faster "
                "than any strain rate can compensate under held stresses; start from a T_g0 "
                "near f0 times the loading rate, or use the hypoplastic level"
            )
        return ""

    def after(self, system, integ, t_out):
        if self.jammed:
            return {}
        self.jammed, self.eps_s, stats = _jamming(self.breakdown, system, integ, t_out,
                                                  self.eps_s)
        return stats


def transfer_state(old_level, old_kernel, new_level, new_kernel, y, t: float, before, params):
    """The state ``y`` (at the end of a stage on ``old_level``) on ``new_level``, by the
    rules of :mod:`gsh_lab.scene.build` ("Level changes"): strain and density unchanged;
    ``T_g`` appended as ``f|v_s|`` of the rates ``before`` (the previous stage's system)
    solves at ``y``, dropped (alpha then saturated), or carried; the elastic strain solved
    anew so that the stress is unchanged (where alpha alone changes by the factor
    ``k^(2/3)``, ``k = (1 - alpha_old)/(1 - alpha_new)``: the stress is homogeneous of degree
    3/2 in it at fixed density [2b-2a]). Returns ``(y, stats, refusal)``: ``stats`` the stage
    attributes ``level_transfer`` (what was done), ``alpha_change``, ``elastic_strain_change``
    (max |change| / max |elastic strain|) and ``stress_jump`` (max |change of a principal
    stress| / max |stress|, rounding); ``refusal`` a message where alpha changes by more than
    :data:`TRANSFER_ALPHA_TOLERANCE` of alpha_bar, or the kinetic pressure by more than
    DENSE_FLOW_FRACTION of p (the elastic strain would jump: a sudden strain not modelled)."""
    from scipy.optimize import root

    y = [float(a) for a in y]
    has_T, wants_T = "T_g" in old_level.state_names, "T_g" in new_level.state_names
    if wants_T and not has_T:
        T_g = max(float(observe(before, params, t, y)["T_g"]), 0.0) if before is not None else 0.0
        y_new = y + [T_g]
        how = f"T_g = f|v_s| = {T_g:.6g} of the rates at the end of the stage before"
    elif has_T and not wants_T:
        y_new = y[:6]
        how = (f"T_g = {y[6]:.6g} dropped (T_g = f|v_s| on the {new_level.name} level), alpha "
               "taken at its saturated value")
    else:
        y_new = list(y)
        how = f"T_g = {y[6]:.6g} carried"
    c_old = old_kernel.prepare(y)
    s_old = [float(a) for a in old_kernel.stress(c_old)]
    o_old = old_kernel.observe(c_old, [0.0, 0.0, 0.0])
    o_new = new_kernel.observe(new_kernel.prepare(y_new), [0.0, 0.0, 0.0])
    a_old, a_new = float(o_old["alpha"]), float(o_new["alpha"])
    scale = max(abs(a) for a in s_old)

    def stress_with(u):
        yu = y_new[:3] + [float(a) for a in u] + y_new[6:]
        return [float(a) for a in new_kernel.stress(new_kernel.prepare(yu))]

    u = np.array(y[3:6]) * ((1.0 - a_old) / (1.0 - a_new)) ** (2.0 / 3.0)
    if max(abs(a - b) for a, b in zip(stress_with(u), s_old)) > 1e-13 * scale:
        u = root(lambda u_: (np.array(stress_with(u_)) - s_old) / scale, u, method="hybr",
                 options={"xtol": 1e-15}).x
    y_new[3:6] = [float(a) for a in u]
    s_new = stress_with(u)
    x = float(o_new["density_ratio"])
    alpha_bar = new_kernel.ab0 * (1.0 - x) ** new_kernel.a_alpha
    jump = max(abs(a - b) for a, b in zip(s_old, s_new)) / scale
    du = float(np.abs(u - np.array(y[3:6])).max() / np.abs(y[3:6]).max())
    p = sum(s_old) / 3.0
    dPT = abs(float(o_new.get("P_T", 0.0)) - float(o_old.get("P_T", 0.0)))
    stats = {
        "level_transfer": f"{old_level.name} -> {new_level.name}: {how}; alpha {a_old:.6g} -> "
                          f"{a_new:.6g} (alpha_bar {alpha_bar:.6g}); elastic strain solved "
                          f"anew to keep the stress: changed by {du:.3g} (relative)",
        "alpha_change": a_new - a_old,
        "elastic_strain_change": du,
        "stress_jump": jump,
    }
    refusal = None
    if abs(a_new - a_old) > TRANSFER_ALPHA_TOLERANCE * alpha_bar:
        T = y[6] if has_T else y_new[6]
        refusal = (
            f"the level change {old_level.name} -> {new_level.name} is refused: alpha would "
            f"jump from {a_old:.4g} to {a_new:.4g} (T_g = {T:.3g}; alpha_bar = "
            f"{alpha_bar:.4g}), more than {TRANSFER_ALPHA_TOLERANCE:g} of alpha_bar, and the "
            f"elastic strain by {du:.3g} (relative) at once")
        refusal += (
            " -- T_g has decayed below the hypoplastic range in the stage before: keep alpha "
            "saturated (T_alpha: 0, as the paper's creep [3b-10] does), shorten that stage, "
            "or give this stage 'level: relaxational' (it then follows the re-saturation of "
            "alpha; under strain control: held stresses cannot follow it)"
            if has_T else
            " -- the stage before ends with a shear rate below the hypoplastic range: give it "
            "'level: relaxational'")
    elif dPT > DENSE_FLOW_FRACTION * abs(p):
        refusal = (
            f"the level change {old_level.name} -> {new_level.name} is refused: the kinetic "
            f"pressure P_T = g_p T_g^2 would change by {dPT:.4g} Pa at once, more than "
            f"{DENSE_FLOW_FRACTION:g} of p (the dense-flow rule's threshold) -- give this "
            "stage 'level: dense_flow'")
    elif jump > 1e-9:
        refusal = (f"the level change {old_level.name} -> {new_level.name} is refused: no "
                   f"elastic strain on the {new_level.name} level holds the stress (left "
                   f"{jump:.3g} relative)")
    return np.array(y_new), stats, refusal


def run_stages(scene: Scene, plan: SamplePlan, element) -> SampleResult:
    """Every stage of ``scene`` for one sample on ``element`` (see :class:`PrincipalElement`
    for the contract): stress targets checked at the stage start, breakdown, stability and
    ``until`` events, integration, outputs and statistics. A stage that does not complete
    keeps its output up to there, and the sample's later stages are skipped."""
    params = scene.params
    y, t = element.y0, 0.0
    results: list[StageResult] = []
    failed = False
    levels = scene.stage_levels or [StageLevel(scene.level.name, scene.level_reason)] * len(
        scene.stages)
    current, before = levels[0].name, None
    for index, stage in enumerate(scene.stages):
        check_interrupt()
        here = levels[index]
        if here.at_start and not failed and hasattr(element, "transfer"):
            here = _level_at_start(here, current, y, params, scene)
        level_stats = {"level": here.name, "level_reason": here.reason}
        if failed:
            results.append(StageResult(stage, index, SKIPPED,
                                       "skipped: an earlier stage of this sample did not complete",
                                       None, stats=level_stats))
            continue
        level_stats.update(level_transfer="", alpha_change=0.0, elastic_strain_change=0.0,
                           stress_jump=0.0)
        if here.name != current:  # the state crosses to this stage's level
            y, info, refusal = element.transfer(here.name, y, t, before)
            level_stats.update(info)
            current = here.name
            if refusal:
                results.append(StageResult(stage, index, STOPPED, refusal,
                                           "level_change_refused", stats=level_stats))
                failed = True
                continue
        stress_now = element.stress(list(y))
        system = element.system(stage, y, t, stress_now)
        refused = element.refuse(system)
        if refused:
            results.append(StageResult(stage, index, STOPPED, refused[0], refused[1],
                                       stats=level_stats))
            failed = True
            continue
        if system.residual(t, list(y)) > max(1e-6, 10.0 * scene.rtol):
            viscous = (getattr(type(system.kernel), "viscous_stress", Kernel.viscous_stress)
                       is not Kernel.viscous_stress)
            results.append(StageResult(
                stage, index, STOPPED,
                "a held stress target differs from the sample's stress at the stage start "
                f"(sigma = {', '.join(f'{s / 1e3:.6g}' for s in stress_now)} kPa"
                f"{element.mismatch_note}); use 'stress: hold' or a stress_rate stage to get "
                "there" + (
                    " (on the dense-flow level the held stress includes the viscous stress "
                    "at the rates solved at the stage start: a sample that starts flowing "
                    "fast cannot hold its static stress)" if viscous else ""),
                "stress_target_mismatch", stats=level_stats))
            failed = True
            continue
        rates = [abs(d.rate) for d in system.drives if d.kind == STRAIN_RATE and d.rate]
        try:  # the shear rate at the stage start, the solved ones included (the residual's
            # solve at this state: at())
            v0 = (system.at(t, y)[1] if hasattr(system, "at")
                  else system.solve_rates(t, list(map(float, y)))[0])
            rates.append(element.shear_rate(v0))
        except (ArithmeticError, ValueError):
            pass
        events = [
            Event(b.name, (lambda t_, y_, f=b.function: f(list(map(float, y_)))), -1,
                  "breakdown", b.reason, bound=b.bound)
            for b in element.events(y, max(rates, default=0.0), stage)
        ]
        if system.S:
            d0 = system.control_determinant(t, y)
            if d0 != 0.0 and math.isfinite(d0):
                events.append(Event(
                    "stress_target_singular",
                    lambda t_, y_, d0=d0, s=system: s.control_determinant(t_, y_) / d0
                    - SINGULAR_STIFFNESS_RATIO,
                    -1, "breakdown",
                    "the stress target cannot be held: the tangent stiffness of the "
                    f"stress-controlled components fell to {SINGULAR_STIFFNESS_RATIO:g} of its "
                    "value at the stage start (at a peak the sample would soften under the "
                    "prescribed stress; in a fast transient no finite rate can follow it)",
                ))
        events.extend(_condition_event(c, system, params) for c in stage.until)
        try:
            integ = element.integrate(stage, system, y, t, events)
        except (ArithmeticError, ValueError) as exc:  # a safety net: report, never crash
            results.append(StageResult(
                stage, index, FAILED,
                f"numerical error at the stage start: {numerical_reason(exc)}", None,
                stats=level_stats))
            failed = True
            continue
        status, message = integ.status, integ.message + element.hint(stage, integ, y, t)
        if status == COMPLETED and integ.event is None and stage.duration is None:
            status = INCOMPLETE
            message = (f"until condition not met within {MAX_STAGE_DURATION:g} s "
                       f"(the stage's time bound)")
        t_out, y_out = integ.sample(stage.output.points, stage.output.every, stage.output.log_from)
        data = add_wave_outputs(element.collect(system, integ, t_out, y_out), scene, stage)
        stats = {
            "nfev": integ.nfev, "njev": integ.njev, "nlu": integ.nlu, "n_steps": integ.n_steps,
            "wall_time": integ.wall_time, "constraint_residual": integ.max_residual,
            "t_start": integ.t_start, "t_end": integ.t_end,
            "stress_controlled": [system.drives[i].label or element.components[i]
                                  for i in system.S],
            **integ.stats, **level_stats,
        }
        stats.update(element.after(system, integ, t_out))
        results.append(StageResult(stage, index, status, message, integ.event, data, stats))
        y, t, before = integ.y_end, integ.t_end, system
        if status != COMPLETED:
            failed = True
    return SampleResult(plan, results)


def _jamming(breakdown, system, integ, t_out, eps_s0: float):
    """Did an unjammed sample jam in this (strain-controlled) stage? ``(jammed, eps_s, stats)``.

    Jammed: at the stage end ``Delta > 0`` and the margin ``g = Delta sqrt(2B/A) - u_s`` of
    [2b-3] is positive (the level's ``Delta_vanished`` and ``yield_surface`` functions). Stats:
    ``jammed_at`` [s], the time ``g`` last crossed from negative to positive (Brent's method on
    the stage's dense solution between the bracketing output times; on a 10001-point grid if
    no output time shows ``g < 0``), and ``eps_s_at_jamming``, the shear strain
    ``eps_s = int v_s dt`` from the sample's start there (``v_s`` the Frobenius norm of the
    imposed strain-rate deviator; ``v_s t`` for one constant-rate stage); NaN if the stage did
    not jam. ``eps_s`` returned: the shear strain at the stage end.
    """
    from scipy.optimize import brentq

    funcs = {b.name: b.function for b in breakdown}
    delta, margin = funcs["Delta_vanished"], funcs["yield_surface"]
    rates = [d.rate for d in system.drives]  # all strain rates: an unjammed stage has no S
    mean = sum(rates) / 3.0
    v_s = math.sqrt(sum((r - mean) ** 2 for r in rates))
    t0, t1 = integ.t_start, integ.t_end
    y_end = list(map(float, integ.y_end))
    jammed = delta(y_end) > 0.0 and margin(y_end) > 0.0
    stats = {"jammed_at": math.nan, "eps_s_at_jamming": math.nan}
    if jammed and integ.solution is not None and t1 > t0:
        def g(t_):
            return margin(list(map(float, integ.solution(t_))))

        for grid in (np.asarray(t_out, dtype=float), np.linspace(t0, t1, 10001)):
            values = [g(t_) for t_ in grid[:-1]] + [margin(y_end)]
            below = [i for i in range(len(grid) - 1) if values[i] < 0.0 <= values[i + 1]]
            if below:
                i = below[-1]
                try:
                    t_jam = brentq(g, grid[i], grid[i + 1], xtol=1e-14 * max(abs(t1), 1.0),
                                   rtol=4 * np.finfo(float).eps)
                except ValueError:  # the crossing is at the stage end (y_end vs dense output)
                    t_jam = float(grid[i + 1])
                stats = {"jammed_at": t_jam, "eps_s_at_jamming": eps_s0 + v_s * (t_jam - t0)}
                break
    return jammed, eps_s0 + v_s * (t1 - t0), stats


def _planned_end(stage: StageSpec, system, y, t: float, events: list[Event]):
    """:func:`gsh_lab.models.controls.planned_end` with the principal strains of the
    strain-rate driven components (and ``eps_a``)."""
    strain_now = to_user(list(map(float, y[:3])))
    driven = {("eps_xx", "eps_yy", "eps_zz")[i]: (d.rate, strain_now[i])  # compression-positive
              for i, d in enumerate(system.drives) if d.kind == STRAIN_RATE and d.weights is None}
    if "eps_zz" in driven:
        driven["eps_a"] = driven["eps_zz"]
    return planned_end(stage, driven, t, events)


def _integrate(scene: Scene, stage: StageSpec, system, y, t: float, events: list[Event]):
    """Integrate one stage: on the axisymmetric fast path where it applies
    (:mod:`gsh_lab.models.axisymmetric`), else on the general element system."""
    settings = scene.protocol.solver
    if stage.duration is not None:
        t_bound, end_msg = t + stage.duration, "reached the stage duration"
    else:
        t_bound, end_msg = t + MAX_STAGE_DURATION, "reached the time bound"
    planned = _planned_end(stage, system, y, t, events)
    output = (stage.output.points, stage.output.every, stage.output.log_from)
    kwargs = dict(max_steps=settings.max_steps, stop_message=end_msg,
                  stiffness_check=settings.stiffness_check, pace_check=settings.pace_check,
                  residual_limit=max(1e-3, 10.0 * scene.rtol), planned=planned, output=output)
    fast = (system.reduced(y) if hasattr(system, "reduced") else reduce_system(system, y)) \
        if settings.fast_path else None
    if fast is None:
        method = scene.method
        if scene.auto_method and METHODS[method].grid and (
                planned is None or not hasattr(system, "batch_breakdown")
                or exact_end(planned, events) is None):
            method = METHODS[method].fallback  # an end not known in advance: stepping
        if METHODS[method].grid and hasattr(system, "batch_breakdown"):
            events = batched_events(system, t, y, events)
        if hasattr(system, "breakdown_values"):  # one state evaluation for all of them
            events = [_one_evaluation(system, ev) for ev in events]
        integ = integrate_stage(system, y, t, t_bound, method, scene.rtol,
                                system.kernel.absolute_tolerances(scene.atol), events, **kwargs)
        integ.stats["jacobian"] = system.jacobian_description(method)
        integ.stats["jacobian_exact"] = system.jacobian_exact
        integ.stats["jacobian_fallbacks"] = system.jacobian_fallbacks
        return integ

    def wrap(ev: Event) -> Event:
        if ev.name == "stress_target_singular":
            d0 = fast.control_determinant(t, fast.reduce(y))
            return Event(ev.name, lambda t_, y_: fast.control_determinant(t_, y_) / d0
                         - SINGULAR_STIFFNESS_RATIO, ev.direction, ev.kind, ev.message,
                         lambda t_, Y: fast.batch_control_determinant(t_, Y) / d0
                         - SINGULAR_STIFFNESS_RATIO)
        fn = ev.function
        if ev.kind == "breakdown" and ev.name in breakdown_names:  # the level's functions
            return Event(ev.name, lambda t_, y_, n=ev.name: fast.breakdown_values(y_)[n],
                         ev.direction, ev.kind, ev.message,
                         lambda t_, Y, n=ev.name: batch_values(Y)[n])
        return Event(ev.name, lambda t_, y_: fn(t_, fast.expand(y_)), ev.direction, ev.kind,
                     ev.message)

    cache = {}

    def batch_values(Y):
        if cache.get("Y") is not Y:
            cache["Y"], cache["g"] = Y, fast.batch_breakdown(Y)
        return cache["g"]

    breakdown_names = fast.BREAKDOWN_NAMES
    integ = integrate_stage(fast, fast.reduce(y), t, t_bound, scene.method, scene.rtol, scene.atol,
                            [wrap(ev) for ev in events], **kwargs)
    sol = integ.solution
    integ.y_end = fast.expand(integ.y_end)
    if integ.grid is not None:
        integ.grid = (integ.grid[0], integ.grid[1], fast.expand(integ.grid[2]))
    if sol is not None:
        integ.solution = lambda t_, sol=sol: fast.expand(sol(t_))
    integ.stats["jacobian"] = fast.jacobian_kind
    integ.fast_system = fast  # outputs are collected vectorised (see _collect)
    return integ


def _one_evaluation(system, ev: Event) -> Event:
    """A breakdown event of the level evaluated by the system's ``breakdown_values`` (all of
    them from one state evaluation), the level's own function where that gives none."""
    if ev.kind != "breakdown" or ev.name not in system.BREAKDOWN_NAMES:
        return ev
    fn, name = ev.function, ev.name

    def function(t_, y_):
        got = system.breakdown_values(t_, y_)
        return fn(t_, y_) if got is None else got[name]

    return Event(ev.name, function, ev.direction, ev.kind, ev.message, ev.batch)


_TENSORS = ("strain", "stress", "elastic_strain", "strain_rate")
#: (kernel, fast system, variables) whose vectorised outputs were checked to be exactly the
#: general path's variables (:func:`_collect`)
_COLLECT_CHECKED: set = set()


def _collect(system, params, t_out, y_out, fast=None) -> dict[str, np.ndarray]:
    """Outputs at the states ``y_out`` (n_state, n): vectorised on the axisymmetric fast
    path (if it yields exactly the general path's variables), point by point otherwise."""
    if fast is not None:
        data = fast.collect_batch(params, t_out, y_out)
        key = (type(system.kernel), type(fast), frozenset(data))
        if key not in _COLLECT_CHECKED:  # the general path's variables, once per process
            first = observe(system, params, float(t_out[0]), y_out[:, 0])
            if {n for n in first if not n.startswith("_")} | set(_TENSORS) == set(data):
                _COLLECT_CHECKED.add(key)
        if key in _COLLECT_CHECKED:
            return data
    elif hasattr(system, "collect_batch"):  # the general element, vectorised
        data = system.collect_batch(params, t_out, y_out)
        if data is not None:
            return data
    rows = [observe(system, params, float(t), y_out[:, i]) for i, t in enumerate(t_out)]
    names = [n for n in rows[0] if not n.startswith("_")]
    data = {n: np.array([r[n] for r in rows]) for n in names}
    n = len(rows)
    data["strain"] = diagonal_tensors([[r["eps_xx"], r["eps_yy"], r["eps_zz"]] for r in rows])
    data["stress"] = diagonal_tensors([[r["sigma_xx"], r["sigma_yy"], r["sigma_zz"]]
                                       for r in rows])
    data["elastic_strain"] = diagonal_tensors([r["_u"] for r in rows])
    data["strain_rate"] = diagonal_tensors([r["_v"] for r in rows])
    assert data["strain"].shape == (n, 3, 3)
    return data


def _level_at_start(planned: StageLevel, current: str, y, params, scene) -> StageLevel:
    """The level of a rule-chosen stage that starts after a stage with ``T_g`` dynamics
    (:attr:`StageLevel.at_start`), on the ``T_g`` it actually starts with: hypoplastic where
    alpha is saturated within the level-change tolerance, else relaxational (the level the
    stage before ran, if richer). ``gsh_lab.scene.build``'s docstring, "Level changes"."""
    names = scene.levels[current].state_names if current in scene.levels else ()
    T = float(y[list(names).index("T_g")]) if "T_g" in names else math.inf
    if unsaturated(T, params):
        name = current if current != "hypoplastic" else "relaxational"
        why = "not saturated: it re-saturates in the stage"
    else:
        name, why = "hypoplastic", "saturated"
    if name == "hypoplastic":
        reason = HYPOPLASTIC_REASON
    else:
        reason = planned.reason if planned.name == name else (
            "T_g dynamics needed: alpha is not saturated at the stage start")
    return StageLevel(name, f"{reason} (decided at the stage start: T_g = {T:.3g} there, "
                      f"alpha {why}; the rule predicted {planned.name})", False, True)


def run_scene(scene: Scene, progress=None) -> RunResult:
    """Run every sample of the scene (``progress(sample_name)`` is called before each)."""
    start = time.perf_counter()
    samples = []
    for plan in scene.samples:
        if progress:
            progress(plan.spec.name)
        samples.append(run_sample(scene, plan))
    return RunResult(scene, samples, time.perf_counter() - start)
