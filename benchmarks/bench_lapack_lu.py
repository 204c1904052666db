"""Benchmark: Radau and BDF with LAPACK's getrf/getrs called directly
(:func:`gsh_lab.solver.methods._lapack_lu`) against the stock scipy solvers, which reach
the same routines through ``scipy.linalg.lu_factor``/``lu_solve``.

For each work-precision scene of ``gsh-lab bench`` (:data:`gsh_lab.bench.WORK_SCENES`),
each of the two methods and ``rtol`` 1e-6 and 1e-10, the two variants run alternately,
``--rounds`` times each, in this process; the figure is the CPU time of the best run of
each. The script also checks that both give the same outputs and counters, bit for bit.

    python benchmarks/bench_lapack_lu.py [--rounds 3] [--scenes a,b] [-o FILE]

Machines are shared and noisy: quote the ratios of one run, not absolute times.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from gsh_lab.bench import WORK_SCENES, _run
from gsh_lab.solver import methods

LAPACK = methods._lapack_lu


def _once(name: str, method: str, rtol: float, hook: bool):
    methods._lapack_lu = LAPACK if hook else (lambda solver: None)
    try:
        text_fn, _ = WORK_SCENES[name]
        t0 = time.process_time()
        _, result = _run(text_fn(rtol, method))
        return time.process_time() - t0, [st for s in result.samples for st in s.stages]
    finally:
        methods._lapack_lu = LAPACK


def _same(a, b) -> bool:
    return all(x.stats.get("nfev") == y.stats.get("nfev") and x.stats.get("nlu") == y.stats.get(
        "nlu") and all(np.array_equal(x.data[k], y.data[k], equal_nan=True) for k in x.data)
        for x, y in zip(a, b, strict=True))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--scenes", default=",".join(WORK_SCENES),
                    help="comma-separated work-precision scenes (default: all)")
    ap.add_argument("-o", "--output", type=Path)
    args = ap.parse_args(argv)
    lines = [f"bench_lapack_lu: {args.rounds} alternated rounds, CPU time, best of each"]
    header = (f"{'scene':20s} {'method':6s} {'rtol':>6s} {'stock ms':>9s} {'lapack ms':>9s} "
              f"{'ratio':>6s}  identical")
    lines.append(header)
    print(lines[0], header, sep="\n", flush=True)
    ratios, total = [], [0.0, 0.0]
    for name in [n.strip() for n in args.scenes.split(",") if n.strip()]:
        if name not in WORK_SCENES:
            ap.error(f"unknown scene {name!r}; known: {', '.join(WORK_SCENES)}")
        for method in ("Radau", "BDF"):
            for rtol in (1e-6, 1e-10):
                _once(name, method, rtol, True)  # warm-up
                stock, fast = [], []
                for _ in range(args.rounds):
                    t, a = _once(name, method, rtol, False)
                    stock.append(t)
                    t, b = _once(name, method, rtol, True)
                    fast.append(t)
                s, f = min(stock), min(fast)
                total[0] += s
                total[1] += f
                ratios.append(f / s)
                line = (f"{name:20s} {method:6s} {rtol:6.0e} {1e3 * s:9.1f} {1e3 * f:9.1f} "
                        f"{f / s:6.3f}  {'yes' if _same(a, b) else 'NO'}")
                lines.append(line)
                print(line, flush=True)
    summary = (f"all together: lapack/stock {total[1] / total[0]:.3f}; per case: median "
               f"{statistics.median(ratios):.3f}, range {min(ratios):.3f}-{max(ratios):.3f}")
    lines.append(summary)
    print(summary)
    if args.output:
        args.output.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
