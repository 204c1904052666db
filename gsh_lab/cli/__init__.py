"""The ``gsh-lab`` command line: thin click commands over library functions.

Exit codes: 0 success; 1 a stage broke down (physics or numerics; results
kept and marked); 2 bad input (nothing written).
"""

from __future__ import annotations

import click

from gsh_lab import __version__
from gsh_lab.result.layout import LAYOUT

_EPILOG = (
    "Exit codes: 0 ok; 1 a stage broke down (results up to it are kept and marked); "
    "2 bad input (nothing is written).\n\n"
    # '\b' keeps click from re-wrapping each paragraph of the layout table
    + "\n\n".join("\b\n" + para for para in LAYOUT.strip().split("\n\n"))
)


@click.group(epilog=_EPILOG, context_settings={"help_option_names": ["-h", "--help"],
                                                "max_content_width": 100})
@click.version_option(__version__, prog_name="gsh-lab")
def cli():
    """gsh-lab: a virtual laboratory for granular media (Granular Solid Hydrodynamics).

    Write a lab protocol in YAML, pick a parameter set, run it: the response of
    a uniform sample goes to an HDF5 file and, optionally, a plot.
    Compression is positive in everything you read or write.
    """


def _register():
    from gsh_lab.cli import bench, params, protocols, run, validate

    cli.add_command(run.run)
    cli.add_command(bench.bench)
    cli.add_command(validate.validate)
    cli.add_command(params.params)
    cli.add_command(protocols.protocols)
    cli.add_command(__import__("gsh_lab.cli.envelope", fromlist=["envelope"]).envelope)
    cli.add_command(__import__("gsh_lab.cli.sweep", fromlist=["sweep"]).sweep)
    from gsh_lab.cli import export, figures, plot

    cli.add_command(plot.plot)
    cli.add_command(export.export)
    cli.add_command(figures.figures)
    from gsh_lab.cli import compare_data, fit

    cli.add_command(compare_data.compare)  # measured curves (not --compare-levels)
    cli.add_command(fit.fit)


_register()


def main():
    cli(prog_name="gsh-lab")
