"""Benchmark: the batch integrator (:mod:`gsh_lab.solver.batch`) against one solve per sample.

The measured study behind the answer to the issue's question "does vectorising one solve
across many samples (one integrator over a batch) beat process parallelism for the
hypoplastic level?" -- on the shipped 1000-run Latin-hypercube sweep of the drained
triaxial (``sweeps/lhs_drained_triaxial.yaml``). Everything runs serially in this
process. For batch sizes ``N`` = 1, 10, 100, 1000 (the design's runs cut into
consecutive blocks of ``N``; every figure is a mean over the same samples, so the
design's heavy tail weighs the same in each) it prints:

* ODE only, per sample: the batch's ``odeint`` call(s) (building the stacked rates
  included) against one scalar ``odeint`` call per sample -- the normal fast path's
  call, with its arguments (``gsh_lab.solver.stage._integrate_on_grid``) -- and the
  batch's right-hand-side evaluations per sample and steps per call;
* accuracy, per sample: the largest deviation over the reduced states at the output
  times, in tolerance units ``|y - y_ref| / (atol + rtol |y_ref|)`` at the sweep's
  ``rtol``/``atol``, against a tight single-sample reference (``odeint``,
  ``rtol = 1e-11``), for the batch and for the scalar solve;
* the whole run, per run, over every run and over the runs that stay in the domain
  (the batch's best case: a design known not to break down): parse + build + solve +
  record of the normal path (:func:`gsh_lab.sweep.run.execute`), against the same with
  the first stage of every sample solved in batches -- build, predict the first stage
  (:func:`predict_first_stage`, the set-up ``run_sample`` makes), the batch, then every
  sample through the normal ``run_sample`` with its first stage's integration answered
  from the batch (checked as the grid method checks its own; a dropped sample or a
  failed check is solved alone with the stepping fallback, which locates the event),
  recorded as the sweep records. Each block of ``N`` runs goes both ways, back to back,
  in alternating order, so the machine's drift cancels in the ratio.

    python benchmarks/bench_batch_solve.py [--sweep sweeps/lhs_drained_triaxial.yaml]
                                           [--sizes 1 10 100 1000]
                                           [--out docs/bench/batch_solve.txt]

Shared machines are noisy: the load average is printed; compare figures of one run.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import statistics
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import gsh_lab.lab as lab
from gsh_lab.errors import InputError
from gsh_lab.sweep.execute import make_plan
from gsh_lab.sweep.run import (
    BREAKDOWN,
    ERROR,
    INVALID,
    OK,
    breakdown_reason,
    build_run,
    execute,
    finish_run,
)
from gsh_lab.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parent.parent


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


@dataclass
class Request:
    """A sample's first stage, predicted for the batch (:func:`predict_first_stage`)."""

    system: object  # AxisymmetricSystem
    y0: np.ndarray  # reduced start state (4,)
    t: np.ndarray  # output times
    planned: tuple  # (t_end, until event name, message)
    rtol: float
    atol: object
    safety: float
    max_steps: int
    result: object = None  # gsh_lab.solver.batch.BatchResult, after the batch


def predict_first_stage(scene, sample_plan) -> Request | None:
    """The first stage of a sample as :func:`gsh_lab.lab.run_sample` will integrate it, if
    the batch can: on the axisymmetric fast path from the sample's initial state, with a
    grid method and an end known in advance (built as ``run_sample`` and
    ``gsh_lab.lab._integrate`` build it: drives from the initial stress, the element
    system, its reduction, the planned end, the output times). None otherwise."""
    from gsh_lab.lab import _condition_event, _drives, _planned_end
    from gsh_lab.models.axisymmetric import reduce_system
    from gsh_lab.models.element import ElementSystem
    from gsh_lab.models.tensor import uses_tensor_element
    from gsh_lab.solver.methods import METHODS
    from gsh_lab.solver.stage import output_times

    settings = scene.protocol.solver
    m = METHODS.get(scene.method)
    if (not scene.stages or not settings.fast_path or m is None or not m.grid
            or uses_tensor_element(scene.stages) or sample_plan.spec.preparation == "unjammed"):
        return None
    stage = scene.stages[0]
    kernel = scene.level.kernel(sample_plan.x0)
    y = np.array(sample_plan.y0, dtype=float)
    stress_now = [float(s) for s in kernel.stress(kernel.prepare(y))]
    drives = _drives(stage, stress_now, [-float(a) for a in y[:3]])
    system = ElementSystem(kernel, drives, 0.0, settings.constraint_stabilization, stage.T_a)
    fast = reduce_system(system, y)
    if fast is None:
        return None
    events = [_condition_event(c, system, scene.params) for c in stage.until]
    planned = _planned_end(stage, system, y, 0.0, events)
    if planned is None:
        return None
    t = output_times(0.0, planned[0], stage.output.points, stage.output.every,
                     stage.output.log_from)
    return Request(fast, fast.reduce(y), t, planned, float(scene.rtol), scene.atol, m.safety,
                   int(settings.max_steps))


def _predict(scene, sample_plan):
    try:
        return predict_first_stage(scene, sample_plan)
    except Exception:  # noqa: BLE001 -- the sample then runs as without the batch
        return None


def solve_batches(requests: list[Request]) -> None:
    """One :func:`~gsh_lab.solver.batch.integrate_batch` per group of equal tolerances."""
    from gsh_lab.solver.batch import BatchItem, integrate_batch

    groups: dict[tuple, list[Request]] = {}
    for r in requests:
        key = (r.rtol, np.asarray(r.atol, dtype=float).tobytes(), r.safety, r.max_steps)
        groups.setdefault(key, []).append(r)
    for reqs in groups.values():
        r0 = reqs[0]
        found = integrate_batch([BatchItem(r.system, r.y0, r.t) for r in reqs], r0.rtol,
                                r0.atol, r0.safety, r0.max_steps)
        for r, res in zip(reqs, found):
            r.result = res


# -- the whole run: run_sample with its first stage answered from the batch ----------------

_ANSWER: list = [None]  # the running sample's Request (None: the normal path)


def _hooked_integrate_stage(system, y0, t0, t_bound, method, rtol, atol, events=(), **kw):
    """``gsh_lab.lab.integrate_stage`` during the batch's whole runs: the first fast-path
    stage of a sample with a batch answer takes it (if it is the predicted problem and
    passes the grid method's checks), or is solved alone with the stepping fallback, as
    the grid method does when its own call fails; anything else: the normal path."""
    from gsh_lab.models.axisymmetric import AxisymmetricSystem
    from gsh_lab.solver.batch import BATCH_METHOD, complete_on_grid
    from gsh_lab.solver.methods import get_method
    from gsh_lab.solver.stage import COMPLETED, _integrate_stepping, integrate_stage

    req = _ANSWER[0]
    planned = kw.get("planned")
    if (req is None or not isinstance(system, AxisymmetricSystem) or planned is None
            or not get_method(method).grid or t0 != 0.0 or planned[0] != req.planned[0]
            or not np.array_equal(np.asarray(y0, dtype=float), req.y0)):
        return integrate_stage(system, y0, t0, t_bound, method, rtol, atol, events, **kw)
    _ANSWER[0] = None  # later stages: the normal path
    res = req.result
    why = res.why if res is not None else "not in a batch"
    if res is not None and res.Y is not None:
        start = time.perf_counter()
        integ = complete_on_grid(system, y0, t0, events, kw["residual_limit"], planned, req.t,
                                 res.Y, res.stats, 0.0)
        if integ is not None:
            integ.wall_time = (res.stats.wall_time / max(res.stats.size, 1)
                               + time.perf_counter() - start)
            return integ
        why = "an event crossed between output points, or a check failed on the grid"
    m = get_method(method)
    start = time.perf_counter()
    t_end, planned_event, planned_message = planned
    integ = _integrate_stepping(system, y0, t0, t_end, get_method(m.fallback), rtol, atol,
                                events, kw["max_steps"], kw["residual_limit"], planned_message)
    if integ.status == COMPLETED and integ.event is None and planned_event is not None:
        integ.event = planned_event
    integ.stats["method_used"] = f"{m.fallback} (fallback of {BATCH_METHOD}: {why})"
    integ.wall_time = time.perf_counter() - start
    return integ


@contextlib.contextmanager
def batch_hook():
    real = lab.integrate_stage
    lab.integrate_stage = _hooked_integrate_stage
    try:
        yield
    finally:
        lab.integrate_stage = real
        _ANSWER[0] = None


def run_block_batched(plan, indices: list[int]) -> list:
    """The outcomes of the runs ``indices``, their samples' first stages solved in one
    batch; counts as :func:`gsh_lab.sweep.run.execute` counts (build, solve, record)."""
    from gsh_lab.lab import RunResult, run_sample

    runs = []
    for i in indices:  # build, and predict every sample's first stage
        run = {"index": i, "scene": None, "status": OK, "reason": "", "requests": [],
               "timing": {}}
        t0 = time.perf_counter()
        try:
            run["scene"] = build_run(plan, i)
            run["timing"]["build"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            run["requests"] = [_predict(run["scene"], sp) for sp in run["scene"].samples]
            run["timing"]["predict"] = time.perf_counter() - t1
        except InputError as exc:
            run["status"], run["reason"] = INVALID, exc.one_line()
        runs.append(run)
    solve_batches([r for run in runs for r in run["requests"] if r is not None])
    outcomes = []
    with batch_hook():
        for run in runs:
            result, times, timing = None, [], run["timing"]
            if run["status"] == OK:
                t1 = time.perf_counter()
                samples = []
                try:
                    for sp, req in zip(run["scene"].samples, run["requests"]):
                        share = 0.0
                        if req is not None and req.result is not None:
                            share = req.result.stats.wall_time / max(req.result.stats.size, 1)
                        ts = time.perf_counter()
                        _ANSWER[0] = req
                        samples.append(run_sample(run["scene"], sp))
                        times.append(time.perf_counter() - ts + share)
                        timing["batch"] = timing.get("batch", 0.0) + share
                    result = RunResult(run["scene"], samples, time.perf_counter() - t1
                                       + timing.get("batch", 0.0) + timing["predict"])
                    timing["solve"] = result.wall_time
                    if not result.ok:
                        run["status"], run["reason"] = BREAKDOWN, breakdown_reason(samples)
                except Exception as exc:  # noqa: BLE001 -- as execute()
                    run["status"], run["reason"] = ERROR, f"{type(exc).__name__}: {exc}"
                    result = None
            outcomes.append(finish_run(plan, run["index"], run["status"], run["reason"],
                                       result, times, timing))
    return outcomes


def _first_stage(outcome):
    tree = outcome.tree
    if tree is None or "runs" not in tree.groups:
        return None
    sample = next(iter(tree.groups["runs"].groups.values()))
    return next(iter(sample.groups["stages"].groups.values()))


# -- ODE only ------------------------------------------------------------------------------

def scalar_solve(r: Request):
    """The normal fast path's ``odeint`` call for one sample (``_integrate_on_grid``'s
    arguments); (states (4, n_t) or None, wall time)."""
    from scipy.integrate import odeint

    system = r.system
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        Y, info = odeint(system.rhs_grid, r.y0, r.t, Dfun=system.jacobian_list, tfirst=True,
                         rtol=r.safety * r.rtol, atol=r.safety * np.asarray(r.atol),
                         full_output=True, mxstep=max(r.max_steps // max(len(r.t) - 1, 1), 10))
    wall = time.perf_counter() - t0
    ok = info["message"] == "Integration successful." and np.all(np.isfinite(Y))
    return (Y.T if ok else None), wall, int(info["nfe"][-1]) if ok else 0


def reference(r: Request):
    from scipy.integrate import odeint

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        Y, info = odeint(r.system.rhs_grid, r.y0, r.t, Dfun=r.system.jacobian_list,
                         tfirst=True, rtol=1e-11, atol=1e-14, mxstep=200_000,
                         full_output=True)
    ok = info["message"] == "Integration successful." and np.all(np.isfinite(Y))
    return Y.T if ok else None


def tol_units(a, ref, rtol, atol) -> float:
    return float(np.max(np.abs(a - ref) / (np.asarray(atol) + rtol * np.abs(ref))))


def _blocks(seq: list, n: int) -> list[list]:
    return [seq[i:i + n] for i in range(0, len(seq), n)]


def main() -> None:
    from gsh_lab.solver.batch import BatchItem, integrate_batch

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", default=str(ROOT / "sweeps" / "lhs_drained_triaxial.yaml"))
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 10, 100, 1000])
    ap.add_argument("--out", default=str(ROOT / "docs" / "bench" / "batch_solve.txt"),
                    help="also write the output here ('' : do not)")
    args = ap.parse_args()

    buf = io.StringIO()

    def say(line: str = "") -> None:
        print(line)
        buf.write(line + "\n")

    spec = load_sweep(args.sweep)
    plan = make_plan(spec, "bench_batch_solve", "packed")
    n = spec.n_runs
    say(f"sweep            {spec.name} ({spec.design}, {n} runs, {', '.join(spec.keys)})")
    say(f"load average     {_load()} (1, 5, 15 min; at the start)")
    execute(plan, 0)  # warm-up: imports, the parameter cache

    # the design's first-stage problems, as the normal path will integrate them
    reqs, owner = [], []
    for i in range(n):
        try:
            scene = build_run(plan, i)
        except InputError:
            continue
        for sp in scene.samples:
            if (r := predict_first_stage(scene, sp)) is not None:
                reqs.append(r)
                owner.append(i)
    rtol, atol = reqs[0].rtol, reqs[0].atol
    say(f"first stages     {len(reqs)} on the fast path with a grid method ({len(set(owner))} "
        f"of the {n} runs build; rtol {rtol:g}, atol {atol:g})")

    scalar = [scalar_solve(r) for r in reqs]
    refs = [reference(r) for r in reqs]
    inside = [k for k, (Y, _, _) in enumerate(scalar) if Y is not None]
    say(f"in the domain    {len(inside)} of them: the scalar odeint call completes (the "
        "others leave the closed form's domain on the way: yield surface, rho_lp; the normal "
        "path then locates the breakdown with LSODA)")

    def ode_table(label: str, ks: list[int]) -> None:
        sel = [reqs[k] for k in ks]
        one_ms = 1e3 * sum(scalar[k][1] for k in ks) / len(ks)
        nfev_one = statistics.fmean(scalar[k][2] for k in ks if scalar[k][2])
        err_one = [tol_units(scalar[k][0], refs[k], rtol, atol) for k in ks
                   if scalar[k][0] is not None and refs[k] is not None]
        say(f"\nODE only, per sample, {label} ({len(ks)} samples; serial)")
        say(f"  scalar odeint: {one_ms:.3f} ms, {nfev_one:.1f} rhs evaluations per sample; "
            f"accuracy vs the references: max {max(err_one):.2f}, median "
            f"{statistics.median(err_one):.2f} tolerance units ({len(err_one)} samples)")
        say(f"  {'N':>5s} {'batch ms':>9s} {'/ scalar':>9s} {'calls':>6s} {'rhs/sample':>10s} "
            f"{'steps/call':>10s} {'dropped':>7s} {'err max':>8s} {'err med':>8s}")
        for size in args.sizes:
            t0 = time.perf_counter()
            calls, results = [], []
            for block in _blocks(sel, size):
                found = integrate_batch([BatchItem(r.system, r.y0, r.t) for r in block], rtol,
                                        atol, block[0].safety, block[0].max_steps)
                results.extend(found)
                calls.append(found[0].stats)
            wall = time.perf_counter() - t0
            errs = [tol_units(res.Y, refs[k], rtol, atol) for k, res in zip(ks, results)
                    if res.Y is not None and refs[k] is not None]
            dropped = sum(res.Y is None for res in results)
            ms = 1e3 * wall / len(ks)
            say(f"  {size:5d} {ms:9.3f} {ms / one_ms:9.2f} {len(calls):6d} "
                f"{sum(c.nfev for c in calls) / len(ks):10.1f} "
                f"{statistics.fmean(c.n_steps for c in calls):10.0f} {dropped:7d} "
                f"{max(errs):8.2f} {statistics.median(errs):8.2f}")

    say("\n(scalar: one odeint call per sample, the normal fast path's; batch ms: the "
        "batch's odeint calls over blocks of N consecutive samples, building the stacked "
        "rates included, per sample; dropped: left the closed form's domain in the batch; "
        "err: the largest deviation of a sample's reduced states at its output times from "
        "an rtol = 1e-11 single-sample reference, in tolerance units, over the samples not "
        "dropped)")
    ode_table("the whole design", list(range(len(reqs))))
    ode_table("only those that stay in the domain", inside)

    def whole(label: str, indices: list[int], sizes: list[int]) -> None:
        say(f"\nwhole run, per run, {label} ({len(indices)} runs; serial; ms: parse + "
            "build + solve + record, as a sweep's worker does; each block of N runs normal "
            "and batched back to back, in alternating order, so the machine's drift cancels)")
        for size in sizes:
            t_norm = t_batch = 0.0
            outs, outs_normal = [], []
            for k, block in enumerate(_blocks(indices, size)):
                for batched_now in ((False, True) if k % 2 == 0 else (True, False)):
                    t0 = time.perf_counter()
                    if batched_now:
                        outs.extend(run_block_batched(plan, block))
                        t_batch += time.perf_counter() - t0
                    else:
                        outs_normal.extend(execute(plan, i) for i in block)
                        t_norm += time.perf_counter() - t0
            assert [o.status for o in outs] == [o.status for o in outs_normal]
            batched = sum(1 for o in outs if (st := _first_stage(o)) is not None
                          and str(st.attrs["method_used"]).startswith("odeint-batch"))
            m = len(indices)
            t = {k: 1e3 * sum(o.timing.get(k, 0.0) for o in outs) / m
                 for k in ("build", "predict", "batch", "solve", "record")}
            tn = {k: 1e3 * sum(o.timing.get(k, 0.0) for o in outs_normal) / m
                  for k in ("build", "solve", "record")}
            say(f"  N = {size:<5d} batch {1e3 * t_batch / m:7.3f}, normal {1e3 * t_norm / m:7.3f}"
                f"  batch / normal {t_batch / t_norm:.2f}  ({batched} runs batched; load "
                f"{_load()})")
            say(f"      batch per run: build {t['build']:.3f}, predict {t['predict']:.3f}, "
                f"batch share {t['batch']:.3f}, solve in all {t['solve']:.3f} (predict and "
                f"share included), record {t['record']:.3f}; normal per run: build "
                f"{tn['build']:.3f}, solve {tn['solve']:.3f}, record {tn['record']:.3f}")

    whole("every run of the design", list(range(n)), args.sizes)
    whole("only the runs that stay in the domain", [owner[k] for k in inside],
          [s for s in args.sizes if s >= 100])
    say("\n(the statuses of every run equal the normal path's in every mode: checked)")
    if args.out:
        Path(args.out).write_text(
            "# python benchmarks/bench_batch_solve.py" + "".join(f" {a}" for a in sys.argv[1:])
            + "\n" + buf.getvalue())


if __name__ == "__main__":
    main()
