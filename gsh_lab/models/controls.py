"""A stage's controls as the element's drives, and the stage loop's control constants.

:func:`stage_drives` turns a stage's controls (``docs/protocol.md``: a strain rate, a held
or ramped stress, a spring, the volume, or two triaxial measures -- ``p``, ``q``,
``sigma_s``, ``axial``, ``radial``, ``volume``) into the three
:class:`~gsh_lab.models.element.Drive` of the principal-axes element
(:class:`~gsh_lab.models.element.ElementSystem`). The stage loop
(:func:`gsh_lab.lab.run_stages`) and the full-tensor element
(:mod:`gsh_lab.models.tensor`, whose non-shear stages take the same drives) both read it
here, so neither imports the other.
"""

from __future__ import annotations

import math

from gsh_lab.models.element import SPRING, STRAIN_RATE, STRESS, Drive
from gsh_lab.protocol.schema import StageSpec

#: time bound of a stage that has only 'until' conditions [s]
MAX_STAGE_DURATION = 1e9
#: a stress-controlled stage stops when det(d sigmadot_S / d v_S) has fallen to this fraction
#: of its value at the stage start: the rates needed to hold the stress are then ~1/ratio
#: times the initial ones, i.e. the sample is at its peak (mixed control turns singular)
SINGULAR_STIFFNESS_RATIO = 1e-3


def stage_drives(stage: StageSpec, stress_now, strain_now=(0.0, 0.0, 0.0)) -> list[Drive]:
    """Drives of a stage starting at ``stress_now`` and ``strain_now`` (compression-positive;
    the strain is needed by a spring only)."""
    if stage.measures:
        return _measure_drives(stage, stress_now, strain_now)
    xx, _, zz = stage.controls
    if xx.kind == "p":  # radial components adjust so that p is held and sigma_xx = sigma_yy
        p_now = sum(stress_now) / 3.0
        return [
            Drive(STRESS, 0.0, 0.0, weights=(1.0, -1.0, 0.0)),
            Drive(STRESS, 0.0, p_now if xx.value is None else xx.value,
                  weights=(1 / 3, 1 / 3, 1 / 3)),
            _drives_one(zz, stress_now[2], strain_now[2]),
        ]
    if xx.kind == "volume":  # isochoric: radial rates -axial/2
        return [Drive(STRAIN_RATE, rate=-zz.value / 2.0)] * 2 + [_drives_one(zz, stress_now[2])]
    return [_drives_one(ctl, stress_now[comp], strain_now[comp])
            for comp, ctl in enumerate(stage.controls)]


#: weights of the stress measures over (sigma_xx, sigma_yy, sigma_zz) (sigma_s: times sign(q))
MEASURE_WEIGHTS = {"p": (1 / 3, 1 / 3, 1 / 3), "q": (-0.5, -0.5, 1.0), "axial": (0.0, 0.0, 1.0)}
_SQRT_2_3 = math.sqrt(2.0 / 3.0)


def _stress_measure(name: str, ctl, stress_now) -> Drive:
    """A stress drive holding (or ramping) the measure ``name`` from its value at the stage
    start. ``sigma_s = sqrt(2/3) |q|`` in a triaxial stage: held through ``sqrt(2/3) sign(q) q``
    (``sign(0) = +1``), which equals ``sigma_s`` while ``q`` keeps its sign."""
    if name == "sigma_s":
        q = stress_now[2] - 0.5 * (stress_now[0] + stress_now[1])
        sign = -1.0 if q < 0.0 else 1.0
        w = tuple(sign * _SQRT_2_3 * a for a in MEASURE_WEIGHTS["q"])
    else:
        w = MEASURE_WEIGHTS[name]
    now = sum(a * b for a, b in zip(w, stress_now))
    if ctl.kind == "stress":
        return Drive(STRESS, 0.0, now if ctl.value is None else ctl.value, weights=w,
                     label=name)
    return Drive(STRESS, ctl.value, now, weights=w, label=name)  # stress_rate


def _measure_drives(stage: StageSpec, stress_now, strain_now) -> list[Drive]:
    """Drives of a triaxial stage given by two measures (``stage.measures``; see
    docs/protocol.md, "Combined controls"). The radial components are controlled alike:
    by their own control if ``radial`` is one of the two, else by a row that keeps them
    equal -- their stress difference held (zero in a triaxial sample) where every other row
    is a stress, their strain rates equal where a strain measure is one of the rows."""
    by = {m.measure: m.control for m in stage.measures}
    xx, _, zz = stage.controls  # strain rates that two strain measures fix are known here
    vol = by.get("volume")
    stress_names = [n for n in ("axial", "p", "q", "sigma_s")
                    if n in by and (n != "axial" or by[n].kind != "strain_rate")]
    if xx.kind == "strain_rate" and zz.kind == "strain_rate":  # two strain measures
        return [Drive(STRAIN_RATE, rate=xx.value)] * 2 + [Drive(STRAIN_RATE, rate=zz.value)]
    if "radial" in by:
        r = by["radial"]
        radial = [_drives_one(r, stress_now[i], strain_now[i]) for i in (0, 1)]
        if vol is not None:  # radial stress + volume: the volume row
            return radial + [Drive(STRAIN_RATE, rate=vol.value, weights=(1.0, 1.0, 1.0),
                                   label="volume")]
        return radial + [_stress_measure(stress_names[0], by[stress_names[0]], stress_now)]
    if vol is not None:  # a stress measure and the volume: radial strain rates equal
        name = stress_names[0]
        return [Drive(STRAIN_RATE, rate=vol.value, weights=(1.0, 1.0, 1.0), label="volume"),
                Drive(STRAIN_RATE, rate=0.0, weights=(1.0, -1.0, 0.0),
                      label="eps_xx - eps_yy"),
                _stress_measure(name, by[name], stress_now)]
    symmetric = Drive(STRESS, 0.0, stress_now[0] - stress_now[1], weights=(1.0, -1.0, 0.0),
                      label="sigma_xx - sigma_yy")
    if "axial" in by and by["axial"].kind == "strain_rate":  # axial rate + a stress measure
        name = stress_names[0]
        return [_stress_measure(name, by[name], stress_now), symmetric,
                Drive(STRAIN_RATE, rate=by["axial"].value)]
    first, second = stress_names  # two stress measures (axial stress counts as one)
    return [_stress_measure(first, by[first], stress_now), symmetric,
            _stress_measure(second, by[second], stress_now)]


def _drives_one(ctl, stress_now_comp, strain_now_comp=0.0) -> Drive:
    if ctl.kind == "spring":
        return Drive(SPRING, rate=ctl.value, target=stress_now_comp, stiffness=ctl.stiffness,
                     strain0=strain_now_comp)
    if ctl.kind == "strain_rate":
        return Drive(STRAIN_RATE, rate=ctl.value)
    if ctl.kind == "stress":
        return Drive(STRESS, rate=0.0, target=stress_now_comp if ctl.value is None else ctl.value)
    return Drive(STRESS, rate=ctl.value, target=stress_now_comp)  # stress_rate


def batched_events(system, t: float, y, events: list) -> list:
    """The stage's events with vectorised versions for an output grid where the element
    gives them (its ``batch_breakdown`` for the breakdown events it names, its
    ``batch_control_determinant`` for ``stress_target_singular``, relative to the
    determinant at the stage start ``(t, y)``); the principal-axes and the tensor element
    alike."""
    from dataclasses import replace

    names = system.BREAKDOWN_NAMES
    last = [None, None, None]  # (t, Y, values): every breakdown function from one evaluation

    def breakdown(t_, Y, name):
        if last[1] is not Y or last[0] is not t_:
            last[:] = [t_, Y, system.batch_breakdown(t_, Y)]
        return last[2][name]

    out = []
    for ev in events:
        if ev.name == "stress_target_singular":
            d0 = system.control_determinant(t, y)
            ev = replace(ev, batch=lambda t_, Y, d0=d0: system.batch_control_determinant(t_, Y)
                         / d0 - SINGULAR_STIFFNESS_RATIO)
        elif ev.kind == "breakdown" and ev.name in names:
            ev = replace(ev, batch=lambda t_, Y, n=ev.name: breakdown(t_, Y, n))
        out.append(ev)
    return out


def planned_end(stage: StageSpec, driven: dict, t: float, events: list):
    """``(t_end, until_event_name, message)`` if the stage's end is known in advance: its
    duration, or an ``until`` crossing of time or of a variable in ``driven`` (``name ->
    (rate, value now)``, compression-positive: the strains of strain-rate driven components,
    linear in time), whichever comes first; None otherwise. Each element says which of its
    variables are driven (:func:`gsh_lab.lab._planned_end`,
    :func:`gsh_lab.models.tensor.planned_end`)."""
    ends = []
    if stage.duration is not None:
        ends.append((t + stage.duration, None, "reached the stage duration"))
    by_name = {ev.name: ev for ev in events}
    for cond in stage.until:
        if cond.kind == "stationary":
            continue
        if cond.variable == "time":
            rate, now = 1.0, t
        elif cond.variable in driven:
            rate, now = driven[cond.variable]
        else:
            continue
        gap = cond.value - now
        if rate == 0.0 or gap == 0.0 or (gap > 0) != (rate > 0):
            continue  # never crossed, or already met (the stepping loop reports it)
        if (cond.kind == "rises_to" and rate < 0) or (cond.kind == "falls_to" and rate > 0):
            continue
        ev = by_name.get(f"until_{cond.variable}")
        if ev is not None and gap / rate <= MAX_STAGE_DURATION:  # else: the time bound first
            ends.append((t + gap / rate, ev.name, ev.message))
    return min(ends, key=lambda e: e[0]) if ends else None
