"""Benchmark: the exact (generated) Jacobian of the element against the complex-step one.

Part 1, one Jacobian: for each model level and control mode, the median time of
one :meth:`ElementSystem.jacobian` (generated partials at fixed rates and the
implicit function theorem; one real rate solve) against one
:meth:`ElementSystem.jacobian_complex_step` (one complex rate solve per state
component), at random valid states of ``tests/test_jacobian_exact.py``.

Part 2, whole stages: the shipped ``creep`` protocol (relaxational, held
stresses) and the shipped ``drained_triaxial`` scene on the relaxational level
(with ``T_g0`` near ``f0`` times the loading rate; the general path), with
Radau, BDF and LSODA, once with the exact Jacobian and once with the
complex-step one: wall time of the run (all stages), nfev, njev, steps, and
how many Jacobians fell back to complex step.

    python benchmarks/bench_jacobian_exact.py [--repeat 200] [--runs 3] [-o FILE]

Machines are shared and noisy: quote the ratios of one run, not absolute times.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_jacobian_exact import _level, _state, _system  # noqa: E402

from gsh_lab.lab import run_scene  # noqa: E402
from gsh_lab.models.element import ElementSystem  # noqa: E402
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text  # noqa: E402
from gsh_lab.scene.build import build_scene  # noqa: E402

#: the shipped drained triaxial (dense and loose, set I, 500 kPa) on the relaxational level,
#: from T_g0 near f0 times the loading rate (from rest no rates hold the radial stress)
TRIAXIAL = """
name: drained_triaxial_relaxational
material: {parameter_set: I}
model: {level: relaxational}
samples:
  dense: {density: {void_ratio: 0.765}, stress: {isotropic: 500 kPa}, T_g0: 1.2247e-4}
  loose: {density: {void_ratio: 0.950}, stress: {isotropic: 500 kPa}, T_g0: 1.2247e-4}
stages:
  - name: shear
    control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
    until: [{variable: eps_a, rises_to: 25 %}]
"""
LEVEL_CASES = [("hypoplastic", False), ("relaxational", False), ("dense_flow", False)]
MODES = ["strain", "one_stress", "two_radial", "mean_p", "spring", "kappa"]


def _median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def one_jacobian(repeat, out):
    out("Part 1: one Jacobian, median over repeats (us). 'exact' reuses the rates of the")
    out("last rhs at the same state (what an implicit solver does), 'exact+solve' solves")
    out("them again; ratio = complex step / exact (and / exact+solve)")
    out(f"{'level':14s} {'control':11s} {'exact':>7s} {'+solve':>7s} {'complex':>8s} "
        f"{'ratio':>6s} {'ratio+solve':>11s}")
    ratios, ratios_solve = [], []
    for name, a1 in LEVEL_CASES:
        level = _level(name, a1)
        rng = np.random.default_rng(0)
        for mode in MODES:
            kernel, y = _state(level, rng)
            system = _system(mode, kernel, y)
            system.rhs(0.0, y)
            exact = _median_time(lambda s=system, y=y: s.jacobian(0.0, y), repeat)
            at = system._v_at

            def solve_and_jacobian(s=system, y=y):
                s._v_at = None
                s.jacobian(0.0, y)

            solve = _median_time(solve_and_jacobian, repeat)
            system._v_at = at
            assert system.jacobian_fallbacks == 0
            cs = _median_time(lambda s=system, y=y: s.jacobian_complex_step(0.0, y), repeat)
            ratios.append(cs / exact)
            ratios_solve.append(cs / solve)
            out(f"{name:14s} {mode:11s} {1e6 * exact:7.1f} {1e6 * solve:7.1f} {1e6 * cs:8.1f} "
                f"{cs / exact:6.2f} {cs / solve:11.2f}")
    out(f"complex step / exact: median {statistics.median(ratios):.2f} "
        f"(range {min(ratios):.2f} .. {max(ratios):.2f}); / exact+solve: median "
        f"{statistics.median(ratios_solve):.2f} "
        f"(range {min(ratios_solve):.2f} .. {max(ratios_solve):.2f})")


def _run(protocol, method, level, complex_step):
    scene = build_scene(protocol, method=method, level=level)
    saved = ElementSystem.jacobian
    counts = {"exact": 0, "fallbacks": 0}
    orig_init = ElementSystem.__init__

    def init(self, *a, **k):  # collect the counters of every stage's system
        orig_init(self, *a, **k)
        systems.append(self)

    systems = []
    if complex_step:
        ElementSystem.jacobian = ElementSystem.jacobian_complex_step
    ElementSystem.__init__ = init
    try:
        t0 = time.perf_counter()
        result = run_scene(scene)
        wall = time.perf_counter() - t0
    finally:
        ElementSystem.jacobian = saved
        ElementSystem.__init__ = orig_init
    for s in systems:
        counts["exact"] += s.jacobian_exact
        counts["fallbacks"] += s.jacobian_fallbacks
    sts = [st for s in result.samples for st in s.stages]
    ok = all(st.ok for st in sts)
    stats = {k: sum(int(st.stats.get(k, 0)) for st in sts) for k in ("nfev", "njev", "n_steps")}
    return ok, wall, stats, counts


def whole_stages(runs, out):
    out("")
    out(f"Part 2: whole runs (all stages), median wall over {runs} runs; "
        "ratio = complex step / exact")
    out(f"{'scene':28s} {'method':6s} {'jacobian':8s} {'ok':3s} {'wall s':>8s} "
        f"{'nfev':>7s} {'njev':>6s} {'steps':>6s} {'fallbk':>6s}  ratio")
    scenes = [("creep", load_protocol("creep"), None),
              ("drained triaxial relaxational", parse_protocol_text(TRIAXIAL), "relaxational")]
    for label, protocol, level in scenes:
        for method in ("Radau", "BDF", "LSODA"):
            _run(protocol, method, level, False)  # warm-up
            walls = {}
            for cs in (False, True):
                res = [_run(protocol, method, level, cs) for _ in range(runs)]
                ok, _, stats, counts = res[-1]
                walls[cs] = statistics.median(r[1] for r in res)
                tag = "complex" if cs else "exact"
                ratio = f"{walls[True] / walls[False]:6.2f}" if cs else ""
                fb = counts["fallbacks"] if not cs else "-"
                out(f"{label:28s} {method:6s} {tag:8s} {'ok' if ok else 'NO':3s} "
                    f"{walls[cs]:8.3f} {stats['nfev']:7d} {stats['njev']:6d} "
                    f"{stats['n_steps']:6d} {fb!s:>6s}  {ratio}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200, help="repeats of one Jacobian")
    ap.add_argument("--runs", type=int, default=3, help="runs of each whole scene")
    ap.add_argument("-o", "--output", type=Path, default=None, help="also write the table")
    args = ap.parse_args(argv)
    lines = []

    def out(s):
        print(s, flush=True)
        lines.append(s)

    out("# python benchmarks/bench_jacobian_exact.py"
        + (f" --repeat {args.repeat} --runs {args.runs}"))
    out("# timings on a shared, loaded machine: read the ratios, not the absolute times")
    one_jacobian(args.repeat, out)
    whole_stages(args.runs, out)
    if args.output:
        args.output.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
