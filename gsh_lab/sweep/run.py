"""One run of a sweep, as a worker executes it: protocol -> scene -> result -> tree.

A worker gets a :class:`SweepPlan` once (a process pool's initializer, or a Dask
scatter) and then chunks of run indices. Each run applies its values to the base
protocol data (already parsed from YAML once), validates it with the protocol parser,
builds the scene (with the parameter set the worker loaded once), runs every sample, and
records the result with :func:`gsh_lab.result.hdf5.write_result_group`. Per-run layout:
into an in-memory :class:`~gsh_lab.sweep.tree.Node` -- the run's HDF5 tree -- which the
worker encodes as an HDF5 file image (so the HDF5 encoding runs in parallel in the
workers). Packed layout: into the chunk's :class:`~gsh_lab.sweep.tree.ChunkRecorder`,
which gives the chunk's runs as columns (per group path, attribute and dataset, one
array over the chunk's runs), journalled by the worker (:func:`chunk_entry_parts`), so
the parent only puts arrays together.

A run that cannot be built (the protocol parser or the scene checks refuse the
combination of values: e.g. a void ratio outside the elastic window at that stress)
is recorded as ``invalid`` with the one-line reason; an unexpected exception as
``error``; neither stops the sweep.
"""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.sweep.tree import ChunkRecorder, Node, encode_image, pack_chunk

#: run status in the sweep's summary (``ok`` and ``breakdown`` as for ``gsh-lab run``)
OK, BREAKDOWN, INVALID, ERROR = "ok", "breakdown", "invalid", "error"
#: storage layouts of a sweep file (docs/sweep.md)
PER_RUN, PACKED = "per-run", "packed"
LAYOUTS = (PER_RUN, PACKED)
JOURNAL_FORMAT = "gsh-lab sweep journal"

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
    token: str = ""  # identifies the plan (Dask keys, worker caches)
    layout: str = PER_RUN

    def run_id(self, index: int) -> str:
        return self.spec.run_id(index)


@dataclass
class RunOutcome:
    index: int
    run_id: str
    status: str
    reason: str
    rows: list  # the run's summary rows (one per sample, see METRICS)
    tree: Node | None = None  # the run's HDF5 tree (packed layout)
    image: bytes | None = None  # the tree as an HDF5 file image (per-run layout)
    timing: dict = field(default_factory=dict)  # seconds: build, solve, record, encode


# --- a parameter set per worker, loaded once ---------------------------------------------

_PARAMETER_SETS: dict = {}
_CACHE_LOCK = threading.Lock()


def parameter_set_for(plan: SweepPlan, protocol):
    """The protocol's parameter set, loaded once per process and plan (``None`` if it
    cannot be loaded: ``build_scene`` then reports the error with the key path).

    ``load_parameter_set`` reads and parses YAML (milliseconds, as long as a solve);
    every run of a sweep usually names the same set, so a worker keeps the parsed
    :class:`~gsh_lab.material.parameters.ParameterSet` (immutable: overrides make
    copies) and hands it to ``build_scene``. The cache holds one plan's sets: a new
    plan (another sweep in the same Dask worker) empties it.
    """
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


# --- one run -----------------------------------------------------------------------------

def protocol_text(data: dict) -> str:
    """The run's protocol as text: JSON, which is YAML (the protocol parser reads it back).

    ``yaml.dump`` would read more like the base file but costs about 1 ms per run, a
    large part of a fast solve; ``json.dumps`` costs about 20 us. Comments of the base
    protocol are in the sweep file's ``protocol_text`` attribute.
    """
    return json.dumps(data, indent=1, ensure_ascii=False)


def build_run(plan: SweepPlan, index: int):
    """Run ``index``'s scene: its values applied to the base protocol, parsed, built.
    Raises :class:`~gsh_lab.errors.InputError` for a combination the parser or the scene
    checks refuse."""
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


def finish_run(plan: SweepPlan, index: int, status: str, reason: str, result, times,
               timing: dict, recorder: ChunkRecorder | None = None) -> RunOutcome:
    """A run's outcome from its result (None if it could not be built or failed):
    summary rows, and its tree (for the per-run layout its HDF5 image); with
    ``recorder`` (packed layout: the chunk's) the run is recorded there instead, column
    by column, and the outcome holds no tree."""
    t2 = time.perf_counter()
    rows = summary_rows(plan.spec, result, times)
    tree = None
    if recorder is not None:
        record(plan, index, status, reason, result, rows, recorder.run(index))
    else:
        tree = record(plan, index, status, reason, result, rows)
    t3 = time.perf_counter()
    timing["record"] = t3 - t2
    outcome = RunOutcome(index, plan.run_id(index), status, reason, rows, tree=tree,
                         timing=timing)
    if plan.layout == PER_RUN:
        outcome.image = encode_image(tree, f"gsh-lab-sweep-run-{plan.token}-{outcome.run_id}")
        outcome.tree = None
        timing["encode"] = time.perf_counter() - t3
    return outcome


def build(plan: SweepPlan, index: int) -> tuple:
    """Build run ``index``'s scene: ``(scene, timing)``, or ``((status, reason), timing)``
    if it cannot be built (the first part of :func:`solve`)."""
    t0 = time.perf_counter()
    try:
        scene = build_run(plan, index)
    except InputError as exc:
        return (INVALID, exc.one_line()), {}
    except Exception as exc:  # a safety net: one broken run must not stop the sweep
        return (ERROR, f"{type(exc).__name__}: {exc}"), {}
    return scene, {"build": time.perf_counter() - t0}


def solve_built(built: tuple) -> tuple:
    """Solve a scene from :func:`build`: the arguments of :func:`finish_run` after
    ``plan`` and ``index``, ``(status, reason, result, times, timing)``."""
    from gsh_lab.lab import RunResult, run_sample

    scene, timing = built
    if isinstance(scene, tuple):
        return scene[0], scene[1], None, [], timing
    result, status, reason, times = None, OK, "", []
    try:
        t1 = time.perf_counter()
        samples = []
        for sample_plan in scene.samples:
            ts = time.perf_counter()
            samples.append(run_sample(scene, sample_plan))
            times.append(time.perf_counter() - ts)
        result = RunResult(scene, samples, time.perf_counter() - t1)
        timing["solve"] = result.wall_time
        if not result.ok:
            status, reason = BREAKDOWN, breakdown_reason(samples)
    except InputError as exc:
        status, reason = INVALID, exc.one_line()
    except Exception as exc:  # a safety net: one broken run must not stop the sweep
        status, reason = ERROR, f"{type(exc).__name__}: {exc}"
        result = None
    return status, reason, result, times, timing


def solve(plan: SweepPlan, index: int) -> tuple:
    """Build and solve run ``index`` of the plan; never raises for a bad combination or
    a breakdown. The arguments of :func:`finish_run` after ``plan`` and ``index``:
    ``(status, reason, result, times, timing)``."""
    return solve_built(build(plan, index))


def execute(plan: SweepPlan, index: int, recorder: ChunkRecorder | None = None) -> RunOutcome:
    """Run ``index`` of the plan (:func:`solve`, then :func:`finish_run`); never raises
    for a bad combination or a breakdown. ``recorder``: see :func:`finish_run`."""
    return finish_run(plan, index, *solve(plan, index), recorder)


def record_task(plan: SweepPlan, indices: list[int], recorder: ChunkRecorder) -> list[RunOutcome]:
    """The runs ``indices`` (one task) in three passes: every scene built, then every
    one solved, then every run recorded into ``recorder``.

    Each pass keeps its code and data in the CPU's caches from one run to the next;
    building, solving and recording each run in turn took 1 / 0.88 of the sweep's wall
    time (``benchmarks/bench_sweep_ab.py``, ``docs/bench/sweep_ab.txt``). A task holds
    at most ``MAX_CHUNK`` scenes and results at once.
    """
    built = [build(plan, i) for i in indices]
    solved = [solve_built(b) for b in built]
    return [finish_run(plan, i, *done, recorder) for i, done in zip(indices, solved)]


def execute_chunk(plan: SweepPlan, indices: list[int], journal=None):
    """Run several indices (one task of a worker: fewer round trips than one per run).

    Per-run layout: the outcomes (each with its HDF5 image). Packed: the chunk's journal
    entry, built here in the worker (the runs recorded into a :class:`ChunkRecorder`,
    the entry's buffers by :func:`chunk_entry_parts`); with ``journal`` (a folder: local
    worker processes) the worker writes the entry there itself (one ``writev``) and
    returns only a :class:`Journalled` note (no array goes through the pipe to the
    parent), else the entry's bytes (Dask).
    """
    if plan.layout == PER_RUN:
        return [execute(plan, i) for i in indices]
    cpu = time.process_time()
    recorder = ChunkRecorder()
    outcomes = record_task(plan, indices, recorder)
    parts = chunk_entry_parts(plan, outcomes, recorder)
    if journal is None:
        return b"".join(parts)
    name = entry_name(plan, outcomes)
    atomic_write(Path(journal) / name, parts)
    return Journalled(name, len(outcomes), time.process_time() - cpu)


@dataclass
class Journalled:
    """A worker's answer for a packed chunk it journalled itself: the entry's file name in
    the journal folder, its number of runs, and the CPU time [s] the worker spent on it
    (runs, recording, entry)."""

    name: str
    n_runs: int
    cpu: float = 0.0


def entry_name(plan: SweepPlan, outcomes: list[RunOutcome]) -> str:
    """``<first_run_id>+<n>.pkl``: a packed journal entry's file name."""
    return f"{outcomes[0].run_id}+{len(outcomes)}.pkl"


def atomic_write(path: Path, parts) -> None:
    """Write the bytes ``parts`` (one or several buffers) to ``path`` atomically
    (:func:`gsh_lab.fileio.atomic_write`)."""
    from gsh_lab.fileio import atomic_write as write

    write(path, parts)


#: a packed journal entry (version 4: copies of other datasets marked, see
#: ``gsh_lab.sweep.tree._mark_copies``) starts with these bytes
ENTRY_MAGIC = b"gsh-lab sweep chunk 4\n"
_ALIGN = 64  # out-of-band buffers start at multiples of this (aligned numpy views)
_IN_BAND = 4096  # arrays smaller than this many bytes stay inside the pickle


def chunk_entry_parts(plan: SweepPlan, outcomes: list[RunOutcome],
                      recorder: ChunkRecorder | None = None) -> list:
    """A packed journal entry as a list of buffers to write one after the other: a
    chunk's runs as columns (per group path, attribute and dataset, one array over the
    chunk's runs: ``recorder.columns()``, or :func:`~gsh_lab.sweep.tree.pack_chunk` of
    the outcomes' trees), the outcomes without their trees (status, reason, summary
    rows, timings) and the plan's token, pickled with the large arrays (the datasets'
    blocks) out of band (pickle protocol 5), so that :func:`read_chunk_entry` gives
    arrays that are views of the entry's bytes, without a copy.

    Layout: :data:`ENTRY_MAGIC`, a little-endian uint64 header (length of the pickle,
    number of out-of-band buffers, then each buffer's offset and length from the start
    of the entry), the pickle, the buffers (each aligned to 64 bytes).
    """
    import pickle
    import struct

    t0 = time.perf_counter()
    if recorder is not None:
        columns = recorder.columns()
    else:
        columns = pack_chunk([o.tree for o in outcomes], [o.index for o in outcomes])
    light = [dataclasses.replace(o, tree=None, timing=dict(o.timing)) for o in outcomes]
    share = (time.perf_counter() - t0) / max(len(light), 1)
    for o in light:  # the packing's cost (not the pickling), spread over the chunk's runs
        o.timing["pack"] = share
    buffers: list = []

    def out_of_band(buf) -> bool:
        if buf.raw().nbytes < _IN_BAND:
            return True  # in band
        buffers.append(buf.raw())
        return False

    meta = pickle.dumps({"format": JOURNAL_FORMAT, "token": plan.token, "outcomes": light,
                         "columns": columns}, protocol=5, buffer_callback=out_of_band)
    head_len = len(ENTRY_MAGIC) + 8 * (2 + 2 * len(buffers))
    offset = head_len + len(meta)
    spans, parts = [], []
    for buf in buffers:
        pad = -offset % _ALIGN
        parts.append(bytes(pad))
        offset += pad
        spans += [offset, buf.nbytes]
        parts.append(buf)
        offset += buf.nbytes
    head = ENTRY_MAGIC + struct.pack(f"<{2 + len(spans)}Q", len(meta), len(buffers), *spans)
    return [head, meta, *parts]


def chunk_entry(plan: SweepPlan, outcomes: list[RunOutcome]) -> bytes:
    """A packed journal entry as one bytes object (see :func:`chunk_entry_parts`)."""
    return b"".join(chunk_entry_parts(plan, outcomes))


def read_chunk_entry(data) -> dict:
    """A packed journal entry (bytes, or an ``mmap`` of the file) as written by
    :func:`chunk_entry_parts`: ``{format, token, outcomes, columns}``; the columns'
    large arrays are read-only views of ``data``. Raises ``ValueError`` if the entry is
    not one, or truncated."""
    import pickle
    import struct

    view = memoryview(data)
    m = len(ENTRY_MAGIC)
    if bytes(view[:m]) != ENTRY_MAGIC or len(view) < m + 16:
        raise ValueError("not a gsh-lab sweep journal entry")
    meta_len, n = struct.unpack_from("<2Q", view, m)
    if len(view) < m + 16 + 16 * n:
        raise ValueError("truncated journal entry")
    spans = struct.unpack_from(f"<{2 * n}Q", view, m + 16)
    start = m + 16 + 16 * n
    ends = [start + meta_len] + [spans[2 * i] + spans[2 * i + 1] for i in range(n)]
    if max(ends) != len(view):
        raise ValueError("truncated journal entry")
    pieces = [view[spans[2 * i]:spans[2 * i] + spans[2 * i + 1]] for i in range(n)]
    return pickle.loads(view[start:start + meta_len], buffers=pieces)


def summary_rows(spec, result, times) -> list[dict]:
    """One row of :data:`METRICS` per sample (NaN where there is no result)."""
    if result is None:
        names = list(spec.protocol_data["samples"])
        return [{"sample": n, **dict.fromkeys(METRICS, math.nan)} for n in names]
    return [{"sample": s.plan.spec.name, **sample_metrics(s, t, spec.critical_state_below)}
            for s, t in zip(result.samples, times)]


def sample_metrics(sample, solve_time: float, below: float) -> dict[str, float]:
    """The summary metrics of one sample (see :data:`METRICS`)."""
    out = dict.fromkeys(METRICS, math.nan)
    out["solve_time"] = solve_time
    stages = [st for st in sample.stages if st.data and len(st.data.get("q", ())) > 0]
    if not stages:
        return out
    cat = {k: (stages[0].data[k] if len(stages) == 1 else
               np.concatenate([st.data[k] for st in stages]))
           for k in ("q", "p", "eps_a", "eps_v", "void_ratio")}
    i = int(np.argmax(cat["q"]))
    out["peak_q"], out["eps_a_at_peak_q"] = float(cat["q"][i]), float(cat["eps_a"][i])
    for k in ("q", "p", "void_ratio", "eps_a", "eps_v"):
        out[f"{k}_end"] = float(cat[k][-1])
    last = stages[-1]
    reached = last.event == "until_stationary"
    if not reached:
        from gsh_lab.sweep.spec import CRITICAL_STATE_WINDOW

        ea, q, e = last.data["eps_a"], last.data["q"], last.data["void_ratio"]
        j = int(np.searchsorted(ea, ea[-1] - CRITICAL_STATE_WINDOW)) if ea[-1] > ea[0] else -1
        if 0 <= j < len(ea) - 1 and ea[-1] - ea[j] > 0.0 and q[-1] != 0.0:
            d = ea[-1] - ea[j]
            reached = bool(abs((q[-1] - q[j]) / d / q[-1]) < below
                           and abs((e[-1] - e[j]) / d / e[-1]) < below)
    out["critical_state_reached"] = 1.0 if reached else 0.0
    if reached:
        out["q_critical"], out["p_critical"] = out["q_end"], out["p_end"]
        out["void_ratio_critical"] = out["void_ratio_end"]
        out["stress_ratio_critical"] = out["q_end"] / out["p_end"]
    return out


def _json(obj) -> str:
    return json.dumps(obj, sort_keys=True, default=str)


def record(plan: SweepPlan, index: int, status: str, reason: str, result, rows,
           node=None):
    """The run's tree: :func:`write_result_group`'s layout of a result file's root (if
    there is a result) plus the run's sweep attributes (``run_id``, ``run_index``,
    ``sweep_status``, ``sweep_reason``, ``sweep_values``, ``summary``); written into
    ``node`` (a :class:`~gsh_lab.sweep.tree.Node` by default, or a chunk recorder's run),
    which is returned."""
    from gsh_lab.result.hdf5 import write_result_group

    run_id = plan.run_id(index)
    node = Node() if node is None else node
    if result is not None:
        write_result_group(node, result, command=[plan.command, f"(run {run_id})"])
    else:
        node.attrs["status"] = status
    node.attrs["run_id"] = run_id
    node.attrs["run_index"] = index
    node.attrs["sweep_status"] = status
    node.attrs["sweep_reason"] = reason
    node.attrs["sweep_values"] = _json(plan.values[index])
    node.attrs["summary"] = json.dumps(rows, sort_keys=True)
    return node


def error_outcome(plan: SweepPlan, index: int, reason: str) -> RunOutcome:
    """The outcome of a run whose worker was lost (Dask)."""
    rows = summary_rows(plan.spec, None, [])
    tree = record(plan, index, ERROR, reason, None, rows)
    out = RunOutcome(index, plan.run_id(index), ERROR, reason, rows, tree=tree)
    if plan.layout == PER_RUN:
        out.image, out.tree = encode_image(tree, f"gsh-lab-sweep-err-{plan.token}-{index}"), None
    return out


def warm_up(plan: SweepPlan, index: int) -> None:
    """Import what a run needs and load its parameter set, in the parent before the
    worker processes are forked: they inherit both instead of each paying for them in
    its first run (about a second of imports). Builds run ``index``'s scene (no solve);
    a run that cannot be built is left to the worker to report."""
    import gsh_lab.lab  # noqa: F401  (the solver, scipy)
    import gsh_lab.result.hdf5  # noqa: F401
    from gsh_lab.protocol.parse import parse_protocol_data
    from gsh_lab.scene.build import build_scene

    if plan.layout == PER_RUN:
        import h5py  # noqa: F401
    spec = plan.spec
    try:
        data = spec.protocol_for(plan.values[index])
        prot = parse_protocol_data(data, protocol_text(data), spec.protocol_path.name,
                                   spec.protocol_path.parent)
        build_scene(prot, parameter_set=parameter_set_for(plan, prot))
    except Exception:  # noqa: BLE001 -- the worker runs it again and records why
        pass


# --- worker-side state (process pool) ------------------------------------------------------

_PLAN: SweepPlan | None = None
_JOURNAL: str | None = None


def init_worker(plan: SweepPlan, journal: str | None = None) -> None:
    """Process-pool initializer: keep the plan and the journal folder (packed chunks are
    journalled by the worker), leave Ctrl-C to the parent (which cancels the pool and
    keeps the journal)."""
    import signal

    global _PLAN, _JOURNAL
    _PLAN, _JOURNAL = plan, journal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def execute_chunk_in_worker(indices: list[int]):
    return execute_chunk(_PLAN, indices, _JOURNAL)


def execute_dask_chunk(plan: SweepPlan, indices: list[int]) -> list[RunOutcome] | bytes:
    """Dask task: the plan is scattered once; parameter sets are kept per worker. The
    worker may run elsewhere: it returns the packed entry's bytes, the client journals
    them."""
    return execute_chunk(plan, indices)
