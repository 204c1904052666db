"""Benchmark: the shipped drained triaxial protocol, per method, fast path on and off.

Prints, for each method and sample at the protocol's rtol (1e-6 unless
``--rtol``), the median wall time of one solve (the stage integration: 25 %
axial strain, events checked, nothing sampled), nfev/njev/steps, the median
time of a whole sample run (set-up, solve and all 251 outputs), and ratios:
each solve against the fastest, and ``solve_ivp`` Radau against ``odeint`` on
the *same equations with the same Jacobian* (the axisymmetric fast path for
both). Also times the whole ``gsh-lab run`` process and ``gsh-lab --help``.

    python benchmarks/bench_drained_triaxial.py [--repeat 30] [--rtol 1e-6]

Machines are shared and noisy: quote the ratios of one run, not absolute times.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gsh_lab.lab import run_sample
from gsh_lab.protocol.parse import load_protocol
from gsh_lab.scene.build import build_scene
from gsh_lab.solver.methods import METHODS


def measure(scene, plan, repeat):
    solves, runs = [], []
    for _ in range(repeat):
        start = time.perf_counter()
        res = run_sample(scene, plan)
        runs.append(time.perf_counter() - start)
        st = res.stages[0]
        assert st.status == "completed", st.message
        solves.append(st.stats["wall_time"])
    return statistics.median(solves), statistics.median(runs), st.stats


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--rtol", type=float, default=None)
    args = ap.parse_args(argv)
    protocol = load_protocol("drained_triaxial")
    general = dataclasses.replace(protocol, solver=dataclasses.replace(protocol.solver,
                                                                       fast_path=False))
    rows = []
    for fast, proto in ((True, protocol), (False, general)):
        for method in METHODS:
            scene = build_scene(proto, method=method, rtol=args.rtol)
            for plan in scene.samples:
                run_sample(scene, plan)  # warm-up
                solve, run, stats = measure(scene, plan, args.repeat)
                rows.append((fast, method, plan.spec.name, solve, run, stats))
    best = min(r[3] for r in rows)
    print(f"drained_triaxial, rtol = {scene.rtol:g}, median of {args.repeat} runs per row")
    print(f"{'path':8s} {'method':7s} {'sample':6s} {'solve [ms]':>10s} {'x fastest':>9s} "
          f"{'run [ms]':>9s} {'nfev':>6s} {'njev':>5s} {'steps':>6s}  method used")
    for fast, method, name, solve, run, st in rows:
        print(f"{'fast' if fast else 'general':8s} {method:7s} {name:6s} {1e3 * solve:10.3f} "
              f"{solve / best:9.2f} {1e3 * run:9.2f} {st['nfev']:6d} {st['njev']:5d} "
              f"{st['n_steps']:6d}  {st['method_used']}")
    by = {(f, m, n): s for f, m, n, s, _, _ in rows}
    for name in ("dense", "loose"):
        r = by[(True, "Radau", name)] / by[(True, "odeint", name)]
        g = by[(False, "LSODA", name)] / by[(True, "odeint", name)]
        print(f"{name}: Radau / odeint, same equations and Jacobian: {r:.1f}x; "
              f"general LSODA path / fast odeint: {g:.1f}x")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "o.h5"
        cmd = [sys.executable, "-m", "gsh_lab", "run", "drained_triaxial", "-o", str(out),
               "--overwrite", "-q"]
        t_proc = statistics.median(_timed(lambda: subprocess.run(cmd, check=True))
                                   for _ in range(5))
        t_help = statistics.median(_timed(lambda: subprocess.run(
            [sys.executable, "-m", "gsh_lab", "--help"], check=True, capture_output=True))
            for _ in range(5))
    print(f"whole process 'gsh-lab run drained_triaxial': {t_proc:.2f} s; "
          f"'gsh-lab --help': {t_help:.2f} s (median of 5)")


def _timed(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
