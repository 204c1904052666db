"""The ``gsh-lab`` command line: thin click commands over library functions.

Exit codes: 0 success; 1 a stage broke down (physics or numerics; results
kept and marked) or a file could not be written (no space; nothing written);
2 bad input (one line, nothing written); 130 interrupted (Ctrl-C).

Commands are loaded lazily: :data:`COMMANDS` names each command's module and its
one-line summary, so ``gsh-lab --help`` imports no command module and
``gsh-lab run`` imports only ``gsh_lab.cli.run`` (start-up time:
``benchmarks/bench_startup.py``).
"""

from __future__ import annotations

import importlib
import sys

import click

from gsh_lab import __version__
from gsh_lab.result.layout import LAYOUT

_EPILOG = (
    "Exit codes: 0 ok; 1 a stage broke down (results up to it are kept and marked) or a "
    "file could not be written (no space: nothing is written); 2 bad input (nothing is "
    "written); 130 interrupted.\n\n"
    # '\b' keeps click from re-wrapping each paragraph of the layout table
    + "\n\n".join("\b\n" + para for para in LAYOUT.strip().split("\n\n"))
)

#: command name -> (module, attribute, one-line summary shown by ``gsh-lab --help``)
COMMANDS: dict[str, tuple[str, str, str]] = {
    "run": ("gsh_lab.cli.run", "run",
            "Run a protocol: every sample through every stage, to HDF5 (and a plot)."),
    "validate": ("gsh_lab.cli.validate", "validate",
                 "Check a protocol without running it; print what would run."),
    "params": ("gsh_lab.cli.params", "params", "List or show material parameter sets."),
    "protocols": ("gsh_lab.cli.protocols", "protocols",
                  "List or print the shipped protocols."),
    "plot": ("gsh_lab.cli.plot", "plot",
             "Draw the standard soil-mechanics plots of a result (or of one sweep run)."),
    "export": ("gsh_lab.cli.export", "export",
               "Flatten a result (or one sweep run) to CSV, units in the header."),
    "sweep": ("gsh_lab.cli.sweep", "sweep",
              "Run one protocol many times, varied, into one HDF5 file."),
    "summary": ("gsh_lab.cli.summary", "summary",
                "Print, export or plot the summary table of a sweep file."),
    "envelope": ("gsh_lab.cli.envelope", "envelope",
                 "Response envelopes: small probes of a state in every direction."),
    "compare": ("gsh_lab.cli.compare_data", "compare",
                "Compare a result with measured tests (or make a protocol from them)."),
    "fit": ("gsh_lab.cli.fit", "fit",
            "Calibrate parameters to measured tests; write a parameter set."),
    "figures": ("gsh_lab.cli.figures", "figures",
                "Regenerate the paper's element figures from the shipped protocols."),
    "bench": ("gsh_lab.cli.bench", "bench",
              "Work-precision, stability map and model-level benchmarks, with charts."),
}


class LazyGroup(click.Group):
    """A click group whose commands are imported when they are used (:data:`COMMANDS`);
    the command list of ``--help`` comes from the table, not from the modules. Its
    ``main`` gives every error of the command line as one line (exit code 2) and
    Ctrl-C, also during start-up, as exit code 130 (not click's 'Aborted!' and 1)."""

    def list_commands(self, ctx):
        return sorted(set(COMMANDS) | set(self.commands))

    def get_command(self, ctx, name):
        if name not in self.commands and name in COMMANDS:
            module, attr, summary = COMMANDS[name]
            cmd = getattr(importlib.import_module(module), attr)
            cmd.short_help = summary
            self.add_command(cmd, name)
        return self.commands.get(name)

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True,
             **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, **extra)
        from gsh_lab.errors import one_line
        from gsh_lab.interrupt import pending

        try:
            rv = super().main(args, prog_name, complete_var, False, **extra)
        except SystemExit as exc:  # a command's own exit (1 on a breakdown, ...)
            if pending() and exc.code != 130:  # ... after a Ctrl-C the interpreter dropped
                click.echo("interrupted", err=True)
                sys.exit(130)
            raise
        except click.UsageError as exc:
            where = f"{exc.ctx.command_path}: " if exc.ctx is not None else ""
            click.echo(one_line(f"error: {where}{exc.format_message()}"), err=True)
            sys.exit(2)
        except click.ClickException as exc:
            click.echo(one_line(f"error: {exc.format_message()}"), err=True)
            sys.exit(exc.exit_code)
        except (click.Abort, KeyboardInterrupt, EOFError):
            click.echo("interrupted", err=True)
            sys.exit(130)
        if pending():  # a Ctrl-C the interpreter dropped (see gsh_lab.interrupt)
            click.echo("interrupted", err=True)
            sys.exit(130)
        sys.exit(rv if isinstance(rv, int) else 0)

    def format_commands(self, ctx, formatter):
        rows = []
        for name in self.list_commands(ctx):
            if name in COMMANDS:
                rows.append((name, COMMANDS[name][2]))
            else:
                cmd = self.commands[name]
                if not cmd.hidden:
                    rows.append((name, cmd.get_short_help_str(formatter.width)))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


@click.group(cls=LazyGroup, epilog=_EPILOG,
             context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="gsh-lab")
def cli():
    """gsh-lab: a virtual laboratory for granular media (Granular Solid Hydrodynamics).

    Write a lab protocol in YAML, pick a parameter set, run it: the response of
    a uniform sample goes to an HDF5 file and, optionally, a plot.
    Compression is positive in everything you read or write.
    """


def main():
    from gsh_lab import interrupt

    previous = interrupt.install()
    try:
        cli(prog_name="gsh-lab")
    except KeyboardInterrupt:  # before click runs (the imports)
        sys.exit(130)
    finally:  # (main() called in a long-lived process: it leaves no trace there)
        interrupt.uninstall(previous)
