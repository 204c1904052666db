"""Benchmark: two versions of ``gsh-lab sweep`` against each other, interleaved.

On a shared machine the speed drifts by tens of per cent within a minute, so two
versions measured one after the other are not comparable. This script keeps two
processes, A and B, each with the sweep loaded and warmed up, and runs the sweep in
them alternately (A B, B A, A B, ...): each pair sees about the same machine. It
prints every wall time and the paired ratios B / A (their median is the figure to
quote), and each side's median and fastest run.

A side is a source tree (``--a-tree`` / ``--b-tree``: a checkout of another commit,
put first on ``PYTHONPATH``; default: the installed package) and settings of
``gsh_lab.sweep.execute`` (``--a-set NAME=VALUE``, e.g.
``MAX_CHUNK=25``)::

    git worktree add /some/where/old <commit>
    python benchmarks/bench_sweep_ab.py --a-tree /some/where/old --pairs 12
    python benchmarks/bench_sweep_ab.py --a-set MAX_CHUNK=25 --a-set GUIDED_SHARE=4

Quote ratios, not absolute times; the load average is printed with them.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def serve(sweep: str, workers: int, settings: list[str]) -> None:
    """One side: load the sweep, warm up, then one sweep per line read, its wall time
    [s] printed."""
    import gsh_lab
    import gsh_lab.sweep.execute as ex
    from gsh_lab.sweep.run import execute
    from gsh_lab.sweep.spec import load_sweep

    for item in settings:
        name, value = item.split("=", 1)
        old = getattr(ex, name)  # an unknown name fails here, loudly
        setattr(ex, name, type(old)(float(value)) if isinstance(old, (int, float)) else value)
    spec = load_sweep(sweep)
    plan = ex.make_plan(spec, "bench_sweep_ab")
    for i in range(5):
        execute(plan, i)  # lazy imports, the parameter set
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "sweep.h5"
        print(f"ready {Path(gsh_lab.__file__).parent}", flush=True)
        for _ in sys.stdin:
            out.unlink(missing_ok=True)
            t0 = time.perf_counter()
            ex.run_sweep(spec, out, workers=workers, command="bench_sweep_ab")
            print(f"{time.perf_counter() - t0:.4f}", flush=True)


def side(tree: str | None, settings: list[str], args) -> subprocess.Popen:
    env = dict(os.environ)
    if tree:
        env["PYTHONPATH"] = os.pathsep.join([tree, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    cmd = [sys.executable, __file__, "--serve", "--sweep", args.sweep, "-j", str(args.jobs)]
    for item in settings:
        cmd += ["--set", item]
    return subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env=env, cwd=tempfile.gettempdir())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", default=str(ROOT / "sweeps" / "lhs_drained_triaxial.yaml"))
    ap.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--pairs", type=int, default=12)
    ap.add_argument("--a-tree"), ap.add_argument("--b-tree")
    ap.add_argument("--a-set", action="append", default=[])
    ap.add_argument("--b-set", action="append", default=[])
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--set", action="append", default=[], help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.serve:
        serve(args.sweep, args.jobs, args.set)
        return
    procs = {"A": side(args.a_tree, args.a_set, args), "B": side(args.b_tree, args.b_set, args)}
    where = {}
    for name, p in procs.items():
        line = p.stdout.readline().split()
        if not line or line[0] != "ready":
            sys.exit(f"side {name} did not start")
        where[name] = line[1]
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    walls: dict[str, list[float]] = {"A": [], "B": []}
    for i in range(args.pairs):
        for name in (("A", "B") if i % 2 == 0 else ("B", "A")):
            p = procs[name]
            p.stdin.write("go\n")
            p.stdin.flush()
            walls[name].append(float(p.stdout.readline()))
    for p in procs.values():
        p.stdin.close()
        p.wait()
    ratios = [b / a for a, b in zip(walls["A"], walls["B"])]
    print(f"sweep {Path(args.sweep).name}, {args.jobs} workers, {args.pairs} pairs (A B, B A, "
          f"...); load average at the start {load}")
    for name, tree, settings in (("A", args.a_tree, args.a_set), ("B", args.b_tree, args.b_set)):
        label = ("tree " + ("given" if tree else "installed")
                 + f" ({Path(where[name]).parent.name})"
                 + ("; " + ", ".join(settings) if settings else "; default settings"))
        print(f"  {name}: {label}")
        print("     wall [s] " + " ".join(f"{w:.3f}" for w in walls[name])
              + f"   median {statistics.median(walls[name]):.3f}, fastest {min(walls[name]):.3f}")
    print("  B / A per pair: " + " ".join(f"{r:.3f}" for r in ratios))
    print(f"  B / A: median {statistics.median(ratios):.3f} (range {min(ratios):.3f}-"
          f"{max(ratios):.3f}); fastest B / fastest A {min(walls['B']) / min(walls['A']):.3f}")


if __name__ == "__main__":
    main()
