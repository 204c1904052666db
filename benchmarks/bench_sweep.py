"""Benchmark: a sweep against the bare parallel work of its runs (``gsh-lab sweep``).

The floors (issue 15): the shipped 1000-run Latin hypercube of the hypoplastic drained
triaxial takes <= 10 s on 2 cores, every run in the file, and its wall time is within
1.2x of the *bare parallel work* measured in the same run: every run's protocol parse,
scene build and solve on the same number of forked processes, split statically,
nothing recorded -- what this machine gives in parallel right now. The machine is
shared (its second core comes and goes), so each round measures the bare work just
before and just after the sweep and takes their mean; the spread of the ratio over
the rounds is the machine's.

Once, first: the per-run costs inside a serial sweep (``-j 1``: build, solve, the
recording of the run, the chunk's columns and journal entry, the parent reading and
filing it; the file at the end), and the same for a small sweep on the general path
(``--small`` runs with ``solver.fast_path: false``: slower solves, the same recording),
each against its own bare work.

    python benchmarks/bench_sweep.py [--sweep sweeps/lhs_drained_triaxial.yaml]
                                     [--runs 1000] [-j 2] [--repeat 5] [--small 20]

Quote the ratios, not absolute times; the load average is printed with them.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import tempfile
import time
from pathlib import Path

import h5py

from gsh_lab.sweep.execute import make_plan, run_sweep
from gsh_lab.sweep.spec import copy_data, load_sweep, set_key

ROOT = Path(__file__).resolve().parent.parent


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def bare_run(plan, index: int) -> None:
    """Parse + build + solve of one run, nothing recorded: the work a sweep cannot avoid."""
    from gsh_lab.lab import run_sample
    from gsh_lab.protocol.parse import parse_protocol_data
    from gsh_lab.scene.build import build_scene
    from gsh_lab.sweep.run import parameter_set_for, protocol_text

    spec = plan.spec
    try:
        data = spec.protocol_for(plan.values[index])
        prot = parse_protocol_data(data, protocol_text(data), spec.protocol_path.name,
                                   spec.protocol_path.parent)
        scene = build_scene(prot, parameter_set=parameter_set_for(plan, prot))
        for sample_plan in scene.samples:
            run_sample(scene, sample_plan)
    except Exception:  # noqa: BLE001 -- invalid runs cost their parse + build
        pass


_PLAN = None


def _bare_part(part: list[int]) -> None:
    for i in part:
        bare_run(_PLAN, i)


def bare(spec, workers: int) -> float:
    """Wall time of every run's bare work on ``workers`` forked processes (serial: here)."""
    import multiprocessing as mp

    global _PLAN
    _PLAN = make_plan(spec, "bench_sweep")
    bare_run(_PLAN, 0)  # imports and the parameter set, inherited by the forks
    parts = [list(range(w, spec.n_runs, workers)) for w in range(workers)]
    t0 = time.perf_counter()
    if workers == 1:
        _bare_part(parts[0])
    else:
        with mp.get_context("fork").Pool(workers) as pool:
            pool.map(_bare_part, parts)
    return time.perf_counter() - t0


def sweep(spec, workers: int, out: Path):
    t0 = time.perf_counter()
    report = run_sweep(spec, out, workers=workers, command="bench_sweep", overwrite=True)
    wall = time.perf_counter() - t0
    with h5py.File(out) as f:
        in_file = int(f.attrs["n_runs"])
    return wall, report, out.stat().st_size, in_file


def breakdown(name: str, spec, tmp: Path) -> None:
    """A serial sweep's per-run costs against its serial bare work."""
    b = bare(spec, 1)
    wall, report, size, _ = sweep(spec, 1, tmp / "serial.h5")
    t, n = report.timing, report.ran
    per = {k: 1e3 * t[k] / n for k in ("build", "solve", "record", "pack", "parent") if k in t}
    print(f"{name}: {n} runs serial, bare {1e3 * b / n:.3f} ms a run, sweep {1e3 * wall / n:.3f}"
          f" ms a run: ratio to bare {wall / b:.2f}; file {size / 1e3 / n:.1f} kB a run")
    print("  per run [ms]: " + ", ".join(f"{k} {v:.3f}" for k, v in per.items())
          + f"; the file at the end {1e3 * t['write']:.0f} ms in all ("
          f"{1e3 * t['write'] / n:.3f} a run)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", default=str(ROOT / "sweeps" / "lhs_drained_triaxial.yaml"))
    ap.add_argument("--runs", type=int, default=None, help="override the sweep's run count")
    ap.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--repeat", type=int, default=5, help="rounds of bare, sweep, bare")
    ap.add_argument("--small", type=int, default=20,
                    help="runs of the general-path sweep (0: none)")
    args = ap.parse_args()

    spec = load_sweep(args.sweep)
    if args.runs is not None:
        spec = dataclasses.replace(spec, n_runs=args.runs)
    n = spec.n_runs
    print(f"sweep            {spec.name} ({spec.design}, {', '.join(spec.keys)}), {n} runs, "
          f"{args.jobs} workers")
    print(f"load average     {_load()} (1, 5, 15 min; at the start)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        breakdown("fast path", spec, tmp)
        if args.small:
            data = copy_data(spec.protocol_data)
            set_key(data, "solver.fast_path", False)
            general = dataclasses.replace(spec, protocol_data=data,
                                          n_runs=min(args.small, spec.n_runs))
            breakdown("general path", general, tmp)
        rows = []
        for rep in range(args.repeat):
            load = _load()
            before = bare(spec, args.jobs)
            wall, report, size, in_file = sweep(spec, args.jobs, tmp / "sweep.h5")
            after = bare(spec, args.jobs)
            ratio = wall / ((before + after) / 2)
            rows.append((wall, ratio, after / before))
            counts = ", ".join(f"{c} {s}" for s, c in sorted(report.counts.items()))
            print(f"\n[round {rep + 1}]  load {load} at the start, {_load()} at the end")
            print(f"  sweep          {wall:.2f} s   ({n} runs: {counts}; {in_file} in the file, "
                  f"{size / 1e6:.1f} MB); floor 10 s {'met' if wall <= 10 else 'NOT met'}")
            print(f"  bare parallel  {before:.2f} s before, {after:.2f} s after")
            print(f"  ratio to bare  {ratio:.2f}   (the floor: <= 1.2)")
            print(f"  inside         parent {1e3 * report.timing.get('parent', 0) / n:.3f} ms a "
                  f"run, the file {1e3 * report.timing.get('write', 0):.0f} ms, workers' CPU "
                  f"{report.timing.get('worker_cpu', 0):.2f} s")

        def stat(name: str, values: list[float]) -> None:
            print(f"  {name:<16s} median {statistics.median(values):.2f}, range "
                  f"{min(values):.2f}-{max(values):.2f}  ("
                  + ", ".join(f"{v:.2f}" for v in values) + ")")

        print(f"\nover the {len(rows)} rounds:")
        stat("wall [s]", [r[0] for r in rows])
        stat("ratio to bare", [r[1] for r in rows])
        stat("bare after/before", [r[2] for r in rows])
        print("  (bare after/before far from 1: the machine's speed changed within the round)")


if __name__ == "__main__":
    main()
