"""Benchmark: what building an HDF5 file in memory costs against writing it straight.

Issue 15: HDF5 writing straight to a file crashes the process on a full disk (a
segmentation fault, a stray temporary file), so every HDF5 output of gsh-lab is built
in memory (the core driver, ``gsh_lab.fileio.write_hdf5``) and its bytes written at
once (``atomic_write``). Its cost, measured here against the old path (``h5py.File``
on a temporary file, renamed), for three files: the shipped drained triaxial's result
(2 samples x 251 points), a 501-stage load/unload result (the shipped
``load_unload_cycles`` repeated 250 times, 151 points a stage) and, with ``--sweep``,
the shipped 1000-run sweep's file (from its journal entries). Alternating the two
ways, ``--repeat`` times each; CPU time (``time.process_time``) and wall, and the
bytes held in memory at once (the core file's buffer and its image: twice the file).

    python benchmarks/bench_write.py [--repeat 5] [--sweep]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import h5py

from gsh_lab.lab import run_scene
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.resources import shipped_files
from gsh_lab.result.hdf5 import write_result_group
from gsh_lab.scene.build import build_scene


def direct(path: Path, fill) -> None:
    """The old path: HDF5 writing to a temporary file, renamed."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    with h5py.File(tmp, "w") as f:
        fill(f)
    os.replace(tmp, path)


def in_memory(path: Path, fill) -> None:
    from gsh_lab.fileio import write_hdf5

    write_hdf5(path, fill)


def measure(name: str, fill, folder: Path, repeat: int) -> None:
    times = {"direct": [], "in memory": []}
    for i in range(repeat):
        for way, write in ((("direct", direct), ("in memory", in_memory)) if i % 2 == 0 else
                           (("in memory", in_memory), ("direct", direct))):
            out = folder / f"{way.replace(' ', '_')}.h5"
            c0, t0 = time.process_time(), time.perf_counter()
            write(out, fill)
            times[way].append((time.process_time() - c0, time.perf_counter() - t0))
    size = (folder / "in_memory.h5").stat().st_size / 1e6
    cpu = {w: statistics.median(c for c, _ in v) for w, v in times.items()}
    wall = {w: statistics.median(t for _, t in v) for w, v in times.items()}
    print(f"{name}: {size:.1f} MB; CPU median direct {cpu['direct']:.3f} s, in memory "
          f"{cpu['in memory']:.3f} s (ratio {cpu['in memory'] / cpu['direct']:.2f}); wall "
          f"direct {wall['direct']:.3f} s, in memory {wall['in memory']:.3f} s (ratio "
          f"{wall['in memory'] / wall['direct']:.2f}); memory held while writing: "
          f"{2 * size:.1f} MB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sweep", action="store_true", help="also the 1000-run sweep's file")
    args = ap.parse_args()
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (at the start); "
          f"{args.repeat} of each, alternating")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        result = run_scene(build_scene(load_protocol("drained_triaxial")))
        measure("drained_triaxial result", lambda f: write_result_group(f, result), folder,
                args.repeat)
        text = shipped_files("protocols")["load_unload_cycles"].read_text()
        result = run_scene(build_scene(parse_protocol_text(
            text.replace("repeat: 3", "repeat: 250"), "load_unload_cycles.yaml")))
        measure("501-stage load/unload result", lambda f: write_result_group(f, result), folder,
                max(1, args.repeat // 2))
        if args.sweep:
            from gsh_lab.sweep.execute import Journal, _outcomes, make_plan
            from gsh_lab.sweep.spec import load_sweep
            from gsh_lab.sweep.tree import Columns

            spec = load_sweep(Path(__file__).resolve().parent.parent / "sweeps"
                              / "lhs_drained_triaxial.yaml")
            import gsh_lab.sweep.execute as ex

            out = folder / "sweep.h5"
            ex.Journal.remove = lambda self: None  # keep the entries
            ex.run_sweep(spec, out, command="bench_write")
            plan = make_plan(spec, "bench_write")
            columns, entries = Columns(spec.n_runs), {}
            journal = Journal(plan, out, print)
            for p in sorted(journal.dir.glob("*.chunk")):
                header, arrays = journal.read(p)
                columns.add(header, arrays)
                entries.update(_outcomes(header))

            def fill(f):
                columns.write(f.create_group("packed"))
                ex._write_summary(f, plan, entries)
                f.attrs["n_runs"] = spec.n_runs
            measure("1000-run sweep file", fill, folder, args.repeat)


if __name__ == "__main__":
    main()
