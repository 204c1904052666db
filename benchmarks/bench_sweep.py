"""Benchmark: a Latin-hypercube sweep of the hypoplastic drained triaxial (``gsh-lab sweep``).

The issue's floor: 1000 runs <= 10 s on a 2-core machine, all runs in the file, and the
wall time within 1.3x of ``runs x single-run time / workers`` (the ideal). On a shared
machine the single-run time drifts by tens of per cent within a minute, so a
calibration measured once, long before the sweep, misjudges the ideal. This script
therefore measures in ``--repeat`` rounds (default 5), each of:

1. *calibration*: the serial single-run time (protocol parse + scene build + solve of
   one run of the design, outputs collected), the mean over a fixed subset of the
   design (every ``--every``-th run, default 4: 250 runs; the per-run times vary over
   the design, and a strided subset holds its share of the slow runs -- the script
   checks, once at the start, the subset's mean against the whole design's from one
   serial pass over every run), measured just before the bare run and again right
   after the sweep: the ideal uses their mean, and their ratio is printed as the
   round's drift;
2. a *bare parallel* run: parse + build + solve of every run on the same number of
   forked processes, nothing recorded (what this machine gives in parallel right now);
3. the *sweep* (``run_sweep``, the ``--layout``, default packed).

Per round it prints the sweep's wall time, the ratio wall / ideal (ideal from the
round's calibration), the ratio to bare parallel and bare / ideal (the machine's
share), and the CPU time of the sweep's processes against runs x the single run's CPU
time; then the median and range of each over the rounds, and the ratio in the rounds
where the machine gave its full parallel speed (bare / ideal <= 1.1, drift within
10 %: on this shared machine the second core is at times much slower, which no sweep
can make up for). Once, before the rounds: the
per-run cost breakdown (serial, over the subset: parse + build, solve, recording the
run in the worker; for the packed layout the task's columns, pickle and journal entry,
reading the entry back in the parent, filing it and drafting the file while the
workers run, and completing the file at the end; for the per-run layout the HDF5
encoding and the parent's journal + copy), and the per-run costs inside each sweep.

    python benchmarks/bench_sweep.py [--sweep sweeps/lhs_drained_triaxial.yaml]
                                     [--runs 1000] [-j 2] [--repeat 5] [--every 4]
                                     [--layout packed|per-run]

Machines here are shared and noisy: the load average (other processes) is printed with
the figures; quote the ratios, not absolute times.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import statistics
import tempfile
import time
from pathlib import Path

import h5py

from gsh_lab.sweep.execute import (
    DRAFT_AT,
    _copy_run,
    _read_chunk,
    chunks,
    make_plan,
    run_sweep,
)
from gsh_lab.sweep.run import (
    atomic_write,
    chunk_entry_parts,
    entry_name,
    execute,
    record_task,
)
from gsh_lab.sweep.spec import load_sweep
from gsh_lab.sweep.tree import ChunkRecorder, PackedColumns, encode_image

ROOT = Path(__file__).resolve().parent.parent


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def calibrate(spec, picks, tmp: Path) -> dict:
    """Serial per-run costs [s] over the runs ``picks`` (means)."""
    plan = make_plan(spec, "bench_sweep", "packed")
    execute(plan, picks[0])  # warm-up: lazy imports, the parameter cache
    k = len(picks)
    # packed, as the workers do it: each task's runs solved, then recorded column-wise
    # into the task's recorder, then its columns, pickle and journal entry (the file)
    tasks = chunks(list(range(k)), 2)
    outs, names = [], []
    t_entry = 0.0
    for task in tasks:
        recorder = ChunkRecorder()
        part = record_task(plan, [picks[j] for j in task], recorder)
        # numbered 0..k-1: the subset's columns then fill a file of k runs
        recorder.rows[:] = task
        part = [dataclasses.replace(o, index=j) for o, j in zip(part, task)]
        outs += part
        t0 = time.perf_counter()
        names.append(entry_name(plan, part))
        atomic_write(tmp / names[-1], chunk_entry_parts(plan, part, recorder))
        t_entry += time.perf_counter() - t0
    cost = {"single run": statistics.fmean(o.timing.get("build", 0.0) + o.timing.get("solve", 0.0)
                                           for o in outs),
            "parse + build": statistics.fmean(o.timing.get("build", 0.0) for o in outs),
            "solve": statistics.fmean(o.timing.get("solve", 0.0) for o in outs),
            "record (worker)": statistics.fmean(o.timing["record"] for o in outs),
            "packed: columns + pickle + journal (worker)": t_entry / k}
    # the parent maps each entry file (no copy of its arrays) and files its columns; it
    # drafts the file once DRAFT_AT of the runs are in (the workers still busy) and
    # completes it at the end (the workers idle)
    t0 = time.perf_counter()
    entries = [_read_chunk(tmp / name, plan.token)[1] for name in names]
    cost["packed: read entry back (parent)"] = (time.perf_counter() - t0) / k
    columns = PackedColumns(k)
    with h5py.File(tmp / "packed.h5", "w") as f:
        group = f.create_group("packed")
        t0 = time.perf_counter()
        drafted = False
        for entry in entries:
            columns.add(entry)
            if not drafted and columns.runs >= DRAFT_AT * k:
                columns.sync(group)
                drafted = True
        t1 = time.perf_counter()
        in_place = columns.sync(group)
        t2 = time.perf_counter()
    columns.release()
    cost["packed: add + draft (parent, workers busy)"] = (t1 - t0) / k
    cost["packed: completion (parent, end)"] = (t2 - t1) / k
    cost["packed: journal per run [kB]"] = sum((tmp / name).stat().st_size
                                               for name in names) / k / 1e3
    if not in_place:
        print("  (the draft of the calibration subset was not completed in place)")
    # per-run: the worker encodes an HDF5 image, the parent journals and copies it
    enc, par = [], []
    with h5py.File(tmp / "per_run.h5", "w") as f:
        runs = f.create_group("runs")
        for i in picks:
            o = execute(plan, i)
            t0 = time.perf_counter()
            image = encode_image(o.tree, f"bench-{o.run_id}")
            t1 = time.perf_counter()
            atomic_write(tmp / f"{o.run_id}.h5", image)
            _copy_run(runs, image, o.run_id)
            t2 = time.perf_counter()
            enc.append(t1 - t0)
            par.append(t2 - t1)
    cost["per-run: HDF5 encode (worker)"] = statistics.fmean(enc)
    cost["per-run: journal + copy (parent)"] = statistics.fmean(par)
    return cost


def bare_run(plan, index: int) -> float:
    """Parse + build + solve of one run, nothing recorded: the work a sweep cannot avoid."""
    from gsh_lab.lab import run_sample
    from gsh_lab.protocol.parse import parse_protocol_data
    from gsh_lab.scene.build import build_scene
    from gsh_lab.sweep.run import parameter_set_for, protocol_text

    spec = plan.spec
    t0 = time.perf_counter()
    try:
        data = spec.protocol_for(plan.values[index])
        prot = parse_protocol_data(data, protocol_text(data), spec.protocol_path.name,
                                   spec.protocol_path.parent)
        scene = build_scene(prot, parameter_set=parameter_set_for(plan, prot))
        for sample_plan in scene.samples:
            run_sample(scene, sample_plan)
    except Exception:  # noqa: BLE001 -- invalid runs cost their parse + build
        pass
    return time.perf_counter() - t0


_BARE_PLAN = None


def _bare_part(part: list[int]) -> float:
    return sum(bare_run(_BARE_PLAN, i) for i in part)


def bare_parallel(spec, workers: int) -> float:
    """Wall time of every run's bare work on ``workers`` forked processes, split
    statically (no IPC but one message per worker): the machine's real parallel speed,
    against which the sweep's own overhead shows."""
    import multiprocessing as mp

    global _BARE_PLAN
    _BARE_PLAN = make_plan(spec, "bench_sweep", "packed")
    bare_run(_BARE_PLAN, 0)  # imports and the parameter set, inherited by the fork
    parts = [list(range(w, spec.n_runs, workers)) for w in range(workers)]
    t0 = time.perf_counter()
    with mp.get_context("fork").Pool(workers) as pool:
        pool.map(_bare_part, parts)
    return time.perf_counter() - t0


def single_run(plan, picks) -> tuple[float, float]:
    """The serial single-run time [s]: the mean of parse + build + solve (outputs
    collected, nothing recorded) over the runs ``picks``; and its CPU time [s]."""
    c0 = time.process_time()
    wall = statistics.fmean(bare_run(plan, i) for i in picks)
    return wall, (time.process_time() - c0) / len(picks)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", default=str(ROOT / "sweeps" / "lhs_drained_triaxial.yaml"))
    ap.add_argument("--runs", type=int, default=None, help="override the sweep's run count")
    ap.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--repeat", type=int, default=5,
                    help="rounds of calibration, bare parallel run and sweep")
    ap.add_argument("--every", type=int, default=4,
                    help="the calibration subset: every N-th run of the design")
    ap.add_argument("--layout", choices=("packed", "per-run"), default="packed")
    args = ap.parse_args()

    spec = load_sweep(args.sweep)
    if args.runs is not None:
        spec = dataclasses.replace(spec, n_runs=args.runs)
    n = spec.n_runs
    picks = list(range(0, n, max(args.every, 1)))
    plan = make_plan(spec, "bench_sweep", "packed")

    print(f"sweep            {spec.name} ({spec.design}, {', '.join(spec.keys)}), {n} runs, "
          f"{args.jobs} workers, layout {args.layout}")
    print(f"load average     {_load()} (1, 5, 15 min; at the start)")
    bare_run(plan, 0)  # warm-up: lazy imports, the parameter cache
    # the subset against the whole design, from ONE serial pass over every run (the same
    # machine state for both): the subset's mean, and those of the other strided subsets
    times = [bare_run(plan, i) for i in range(n)]
    whole = statistics.fmean(times)
    k = max(args.every, 1)
    offsets = [statistics.fmean(times[o::k]) / whole for o in range(k)]
    print(f"calibration set  every {k}th run ({len(picks)} runs); one serial pass over the "
          f"whole design: mean {1e3 * whole:.3f} ms, median "
          f"{1e3 * statistics.median(times):.3f} ms, max {1e3 * max(times):.3f} ms; the "
          f"subset's mean / the whole's {offsets[0]:.3f} (the {k} strided subsets: "
          + ", ".join(f"{r:.3f}" for r in offsets) + ")")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cost = calibrate(spec, picks, tmp)
        single = cost["single run"]
        print(f"per-run costs (serial, over the calibration set, ms; share of one run of "
              f"{1e3 * single:.2f} ms):")
        for name, v in cost.items():
            if name.endswith("[kB]"):
                print(f"  {name:<44s} {v:7.1f}")
            elif name != "single run":
                print(f"  {name:<44s} {1e3 * v:7.3f}   {v / single:6.1%}")

        def one_sweep(rep: int):
            out = tmp / f"sweep-{rep}.h5"
            c0, t0 = time.process_time(), time.perf_counter()
            report = run_sweep(spec, out, workers=args.jobs, progress=False,
                               command="bench_sweep", layout=args.layout)
            wall = time.perf_counter() - t0
            report.timing["parent_cpu"] = time.process_time() - c0
            size = out.stat().st_size
            with h5py.File(out) as f:
                in_file = int(f.attrs["n_runs"])
            out.unlink()
            return wall, report, size, in_file

        def inside(report) -> str:
            t = report.timing
            return ("mean ms per run: " + ", ".join(
                f"{name} {1e3 * t[name] / report.ran:.2f}"
                for name in ("build", "solve", "record", "pack", "encode", "parent")
                if name in t) + f"; file at the end {1e3 * t.get('write', 0.0):.0f} ms in all")

        rows = []
        for rep in range(args.repeat):
            load = _load()
            before, cpu_before = single_run(plan, picks)
            bare = bare_parallel(spec, args.jobs)
            wall, report, size, in_file = one_sweep(rep)
            after, cpu_after = single_run(plan, picks)
            single = (before + after) / 2
            ideal = n * single / args.jobs
            # CPU: the sweep's processes (parent + workers) against runs x the single
            # run's CPU time -- the sweep's own cost, whatever the machine gives in
            # parallel at the moment
            cpu = report.timing.get("parent_cpu", 0.0) + (  # -j 1: the tasks run in the parent
                report.timing.get("worker_cpu", 0.0) if args.jobs > 1 else 0.0)
            cpu_ratio = cpu / (n * (cpu_before + cpu_after) / 2) if "worker_cpu" in \
                report.timing else math.nan
            rows.append((wall, ideal, bare, after / before, cpu_ratio))
            counts = ", ".join(f"{c} {s}" for s, c in sorted(report.counts.items()))
            print(f"\n[round {rep + 1}]  load {load} at the start, {_load()} at the end")
            print(f"  single run     {1e3 * single:.3f} ms  (serial calibration: "
                  f"{1e3 * before:.3f} just before the bare run, {1e3 * after:.3f} right "
                  "after the sweep; the mean)")
            print(f"  wall           {wall:.2f} s   ({n} runs: {counts}; {in_file} in the "
                  f"file, {size / 1e6:.1f} MB); floor 10 s {'met' if wall <= 10 else 'NOT met'}")
            print(f"  ideal          {ideal:.2f} s   (runs x single run / workers)")
            print(f"  bare parallel  {bare:.2f} s   (just before the sweep)")
            print(f"  ratio          {wall / ideal:.2f}   (wall / ideal; the issue asks <= 1.3);"
                  f" ratio to bare {wall / bare:.2f}, bare / ideal {bare / ideal:.2f}")
            if report.ran:
                print(f"  inside the sweep: {inside(report)}")
            print(f"  CPU            {cpu:.2f} s (parent "
                  f"{report.timing.get('parent_cpu', 0.0):.2f}, workers "
                  f"{report.timing.get('worker_cpu', math.nan):.2f}) = {cpu_ratio:.2f} x runs x "
                  "the single run's CPU time")

        def stat(name: str, values: list[float]) -> None:
            print(f"  {name:<16s} median {statistics.median(values):.2f}, range "
                  f"{min(values):.2f}-{max(values):.2f}  ("
                  + ", ".join(f"{v:.2f}" for v in values) + ")")

        print(f"\nover the {len(rows)} rounds:")
        stat("wall [s]", [r[0] for r in rows])
        stat("ratio", [r[0] / r[1] for r in rows])
        stat("ratio to bare", [r[0] / r[2] for r in rows])
        stat("bare / ideal", [r[2] / r[1] for r in rows])
        stat("drift", [r[3] for r in rows])
        stat("CPU ratio", [r[4] for r in rows])

        print("  (drift: the single-run time after the sweep over that before the bare run; "
              "far from 1, the machine's speed changed within the round)")
        print("  (CPU ratio: CPU time of the sweep's processes over runs x the single run's "
              "CPU time; the sweep's own overhead, though it too grows when the machine is "
              "contended)")
        # the rounds in which the machine gave its full parallel speed (bare parallel
        # within 10 % of the ideal, the calibration steady within 10 %)
        full = [r for r in rows if r[2] / r[1] <= 1.1 and 0.9 <= r[3] <= 1.1]
        if full:
            print(f"  rounds with bare / ideal <= 1.10 and drift within 10 %: {len(full)} of "
                  f"{len(rows)}; ratio " + ", ".join(f"{r[0] / r[1]:.2f}" for r in full)
                  + f" (median {statistics.median(r[0] / r[1] for r in full):.2f})")
        else:
            print(f"  no round with bare / ideal <= 1.10 and drift within 10 % (of {len(rows)})")


if __name__ == "__main__":
    main()
