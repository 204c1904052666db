"""One run of a sweep, as a worker executes it: protocol -> scene -> result -> tree.

A worker gets the :class:`SweepPlan` once and then chunks of run indices. A run applies
its values to the base protocol data (parsed from YAML once), is validated by the
protocol parser, built (with the parameter set the worker loaded once), solved, and
recorded by :func:`gsh_lab.result.hdf5.write_result_group` into a
:class:`~gsh_lab.result.sweepfile.Node`. A run the checks refuse (e.g. a void ratio
outside the elastic window at that stress) is ``invalid``, with the one-line reason; an
unexpected exception ``error``; neither stops the sweep.
"""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from gsh_lab.errors import InputError, one_line
from gsh_lab.result.sweepfile import Node

#: run status in the sweep's summary (``ok`` and ``breakdown`` as for ``gsh-lab run``)
OK, BREAKDOWN, INVALID, ERROR = "ok", "breakdown", "invalid", "error"

#: summary metrics of one sample of one run: name -> (unit, description)
METRICS: dict[str, tuple[str, str]] = {
    "peak_q": ("Pa", "largest deviator stress q over all stages"),
    "eps_a_at_peak_q": ("1", "axial log strain at peak_q"),
    "q_end": ("Pa", "q at the last output point"),
    "p_end": ("Pa", "mean stress p at the last output point"),
    "void_ratio_end": ("1", "void ratio at the last output point"),
    "eps_a_end": ("1", "axial log strain at the last output point"),
    "eps_v_end": ("1", "volumetric log strain at the last output point"),
    "critical_state_reached": ("", "1 if the last stage ended on a stationarity condition, or "
                               "its end slopes |dq/deps_a|/q and |de/deps_a|/e (over the last "
                               "1 % of axial strain) are below critical_state.below; else 0"),
    "q_critical": ("Pa", "q at the end if the critical state was reached, else NaN"),
    "p_critical": ("Pa", "p at the end if the critical state was reached, else NaN"),
    "void_ratio_critical": ("1", "void ratio at the end if the critical state was reached, "
                            "else NaN"),
    "stress_ratio_critical": ("1", "q/p at the end if the critical state was reached, else NaN"),
    "solve_time": ("s", "wall time of the sample's solve (all its stages, outputs included)"),
}


@dataclass
class SweepPlan:
    """What every worker needs: the sweep and every run's values (computed once)."""

    spec: object  # gsh_lab.sweep.spec.SweepSpec
    values: list[dict]  # per run index: {key: protocol value}
    command: str = ""
    token: str = ""  # identifies the plan: journal entries, Dask keys, worker caches

    def run_id(self, index: int) -> str:
        return self.spec.run_id(index)


@dataclass
class RunOutcome:
    index: int
    run_id: str
    status: str
    reason: str
    rows: list  # the run's summary rows (one per sample, see METRICS)
    timing: dict = field(default_factory=dict)  # seconds: build, solve, record
    tree: Node | None = None  # the run as recorded (unless into a chunk's recorder)


_PARAMETER_SETS: dict = {}
_CACHE_LOCK = threading.Lock()


def parameter_set_for(plan: SweepPlan, protocol):
    """The protocol's parameter set, loaded once per process and plan (None: cannot be)."""
    from gsh_lab.material.parameters import load_parameter_set

    mat = protocol.material
    key = (plan.token, str(mat.parameter_set), str(mat.base_dir))
    found = _PARAMETER_SETS.get(key)
    if found is None:
        try:
            found = load_parameter_set(mat.parameter_set, mat.base_dir)
        except InputError:
            return None
        with _CACHE_LOCK:
            if any(k[0] != plan.token for k in _PARAMETER_SETS):
                _PARAMETER_SETS.clear()
            _PARAMETER_SETS[key] = found
    return found


def protocol_text(data: dict) -> str:
    """The run's protocol as JSON, which is YAML (its parser reads it back): ``yaml.dump``
    costs about 1 ms a run; the base protocol, comments and all, is the file's."""
    return json.dumps(data, indent=1, ensure_ascii=False)


def build_run(plan: SweepPlan, index: int):
    """Run ``index``'s scene (InputError for a combination the checks refuse)."""
    from gsh_lab.protocol.parse import parse_protocol_data
    from gsh_lab.scene.build import build_scene

    spec = plan.spec
    data = spec.protocol_for(plan.values[index])
    prot = parse_protocol_data(data, protocol_text(data), spec.protocol_path.name,
                               spec.protocol_path.parent)
    return build_scene(prot, parameter_set=parameter_set_for(plan, prot))


def breakdown_reason(samples) -> str:
    """The one-line reason of a run whose stages did not all complete."""
    return "; ".join(f"{s.plan.spec.name}/{st.spec.name}: {st.status}: {st.message}"
                     for s in samples for st in s.stages if not st.ok and st.status != "skipped")


def build(plan: SweepPlan, index: int) -> tuple:
    """``(scene, timing)``, or ``((status, reason), timing)`` if it cannot be built."""
    t0 = time.perf_counter()
    try:
        return build_run(plan, index), {"build": time.perf_counter() - t0}
    except InputError as exc:
        return (INVALID, exc.one_line()), {}
    except Exception as exc:  # a safety net: one broken run must not stop the sweep
        return (ERROR, one_line(f"{type(exc).__name__}: {exc}")), {}


def solve_built(built: tuple) -> tuple:
    """Solve a scene from :func:`build`: ``(status, reason, result, times, timing)``."""
    from gsh_lab.lab import run_scene

    scene, timing = built
    if isinstance(scene, tuple):
        return (*scene, None, [], timing)
    starts: list[float] = []  # each sample's start (run_scene's progress call), for its time
    try:
        result = run_scene(scene, lambda _name: starts.append(time.perf_counter()))
    except InputError as exc:
        return INVALID, exc.one_line(), None, [], timing
    except Exception as exc:  # a safety net: one broken run must not stop the sweep
        return ERROR, one_line(f"{type(exc).__name__}: {exc}"), None, [], timing
    times = [b - a for a, b in zip(starts, [*starts[1:], time.perf_counter()])]
    timing["solve"] = result.wall_time
    status, reason = (OK, "") if result.ok else (BREAKDOWN, breakdown_reason(result.samples))
    return status, reason, result, times, timing


def finish_run(plan: SweepPlan, index: int, status: str, reason: str, result, times,
               timing: dict, recorder=None) -> RunOutcome:
    """The run's outcome and summary rows, recorded into ``recorder`` or else a tree."""
    t2 = time.perf_counter()
    rows = summary_rows(plan.spec, result, times)
    tree = record(plan, index, status, reason, result, rows,
                  Node() if recorder is None else recorder.run(index))
    timing["record"] = time.perf_counter() - t2
    return RunOutcome(index, plan.run_id(index), status, reason, rows, timing,
                      tree if recorder is None else None)


def execute(plan: SweepPlan, index: int) -> RunOutcome:
    """Build, solve and record run ``index`` (never raises for a bad run or a breakdown)."""
    return finish_run(plan, index, *solve_built(build(plan, index)))


def record_task(plan: SweepPlan, indices: list[int], recorder) -> list[RunOutcome]:
    """The runs in three passes (all built, solved, recorded: each pass keeps its code in the
    CPU's caches; 0.88 of run by run's wall), each outcome the one the run gives alone."""
    built = [build(plan, i) for i in indices]
    solved = [solve_built(b) for b in built]
    return [finish_run(plan, i, *done, recorder) for i, done in zip(indices, solved)]


def summary_rows(spec, result, times) -> list[dict]:
    """One row of :data:`METRICS` per sample (NaN where there is no result)."""
    if result is None:
        return [{"sample": n, **dict.fromkeys(METRICS, math.nan)}
                for n in spec.protocol_data["samples"]]
    return [{"sample": s.plan.spec.name, **sample_metrics(s, t, spec.critical_state_below)}
            for s, t in zip(result.samples, times)]


def sample_metrics(sample, solve_time: float, below: float) -> dict[str, float]:
    """The summary metrics of one sample (see :data:`METRICS`)."""
    from gsh_lab.sweep.spec import CRITICAL_STATE_WINDOW

    out = dict.fromkeys(METRICS, math.nan)
    out["solve_time"] = solve_time
    stages = [st for st in sample.stages if st.data and len(st.data.get("q", ())) > 0]
    if not stages:
        return out
    cat = {k: np.concatenate([st.data[k] for st in stages])
           for k in ("q", "p", "eps_a", "eps_v", "void_ratio")}
    i = int(np.argmax(cat["q"]))
    out["peak_q"], out["eps_a_at_peak_q"] = float(cat["q"][i]), float(cat["eps_a"][i])
    out.update({f"{k}_end": float(cat[k][-1]) for k in ("q", "p", "void_ratio", "eps_a", "eps_v")})
    last = stages[-1]
    reached = last.event == "until_stationary"
    ea, q, e = last.data["eps_a"], last.data["q"], last.data["void_ratio"]
    j = int(np.searchsorted(ea, ea[-1] - CRITICAL_STATE_WINDOW)) if ea[-1] > ea[0] else -1
    if not reached and 0 <= j < len(ea) - 1 and ea[-1] - ea[j] > 0.0 and q[-1] != 0.0:
        d = ea[-1] - ea[j]
        reached = bool(abs((q[-1] - q[j]) / d / q[-1]) < below
                       and abs((e[-1] - e[j]) / d / e[-1]) < below)
    out["critical_state_reached"] = 1.0 if reached else 0.0
    if reached:
        out.update(q_critical=out["q_end"], p_critical=out["p_end"],
                   void_ratio_critical=out["void_ratio_end"],
                   stress_ratio_critical=out["q_end"] / out["p_end"])
    return out


def record(plan: SweepPlan, index: int, status: str, reason: str, result, rows, node):
    """Write the run into ``node``: a result file's root (if there is a result) and the
    sweep attributes run_id, run_index, sweep_status, sweep_reason, sweep_values, summary."""
    from gsh_lab.result.hdf5 import write_result_group

    run_id = plan.run_id(index)
    if result is not None:
        write_result_group(node, result, command=[plan.command, f"(run {run_id})"])
    else:
        node.attrs["status"] = status
    node.attrs.update(run_id=run_id, run_index=index, sweep_status=status, sweep_reason=reason,
                      sweep_values=json.dumps(plan.values[index], sort_keys=True, default=str),
                      summary=json.dumps(rows, sort_keys=True))
    return node
