"""``gsh-lab envelope``: response envelopes of the samples of a protocol."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import click

from gsh_lab.cli.options import (
    EXIT_BREAKDOWN,
    check_output_path,
    fail_input,
    handles_input_errors,
    level_option,
    overwrite_option,
    params_option,
    parse_set_options,
    quiet_option,
    set_option,
)


@click.command()
@click.argument("protocol", metavar="PROTOCOL")
@click.option("--after", "after", default=None, metavar="STAGE",
              help="Probe the state at the end of this stage (default: the initial state).")
@click.option("--sample", "samples", multiple=True, metavar="NAME",
              help="Sample to probe (repeatable; default: every sample).")
@click.option("--directions", default=36, show_default=True, type=int,
              help="Number of probe directions in the Rendulic plane.")
@click.option("--space", type=click.Choice(["strain", "stress"]), default="strain",
              show_default=True, help="Probe strain increments or stress increments.")
@click.option("--size", default=None, metavar="SIZE",
              help="Norm of the probes: a strain (default 1e-4) or, with --space stress, a "
                   "stress such as '5 kPa' (default 1 % of p).")
@click.option("--rate", default=None, metavar="RATE",
              help="Probe rate: '1e-4 /s' (strain) or '10 kPa/s' (stress); matters on the "
                   "relaxational level only.")
@click.option("-o", "--output", "output", type=click.Path(path_type=Path), default=None,
              help="HDF5 file to write (/envelopes/<sample>).")
@click.option("--plot", "plot_path", type=click.Path(path_type=Path), default=None,
              help="Draw probes and responses in the Rendulic plane to this PNG.")
@params_option
@set_option
@level_option
@overwrite_option
@quiet_option
@handles_input_errors
def envelope(protocol, after, samples, directions, space, size, rate, output, plot_path,
             parameter_set, set_values, level, overwrite, quiet):
    """Response envelope of PROTOCOL's samples: small probes in every direction.

    From the initial state (or the end of stage --after), probe the sample with
    strain (or stress) increments of fixed norm in --directions directions of
    the Rendulic plane (axial against sqrt(2) radial) and report the response
    ellipse fitted to the stress (or strain) increments: centre, semi-axes,
    orientation and fit residual. On the hypoplastic level the centre is offset
    from the origin: d sigma/dt = L v + N |v_s|.
    """
    from gsh_lab.envelope import (
        EnvelopeBreakdown,
        plot_envelopes,
        response_envelope,
        write_envelopes,
    )
    from gsh_lab.errors import InputError
    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.scene.build import build_scene
    from gsh_lab.units import format_quantity, parse_quantity, parse_stress_rate

    check_output_path(output, overwrite, "output")
    check_output_path(plot_path, overwrite, "plot")
    if plot_path is not None and plot_path.suffix.lower() not in (".png", ".pdf", ".svg"):
        fail_input(f"{plot_path}: --plot needs a .png, .pdf or .svg file name")
    size_value = None
    if size is not None:
        size_value = parse_quantity(size, "strain" if space == "strain" else "pressure",
                                    "--size")
    rate_value = None
    if rate is not None:
        if space == "strain":
            rate_value = parse_quantity(rate, "rate", "--rate")
        else:
            try:
                rate_value = parse_stress_rate(rate, "--rate")
            except InputError as exc:
                raise InputError(exc.message, "command line", "--rate") from None
    prot = load_protocol(protocol)
    scene = build_scene(prot, parameter_set, parse_set_options(set_values), level)
    for w in scene.warnings:
        click.echo(f"warning: {w}", err=True)
    names = list(samples) or [p.spec.name for p in scene.samples]
    envelopes = []
    try:
        for name in names:
            envelopes.append(response_envelope(scene, name, after, directions, size_value,
                                               space, rate_value))
    except InputError as exc:
        where = "command line" if exc.path and exc.path.startswith("--") else exc.source
        raise InputError(exc.message, where, exc.path) from None
    except EnvelopeBreakdown as exc:
        click.echo(f"error: {exc}; nothing written", err=True)
        sys.exit(EXIT_BREAKDOWN)
    unit = "kPa" if space == "strain" else "%"
    scale = 1e-3 if space == "strain" else 1e2
    say = (lambda *a, **k: None) if quiet else click.echo
    size_shown = (f"{envelopes[0].size:g}" if space == "strain"
                  else format_quantity(envelopes[0].size, "pressure"))
    say(f"{prot.name}: level {scene.level.name}, {space} probes of size "
               f"{size_shown}, {directions} directions, "
               f"{'initial state' if after is None else 'after stage ' + after}")
    for env in envelopes:
        if not env.ok:
            bad = [m for s, m in zip(env.status, env.messages) if s != "completed"]
            click.echo(f"  {env.sample}: {len(bad)} probe(s) broke down: {bad[0]}", err=True)
            continue
        el = env.ellipse
        if el is None:
            click.echo(f"  {env.sample}: no ellipse fits the responses", err=True)
            continue
        say(f"  {env.sample}: centre ({scale * el.centre[0]:.4g}, "
                   f"{scale * el.centre[1]:.4g}) {unit}, semi-axes ({scale * el.semi_axes[0]:.4g},"
                   f" {scale * el.semi_axes[1]:.4g}) {unit}, major axis at "
                   f"{math.degrees(el.orientation):.2f} deg, fit residual {el.residual:.2e} "
                   "[Rendulic plane: sqrt(2) radial, axial]")
    if output is not None:
        write_envelopes(output, envelopes, scene, command=["gsh-lab", *sys.argv[1:]])
    if plot_path is not None:
        plot_envelopes(plot_path, envelopes, title=f"{prot.name}: response envelope")
    if output is not None or plot_path is not None:
        say("wrote " + " and ".join(str(p) for p in (output, plot_path) if p))
    if not all(env.ok for env in envelopes):
        sys.exit(EXIT_BREAKDOWN)
