"""``gsh-lab figures``: regenerate the paper's element figures from the shipped protocols."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from gsh_lab.cli.options import (
    EXIT_BREAKDOWN,
    check_output_folder,
    fail_input,
    handles_input_errors,
    overwrite_option,
    quiet_option,
    rtol_option,
)


@click.command()
@click.option("-o", "--output", "outdir", type=click.Path(path_type=Path),
              default=Path("docs/figures"), show_default=True,
              help="Folder for the PNGs (created if missing; its parent must exist).")
@click.option("--only", default=None, metavar="NAME", help="Make just this figure (see --list).")
@rtol_option
@click.option("--keep-results", is_flag=True,
              help="Also write each protocol's HDF5 result, <protocol>.h5, next to the PNGs.")
@click.option("--list", "list_only", is_flag=True, help="List the figures and exit.")
@overwrite_option
@quiet_option
@handles_input_errors
def figures(outdir, only, rtol, keep_results, list_only, overwrite, quiet):
    """Regenerate the paper's element figures (Figs. 2, 3, 3b, the triaxial figure, creep,
    cyclic, dense-flow rheology, wave speeds of the bender-element scene) from the shipped
    protocols, one PNG per figure.

    A figure whose protocol is not shipped yet is skipped with a message. A
    stage that breaks down is drawn up to there and marked; the exit code is
    then 1.
    """
    from gsh_lab.figures import FIGURES, missing_protocols, planned_outputs, skip_message

    if list_only:
        for spec in FIGURES.values():
            state = "" if not missing_protocols(spec) else "  [skipped: protocol not shipped]"
            click.echo(f"{spec.name:<24s} {spec.paper_figure}; protocols "
                       f"{', '.join(spec.protocols)}{state}")
        return
    if only is not None:
        if only not in FIGURES:
            fail_input(f"command line: --only: unknown figure {only!r}; valid: "
                       f"{', '.join(FIGURES)}")
        if missing_protocols(FIGURES[only]):
            fail_input(f"command line: --only: {skip_message(FIGURES[only])}")
    check_output_folder(outdir, "figure folder")
    if rtol is not None and not (0 < rtol < 1):
        fail_input(f"command line: --rtol: must lie between 0 and 1, got {rtol:g}")
    for target in planned_outputs(outdir, only, keep_results):
        if target.exists() and not overwrite:
            fail_input(f"{target}: figure exists; pass --overwrite to replace it")

    from gsh_lab.figures import make_figures
    from gsh_lab.progress import Countdown

    todo = [s for s in ([FIGURES[only]] if only else FIGURES.values()) if not missing_protocols(s)]
    count = Countdown(len(todo))

    def progress(spec):
        if not quiet and not missing_protocols(spec):
            click.echo(f"{count.tag()} {spec.name}: {spec.paper_figure}, protocol(s) "
                       f"{', '.join(spec.protocols)}")

    broke = []

    def done(out):
        if out.status != "skipped":
            count.tick()
        if out.status == "skipped":
            click.echo(out.message, err=True)
            return
        for line in out.breakdowns:
            click.echo(f"  breakdown: {line}", err=True)
        broke.extend(out.breakdowns)
        if not quiet:
            click.echo(f"wrote {out.path}" + "".join(f" and {p}" for p in out.results))

    make_figures(outdir, only, rtol, keep_results, progress, done)
    if broke:
        sys.exit(EXIT_BREAKDOWN)
