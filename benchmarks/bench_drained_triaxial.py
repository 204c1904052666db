"""Benchmark: the shipped drained triaxial protocol, per method.

Prints, for each sample and method at the protocol's rtol (1e-6 unless
``--rtol``), the median wall time of one solve (the stage integration alone,
25 % axial strain), nfev/njev/steps, the time of the whole library run (with
output sampling), and the ratio of each method to the fastest. Also times the
whole ``gsh-lab run`` process and ``gsh-lab --help``.

    python benchmarks/bench_drained_triaxial.py [--repeat 20] [--rtol 1e-6]

Machines are shared and noisy: quote the ratios of one run, not absolute times.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gsh_lab.lab import run_scene
from gsh_lab.models.element import ElementSystem
from gsh_lab.protocol.parse import load_protocol
from gsh_lab.scene.build import build_scene
from gsh_lab.solver.methods import METHODS
from gsh_lab.solver.stage import Event, integrate_stage


def solve_once(scene, plan, method):
    """One stage integration (what a sweep pays per run), outputs not sampled."""
    from gsh_lab.lab import _condition_event, _drives

    stage = scene.stages[0]
    kernel = scene.level.kernel(plan.x0)
    y0 = plan.y0
    stress0 = [float(s) for s in kernel.stress(kernel.prepare(y0))]
    system = ElementSystem(kernel, _drives(stage, stress0), 0.0)
    events = [Event(b.name, (lambda t, y, f=b.function: f(y)), -1, "breakdown", b.reason)
              for b in scene.level.breakdown_events(kernel)]
    events += [_condition_event(c, system, scene.params) for c in stage.until]
    start = time.perf_counter()
    integ = integrate_stage(system, y0, 0.0, 1e9, method, scene.rtol, scene.atol, events)
    return time.perf_counter() - start, integ


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--rtol", type=float, default=None)
    args = ap.parse_args(argv)
    protocol = load_protocol("drained_triaxial")
    rows = []
    for method in METHODS:
        scene = build_scene(protocol, method=method, rtol=args.rtol)
        for plan in scene.samples:
            times = []
            for _ in range(args.repeat):
                dt, integ = solve_once(scene, plan, method)
                times.append(dt)
            assert integ.status == "completed", integ.message
            rows.append((method, plan.spec.name, statistics.median(times), integ))
        t_run = statistics.median(
            _timed(lambda s=scene: run_scene(s)) for _ in range(max(args.repeat // 4, 3))
        )
        rows.append((method, "(run_scene, both samples)", t_run, None))
    best = min(r[2] for r in rows if r[3] is not None)
    print(f"drained_triaxial, rtol = {scene.rtol:g}, median of {args.repeat} solves")
    print(f"{'method':8s} {'sample':28s} {'median [ms]':>11s} {'x fastest':>9s} "
          f"{'nfev':>6s} {'njev':>5s} {'steps':>6s} {'residual':>9s}")
    for method, name, t, integ in rows:
        if integ is None:
            print(f"{method:8s} {name:28s} {1e3 * t:11.2f}")
            continue
        print(f"{method:8s} {name:28s} {1e3 * t:11.2f} {t / best:9.2f} {integ.nfev:6d} "
              f"{integ.njev:5d} {integ.n_steps:6d} {integ.max_residual:9.1e}")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "o.h5"
        cmd = [sys.executable, "-m", "gsh_lab", "run", "drained_triaxial", "-o", str(out),
               "--overwrite", "-q"]
        t_proc = statistics.median(_timed(lambda: subprocess.run(cmd, check=True))
                                   for _ in range(3))
        t_help = statistics.median(_timed(lambda: subprocess.run(
            [sys.executable, "-m", "gsh_lab", "--help"], check=True, capture_output=True))
            for _ in range(5))
    print(f"whole process 'gsh-lab run drained_triaxial': {t_proc:.2f} s; "
          f"'gsh-lab --help': {t_help:.2f} s (median)")


def _timed(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
