"""``gsh-lab plot``: the standard plots of a result file."""

from __future__ import annotations

from pathlib import Path

import click

from gsh_lab.cli.options import (
    check_output_path,
    handles_input_errors,
    overwrite_option,
    quiet_option,
    run_option,
)
from gsh_lab.errors import InputError

_KINDS = ("auto", "triaxial", "stress-path", "cyclic", "creep", "time", "shear", "waves")


def read_result_file(path: Path, run_id: str | None = None) -> tuple[dict, dict]:
    """``(runs, provenance)`` of a result file, or of the run ``run_id`` (``--run``) of a
    sweep file; a missing or foreign file, a sweep file without ``--run``, an unknown
    run or one without a result is an InputError."""
    from gsh_lab.result.plot import read_runs
    from gsh_lab.result.reader import open_hdf5
    from gsh_lab.result.sweepfile import SWEEP_FORMAT

    with open_hdf5(path, "a gsh-lab result file") as f:
        fmt, n_runs = f.attrs.get("format"), f.attrs.get("n_runs")
    if fmt == SWEEP_FORMAT:
        if run_id is None:
            raise InputError(f"a sweep file of {n_runs if n_runs is not None else '?'} runs: "
                             "name the run with --run ID (e.g. --run 0; the summary table "
                             "lists them)", str(path))
        from gsh_lab.sweep import read_run_result

        try:
            return read_run_result(path, run_id)
        except KeyError as exc:
            raise InputError(str(exc.args[0]), str(path), "--run") from None
        except (ValueError, OSError) as exc:
            raise InputError(str(exc), str(path), "--run") from None
    if run_id is not None:
        raise InputError("only a sweep file (gsh-lab sweep) has runs to choose from; this is "
                         "not one", str(path), "--run")
    try:
        return read_runs(path)
    except (ValueError, KeyError, OSError) as exc:
        detail = str(exc).removeprefix(f"{path}: ")  # (the file is named once)
        raise InputError(f"not a readable gsh-lab result file ({detail})", str(path)) from None


def check_variable(name: str, runs: dict, option: str) -> None:
    from gsh_lab.result.plot import variables_in

    valid = variables_in(runs)
    if name not in valid:
        raise InputError(f"unknown variable {name!r}; valid: {', '.join(valid)}",
                         "command line", option)


@click.command()
@click.argument("result", metavar="RESULT.h5", type=click.Path(path_type=Path))
@click.option("-o", "--output", type=click.Path(path_type=Path), default=None,
              help="Image to write (.png, .pdf, .svg); default: RESULT.png for --kind auto, "
                   "RESULT_<kind>.png, RESULT_<y>_vs_<x>.png (a sweep run: RESULT_run<ID>...).")
@click.option("--kind", type=click.Choice(_KINDS), default="auto", show_default=True,
              help="Which plots: triaxial (q, eps_v, e, phi_mob vs eps_a; q-p; e-ln p), "
                   "stress-path, cyclic (hysteresis, butterfly), creep (held stages vs log "
                   "time), time (vs time: vibration, tapping), shear (tau, tau/sigma_n, "
                   "eps_v, e vs gamma_xy: simple shear), waves (wave speeds against p and eps_a "
                   "with the Hardin-Richart line, anisotropy, omega_0, decay lengths: a run "
                   "with --waves); auto picks by what the protocol controls.")
@click.option("--x", "x", default=None, metavar="VAR",
              help="Plot --y against this variable instead (default time).")
@click.option("--y", "y", default=None, metavar="VAR",
              help="Any scalar dataset, or phi_mob, stage_time, void_ratio_change, eps_s, "
                   "u_s_signed, v_s.")
@click.option("--logx", is_flag=True, help="Log x axis (with --y).")
@click.option("--logy", is_flag=True, help="Log y axis (with --y).")
@click.option("--title", default=None, help="Figure title (default: protocol, set, level).")
@run_option
@overwrite_option
@quiet_option
@handles_input_errors
def plot(result, output, kind, x, y, logx, logy, title, run_id, overwrite, quiet):
    """Draw the standard soil-mechanics plots of RESULT.h5 (written by gsh-lab run,
    or one run of a gsh-lab sweep file with --run).

    Every sample is overlaid; a stage that did not complete is marked with a
    cross at its last point, its status in the legend and its reason in a
    footnote. Strains in %, stresses in kPa, compression-positive.
    """
    runs, info = read_result_file(result, run_id)
    if x is not None and y is None:
        raise InputError("--x needs --y (the variable to plot against it)", "command line", "--x")
    if y is not None:
        check_variable(y, runs, "--y")
        check_variable(x or "time", runs, "--x")
    if output is None:
        output = default_plot_name(result, info.get("run_id"), kind, x, y)
    if output.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise InputError("needs a .png, .pdf or .svg file name", str(output))
    check_output_path(output, overwrite, "plot")
    from gsh_lab.result.plot import draw, variables_in

    if kind == "shear" and "gamma_xy" not in variables_in(runs):
        raise InputError("--kind shear needs a simple-shear result (gamma_xy); this one has "
                         "none: use --kind auto", str(result), "--kind")

    if kind == "waves" and y is None and not any(
            "c_s_ar" in st[2] for stages in runs.values() for st in stages):
        raise InputError("--kind waves needs the wave outputs; this result has none: run "
                         "with --waves (or 'outputs: [waves]' in the protocol)", str(result),
                         "--kind")
    draw(runs, info, output, kind=kind, x=x, y=y, title=title, logx=logx, logy=logy)
    if not quiet:
        click.echo(f"wrote {output}")


def default_plot_name(result: Path, run_id: str | None, kind: str, x: str | None,
                      y: str | None) -> Path:
    """``out.png`` (``--kind auto``), ``out_stress-path.png``, ``out_T_g_vs_stage_time.png``;
    a sweep run's with ``_run0042``: different plots of one file get different names."""
    stem = result.stem + (f"_run{run_id}" if run_id else "")
    if y is not None:
        stem += f"_{y}_vs_{x or 'time'}"
    elif kind != "auto":
        stem += f"_{kind}"
    return result.with_name(stem + ".png")
