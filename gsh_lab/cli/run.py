"""``gsh-lab run``: run a protocol, write HDF5 (and a plot)."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from gsh_lab.cli.options import (
    EXIT_BREAKDOWN,
    check_output_path,
    fail_input,
    handles_input_errors,
    level_option,
    method_option,
    overwrite_option,
    params_option,
    parse_set_options,
    quiet_option,
    rtol_option,
    set_option,
)


def _levels_shown(scene) -> str:
    """The scene's level, or each level with the stages on it where they differ."""
    from collections import Counter

    from gsh_lab.compare import stage_levels_of

    by = Counter(stage_levels_of(scene))
    later = sum(sl.at_start for sl in scene.stage_levels)
    note = f"; {later} decided at the stage start" if later else ""
    if len(by) <= 1 and not later:
        return scene.level.name
    return "per stage (" + ", ".join(f"{name} x{n}" for name, n in by.items()) + note + ")"


@click.command()
@click.argument("protocol", metavar="PROTOCOL")
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              help="HDF5 file to write.")
@params_option
@set_option
@click.option("--plot", "plot_path", type=click.Path(path_type=Path), default=None,
              help="Also draw the standard plots to this image (as `gsh-lab plot --kind auto`: "
                   "triaxial, cyclic, creep, time or shear panels by the controls).")
@level_option
@method_option
@rtol_option
@click.option("--compare-levels", "compare", is_flag=True,
              help="Also run every stage on the next richer model level than its own; report "
                   "the largest difference per stage and output and the cost ratio (stored "
                   "in /comparison of the file).")
@click.option("--waves", is_flag=True,
              help="Also write the wave outputs at every output point of every stage (as "
                   "'outputs: [waves]' in the protocol): P and S speeds along the axial and "
                   "radial axes [m/s], softened by 1 - alpha, the crossover frequency "
                   "omega_0 = lambda T_g [1/s] and the decay lengths [m] (docs/waves.md).")
@overwrite_option
@quiet_option
@handles_input_errors
def run(protocol, output, parameter_set, set_values, plot_path, level, method, rtol, compare,
        waves, overwrite, quiet):
    """Run PROTOCOL (a YAML file, or the name of a shipped protocol).

    Every sample goes through every stage. A stage that breaks down (yield
    surface, density window, alpha >= 1, a stress it cannot hold, the solver
    giving up) stops with its reason; its output up to there is kept and
    marked, and the exit code is 1.
    """
    from gsh_lab.lab import run_scene
    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.result.hdf5 import write_result
    from gsh_lab.scene.build import build_scene

    check_output_path(output, overwrite, "output")
    check_output_path(plot_path, overwrite, "plot")
    if plot_path is not None and plot_path.resolve() == output.resolve():
        fail_input(f"{plot_path}: --plot and -o name the same file")
    if plot_path is not None and plot_path.suffix.lower() not in (".png", ".pdf", ".svg"):
        fail_input(f"{plot_path}: --plot needs a .png, .pdf or .svg file name")
    prot = load_protocol(protocol)
    if waves:
        from gsh_lab.protocol.parse import with_outputs

        prot = with_outputs(prot, ("waves",))
    overrides = parse_set_options(set_values)
    scene = build_scene(prot, parameter_set, overrides, level, method, rtol)
    if compare:  # every stage one level richer: those levels' parameters are needed
        from gsh_lab.compare import richer_levels
        from gsh_lab.models import LEVELS

        for richer in dict.fromkeys(richer_levels(scene)):
            missing = [p for p in LEVELS[richer].PARAMETERS if p not in scene.params.values]
            if missing:
                fail_input(f"--compare-levels: level '{richer}' needs {', '.join(missing)}, "
                           f"which parameter set '{scene.params.name}' lacks")
    from gsh_lab.scene.build import predicted_problems

    for w in scene.warnings + predicted_problems(scene):  # (as validate says them)
        click.echo(f"warning: {w}", err=True)
    if not quiet:
        shown = ("auto (odeint where a stage's end is known, else LSODA)" if scene.auto_method
                 else scene.method)
        click.echo(f"{prot.name}: {len(scene.samples)} sample(s) x {len(scene.stages)} stage(s), "
                   f"parameter set {scene.params.name}, level {_levels_shown(scene)}, "
                   f"{shown} rtol={scene.rtol:g}")
    result = run_scene(scene)
    comparison = None
    if compare:
        from gsh_lab.compare import compare_levels

        comparison = compare_levels(scene, result, parameter_set=parameter_set,
                                    overrides=overrides, method=method, rtol=rtol)
    write_result(output, result, command=["gsh-lab", *sys.argv[1:]],
                 comparison=comparison.to_json() if comparison else None)
    if plot_path is not None:
        from gsh_lab.result.plot import plot_result

        plot_result(output, plot_path, kind="auto")
    for sample in result.samples:
        for st in sample.stages:
            line = (f"  {sample.plan.spec.name:>12s} / {st.spec.name:<12s} {st.status:<10s} "
                    f"{st.message}")
            if "nfev" in st.stats:
                line += (f"  [nfev {st.stats['nfev']}, {st.stats['n_steps']} steps, "
                         f"{1e3 * st.stats['wall_time']:.1f} ms]")
            if st.ok and quiet:
                continue
            click.echo(line, err=not st.ok)
    for sample in result.samples:
        for st in sample.stages:
            if st.ok and st.message.endswith("(already at stage start)"):
                click.echo(f"warning: {sample.plan.spec.name} / {st.spec.name}: its until "
                           "condition held at the stage start, so the stage computed nothing "
                           "(check rises_to / falls_to and the value)", err=True)
    if comparison is not None:
        click.echo(comparison.table())
    if not quiet:
        click.echo(f"wrote {output}" + (f" and {plot_path}" if plot_path else ""))
    if not result.ok:
        sys.exit(EXIT_BREAKDOWN)
