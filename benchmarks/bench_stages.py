"""Benchmark: run time against the number of stages (issue 15: linear in stages).

The shipped ``load_unload_cycles`` protocol (isochoric load/unload cycles of set I, 151
output points a stage) with its repeat block run ``N`` times: ``1 + 2 N`` stages. One
measurement is what ``gsh-lab run`` does, in this process: parse the protocol, build
the scene, run it, write the HDF5 file (built in memory, its bytes written at once).
Rounds alternate about 500 and 2000 stages (``N`` = 250 and 1000), each timed by
``time.process_time`` (the CPU time: on a shared machine the wall clock measures the
neighbours); a round's ratio is t(2001 stages) / t(501 stages), 3.99 if linear (the
floor: <= 4.5). Then, with ``--max``, once the 10,000-stage maximum (``N`` = 4999:
9999 stages; the parser refuses more than 10 000): its time a stage and the peak RSS.

    python benchmarks/bench_stages.py [--rounds 3] [--max]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

from gsh_lab.lab import run_scene
from gsh_lab.protocol.parse import parse_protocol_text
from gsh_lab.resources import shipped_files
from gsh_lab.result.hdf5 import write_result
from gsh_lab.scene.build import build_scene

TEXT = shipped_files("protocols")["load_unload_cycles"].read_text()


def one(n_repeat: int, out: Path) -> dict:
    """The phases of one run of 1 + 2 n_repeat stages [s of CPU]."""
    assert "repeat: 3" in TEXT
    text = TEXT.replace("repeat: 3", f"repeat: {n_repeat}")
    t = [time.process_time()]
    prot = parse_protocol_text(text, "load_unload_cycles.yaml")
    t.append(time.process_time())
    scene = build_scene(prot)
    t.append(time.process_time())
    result = run_scene(scene)
    t.append(time.process_time())
    write_result(out, result)
    t.append(time.process_time())
    assert result.ok, [st.message for st in result.samples[0].stages if not st.ok][:1]
    stages = len(result.samples[0].stages)
    return {"stages": stages, "parse": t[1] - t[0], "build": t[2] - t[1], "run": t[3] - t[2],
            "write": t[4] - t[3], "total": t[4] - t[0], "MB": out.stat().st_size / 1e6}


def show(r: dict) -> str:
    per = 1e3 * r["total"] / r["stages"]
    return (f"{r['stages']:5d} stages: {r['total']:7.2f} s CPU ({per:.2f} ms a stage; "
            f"parse {r['parse']:.2f}, build {r['build']:.2f}, run {r['run']:.2f}, "
            f"write {r['write']:.2f}; file {r['MB']:.0f} MB)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--max", action="store_true", help="also the 10,000-stage maximum")
    ap.add_argument("--small", type=int, nargs=2, default=(250, 1000), metavar=("N1", "N2"),
                    help="the two repeat counts")
    args = ap.parse_args()
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (at the start)")
    ratios = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "r.h5"
        one(3, out)  # warm-up: imports, caches
        for i in range(args.rounds):
            pair = {}
            for n in (args.small if i % 2 == 0 else args.small[::-1]):
                pair[n] = one(n, out)
            a, b = pair[args.small[0]], pair[args.small[1]]
            ratios.append(b["total"] / a["total"])
            print(f"[round {i + 1}]\n  {show(a)}\n  {show(b)}\n  ratio {ratios[-1]:.2f} "
                  f"(linear: {b['stages'] / a['stages']:.2f}; the floor <= 4.5)")
        print(f"ratio over {len(ratios)} rounds: median {statistics.median(ratios):.2f}, range "
              f"{min(ratios):.2f}-{max(ratios):.2f}")
        if args.max:
            t0 = time.perf_counter()
            r = one(4999, out)
            peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
            print(f"the maximum:\n  {show(r)}\n  wall {time.perf_counter() - t0:.0f} s, peak RSS "
                  f"{peak:.0f} MB (of the whole benchmark)")


if __name__ == "__main__":
    main()
