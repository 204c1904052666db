"""The Karlsruhe table of ``docs/compare-and-fit.md``: sets against the shipped tests.

Run ``python -m gsh_lab.experiments.report`` (about half a minute on a quiet
machine: the two shipped curve fits run first). For each parameter set it
makes the protocol of the shipped tests (:func:`protocol_for_tests`), runs it on
the hypoplastic level and scores it by compare's rule
(:class:`~gsh_lab.experiments.metrics.Objective`: each test's whole measured
range, 201 grid points, a stopped run's last state held and 100 kPa / 1 % per
missing point). The sets:

* ``I`` -- the paper's set I;
* ``fit karlsruhe_set_I`` and ``fit karlsruhe_set_I_with_B_over_A`` -- the shipped
  fit files, fitted now (their tests are five of the fifteen);
* ``karlsruhe_fine_sand_cs`` -- the shipped critical-state calibration.

``--sets A B ...`` takes other sets (names or YAML files) instead of the fits
(``--no-fits``); ``--per-test`` adds the per-test table; ``--json FILE`` writes
every number.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from gsh_lab.experiments.data import read_dataset
from gsh_lab.experiments.metrics import Objective, compare_curves, curves_from_run, overall
from gsh_lab.experiments.protocol import protocol_for_tests, sample_name

DATA = "karlsruhe_fine_sand_drained"
SHIPPED_FITS = ("karlsruhe_set_I.yaml", "karlsruhe_set_I_with_B_over_A.yaml")
CS_SET = "karlsruhe_fine_sand_cs"


def evaluate(params, dataset, tests, objective: Objective | None = None, level="hypoplastic",
             rtol=1e-5):
    """``(metrics, summary, wall)`` of ``params`` (a ParameterSet) on ``tests``."""
    from gsh_lab.lab import run_scene
    from gsh_lab.scene.build import build_scene

    objective = objective or Objective()
    protocol = protocol_for_tests(tests, dataset, rtol=rtol, level=level)
    t0 = time.perf_counter()
    curves = curves_from_run(run_scene(build_scene(protocol, parameter_set=params)))
    metrics = [compare_curves(t, curves.get(sample_name(t.test_id)), objective,
                              params.values["B_over_A"]) for t in tests]
    return metrics, overall(metrics), time.perf_counter() - t0


def _fits_dir() -> Path:
    return Path(__file__).resolve().parents[2] / "fits"


def run_shipped_fits(progress=print):
    """``[(label, ParameterSet, FitResult)]`` of the shipped curve fits (fitted now)."""
    from gsh_lab.experiments.fit import load_fit_spec, run_fit

    out = []
    for name in SHIPPED_FITS:
        path = _fits_dir() / name
        if not path.exists():
            progress(f"# {name}: not found (needs the source tree), skipped")
            continue
        t0 = time.perf_counter()
        result = run_fit(load_fit_spec(path))
        values = ", ".join(f"{p.name} = {p.value:.5g}" for p in result.parameters)
        progress(f"# fit {name}: {values}; cost {result.start_cost:.6g} -> {result.cost:.6g}, "
                 f"{result.evaluations} evaluations, {time.perf_counter() - t0:.1f} s")
        out.append((f"fit {path.stem}", result.final_params, result))
    return out


def _f(x, scale=1.0, fmt=".1f"):
    return format(x * scale, fmt) if x is not None and math.isfinite(x) else "-"


def summary_table(rows) -> str:
    """Markdown: one row per set, ``rows = [(label, summary)]``."""
    lines = ["| set | RMSE q [kPa] | RMSE eps_v [%] | coverage mean (min) | stopped early | "
             "yield surface before the measured peak | measured peak q/p above the yield cap | "
             "RMSE q reached part only [kPa] |",
             "|---|---|---|---|---|---|---|---|"]
    for label, s in rows:
        lines.append(f"| {label} | {_f(s['rmse_q'], 1e-3)} | {_f(s['rmse_eps_v'], 100, '.2f')} | "
                     f"{_f(s['mean_coverage'], 1, '.2f')} ({_f(s['min_coverage'], 1, '.2f')}) | "
                     f"{s['stopped_early']} of {s['tests']} | {s['yield_before_peak']} | "
                     f"{s['peak_above_cap']} | {_f(s['rmse_q_reached'], 1e-3)} |")
    return "\n".join(lines)


def per_test_table(rows, tests) -> str:
    """Markdown: RMSE q [kPa] / RMSE eps_v [%] / coverage per test and set."""
    head = "| test | e0 | sigma_r0 [kPa] | " + " | ".join(label for label, _ in rows) + " |"
    lines = [head, "|---|---|---|" + "---|" * len(rows)]
    for i, t in enumerate(tests):
        cells = []
        for _, metrics in rows:
            m = metrics[i]
            cells.append(f"{_f(m.rmse_q, 1e-3, '.0f')} / {_f(m.rmse_eps_v, 100, '.2f')} / "
                         f"{m.coverage:.2f}")
        lines.append(f"| {t.test_id} | {t.void_ratio0:.3f} | {t.sigma_r0 / 1e3:.0f} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    from gsh_lab.material.parameters import load_parameter_set

    ap = argparse.ArgumentParser(prog="python -m gsh_lab.experiments.report",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--sets", nargs="*", default=None,
                    help="parameter sets to score (default: I, the shipped fits, "
                         f"{CS_SET})")
    ap.add_argument("--no-fits", action="store_true", help="do not run the shipped fits")
    ap.add_argument("--per-test", action="store_true", help="also the per-test table")
    ap.add_argument("--json", default=None, help="write every number to this JSON file")
    args = ap.parse_args(argv)
    dataset = read_dataset(DATA)
    tests = dataset.tests
    sets = []
    if args.sets:
        sets = [(s, load_parameter_set(s)) for s in args.sets]
    else:
        sets.append(("I", load_parameter_set("I")))
        if not args.no_fits:
            sets += [(label, params) for label, params, _ in run_shipped_fits()]
        sets.append((CS_SET, load_parameter_set(CS_SET)))
    objective = Objective()
    print(f"# {len(tests)} shipped tests of {Path(dataset.source).name} "
          f"({', '.join(t.test_id for t in tests)}); rule: {objective.describe()}")
    rows, per, out = [], [], {}
    for label, params in sets:
        metrics, summary, wall = evaluate(params, dataset, tests, objective)
        rows.append((label, summary))
        per.append((label, metrics))
        out[label] = {"summary": summary, "tests": [m.to_dict() for m in metrics],
                      "wall_time_s": wall}
    print(summary_table(rows))
    if args.per_test:
        print()
        print("RMSE q [kPa] / RMSE eps_v [%] / coverage, per test (whole measured range):")
        print()
        print(per_test_table(per, tests))
    if args.json:
        from gsh_lab.fileio import atomic_write

        atomic_write(args.json, json.dumps(out, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
