"""``gsh-lab export``: a result file flattened to CSV for spreadsheets."""

from __future__ import annotations

from pathlib import Path

import click

from gsh_lab.cli.options import (
    check_output_folder,
    check_output_path,
    fail_input,
    handles_input_errors,
    overwrite_option,
    quiet_option,
    run_option,
)


@click.command()
@click.argument("result", metavar="RESULT.h5", type=click.Path(path_type=Path))
@click.option("-o", "--output", "--csv", "csv_out", type=click.Path(path_type=Path),
              default=None, metavar="OUT.csv|FOLDER",
              help="A .csv file (every sample and stage in one table) or a folder (one "
                   "<sample>__<NN>_<stage>.csv per sample and stage); default RESULT.csv "
                   "(a sweep run: RESULT_run<ID>.csv).")
@run_option
@overwrite_option
@quiet_option
@handles_input_errors
def export(result, csv_out, run_id, overwrite, quiet):
    """Flatten RESULT.h5 to CSV: one row per output point (a sweep file: the run
    named with --run).

    Columns: sample, stage, then every scalar variable with its unit in the
    header ("p [Pa]"), SI and compression-positive; a '#' comment block on top
    gives the provenance (gsh-lab version, protocol, parameter set and values,
    model level, solver, command, stage statuses).
    """
    from gsh_lab.cli.plot import read_result_file
    from gsh_lab.result.export import csv_targets, export_csv

    runs, info = read_result_file(result, run_id)
    if csv_out is None:
        csv_out = result.with_name(result.stem + (f"_run{info['run_id']}" if info.get("run_id")
                                                  else "") + ".csv")
    if csv_out.suffix.lower() == ".csv":
        if csv_out.is_dir():
            fail_input(f"{csv_out}: is a folder; name a .csv file or a folder without .csv")
        check_output_path(csv_out, overwrite, "CSV")
    else:
        if csv_out.exists() and not csv_out.is_dir():
            fail_input(f"{csv_out}: exists and is not a folder (a CSV file needs the .csv suffix)")
        check_output_folder(csv_out, "CSV folder")
        for target in csv_targets(runs, csv_out):
            if target.exists() and not overwrite:
                fail_input(f"{target}: CSV exists; pass --overwrite to replace it")
    written = export_csv(result, csv_out, runs, info)
    if not quiet:
        click.echo(f"wrote {len(written)} CSV file(s): " + ", ".join(str(p) for p in written))
