"""Benchmark: a Latin-hypercube sweep of the hypoplastic drained triaxial (``gsh-lab sweep``).

For each storage layout (``packed``, ``per-run``) prints the number of runs and workers,
the sweep's wall time, the serial single-run time (protocol parse + scene build + solve
of one run of the design, outputs collected: the mean over a spread of the design's
runs, measured in this process just before), the ideal time
``runs x single-run / workers``, the ratio wall / ideal, a bare-parallel baseline (parse + build +
solve of every run on the same number of forked processes, nothing recorded: what this
machine gives in parallel right now) and the ratio to it, and the per-run overhead
breakdown (in the workers: recording the run's tree, and for the packed layout packing
the chunk into columns, pickling and journalling it, for the per-run layout the HDF5
encoding; in the parent: reading the packed entry back, or journalling and copying the
per-run image; at the end: the file).

    python benchmarks/bench_sweep.py [--sweep sweeps/lhs_drained_triaxial.yaml]
                                     [--runs 1000] [-j 2] [--calibrate 0]
                                     [--layout packed|per-run|both]

The issue's floor: 1000 runs <= 10 s on a 2-core machine, and a ratio <= 1.3. Machines
here are shared and noisy: the load average (other processes) is printed with the
figures; quote ratios of one run, not absolute times.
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

from gsh_lab.sweep.execute import MAX_CHUNK, _copy_run, _read_chunk, make_plan, run_sweep
from gsh_lab.sweep.run import atomic_write, chunk_entry_parts, entry_name, execute
from gsh_lab.sweep.spec import load_sweep
from gsh_lab.sweep.tree import encode_image, write_chunks

ROOT = Path(__file__).resolve().parent.parent


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def calibrate(spec, picks, tmp: Path) -> dict:
    """Serial per-run costs [s] over the runs ``picks`` (means)."""
    plan = make_plan(spec, "bench_sweep", "packed")
    execute(plan, picks[0])  # warm-up: lazy imports, the parameter cache
    outs = [execute(plan, i) for i in picks]
    cost = {"single run": statistics.fmean(o.timing.get("build", 0.0) + o.timing.get("solve", 0.0)
                                           for o in outs),
            "parse + build": statistics.fmean(o.timing.get("build", 0.0) for o in outs),
            "solve": statistics.fmean(o.timing.get("solve", 0.0) for o in outs),
            "record tree (worker)": statistics.fmean(o.timing["record"] for o in outs)}
    k = len(outs)
    # packed: the worker turns its chunk into columns, pickles them and journals them
    # (writes the entry file); the parent maps each entry file (no copy of its arrays),
    # and at the end puts the chunks' arrays together into the file
    parts = [outs[i:i + MAX_CHUNK] for i in range(0, k, MAX_CHUNK)]
    t0 = time.perf_counter()
    names = []
    for part in parts:
        names.append(entry_name(plan, part))
        atomic_write(tmp / names[-1], chunk_entry_parts(plan, part))
    cost["packed: columns + pickle + journal (worker)"] = (time.perf_counter() - t0) / k
    t0 = time.perf_counter()
    columns = [_read_chunk(tmp / name, plan.token)[1] for name in names]
    cost["packed: read entry back (parent)"] = (time.perf_counter() - t0) / k
    t0 = time.perf_counter()
    with h5py.File(tmp / "packed.h5", "w") as f:
        write_chunks(f.create_group("packed"), k, columns)
    cost["packed: file write (parent, end)"] = (time.perf_counter() - t0) / k
    cost["packed: journal per run [kB]"] = sum((tmp / name).stat().st_size
                                               for name in names) / k / 1e3
    # per-run: the worker encodes an HDF5 image, the parent journals and copies it
    enc, par = [], []
    with h5py.File(tmp / "per_run.h5", "w") as f:
        runs = f.create_group("runs")
        for o in outs:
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", default=str(ROOT / "sweeps" / "lhs_drained_triaxial.yaml"))
    ap.add_argument("--runs", type=int, default=None, help="override the sweep's run count")
    ap.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--calibrate", type=int, default=0,
                    help="runs measured serially for the single-run time and the overheads "
                         "(default 0: every run of the design -- the solve times have a heavy "
                         "tail, a few runs cost 100x the median, so a sample misjudges the mean)")
    ap.add_argument("--layout", choices=("packed", "per-run", "both"), default="both")
    ap.add_argument("--repeat", type=int, default=3,
                    help="packed-layout sweeps (each after a bare-parallel baseline); the "
                         "per-run layout runs once")
    args = ap.parse_args()

    spec = load_sweep(args.sweep)
    if args.runs is not None:
        spec = dataclasses.replace(spec, n_runs=args.runs)
    n = spec.n_runs
    k = min(args.calibrate, n) if args.calibrate > 0 else n
    picks = sorted({round(i * (n - 1) / max(k - 1, 1)) for i in range(k)})
    layouts = ("packed", "per-run") if args.layout == "both" else (args.layout,)

    print(f"sweep            {spec.name} ({spec.design}, {', '.join(spec.keys)})")
    print(f"load average     {_load()} (1, 5, 15 min; before calibration)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cost = calibrate(spec, picks, tmp)
        single = cost["single run"]
        print(f"single run       {1e3 * single:.2f} ms  (parse + build + solve, outputs "
              f"collected; mean over {len(picks)} runs of the design, serial)")
        print("per-run costs (serial measurements, ms; share of one run):")
        for name, v in cost.items():
            if name.endswith("[kB]"):
                print(f"  {name:<38s} {v:7.1f}")
            elif name != "single run":
                print(f"  {name:<38s} {1e3 * v:7.3f}   {v / single:6.1%}")
        ideal = n * single / args.jobs
        for layout in layouts:
            for rep in range(args.repeat if layout == "packed" else 1):
                bare = bare_parallel(spec, args.jobs)
                out = tmp / f"sweep-{layout}-{rep}.h5"
                load = _load()
                t0 = time.perf_counter()
                report = run_sweep(spec, out, workers=args.jobs, progress=False,
                                   command="bench_sweep", layout=layout)
                wall = time.perf_counter() - t0
                size = out.stat().st_size
                out.unlink()
                counts = ", ".join(f"{c} {s}" for s, c in sorted(report.counts.items()))
                print(f"\n[{layout}, run {rep + 1}]")
                print(f"runs             {n}  ({counts})")
                print(f"workers          {args.jobs}")
                print(f"wall             {wall:.2f} s   (file {size / 1e6:.1f} MB)")
                print(f"ideal            {ideal:.2f} s   (runs x single run / workers)")
                print(f"ratio            {wall / ideal:.2f}   (wall / ideal; the issue asks "
                      "<= 1.3)")
                print(f"bare parallel    {bare:.2f} s   (parse + build + solve of every run on "
                      f"{args.jobs} forked processes, nothing recorded, just before)")
                print(f"ratio to bare    {wall / bare:.2f}   (the sweep's own overhead; "
                      f"bare / ideal = {bare / ideal:.2f} is the machine's)")
                print(f"floor 10 s       {'met' if wall <= 10.0 else 'NOT met'}")
                print(f"load average     {load} at the start, {_load()} at the end")
                if report.ran:
                    t = report.timing
                    print("inside the sweep (mean ms per run): "
                          + ", ".join(f"{name} {1e3 * t[name] / report.ran:.2f}"
                                      for name in ("build", "solve", "record", "pack", "encode",
                                                   "parent") if name in t)
                          + f"; file at the end {1e3 * t.get('write', 0.0):.0f} ms in all")

if __name__ == "__main__":
    main()
