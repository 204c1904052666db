"""``gsh-lab bench``: work-precision charts and the stiffness map."""

from __future__ import annotations

from pathlib import Path

import click


@click.command()
@click.option("-o", "--output-dir", "out_dir", type=click.Path(path_type=Path),
              default=Path("bench"), show_default=True,
              help="Folder for the CSV, JSON and PNG files.")
@click.option("--quick", is_flag=True, help="Three tolerances and three stiffnesses only.")
def bench(out_dir, quick):
    """Error against wall time for every method (rtol 1e-3 to 1e-10) on closed-form scenes
    and the drained triaxial, a stability map over the T_g relaxation rate (1e2 to
    1e7 /s), what inexact Jacobians cost, and every model level on every shipped scene.
    Quote ratios of one run: machines here are shared and noisy."""
    from gsh_lab.bench import run_bench

    run_bench(out_dir, quick=quick, progress=click.echo)
    click.echo(f"wrote {out_dir}/work_precision.{{csv,json,png}}, "
               f"{out_dir}/stability_map.{{csv,json,png}}, {out_dir}/jacobian_study.{{csv,json}} "
               f"and {out_dir}/model_levels.{{csv,json,png}}")
