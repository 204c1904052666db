"""``gsh-lab params``: list and show parameter sets."""

from __future__ import annotations

import math

import click

from gsh_lab.cli.options import handles_input_errors, parse_set_options, set_option


@click.group()
def params():
    """List or show material parameter sets."""


@params.command("list")
@handles_input_errors
def list_():
    """Shipped parameter sets."""
    from gsh_lab.material.parameters import list_parameter_sets, load_parameter_set

    names = list_parameter_sets()
    width = max(map(len, names), default=0)
    for name in names:
        ps = load_parameter_set(name)
        click.echo(f"{name:<{width}s}  {ps.meta.get('title', '')}")


@params.command("show")
@click.argument("name", metavar="NAME|PATH")
@set_option
@handles_input_errors
def show(name, set_values):
    """Values, units and provenance of a set, and what follows from it."""
    from gsh_lab.material.critical import angle_of_repose, critical_state
    from gsh_lab.material.elastic import angle_of_stability
    from gsh_lab.material.parameters import SPECS, load_parameter_set
    from gsh_lab.units import format_quantity

    ps = load_parameter_set(name)
    ps = ps.with_overrides(parse_set_options(set_values), "command line")
    click.echo(f"parameter set {ps.name} ({ps.source})")
    for key in ("title", "citation", "compared_to"):
        if key in ps.meta:
            click.echo(f"  {key}: {' '.join(str(ps.meta[key]).split())}")
    click.echo("")
    for pname, value in ps.values.items():
        spec = SPECS[pname]
        prov = ps.provenance.get(pname, {})
        origin = prov.get("origin", "")
        why = prov.get("reason") or prov.get("note") or ""
        why = " ".join(why.split())
        click.echo(f"  {pname:<34s} {format_quantity(value, spec.dimension):>12s}  "
                   f"[{spec.equation}] {origin}" + (f": {why}" if why else ""))
    x_lp = ps.rho_lp_ratio
    click.echo("")
    click.echo("derived:")
    click.echo(f"  rho_lp/rho_cp = {x_lp:.5g}; void ratio window "
               f"({ps.void_ratio(1.0):.4g}, {ps.void_ratio(x_lp):.4g})")
    phi_st = math.degrees(angle_of_stability(ps.values["B_over_A"]))
    click.echo(f"  angle of stability [sb12]: tan(phi_st) = sqrt(A/B): {phi_st:.2f} deg")
    click.echo("  critical states [3b-3a, 3b-4a] (triaxial compression, alpha1 stress term off):")
    click.echo("    rho/rho_cp   void ratio    P_c [kPa]    q_c [kPa]  sigma_r [kPa]   phi_c [deg]"
               "   phi_repose [deg]")
    for x in (x_lp + 0.002, *(x_lp + f * (1 - x_lp) for f in (0.2, 0.4, 0.6, 0.8)), 0.995):
        cs = critical_state(ps, x)
        phi_re = angle_of_repose(ps, x)
        click.echo(f"    {x:10.4f} {ps.void_ratio(x):12.4f} {cs.P_c / 1e3:12.1f} "
                   f"{cs.q_c / 1e3:12.1f} {cs.sigma_r_c / 1e3:14.1f} {cs.friction_angle:13.2f}"
                   f" {phi_re:18.2f}")
