"""``gsh-lab protocols``: the shipped protocols."""

from __future__ import annotations

import click

from gsh_lab.cli.options import fail_input


@click.group()
def protocols():
    """List or print the shipped protocols."""


@protocols.command("list")
def list_():
    """Shipped protocols with their descriptions."""
    from gsh_lab.resources import shipped_files
    from gsh_lab.yamlio import read_yaml_file

    shipped = shipped_files("protocols")
    width = max((len(n) for n in shipped), default=0)
    for name, path in shipped.items():
        data, _ = read_yaml_file(path)
        click.echo(f"{name:<{width}s}  {data.get('description', '')}")


@protocols.command("show")
@click.argument("name")
def show(name):
    """Print the text of shipped protocol NAME (copy it to start your own)."""
    from gsh_lab.resources import shipped_files

    files = shipped_files("protocols")
    if name not in files:
        fail_input(f"unknown protocol '{name}'; shipped: {', '.join(files)}")
    click.echo(files[name].read_text(encoding="utf-8"), nl=False)
