"""``gsh-lab compare``: simulated against measured curves (and protocols from measured tests).

Not to be confused with ``gsh-lab run --compare-levels`` (:mod:`gsh_lab.compare`),
which compares two model levels with each other.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from gsh_lab.cli.options import (
    check_output_path,
    fail_input,
    handles_input_errors,
    overwrite_option,
    params_option,
    quiet_option,
    run_option,
)
from gsh_lab.errors import InputError
from gsh_lab.fileio import atomic_output, atomic_write


def _jsonable(obj):
    """NaN/inf -> None, so the file is strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    return obj


def write_json(path: Path, data: dict) -> None:
    atomic_write(path, json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n")


def save_plot(path: Path, draw) -> None:
    """``draw(tmp_path)`` writes the figure; it lands at ``path`` only when complete."""
    atomic_output(path, draw)


def check_plot_name(path: Path | None) -> None:
    if path is not None and path.suffix.lower() not in (".png", ".pdf", ".svg"):
        fail_input(f"{path}: --plot needs a .png, .pdf or .svg file name")


def load_data(data: str, columns: Path | None, strain_measure: str | None):
    from gsh_lab.experiments.data import load_column_mapping, read_dataset

    mapping = load_column_mapping(columns) if columns is not None else None
    return read_dataset(data, mapping, strain_measure)


def _parse_matches(values) -> dict[str, str]:
    out = {}
    for item in values:
        s, sep, t = item.partition("=")
        if not sep or not s.strip() or not t.strip():
            raise InputError(f"--match {item!r}: expected SAMPLE=TEST", "command line", "--match")
        out[s.strip()] = t.strip()
    return out


def _tolerance(text: str | None, default: float, option: str) -> float:
    from gsh_lab.units import parse_quantity

    if text is None:
        return default
    try:
        value = parse_quantity(text, "strain", option)
    except InputError as exc:
        raise InputError(exc.message, "command line", option) from None
    if not value > 0:
        raise InputError(f"must be positive, got {text!r}", "command line", option)
    return value


@click.command()
@click.argument("inputs", nargs=-1, required=True, metavar="RESULT.h5 DATA")
@click.option("--plot", "plot_path", type=click.Path(path_type=Path), default=None,
              help="Overlay q-eps_a, eps_v-eps_a, q/p-eps_a and q-p to this PNG/PDF/SVG.")
@click.option("--json", "json_path", type=click.Path(path_type=Path), default=None,
              help="Write the metrics to this JSON file (SI: Pa, strains as fractions).")
@click.option("--match", "matches", multiple=True, metavar="SAMPLE=TEST",
              help="Compare result sample SAMPLE with test TEST (repeatable); refused if their "
                   "initial states differ (unless --force). Other samples are paired by "
                   "initial state.")
@click.option("--force", is_flag=True,
              help="Compare --match pairs even if their initial states differ (the report "
                   "and plot then say 'states differ').")
@click.option("--sigma-r0-tol", "sigma_tol", default=None, metavar="REL",
              help="Tolerance on sigma_r0 for a matched state, relative (default 3 %).")
@click.option("--e0-tol", "e0_tol", default=None, metavar="ABS",
              help="Tolerance on the initial void ratio for a matched state (default 0.01).")
@click.option("--stage", default=None, metavar="NAME",
              help="Stage of the result to compare (default: the last stage that ran); "
                   "strains count from its start, its first point is the initial state.")
@click.option("--columns", type=click.Path(path_type=Path), default=None, metavar="MAP.yaml",
              help="Column mapping for a plain CSV (see docs/compare-and-fit.md).")
@click.option("--strain-measure", type=click.Choice(["engineering", "logarithmic"]),
              default=None, help="Strain measure of a database file (default engineering).")
@click.option("--grid-points", type=click.IntRange(2, 100000), default=201, show_default=True,
              help="Points of the eps_a grid over each test's measured range.")
@click.option("--q-scale", default="100 kPa", show_default=True,
              help="Misfit unit of q: a missing grid point costs --penalty of it.")
@click.option("--eps-v-scale", default="1 %", show_default=True,
              help="Misfit unit of eps_v: a missing grid point costs --penalty of it.")
@click.option("--penalty", default=1.0, type=click.FloatRange(min=0.0), show_default=True,
              help="Extra misfit of a grid point the simulation did not reach, in units of "
                   "--q-scale and --eps-v-scale (in quadrature with the held state's misfit).")
@click.option("--make-protocol", "make_protocol", is_flag=True,
              help="Instead: write a protocol reproducing the tests of DATA (one argument) "
                   "to -o.")
@click.option("-o", "--output", type=click.Path(path_type=Path), default=None,
              help="With --make-protocol: the protocol YAML file to write.")
@click.option("--tests", "test_ids", default=None, metavar="ID,ID,...",
              help="With --make-protocol: the tests to include (default: all).")
@params_option
@click.option("--density-from", type=click.Choice(["void_ratio", "relative_density"]),
              default="void_ratio", show_default=True,
              help="With --make-protocol: how e_0 becomes the sample's density. When "
                   "comparing: relative_density matches states by D_r0 instead of e0.")
@click.option("--rtol", default=1e-5, type=float, show_default=True,
              help="With --make-protocol: the protocol's relative tolerance.")
@click.option("--method", default="LSODA", show_default=True,
              help="With --make-protocol: the protocol's integration method.")
@run_option
@overwrite_option
@quiet_option
@handles_input_errors
def compare(inputs, plot_path, json_path, matches, force, sigma_tol, e0_tol, stage, columns,
            strain_measure, grid_points, q_scale, eps_v_scale, penalty, make_protocol, output,
            test_ids, parameter_set, density_from, rtol, method, run_id, overwrite, quiet):
    """Compare the samples of RESULT.h5 (or of one run of a sweep file, --run ID) with
    the measured tests of DATA.

    DATA is a Sand Triaxial Test Database CSV (e.g. the shipped
    karlsruhe_fine_sand_drained, by name or path) or a plain CSV with
    --columns. A sample is compared with a test only when their initial states
    (sigma_r0, e0 at the start of the compared stage) agree within the
    tolerances: by state, or by --match (refused if the states differ, unless
    --force). Metrics cover each test's whole measured range: where a run
    stopped early its last state is held and each missing point costs
    --penalty on top; coverage, the stop strain and its reason are reported,
    with the model's limits (a measured peak q/p above the yield cap
    sqrt(3A/B), the yield surface reached before the measured peak).

    With --make-protocol DATA -o PROTOCOL.yaml: write a drained triaxial protocol
    whose samples are the tests' initial states (sigma_r0, e_0); it always matches.
    """
    if make_protocol:
        _make_protocol(inputs, output, test_ids, parameter_set, density_from, rtol, method,
                       columns, strain_measure, overwrite, quiet)
        return
    if len(inputs) != 2:
        fail_input("compare needs RESULT.h5 and DATA (or --make-protocol DATA -o FILE)")
    if output is not None:
        fail_input("-o is for --make-protocol; use --json/--plot for the comparison")
    result_path, data = Path(inputs[0]), inputs[1]
    check_output_path(json_path, overwrite, "JSON file")
    check_output_path(plot_path, overwrite, "plot")
    check_plot_name(plot_path)
    from gsh_lab.cli.plot import read_result_file
    from gsh_lab.experiments.metrics import (
        Objective,
        StateTolerance,
        compare_curves,
        curves_from_result,
        format_table,
        match_samples,
        overall,
        plot_comparison,
        set_relative_density,
    )
    from gsh_lab.experiments.protocol import relative_density
    from gsh_lab.units import parse_quantity

    try:
        objective = Objective(grid_points, parse_quantity(q_scale, "pressure", "--q-scale"),
                              parse_quantity(eps_v_scale, "strain", "--eps-v-scale"), 1.0,
                              penalty)
    except InputError as exc:
        raise InputError(exc.message, "command line", exc.path) from None
    if not (objective.q_scale > 0 and objective.eps_v_scale > 0):
        fail_input("command line: --q-scale and --eps-v-scale must be positive")
    tol = StateTolerance(_tolerance(sigma_tol, 0.03, "--sigma-r0-tol"),
                         _tolerance(e0_tol, 0.01, "--e0-tol"), density_from)
    result, info = read_result_file(result_path, run_id)
    label = result_path.name + (f" (sweep run {info['run_id']})" if info.get("run_id") else "")
    dataset = load_data(data, columns, strain_measure)
    curves = curves_from_result(result, stage, str(result_path))
    set_params = info.get("parameters", {})

    def value(name):
        v = set_params.get(name)
        return float(v[0]) if v else None

    test_dr0 = {}
    if density_from == "relative_density":
        idx = dataset.index_properties
        e_range = (idx["e_max"][0] - idx["e_min"][0]) if {"e_min", "e_max"} <= set(idx) else None
        if e_range:
            tol = StateTolerance(tol.sigma_r0_rel, tol.void_ratio0_abs, "relative_density",
                                 tol.void_ratio0_abs / e_range)
        set_relative_density(curves, value("void_ratio_min"), value("void_ratio_max"))
        for t in dataset.tests:
            try:
                test_dr0[t.test_id] = relative_density(t, dataset)
            except InputError:
                pass
    pairs, unmatched = match_samples(curves, dataset.tests, _parse_matches(matches), tol,
                                     force, "command line", test_dr0)
    pairs.sort(key=lambda pair: dataset.ids.index(pair.test_id))  # in the data file's order
    B_over_A = value("B_over_A")
    metrics = [compare_curves(dataset.test(p.test_id), curves[p.sample], objective, B_over_A,
                              pair=p) for p in pairs]
    summary = overall(metrics)
    differ = any(p.states_differ for p in pairs)
    if not quiet:
        click.echo(f"{label} against {Path(dataset.source).name}: {len(pairs)} sample(s) "
                   f"matched (initial states within {tol.describe()})"
                   + (f"; STATES DIFFER for {summary['states_differ']} (--force)" if differ
                      else ""))
        click.echo(format_table(metrics, summary, objective))
    for s, why in unmatched.items():
        click.echo(f"warning: sample '{s}' not compared: no test within the tolerances ({why})",
                   err=True)
    if json_path is not None:
        write_json(json_path, {
            "result": str(result_path), "run": info.get("run_id", ""), "data": dataset.source,
            "data_license": dataset.info.get("license", ""),
            "units": "SI: stresses in Pa, strains as fractions (logarithmic), compression "
                     "positive",
            "rule": objective.describe(),
            "objective": {"grid_points": objective.grid_points, "q_scale": objective.q_scale,
                          "eps_v_scale": objective.eps_v_scale, "penalty": objective.penalty},
            "state_tolerance": {"sigma_r0_rel": tol.sigma_r0_rel,
                                "void_ratio0_abs": tol.void_ratio0_abs, "by": tol.by,
                                "relative_density0_abs": tol.relative_density0_abs},
            "states_differ": differ,
            "pairs": [{"sample": p.sample, "test": p.test_id, "how": p.how,
                       "states_differ": p.states_differ, "sample_state": p.sample_state,
                       "test_state": p.test_state, "mismatch": p.mismatch} for p in pairs],
            "unmatched_samples": unmatched,
            "tests": [m.to_dict() for m in metrics],
            "overall": summary,
        })
    if plot_path is not None:
        from gsh_lab.result.plot import parameter_set_of

        show = [(dataset.test(p.test_id), curves[p.sample]) for p in pairs]
        alpha1 = bool((info.get("model_options") or {}).get("alpha1_stress_term", False))
        save_plot(plot_path, lambda tmp: plot_comparison(
            show, tmp, f"{label} (lines) against {Path(dataset.source).name} (points)",
            states_differ=differ, params=parameter_set_of(info), alpha1_stress_term=alpha1))
    if not quiet:
        written = [str(p) for p in (json_path, plot_path) if p is not None]
        if written:
            click.echo(f"wrote {' and '.join(written)}")


def _make_protocol(inputs, output, test_ids, parameter_set, density_from, rtol, method,
                   columns, strain_measure, overwrite, quiet):
    from gsh_lab.experiments.protocol import protocol_for_tests, protocol_text

    if len(inputs) != 1:
        fail_input("--make-protocol takes one argument, DATA")
    if output is None:
        fail_input("--make-protocol needs -o PROTOCOL.yaml")
    check_output_path(output, overwrite, "output")
    dataset = load_data(inputs[0], columns, strain_measure)
    ids = [t.strip() for t in test_ids.split(",") if t.strip()] if test_ids else None
    tests = dataset.select(ids)
    kw = {"parameter_set": parameter_set or "I", "density_from": density_from, "rtol": rtol,
          "method": method}
    from gsh_lab.scene.build import build_scene

    scene = build_scene(protocol_for_tests(tests, dataset, **kw))  # validates: exit 2 first
    from gsh_lab.experiments.protocol import protocol_warnings

    for w in list(scene.warnings) + protocol_warnings(tests):
        click.echo(f"warning: {w}", err=True)
    atomic_write(output, protocol_text(tests, dataset, **kw))
    if not quiet:
        click.echo(f"wrote {output}: {len(tests)} sample(s) "
                   f"({', '.join(t.test_id for t in tests)}); run it with gsh-lab run {output} "
                   "-o RESULT.h5")
