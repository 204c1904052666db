"""``gsh-lab validate``: check a protocol without running it."""

from __future__ import annotations

import click

from gsh_lab.cli.options import (
    handles_input_errors,
    level_option,
    params_option,
    parse_set_options,
    set_option,
)


def _describe_control(ctl) -> str:
    if ctl.kind == "strain_rate":
        return f"strain rate {ctl.value:g} /s"
    if ctl.kind == "stress":
        return "stress held" if ctl.value is None else f"stress held at {ctl.value / 1e3:g} kPa"
    if ctl.kind == "p":
        return "p held" if ctl.value is None else f"p held at {ctl.value / 1e3:g} kPa"
    if ctl.kind == "volume":
        return "volume held (isochoric)"
    if ctl.kind == "spring":
        return f"soft spring {ctl.stiffness / 1e6:g} MPa, device at {ctl.value:g} /s"
    return f"stress rate {ctl.value / 1e3:g} kPa/s"


def _describe_measure(m) -> str:
    ctl, name = m.control, m.measure
    if ctl.kind == "strain_rate":
        return f"{name}: strain rate {ctl.value:g} /s" + (" (held)" if name == "volume"
                                                         and ctl.value == 0.0 else "")
    return f"{name}: {_describe_control(ctl)}"


def _describe_shear(shear) -> str:
    if shear.normal == "height":
        normal = "height held (eps_yy rate 0)"
    elif shear.normal_stress is None:
        normal = "sigma_yy held"
    else:
        normal = f"sigma_yy held at {shear.normal_stress / 1e3:g} kPa"
    return f"d gamma_xy/dt = {shear.rate:g} /s, {normal}"


def _describe_condition(c) -> str:
    if c.kind == "stationary":
        return f"{', '.join(c.variables)} stationary per {c.variable} (below {c.value:g})"
    from gsh_lab.observables import VARIABLES
    from gsh_lab.units import format_quantity

    shown = (format_quantity(c.value, VARIABLES[c.variable][0]) if c.variable in VARIABLES
             else f"{c.value:g}")  # as run says it (kPa, %, s)
    return f"{c.variable} {c.kind.replace('_', ' ')} {shown}"


@click.command()
@click.argument("protocol", metavar="PROTOCOL")
@params_option
@set_option
@level_option
@handles_input_errors
def validate(protocol, parameter_set, set_values, level):
    """Parse and check PROTOCOL (exit 2 on the first error); print what would run.

    Each stage is listed with its model level. Warnings name the stage and the fix where
    the level rule and the stage-start checks already know a problem: a stage that will
    stop at its first step, held stresses no rates can hold at the start, a sample left
    frozen (T_g = 0 and no T_a), a hold in which alpha desaturates."""
    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.scene.build import build_scene

    prot = load_protocol(protocol)
    scene = build_scene(prot, parameter_set, parse_set_options(set_values), level)
    click.echo(f"{prot.source}: ok")
    click.echo(f"  parameter set: {scene.params.name} ({scene.params.source})")
    click.echo(f"  model level:   {scene.level.name} -- {scene.level_reason}")
    shown = ("auto (odeint where a stage's end is known, else LSODA)" if scene.auto_method
             else scene.method)  # (as run says it)
    click.echo(f"  solver:        {shown}, rtol {scene.rtol:g}, atol {scene.atol:g}")
    for s in scene.samples:
        sx, sy, sz = (v / 1e3 for v in s.spec.stress)
        click.echo(f"  sample {s.spec.name}: rho/rho_cp {s.x0:.5g}, void ratio "
                   f"{s.void_ratio0:.4g}, stress (xx, yy, zz) = ({sx:g}, {sy:g}, {sz:g}) kPa, "
                   f"{s.spec.preparation}")
    from gsh_lab.compare import stage_levels_of

    decided = [sl.at_start for sl in scene.stage_levels] or [False] * len(scene.stages)
    for st, lvl, later in zip(scene.stages, stage_levels_of(scene), decided):
        if later:
            other = "relaxational" if lvl == "hypoplastic" else "hypoplastic"
            lvl += f", or {other}: decided at the stage start on its T_g"
        if st.measures:
            ctl = ", ".join(_describe_measure(m) for m in st.measures)
        else:
            ctl = ", ".join(f"{c}: {_describe_control(k)}"
                            for c, k in zip(("xx", "yy", "zz"), st.controls))
        shear = getattr(st, "shear", None)
        if shear is not None:  # the principal rates above stand in for the level rule only
            ctl = f"simple shear ({_describe_shear(shear)})"
        ends = [_describe_condition(c) for c in st.until]
        if st.duration is not None:
            ends.append(f"after {st.duration:g} s")
        extra = f"; outputs {', '.join(st.outputs)}" if getattr(st, "outputs", ()) else ""
        click.echo(f"  stage {st.name} [{lvl}]: {ctl}; ends {' or '.join(ends)}{extra}")
    from gsh_lab.scene.build import predicted_problems

    for w in scene.warnings + predicted_problems(scene):
        click.echo(f"warning: {w}", err=True)
