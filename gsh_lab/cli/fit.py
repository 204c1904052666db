"""``gsh-lab fit``: calibrate a set to measured tests (critical state, curves); write it."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from gsh_lab.cli.compare_data import check_plot_name, save_plot, write_json
from gsh_lab.cli.options import (
    EXIT_BREAKDOWN,
    check_output_path,
    fail_input,
    handles_input_errors,
    overwrite_option,
    quiet_option,
)


@click.command()
@click.argument("fit_file", metavar="FIT.yaml", type=click.Path(path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="Parameter-set YAML to write (loadable by gsh-lab run --params).")
@click.option("--json", "json_path", type=click.Path(path_type=Path), default=None,
              help="Also write the fit report (values, uncertainties, cost, coverage, stops, "
                   "critical-state residuals) as JSON.")
@click.option("--plot", "plot_path", type=click.Path(path_type=Path), default=None,
              help="Overlay the fitted model on the measured curves (PNG/PDF/SVG).")
@click.option("--critical-plot", "critical_plot", type=click.Path(path_type=Path), default=None,
              help="With a critical_state step: the set's critical-state line e_c(p) against "
                   "the tests (PNG/PDF/SVG).")
@click.option("--name", default=None, help="Name of the written set (default: the fit file's "
                                           "'name', else <set>_fit).")
@click.option("--max-nfev", type=click.IntRange(1, 100000), default=None,
              help="Limit the least-squares iterations (overrides the fit file).")
@overwrite_option
@quiet_option
@handles_input_errors
def fit(fit_file, output, json_path, plot_path, critical_plot, name, max_nfev, overwrite,
        quiet):
    """Calibrate the set named in FIT.yaml to its tests.

    Two optional steps: 'critical_state' fits the critical-state parameters to
    phi_c and points (p, e_c) -- given, or the end states of tests that reached
    stationarity -- by the closed forms [3b-3a, 3b-4a] (milliseconds);
    'parameters' then adjusts chosen parameters to the tests' whole curves by
    least squares (the critical state re-solved at every trial). The curve
    objective is compare's: each test's whole measured range, a stopped run's
    last state held and each missing point penalised. Prints the values, their
    standard uncertainty from the Jacobian, the cost and, per test, coverage,
    where and why the run stopped and the model's limits; writes a parameter
    set whose fitted values have origin 'fit'. Exit code 1 if the optimiser
    did not converge (the set is still written, and says so).
    """
    from gsh_lab.experiments.fit import load_fit_spec, run_fit, write_parameter_set

    for path, what in ((output, "output"), (json_path, "JSON file"), (plot_path, "plot"),
                       (critical_plot, "plot")):
        check_output_path(path, overwrite, what)
    check_plot_name(plot_path)
    check_plot_name(critical_plot)
    if output.suffix not in (".yaml", ".yml"):
        fail_input(f"{output}: the parameter set needs a .yaml file name")
    spec = load_fit_spec(fit_file)
    if critical_plot is not None and spec.critical is None:
        fail_input(f"{fit_file}: --critical-plot needs a 'critical_state' step in the fit file")
    if max_nfev is not None:
        spec.options["max_nfev"] = max_nfev
    if not quiet:
        steps = (["the critical state"] if spec.critical else []) + (
            [", ".join(p.name for p in spec.parameters)] if spec.parameters else [])
        click.echo(f"fitting {' then '.join(steps)} of set {spec.parameter_set} to "
                   f"{', '.join(spec.tests) or 'all tests'} of {spec.data} ...")
    progress = None
    if not quiet and spec.parameters:
        from gsh_lab.progress import Countdown

        # least squares: at most max_nfev steps, each one evaluation plus one per parameter
        # for the forward-difference Jacobian, and the start and the final evaluation
        count = Countdown(spec.options["max_nfev"] * (1 + len(spec.parameters)) + 2,
                          at_most=True)

        def progress(n, values, cost):
            count.tick()
            shown = ", ".join(f"{k} = {v:.5g}" for k, v in values.items())
            click.echo(f"{count.tag()} evaluation {n}: {shown}; cost {cost:.6g}", err=True)

    result = run_fit(spec, progress=progress)
    write_parameter_set(output, result, name)
    if json_path is not None:
        report = result.to_dict()
        report["parameter_set_file"] = str(output)
        write_json(json_path, report)
    if plot_path is not None:
        from gsh_lab.experiments.metrics import plot_comparison
        from gsh_lab.experiments.protocol import sample_name

        pairs = [(t, result.curves[sample_name(t.test_id)]) for t in result.tests
                 if sample_name(t.test_id) in result.curves]
        save_plot(plot_path, lambda tmp: plot_comparison(
            pairs, tmp, f"fit {fit_file.name}: model (lines) against measurement (points)",
            params=result.final_params))
    if critical_plot is not None:
        from gsh_lab.experiments.critical import critical_state_figure

        cfit = result.critical
        used = {p.label for p in cfit.target.points}
        shown = [t for t in result.dataset.tests if t.test_id in used] or result.tests
        set_name = name or spec.name or f"{result.params.name}_fit"
        save_plot(critical_plot, lambda tmp: critical_state_figure(
            cfit, shown, tmp, others=[(f"set {result.params.name} (start)", result.params)],
            set_label=f"set {set_name}"))
    if not quiet:
        click.echo(result.table())
        click.echo(f"wrote {output}" + "".join(
            f" and {p}" for p in (json_path, plot_path, critical_plot) if p is not None))
    if not result.success:
        click.echo(f"warning: the optimiser did not converge: {result.message}", err=True)
        sys.exit(EXIT_BREAKDOWN)
