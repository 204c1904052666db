"""Benchmark: the speed of every scene, this tree against an older one, side by side.

The issue's floors (issue 17, "every scene on a path as lean as the drained triaxial's")
are ratios measured in ONE run of this script, in CPU time, the old tree and this one
run alternately in fresh processes (``--repeat`` rounds, default 3; the spread over the
rounds is printed):

* ``scenes`` -- the protocols shipped with the OLD tree (``OLD/protocols/*.yaml``, with
  the OLD tree's parameter sets: :func:`old_scenes`), each run by both trees in one
  process per tree and round: the total CPU of all scenes (the first pass, lazy imports
  and first-use costs included; again in a process that imported every module of the
  package and scipy's integrators before timing -- the imports are the same scipy for
  both trees, and start-up is another issue's; and a warm figure, each scene's best of
  ``--passes`` further passes), per scene the CPU of one run, nfev and
  CPU/nfev ("all in": everything a run costs, divided by its right-hand sides), the
  ratio new/old per scene, and per scene CPU/nfev against the drained triaxial's (the
  fast path) in the same process. Every stage's nfev is compared with the old tree's
  (stages above 1.1x are listed). Then the NEW tree's own shipped protocols, new tree
  only (they may differ from the old ones).
* ``fast`` -- the fast path's fixed costs: a whole ``run_sample`` of the drained
  triaxial's dense sample against the bare ``odeint`` call on the same right-hand side,
  Jacobian, grid and tolerances (the best of alternated blocks, and their medians), per
  tree.
* ``sweep`` -- a 1000-run Latin-hypercube sweep of the OLD tree's creep scene (and sets)
  (``gsh-lab sweep ... -j 2``): wall time and CPU time (the process and its workers).
* ``bench-quick`` / ``bench`` -- ``gsh-lab bench --quick`` and the full ``gsh-lab bench``:
  wall and CPU time (the full one takes tens of minutes on the old tree; not in the
  default parts).

The children keep compiled bytecode (``PYTHONPYCACHEPREFIX`` in a temporary folder, filled
for both trees before anything is timed), as an installed package does: an environment with
``PYTHONDONTWRITEBYTECODE`` would otherwise compile every module afresh in every process
(the 437 kB of generated partials alone take 0.15 s), the same for both trees
(``--no-bytecode-cache``: the environment as it is).

    python benchmarks/bench_speed.py OLD_TREE [--parts scenes,new-scenes,fast,sweep,
                                     bench-quick,bench] [--repeat 3] [--passes 3]
                                     [--runs 1000] [-j 2] [--sweep-repeat 1]
                                     [--bench-repeat 1] [--no-bytecode-cache]
                                     [-o docs/bench/speed.txt]

``OLD_TREE`` is a source tree of the package to compare with (a checkout or an extracted
commit: its ``gsh_lab`` package and ``protocols/`` folder at the top); it is imported
through ``PYTHONPATH`` by the same Python as this tree. The machine is shared: quote
the ratios of one run (and their spread), never the absolute times.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: a fresh process per tree: runs the given protocol files, prints JSON
SCENES_WORKER = r"""
import json, sys, time
t_import = time.process_time()
import gsh_lab
from gsh_lab.lab import run_scene
from gsh_lab.protocol.parse import load_protocol
from gsh_lab.scene.build import build_scene
files, passes, preload = json.loads(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "1"
if len(sys.argv) > 4 and sys.argv[4] == "1":  # the scalar atol of the old code on every state
    import gsh_lab.models as _models  # noqa: F401 (the levels' kernels are defined on import)
    from gsh_lab.models.base import Kernel

    def _subclasses(c):
        for s in c.__subclasses__():
            yield s
            yield from _subclasses(s)

    for c in [Kernel, *_subclasses(Kernel)]:
        if "absolute_tolerances" in c.__dict__:
            c.absolute_tolerances = lambda self, atol: atol
if preload:  # every module of the package and scipy's integrators imported before timing
    import importlib, pkgutil
    import scipy.integrate, scipy.optimize, scipy.interpolate  # noqa: F401
    for m in pkgutil.walk_packages(gsh_lab.__path__, "gsh_lab."):
        try:
            importlib.import_module(m.name)
        except Exception:
            pass
t_import = time.process_time() - t_import

def one(path):
    t0 = time.process_time()
    scene = build_scene(load_protocol(path))
    result = run_scene(scene)
    cpu = time.process_time() - t0
    stages = [[s.plan.spec.name, st.index, st.spec.name, st.status,
               int(st.stats.get("nfev", 0)), str(st.stats.get("method_used", "")),
               str(st.stats.get("jacobian", ""))]
              for s in result.samples for st in s.stages]
    return cpu, scene.level.name, stages

first, best, info = {}, {}, {}
t_all = time.process_time()
for f in files:
    cpu, level, stages = one(f)
    first[f], best[f], info[f] = cpu, cpu, (level, stages)
total_first = time.process_time() - t_all
for _ in range(passes):
    for f in files:
        best[f] = min(best[f], one(f)[0])
print(json.dumps({"package": gsh_lab.__file__, "import_cpu": t_import,
                  "total_first": total_first, "first": first, "best": best,
                  "info": info}))
"""

#: the fast path's fixed costs: whole run_sample against the bare odeint call
FAST_WORKER = r"""
import json, statistics, sys, time, warnings
import numpy as np
from scipy.integrate import odeint
from gsh_lab.lab import PrincipalElement, run_sample
from gsh_lab.models.axisymmetric import reduce_system
from gsh_lab.protocol.parse import load_protocol
from gsh_lab.scene.build import build_scene
from gsh_lab.solver.methods import METHODS
from gsh_lab.solver.stage import output_times
path, n = sys.argv[1], int(sys.argv[2])
scene = build_scene(load_protocol(path))
plan = scene.samples[0]
stage = scene.stages[0]
for _ in range(10):
    res = run_sample(scene, plan)
st = res.stages[0]
assert st.status == "completed" and "odeint" in st.stats["method_used"], st.stats
element = PrincipalElement(scene, plan)
y = element.y0
system = element.system(stage, y, 0.0, element.stress(list(y)))
fast = reduce_system(system, y)
t = output_times(0.0, st.stats["t_end"], stage.output.points, stage.output.every,
                 stage.output.log_from)
m = METHODS["odeint"]
y4 = fast.reduce(y)
def bare():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return odeint(fast.rhs_grid, y4, t, Dfun=fast.jacobian_list, tfirst=True,
                      rtol=m.safety * scene.rtol, atol=m.safety * np.asarray(scene.atol),
                      full_output=True, mxstep=max(int(scene.protocol.solver.max_steps)
                                                   // max(len(t) - 1, 1), 10))
def timed(fn):  # the mean CPU of one call over a block of n calls
    t0 = time.process_time()
    for _ in range(n):
        fn()
    return (time.process_time() - t0) / n
runs, bares = [], []
for _ in range(7):  # blocks alternated, to share the machine's drift
    runs.append(timed(lambda: run_sample(scene, plan)))
    bares.append(timed(bare))
Y, info = bare()
print(json.dumps({"run_sample": min(runs), "bare_odeint": min(bares),
                  "run_sample_median": statistics.median(runs),
                  "bare_odeint_median": statistics.median(bares),
                  "nfev_run": int(st.stats["nfev"]), "nfev_bare": int(info["nfe"][-1])}))
"""


#: where the children keep compiled bytecode (``None``: the environment's own setting)
PYCACHE: Path | None = None

#: imports every module of the package and scipy's integrators (compiles their bytecode)
IMPORT_ALL = r"""
import importlib, pkgutil
import gsh_lab
import scipy.integrate, scipy.optimize, scipy.interpolate  # noqa: F401
for m in pkgutil.walk_packages(gsh_lab.__path__, "gsh_lab."):
    try:
        importlib.import_module(m.name)
    except Exception:
        pass
"""


def _env(tree: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree)
    if PYCACHE is not None:  # bytecode compiled once and kept, as in an installed package
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(PYCACHE)
    for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env[k] = "1"
    return env


def _child(args, tree: Path, cwd: Path) -> tuple[subprocess.CompletedProcess, float, float]:
    """Run ``python args`` with ``tree`` first on the path: (process, wall, CPU of it and its
    descendants)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, *args], cwd=cwd, env=_env(tree), capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(map(str, args))[:200]} in {tree} failed "
                           f"({proc.returncode}):\n{proc.stderr[-3000:]}")
    return proc, wall, cpu


def _spread(xs) -> str:
    xs = sorted(xs)
    return f"{statistics.median(xs):.3g} (range {xs[0]:.3g}-{xs[-1]:.3g})"


class Report:
    def __init__(self):
        self.lines: list[str] = []

    def __call__(self, text: str = "") -> None:
        print(text, flush=True)
        self.lines.append(text)


# -- scenes ---------------------------------------------------------------------------

def old_scenes(old: Path, tmp: Path) -> list[str]:
    """The old tree's protocols, copied with the old tree's parameter sets beside them and
    pointing to those files (``parameter_set: I`` -> ``I.yaml``): both trees then compute
    the same physics (the shipped sets' illustrative values may have changed since)."""
    import re

    folder = tmp / "old_scenes"
    folder.mkdir(exist_ok=True)
    for p in (old / "parameter_sets").glob("*.yaml"):
        (folder / p.name).write_text(p.read_text())
    sets = "|".join(re.escape(p.stem) for p in (old / "parameter_sets").glob("*.yaml"))
    files = []
    for p in sorted((old / "protocols").glob("*.yaml")):
        text = re.sub(rf"(parameter_set:\s*)({sets})\b(?!\.)", r"\1\2.yaml", p.read_text())
        (folder / p.name).write_text(text)
        files.append(str(folder / p.name))
    return files


def bench_scenes(old: Path, new: Path, repeat: int, passes: int, tmp: Path, say) -> dict:
    files = old_scenes(old, tmp)
    names = [Path(f).stem for f in files]
    rounds = {"old": [], "new": []}
    pre = {"old": [], "new": []}  # first pass with every module imported beforehand
    same = []  # the new tree with the old code's scalar absolute tolerance
    for r in range(repeat):
        for label, tree in (("old", old), ("new", new)) if r % 2 == 0 else (("new", new),
                                                                              ("old", old)):
            proc, _, _ = _child(["-c", SCENES_WORKER, json.dumps(files), str(passes), "0"],
                                tree, tmp)
            rounds[label].append(json.loads(proc.stdout.strip().splitlines()[-1]))
            proc, _, _ = _child(["-c", SCENES_WORKER, json.dumps(files), "0", "1"], tree, tmp)
            pre[label].append(json.loads(proc.stdout.strip().splitlines()[-1]))
            if label == "new":  # the same numerics as the old code (its scalar atol)
                proc, _, _ = _child(["-c", SCENES_WORKER, json.dumps(files), str(passes), "0",
                                     "1"], tree, tmp)
                same.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    say(f"## The {len(files)} scenes shipped with the old tree ({old.name}), both trees, "
        f"{repeat} rounds")
    say(f"old package: {rounds['old'][0]['package']}")
    say(f"new package: {rounds['new'][0]['package']}")
    tot = {k: [d["total_first"] for d in v] for k, v in rounds.items()}
    warm = {k: [sum(d["best"].values()) for d in v] for k, v in rounds.items()}
    ratio_first = [n / o for n, o in zip(tot["new"], tot["old"])]
    ratio_warm = [n / o for n, o in zip(warm["new"], warm["old"])]
    say(f"total CPU, one process, first pass [s]: old {_spread(tot['old'])}, "
        f"new {_spread(tot['new'])}; new/old {_spread(ratio_first)} (floor <= 0.2)")
    tot_pre = {k: [d["total_first"] for d in v] for k, v in pre.items()}
    ratio_pre = [n / o for n, o in zip(tot_pre["new"], tot_pre["old"])]
    say(f"total CPU, one process, first pass after importing every module of the package "
        f"and scipy.integrate/optimize/interpolate [s]: old {_spread(tot_pre['old'])}, new "
        f"{_spread(tot_pre['new'])}; new/old {_spread(ratio_pre)}")
    say(f"total CPU, best of {passes} passes per scene [s]: old {_spread(warm['old'])}, "
        f"new {_spread(warm['new'])}; new/old {_spread(ratio_warm)}")
    say(f"import gsh_lab.lab etc. (not in the totals) [s]: old "
        f"{_spread([d['import_cpu'] for d in rounds['old']])}, new "
        f"{_spread([d['import_cpu'] for d in rounds['new']])}; with every module: old "
        f"{_spread([d['import_cpu'] for d in pre['old']])}, new "
        f"{_spread([d['import_cpu'] for d in pre['new']])}")
    say()
    say(f"{'scene':28s} {'level':12s} {'old ms':>8s} {'new ms':>8s} {'new/old':>8s} "
        f"{'nfev o':>7s} {'nfev n':>7s} {'us/nfev o':>9s} {'us/nfev n':>9s} "
        f"{'x fast n':>8s}  (best of {passes} per round, median over rounds)")
    rows = {}
    fast_key = next(f for f in files if Path(f).stem == "drained_triaxial")
    for f, name in zip(files, names):
        def med(label, f=f):
            return statistics.median(d["best"][f] for d in rounds[label])
        o, n = med("old"), med("new")
        nf = {k: sum(s[4] for s in rounds[k][0]["info"][f][1]) for k in ("old", "new")}
        per = {k: [d["best"][f] / max(nf[k], 1) for d in rounds[k]] for k in ("old", "new")}
        fast = [d["best"][fast_key] / max(sum(s[4] for s in d["info"][fast_key][1]), 1)
                for d in rounds["new"]]
        x_fast = [a / b for a, b in zip(per["new"], fast)]
        ratios = [dn["best"][f] / do["best"][f] for dn, do in zip(rounds["new"], rounds["old"])]
        rows[name] = {"level": rounds["new"][0]["info"][f][0], "old_ms": 1e3 * o,
                      "new_ms": 1e3 * n, "ratio": statistics.median(ratios),
                      "ratio_max": max(ratios), "nfev_old": nf["old"], "nfev_new": nf["new"],
                      "us_nfev_old": 1e6 * statistics.median(per["old"]),
                      "us_nfev_new": 1e6 * statistics.median(per["new"]),
                      "x_fast_new": statistics.median(x_fast)}
        r = rows[name]
        say(f"{name:28s} {r['level']:12s} {r['old_ms']:8.1f} {r['new_ms']:8.1f} "
            f"{r['ratio']:8.3f} {r['nfev_old']:7d} {r['nfev_new']:7d} {r['us_nfev_old']:9.1f} "
            f"{r['us_nfev_new']:9.1f} {r['x_fast_new']:8.2f}")
    # the element's cost per right-hand side, all in, against the fast path's (same process)
    def element(f):
        jac = [s[6] for s in rounds["new"][0]["info"][f][1] if s[4]]
        if jac and all("axisymmetric" in j for j in jac):
            return "fast path"
        if any("tensor" in j for j in jac):
            return "tensor"
        return "general"

    kinds = {f: element(f) for f in files}
    for kind, floor in (("general", 2.0), ("tensor", 4.0)):
        members = [f for f in files if kinds[f] == kind]
        if not members:
            continue
        per_round = []
        for d in rounds["new"]:
            cpu = sum(d["best"][f] for f in members)
            nfev = sum(sum(st[4] for st in d["info"][f][1]) for f in members)
            fast = d["best"][fast_key] / max(sum(st[4] for st in d["info"][fast_key][1]), 1)
            per_round.append(cpu / nfev / fast)
        worst = max(rows[Path(f).stem]["x_fast_new"] for f in members)
        say(f"{kind} element ({len(members)} scenes): CPU per nfev, all scenes together, / the "
            f"fast path's: {_spread(per_round)} (floor <= {floor:g}); the worst scene "
            f"{worst:.2f}")
    say(f"(fast path: {', '.join(Path(f).stem for f in files if kinds[f] == 'fast path')})")
    slower = [n for n, r in rows.items() if r["ratio_max"] > 1.0]
    say(f"scenes slower on the new tree in some round: {', '.join(slower) or 'none'}")
    tot_same = [d["total_first"] for d in same]
    warm_same = [sum(d["best"].values()) for d in same]
    say("the new tree with the old code's scalar absolute tolerance (per-component atol off: "
        "the same numerics on both trees):")
    say(f"  total CPU, first pass: new/old {_spread([n / o for n, o in zip(tot_same, tot['old'])])}"
        f"; best of {passes} passes per scene: new/old "
        f"{_spread([n / o for n, o in zip(warm_same, warm['old'])])}")
    # per-stage nfev
    def compare(new_run):
        worse = []
        for f, name in zip(files, names):
            so = {(s[0], s[1]): s for s in rounds["old"][0]["info"][f][1]}
            for s in new_run["info"][f][1]:
                o = so.get((s[0], s[1]))
                if o is None:
                    worse.append(f"{name}: {s[0]}/{s[2]} not in the old run")
                elif s[4] > 1.1 * o[4] and s[4] - o[4] > 2:
                    worse.append(f"{name}: {s[0]}/{s[2]} nfev {o[4]} -> {s[4]} "
                                 f"({o[5]} -> {s[5]})")
                if o is not None and o[3] != s[3]:
                    worse.append(f"{name}: {s[0]}/{s[2]} status {o[3]} -> {s[3]}")
        return worse

    n_st = sum(len(rounds["new"][0]["info"][f][1]) for f in files)
    worse_same = compare(same[0])
    say(f"stages with nfev above 1.1x the old tree's (or another status), of {n_st}, with the "
        f"same numerics (scalar atol): {len(worse_same)}")
    for w in worse_same:
        say(f"  {w}")
    worse = []
    for f, name in zip(files, names):
        so = {(s[0], s[1]): s for s in rounds["old"][0]["info"][f][1]}
        for s in rounds["new"][0]["info"][f][1]:
            o = so.get((s[0], s[1]))
            if o is None:
                worse.append(f"{name}: {s[0]}/{s[2]} not in the old run")
            elif s[4] > 1.1 * o[4] and s[4] - o[4] > 2:
                worse.append(f"{name}: {s[0]}/{s[2]} nfev {o[4]} -> {s[4]} "
                             f"({o[5]} -> {s[5]})")
            if o is not None and o[3] != s[3]:
                worse.append(f"{name}: {s[0]}/{s[2]} status {o[3]} -> {s[3]}")
    say(f"... with the new tree's own tolerances (per-component atol: T_g asked more): "
        f"{len(worse)} stages above 1.1x (total nfev "
        f"{sum(s[4] for f in files for s in rounds['old'][0]['info'][f][1])} -> "
        f"{sum(s[4] for f in files for s in rounds['new'][0]['info'][f][1])}; with the same "
        f"numerics {sum(s[4] for f in files for s in same[0]['info'][f][1])})")
    by_scene = {}
    for w in worse:
        by_scene.setdefault(w.split(":")[0], []).append(w)
    for scene_name, ws in by_scene.items():
        say(f"  {scene_name}: {len(ws)} stages, e.g. {ws[0].split(': ', 1)[1]}")
    return {"rounds": rounds, "preloaded": pre, "same_numerics": same, "rows": rows,
            "ratio_first": ratio_first,
            "ratio_preloaded": ratio_pre, "ratio_warm": ratio_warm, "stages_worse": worse}


def bench_new_scenes(new: Path, passes: int, tmp: Path, say) -> dict:
    files = [str(p) for p in sorted((new / "protocols").glob("*.yaml"))]
    proc, _, _ = _child(["-c", SCENES_WORKER, json.dumps(files), str(passes), "0"], new, tmp)
    d = json.loads(proc.stdout.strip().splitlines()[-1])
    say(f"## This tree's own shipped protocols ({len(files)}), new tree only")
    say(f"total CPU, first pass: {d['total_first']:.3f} s; best of {passes} passes per "
        f"scene, summed: {sum(d['best'].values()):.3f} s")
    fast_key = next(f for f in files if Path(f).stem == "drained_triaxial")
    fast = d["best"][fast_key] / sum(s[4] for s in d["info"][fast_key][1])
    say(f"{'scene':28s} {'level':12s} {'ms':>8s} {'nfev':>7s} {'us/nfev':>8s} {'x fast':>7s}  "
        "statuses")
    for f in files:
        nf = sum(s[4] for s in d["info"][f][1])
        per = d["best"][f] / max(nf, 1)
        statuses = sorted({s[3] for s in d["info"][f][1]})
        say(f"{Path(f).stem:28s} {d['info'][f][0]:12s} {1e3 * d['best'][f]:8.1f} {nf:7d} "
            f"{1e6 * per:8.1f} {per / fast:7.2f}  {','.join(statuses)}")
    return d


# -- fast path ------------------------------------------------------------------------

def bench_fast(old: Path, new: Path, repeat: int, tmp: Path, say) -> dict:
    out = {"old": [], "new": []}
    for r in range(repeat):
        for label, tree in (("old", old), ("new", new)) if r % 2 == 0 else (("new", new),
                                                                              ("old", old)):
            path = str(tree / "protocols" / "drained_triaxial.yaml")
            proc, _, _ = _child(["-c", FAST_WORKER, path, "50"], tree, tmp)
            out[label].append(json.loads(proc.stdout.strip().splitlines()[-1]))
    say("## The fast path's fixed costs: run_sample (drained triaxial, dense) / bare odeint "
        "on the same rhs, Jacobian, grid and tolerances (per process: 7 alternated blocks of "
        "50 calls; the best block of each, and the medians)")
    for label in ("old", "new"):
        d = out[label]
        ratios = [x["run_sample"] / x["bare_odeint"] for x in d]
        medians = [x["run_sample_median"] / x["bare_odeint_median"] for x in d]
        say(f"{label}: run_sample {_spread([1e3 * x['run_sample'] for x in d])} ms, bare "
            f"odeint {_spread([1e3 * x['bare_odeint'] for x in d])} ms (nfev {d[0]['nfev_run']}"
            f" / {d[0]['nfev_bare']}); ratio {_spread(ratios)} (floor <= 2); of the "
            f"medians {_spread(medians)}")
    return out


# -- sweep ----------------------------------------------------------------------------

SWEEP_TEXT = """name: bench_creep_sweep
description: {runs} runs of the creep scene, Latin hypercube over density and T_g0
protocol: {protocol}
design: latin_hypercube
runs: {runs}
seed: 17
vary:
  samples.s.density.density_ratio: {{from: 0.915, to: 0.925}}
  samples.s.T_g0: {{from: 1e-4, to: 1.5e-4}}
"""


def bench_sweep(old: Path, new: Path, repeat: int, runs: int, jobs: int, tmp: Path,
                say) -> dict:
    old_scenes(old, tmp)
    sweep = tmp / "creep_sweep.yaml"
    sweep.write_text(SWEEP_TEXT.format(runs=runs, protocol=tmp / "old_scenes" / "creep.yaml"))
    out = {"old": [], "new": []}
    for r in range(repeat):
        for label, tree in (("old", old), ("new", new)) if r % 2 == 0 else (("new", new),
                                                                              ("old", old)):
            h5 = tmp / f"sweep_{label}.h5"
            proc, wall, cpu = _child(["-m", "gsh_lab", "sweep", str(sweep), "-o", str(h5),
                                      "-j", str(jobs), "-q", "--overwrite"], tree, tmp)
            out[label].append({"wall": wall, "cpu": cpu, "exit": proc.returncode})
            h5.unlink(missing_ok=True)
    say(f"## Sweep: {runs} runs of the old tree's creep scene (Latin hypercube), -j {jobs}")
    for label in ("old", "new"):
        d = out[label]
        say(f"{label}: wall {_spread([x['wall'] for x in d])} s, CPU (process and workers) "
            f"{_spread([x['cpu'] for x in d])} s, exit codes {[x['exit'] for x in d]}")
    say(f"new/old wall {_spread([n['wall'] / o['wall'] for n, o in zip(out['new'], out['old'])])}"
        f" (floor <= 0.2); CPU "
        f"{_spread([n['cpu'] / o['cpu'] for n, o in zip(out['new'], out['old'])])}")
    return out


# -- gsh-lab bench --------------------------------------------------------------------

def bench_bench(old: Path, new: Path, repeat: int, quick: bool, tmp: Path, say) -> dict:
    out = {"old": [], "new": []}
    for r in range(repeat):
        for label, tree in (("old", old), ("new", new)) if r % 2 == 0 else (("new", new),
                                                                              ("old", old)):
            folder = tmp / f"bench_{label}_{'quick' if quick else 'full'}_{r}"  # a new one
            proc, wall, cpu = _child(["-m", "gsh_lab", "bench", "-o", str(folder)]
                                     + (["--quick"] if quick else []), tree, tmp)
            out[label].append({"wall": wall, "cpu": cpu, "exit": proc.returncode})
            if label == "new" and not quick:  # the level chart on the old tree's protocol names
                folder = tmp / f"bench_new_on_old_work_{r}"
                scenes = sorted(p.stem for p in (old / "protocols").glob("*.yaml"))
                proc, wall, cpu = _child(["-c", "from pathlib import Path; "
                                          "from gsh_lab.bench import run_bench; "
                                          f"run_bench(Path({str(folder)!r}), "
                                          f"level_scenes={scenes!r})"], tree, tmp)
                out.setdefault("new_on_old_work", []).append(
                    {"wall": wall, "cpu": cpu, "exit": proc.returncode, "scenes": len(scenes)})
    what = "gsh-lab bench --quick" if quick else "gsh-lab bench"
    say(f"## {what}")
    for label in ("old", "new"):
        d = out[label]
        say(f"{label}: wall {_spread([x['wall'] for x in d])} s, CPU "
            f"{_spread([x['cpu'] for x in d])} s")
    say(f"new/old CPU {_spread([n['cpu'] / o['cpu'] for n, o in zip(out['new'], out['old'])])}, "
        f"wall {_spread([n['wall'] / o['wall'] for n, o in zip(out['new'], out['old'])])}"
        + (" (floor: new under 30 s)" if quick else " (floor <= 0.25)"))
    if out.get("new_on_old_work"):
        d = out["new_on_old_work"]
        say(f"new with the model-level chart on the old tree's {d[0]['scenes']} protocol names "
            "(the new tree's versions of them; the new tree ships more): wall "
            f"{_spread([x['wall'] for x in d])} s, CPU {_spread([x['cpu'] for x in d])} s, "
            f"exit codes {[x['exit'] for x in d]}; "
            f"new/old CPU {_spread([n['cpu'] / o['cpu'] for n, o in zip(d, out['old'])])}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path, help="source tree to compare with (gsh_lab/, protocols/)")
    ap.add_argument("--parts", default="scenes,fast,sweep,bench-quick",
                    help="comma-separated: scenes, new-scenes, fast, sweep, bench-quick, bench")
    ap.add_argument("--repeat", type=int, default=3, help="rounds, old and new alternately")
    ap.add_argument("--passes", type=int, default=3, help="extra passes per scene (best of)")
    ap.add_argument("--runs", type=int, default=1000, help="runs of the creep sweep")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="workers of the sweep")
    ap.add_argument("--sweep-repeat", type=int, default=1, help="rounds of the sweep")
    ap.add_argument("--bench-repeat", type=int, default=1, help="rounds of bench --quick")
    ap.add_argument("--no-bytecode-cache", action="store_true",
                    help="the environment's bytecode setting as it is (by default the children "
                         "keep compiled bytecode in a temporary folder, filled before timing)")
    ap.add_argument("-o", "--output", type=Path, default=None,
                    help="also write the report here (and a .json beside it)")
    args = ap.parse_args(argv)
    old = args.old.resolve()
    if not (old / "gsh_lab").is_dir() or not (old / "protocols").is_dir():
        ap.error(f"{old} has no gsh_lab/ and protocols/")
    parts = [p.strip() for p in args.parts.split(",") if p.strip()]
    say = Report()
    say(f"bench_speed: old tree {old.name}, new tree {ROOT.name}; parts {','.join(parts)}; "
        f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
        f"{os.cpu_count()} cores; {time.strftime('%Y-%m-%d %H:%M')}")
    say()
    result = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        global PYCACHE
        if not args.no_bytecode_cache:  # both trees compiled before anything is timed
            PYCACHE = tmp / "pycache"
            for tree in (old, ROOT):
                _child(["-c", IMPORT_ALL], tree, tmp)
        if PYCACHE is None:
            env = os.environ.get("PYTHONDONTWRITEBYTECODE", "")
            say(f"bytecode: the environment's setting (PYTHONDONTWRITEBYTECODE={env!r})")
        else:
            say("bytecode: compiled once per tree before timing, and kept "
                "(PYTHONPYCACHEPREFIX in a temporary folder)")
        say()
        for part in parts:
            if part == "scenes":
                result[part] = bench_scenes(old, ROOT, args.repeat, args.passes, tmp, say)
            elif part == "new-scenes":
                result[part] = bench_new_scenes(ROOT, args.passes, tmp, say)
            elif part == "fast":
                result[part] = bench_fast(old, ROOT, args.repeat, tmp, say)
            elif part == "sweep":
                result[part] = bench_sweep(old, ROOT, args.sweep_repeat, args.runs, args.jobs,
                                           tmp, say)
            elif part in ("bench-quick", "bench"):
                result[part] = bench_bench(old, ROOT, args.bench_repeat if part == "bench-quick"
                                           else 1, part == "bench-quick", tmp, say)
            else:
                ap.error(f"unknown part {part!r}")
            say()
    say(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.output:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(neutral("\n".join(say.lines) + "\n", old, tmp))
        args.output.with_suffix(".json").write_text(
            neutral(json.dumps(result, indent=1, default=str), old, tmp))


def neutral(text: str, old: Path, tmp) -> str:
    """``text`` without this machine's paths (a report is committed): the trees as
    ``OLD_TREE`` and ``NEW_TREE``, the temporary folder as ``TMP``."""
    for path, name in ((str(tmp), "TMP"), (str(old.resolve()), "OLD_TREE"), (str(old), "OLD_TREE"),
                       (str(ROOT), "NEW_TREE")):
        text = text.replace(path, name)
    return text


if __name__ == "__main__":
    main()
