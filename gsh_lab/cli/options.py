"""Options and error handling shared by the commands (one place, like rasterio's)."""

from __future__ import annotations

import functools
import sys

import click

from gsh_lab.errors import InputError, WriteError, one_line

#: exit codes: ok; a stage broke down, or a file could not be written; bad input;
#: interrupted (Ctrl-C: 128 + SIGINT)
EXIT_OK, EXIT_BREAKDOWN, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def fail_input(message: str) -> None:
    click.echo(one_line(f"error: {message}"), err=True)
    sys.exit(EXIT_INPUT)


def handles_input_errors(func):
    """Turn an :class:`InputError` into one line on stderr and exit code 2, a
    :class:`WriteError` (no space, quota, ...) into one line and exit code 1, and Ctrl-C
    into exit code 130 (temporary files are removed by the writers themselves)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except InputError as exc:
            fail_input(exc.one_line())
        except WriteError as exc:
            click.echo(one_line(f"error: {exc}"), err=True)
            sys.exit(EXIT_BREAKDOWN)
        except KeyboardInterrupt:
            click.echo("interrupted", err=True)
            sys.exit(EXIT_INTERRUPTED)

    return wrapper


def parse_set_options(values: tuple[str, ...]) -> dict[str, str]:
    """``('B0=1.5GPa', ...)`` -> ``{'B0': '1.5GPa'}``; validated later like the file."""
    out: dict[str, str] = {}
    for item in values:
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise InputError(f"--set {item!r}: expected KEY=VALUE, e.g. B0=1.5GPa", "command line")
        out[key] = value
    return out


params_option = click.option(
    "--params", "parameter_set", metavar="NAME|PATH",
    help="Parameter set (I, II, III, or a YAML file); overrides the protocol's.",
)
set_option = click.option(
    "--set", "set_values", multiple=True, metavar="KEY=VALUE",
    help="Override one parameter, with its unit (e.g. --set B0=1.5GPa). Repeatable.",
)
level_option = click.option(
    "--level", default=None, metavar="LEVEL",
    help="Model level (auto, hypoplastic, relaxational, dense_flow); overrides the protocol's.",
)
method_option = click.option(
    "--method", default=None, metavar="METHOD",
    help="Integration method (auto, odeint, LSODA, Radau, BDF, RK45, DOP853).",
)
rtol_option = click.option(
    "--rtol", default=None, type=float, help="Relative tolerance; overrides the protocol's."
)


def check_output_path(path, overwrite: bool, what: str = "output") -> None:
    """Before any computation: refuse an existing ``path`` without ``--overwrite``, a
    missing or unwritable folder (exit code 2, one line; the rule of ``gsh-lab run``), and
    a disk or quota without room (exit code 1): :func:`gsh_lab.fileio.check_writable`."""
    from gsh_lab.fileio import check_writable

    if path is None:
        return
    if path.exists() and not overwrite:
        fail_input(f"{path}: {what} exists; pass --overwrite to replace it")
    check_writable(path, what)


def check_output_folder(folder, what: str = "output folder") -> None:
    """Before any computation: an output folder exists and takes files, or its parent
    takes it (it is then created): exit code 2 (1 for a disk without room)."""
    from gsh_lab.fileio import check_writable

    if folder.exists() and not folder.is_dir():
        fail_input(f"{folder}: exists and is not a folder")
    check_writable(folder / ".gsh-lab" if folder.is_dir() else folder, what)


overwrite_option = click.option("--overwrite", is_flag=True, help="Replace existing output files.")
run_option = click.option(
    "--run", "run_id", default=None, metavar="ID",
    help="For a sweep file (gsh-lab sweep): the run to read, by its id (0042) or index (42).",
)
quiet_option = click.option("-q", "--quiet", is_flag=True, help="Print only warnings and errors.")
