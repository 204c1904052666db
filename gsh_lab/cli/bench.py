"""``gsh-lab bench``: work-precision charts, the stability map, Jacobians and model levels."""

from __future__ import annotations

from pathlib import Path

import click

from gsh_lab.cli.options import (
    check_output_folder,
    fail_input,
    handles_input_errors,
    overwrite_option,
    quiet_option,
)

#: the files ``gsh-lab bench`` writes into its folder
OUTPUTS = ("work_precision.csv", "work_precision.json", "work_precision.png",
           "stability_map.csv", "stability_map.json", "stability_map.png",
           "jacobian_study.csv", "jacobian_study.json",
           "model_levels.csv", "model_levels.json", "model_levels.png")


@click.command()
@click.option("-o", "--output", "out_dir", type=click.Path(path_type=Path),
              default=Path("bench"), show_default=True,
              help="Folder for the CSV, JSON and PNG files (created if missing; its parent "
                   "must exist).")
@click.option("--quick", is_flag=True,
              help="About a tenth of the work: rtol 1e-3, 1e-6, 1e-9 once each, stiffness "
                   "1e2, 1e4, 1e6 /s, the Jacobian study on creep with Radau only, the "
                   "model levels of drained_triaxial and creep, a step cap of 2000 (the "
                   "explicit methods on the stiff scenes give up sooner).")
@overwrite_option
@quiet_option
@handles_input_errors
def bench(out_dir, quick, overwrite, quiet):
    """Error against wall time for every method (rtol 1e-3 to 1e-10) on closed-form scenes
    and the drained triaxial, a stability map over the T_g relaxation rate (1e2 to
    1e7 /s), what inexact Jacobians cost, and every model level on every shipped scene.

    Each progress line starts with the points done, of how many, and an estimate of the
    time left. The full run takes many minutes (use --quick to try it). Quote ratios of
    one run: machines here are shared and noisy.
    """
    check_output_folder(out_dir, "benchmark folder")
    for name in OUTPUTS:
        if (out_dir / name).exists() and not overwrite:
            fail_input(f"{out_dir / name}: exists; pass --overwrite to replace it")
    from gsh_lab.bench import run_bench

    run_bench(out_dir, quick=quick, progress=None if quiet else click.echo)
    if not quiet:
        click.echo(f"wrote {out_dir}/work_precision.{{csv,json,png}}, "
                   f"{out_dir}/stability_map.{{csv,json,png}}, "
                   f"{out_dir}/jacobian_study.{{csv,json}} and "
                   f"{out_dir}/model_levels.{{csv,json,png}}")
