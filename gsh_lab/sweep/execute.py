"""Run a sweep: executors, the journal, and the one HDF5 file that holds every run.

Design (see ``docs/sweep.md``, "Resume" and "Layouts")
------------------------------------------------------
* The runs go to the workers (local processes or Dask) in chunks (one task = several
  runs; :func:`chunks`), recorded there (:mod:`gsh_lab.sweep.run`).
* Every finished chunk is journalled in a folder ``OUT.journal/`` next to the output --
  written to a temporary name and renamed, so an entry is either complete or absent:
  per-run layout, one HDF5 file image ``<run_id>.h5`` per run (encoded by the worker,
  journalled by the parent), copied into the output's temporary file
  (``OUT.journal/.partial.h5``) as ``/runs/<run_id>`` as it comes in; packed layout,
  one entry ``<first_run_id>+<n>.pkl`` per chunk holding the chunk's runs already as
  columns (:func:`~gsh_lab.sweep.run.chunk_entry_parts`), written by the local worker
  that ran it (Dask: by the parent), mapped by the parent and filed as it comes in
  (:class:`~gsh_lab.sweep.tree.PackedColumns`); once :data:`DRAFT_AT` of the runs are
  in, the parent drafts ``/packed`` in the temporary file while the workers run the
  last ones, and at the end completes it (the last runs' rows), or writes it afresh
  if a dataset grew.
* When every run is in, the summary table and the root attributes are written, the
  temporary file is renamed to ``OUT`` and the journal removed.
* After an interruption (Ctrl-C, ``kill -9`` of the parent, a dead worker) the journal
  holds every finished run. ``--resume`` checks that the journal belongs to the same
  sweep (``manifest.json``: sweep text, base protocol text, seed, the design, the
  layout), takes the journalled runs, and runs only the missing ones. A run is never
  run twice once journalled, and none is lost; runs are deterministic, so the result
  equals an uninterrupted sweep's, run for run.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import os
import shutil
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gsh_lab import __version__
from gsh_lab.errors import InputError
from gsh_lab.sweep.run import (
    BREAKDOWN,
    ERROR,
    INVALID,
    JOURNAL_FORMAT,
    LAYOUTS,
    METRICS,
    OK,
    PACKED,
    PER_RUN,
    Journalled,
    RunOutcome,
    SweepPlan,
    atomic_write,
    chunk_entry,
    entry_name,
    error_outcome,
    execute_chunk,
    execute_chunk_in_worker,
    execute_dask_chunk,
    init_worker,
    read_chunk_entry,
    warm_up,
)
from gsh_lab.sweep.spec import SweepSpec, parse_value_quantity, run_id_for
from gsh_lab.sweep.tree import ChunkColumns, Node, PackedColumns, read_packed, read_tree

SWEEP_FORMAT = "gsh-lab sweep"
#: 2: the root attribute ``layout`` and the packed layout (version 1 files are per-run);
#: 3: packed tensors of fixed principal axes may be stored as their diagonals
#: (attribute ``_packed = 'diagonal'``). :func:`read_run` reads versions 1 to 3.
SWEEP_FORMAT_VERSION = 3
#: ``layout='auto'``: packed from this many runs on, per-run below
PACKED_FROM = 200
#: the largest number of runs per worker task (chunks are smaller for small sweeps, so
#: that every worker gets several tasks). A task costs the parent and the worker about
#: 3 ms besides its runs (its columns, journal entry and reading it back: per column,
#: not per run), so large tasks pay: on the 1000-run benchmark, tasks of up to 100
#: runs took 0.936 of the wall of tasks of up to 25 (docs/bench/sweep_ab.txt)
MAX_CHUNK = 100
#: the smallest default task (the last tasks of a large sweep)
MIN_CHUNK = 4
#: a default task is about the runs left per worker over this
GUIDED_SHARE = 2
#: packed layout: the file is drafted once this share of the runs is in (the workers
#: still busy with the last ones), so that the end only writes the last runs' rows
#: (28-106 ms instead of 147-246 for the 1000-run benchmark). On 2 cores with 2
#: workers the draft's CPU comes from the workers: no gain in wall time there
#: (docs/bench/sweep_ab.txt); it pays where the parent has a core of its own
DRAFT_AT = 0.85


class SweepInterrupted(Exception):
    """The sweep stopped before every run was in; the journal keeps the finished ones."""


@dataclass
class SweepReport:
    path: Path
    n_runs: int
    counts: dict = field(default_factory=dict)  # status -> number of runs
    ran: int = 0  # runs executed by this invocation
    resumed: int = 0  # runs taken from the journal
    wall_time: float = 0.0
    timing: dict = field(default_factory=dict)  # summed worker timings [s] of the runs ran
    # (and "worker_cpu": the local workers' CPU time over their tasks; "parent", "write")
    layout: str = PER_RUN

    @property
    def ok(self) -> bool:
        return self.counts.get(OK, 0) == self.n_runs


# --- plans and journals --------------------------------------------------------------------

def resolve_layout(layout: str, n_runs: int) -> str:
    """``per-run``, ``packed``, or ``auto``: packed from :data:`PACKED_FROM` runs on."""
    if layout == "auto":
        return PACKED if n_runs >= PACKED_FROM else PER_RUN
    if layout not in LAYOUTS:
        raise InputError(f"unknown layout {layout!r} (known: auto, {', '.join(LAYOUTS)})",
                         "--layout")
    return layout


def make_plan(spec: SweepSpec, command: str = "", layout: str = "auto") -> SweepPlan:
    values = spec.design_values()
    digest = hashlib.sha256(json.dumps(
        [spec.text, spec.protocol_text, spec.seed, values], sort_keys=True, default=str
    ).encode()).hexdigest()
    return SweepPlan(spec, values, command, digest[:16], resolve_layout(layout, spec.n_runs))


def chunks(indices: list[int], workers: int, size: int | None = None) -> list[list[int]]:
    """``indices`` cut into tasks: of ``size`` runs if given; by default guided: each task
    about half the runs left per worker (:data:`GUIDED_SHARE`), at most
    :data:`MAX_CHUNK` and at least :data:`MIN_CHUNK` runs (fewer for small sweeps, so
    that every worker gets at least two tasks). Tasks shrink towards the end, so the
    workers finish together (a task of :data:`MAX_CHUNK` runs, the last one on one
    worker while the others idle, would cost about half a task's time)."""
    if size is not None:
        return [indices[i:i + size] for i in range(0, len(indices), size)]
    per = GUIDED_SHARE * max(workers, 1)
    least = max(1, min(MIN_CHUNK, math.ceil(len(indices) / per)))
    out, i = [], 0
    while i < len(indices):
        size = max(least, min(MAX_CHUNK, math.ceil((len(indices) - i) / per)))
        out.append(indices[i:i + size])
        i += size
    return out


def journal_dir(output: Path) -> Path:
    return output.with_name(output.name + ".journal")


def _manifest(plan: SweepPlan) -> dict:
    s = plan.spec
    return {"format": JOURNAL_FORMAT, "token": plan.token, "sweep_file": s.source,
            "seed": s.seed, "n_runs": s.n_runs, "sweep_text": s.text,
            "protocol_text": s.protocol_text, "layout": plan.layout}


_atomic_write = atomic_write


def _read_entry(path: Path) -> bytes | None:
    """A journal entry's bytes if it is a complete run image, else None."""
    import h5py

    try:
        image = path.read_bytes()
        with h5py.File(h5py.h5f.open_file_image(image)) as f:
            if "sweep_status" not in f.attrs:
                return None
        return image
    except (OSError, ValueError, KeyError):
        return None


def _unpack_entry(blob: bytes, token: str) -> tuple[list[RunOutcome], ChunkColumns] | None:
    """A packed journal entry's outcomes and columns if it is complete and of this plan,
    else None.

    The entries are pickles written by this program for this sweep (the manifest is
    checked first); do not resume from a journal of unknown origin.
    """
    try:
        entry = read_chunk_entry(blob)
        if entry.get("format") != JOURNAL_FORMAT or entry.get("token") != token:
            return None
        outcomes, columns = list(entry["outcomes"]), entry["columns"]
        if not isinstance(columns, ChunkColumns) or \
                [o.index for o in outcomes] != columns.rows.tolist():
            return None
        return outcomes, columns
    except Exception:  # truncated or foreign: run again
        return None


def _read_chunk(path: Path, token: str) -> tuple[list[RunOutcome], ChunkColumns] | None:
    """A packed journal file's outcomes and columns (mapped, not read: the columns' large
    arrays are views of the file's pages), or None if it is not a complete entry."""
    import mmap

    try:
        with open(path, "rb") as fh:
            if os.fstat(fh.fileno()).st_size == 0:
                return None
            data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    except (OSError, ValueError):
        return None
    return _unpack_entry(data, token)


def _journal_chunk(jdir: Path, plan: SweepPlan, chunk):
    """Journal a finished chunk (a worker's answer) and return its outcomes and its
    columns: per-run layout, one image per run (columns None); packed, the worker's
    pickled entry as one file."""
    if plan.layout == PER_RUN:
        for o in chunk:
            _atomic_write(jdir / f"{o.run_id}.h5", o.image)
        return chunk, None
    if isinstance(chunk, Journalled):  # a local worker wrote the entry
        path = jdir / chunk.name
    else:
        if not isinstance(chunk, bytes):  # outcomes made here (a lost Dask worker)
            chunk = chunk_entry(plan, chunk)
        got = _unpack_entry(chunk, plan.token)
        if got is None:
            raise SweepInterrupted("a worker's answer is not a journal entry of this sweep")
        path = jdir / entry_name(plan, got[0])
        _atomic_write(path, chunk)
    got = _read_chunk(path, plan.token)  # the file, mapped: no copy of its arrays
    if got is None:
        raise SweepInterrupted(f"the journal entry {path.name} cannot be read back")
    return got


def open_journal(plan: SweepPlan, output: Path, resume: bool, overwrite: bool,
                 columns: PackedColumns | None = None) -> dict:
    """Prepare the journal; returns the runs already finished, ``{run_id: image}`` (per-run
    layout) or ``{run_id: RunOutcome}`` (packed; the journalled chunks' columns are
    added to ``columns``)."""
    jdir = journal_dir(output)
    manifest = _manifest(plan)
    if jdir.exists() and not resume:
        if not overwrite:
            raise InputError(f"{jdir} holds an interrupted sweep: pass --resume to continue it, "
                             "or --overwrite to start afresh", str(output))
        shutil.rmtree(jdir)
    done: dict = {}
    if jdir.exists():
        try:
            old = json.loads((jdir / "manifest.json").read_text())
        except (OSError, ValueError):
            old = None
        if isinstance(old, dict) and old.get("layout", PER_RUN) != plan.layout and \
                {k: v for k, v in old.items() if k != "layout"} == \
                {k: v for k, v in manifest.items() if k != "layout"}:
            raise InputError(f"{jdir} holds runs in the {old.get('layout', PER_RUN)} layout: "
                             f"resume with --layout {old.get('layout', PER_RUN)}, or pass "
                             "--overwrite to start afresh", str(output))
        if old != manifest:
            raise InputError(f"{jdir} belongs to a different sweep (sweep file, base "
                             "protocol or seed changed): pass --overwrite to start afresh",
                             str(output))
        wanted = {plan.run_id(i) for i in range(plan.spec.n_runs)}
        for entry in sorted(jdir.iterdir()):
            if entry.name.startswith("."):  # a temporary file of an interrupted write
                entry.unlink(missing_ok=True)
            elif plan.layout == PER_RUN and entry.suffix == ".h5" and entry.stem in wanted:
                image = _read_entry(entry)
                if image is None:  # not readable: run again
                    entry.unlink(missing_ok=True)
                else:
                    done[entry.stem] = image
            elif plan.layout == PACKED and entry.suffix == ".pkl":
                got = _read_chunk(entry, plan.token)
                if got is None or not {o.run_id for o in got[0]} <= wanted:
                    entry.unlink(missing_ok=True)
                else:
                    done.update((o.run_id, o) for o in got[0])
                    if columns is not None:
                        columns.add(got[1])
    else:
        jdir.mkdir()
        _atomic_write(jdir / "manifest.json", json.dumps(manifest, sort_keys=True).encode())
    return done


# --- executors -------------------------------------------------------------------------------

class _Outcomes:
    """The answers of submitted chunks (see :func:`~gsh_lab.sweep.run.execute_chunk`), as
    they finish; ``close()`` cancels the rest."""

    def __init__(self, results: Iterator, cancel):
        self._results, self._cancel = results, cancel

    def __iter__(self) -> Iterator:
        return self._results

    def close(self) -> None:
        self._results.close()
        self._cancel()


def local_outcomes(plan: SweepPlan, tasks: list[list[int]], workers: int,
                   journal: Path | None = None) -> Iterator:
    """Run the chunks ``tasks`` on ``workers`` local processes (in this process if 1);
    yields each chunk's answer (:func:`~gsh_lab.sweep.run.execute_chunk`) as it finishes.
    ``journal``: the journal folder, where packed chunks are journalled by the worker
    that ran them.

    The worker processes are started and the chunks submitted here, at the call (not
    when the iterator is first advanced): the caller opens HDF5 files only afterwards,
    so no forked worker inherits an open HDF5 file.
    """
    if workers <= 1 or len(tasks) <= 1:
        def serial():
            for chunk in tasks:
                yield execute_chunk(plan, chunk, journal)
        return _Outcomes(serial(), lambda: None)
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    methods = mp.get_all_start_methods()
    fork = "fork" in methods
    ctx = mp.get_context("fork" if fork else None)  # fork: no re-import per worker
    if fork:
        warm_up(plan, tasks[0][0])  # the forked workers inherit the imports
    pool = ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=ctx,
                               initializer=init_worker,
                               initargs=(plan, None if journal is None else str(journal)))
    try:
        futures = [pool.submit(execute_chunk_in_worker, chunk) for chunk in tasks]
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise

    def results():
        from concurrent.futures.process import BrokenProcessPool

        try:
            for fut in as_completed(futures):
                yield fut.result()
        except BrokenProcessPool as exc:
            raise SweepInterrupted(f"a worker process died ({exc})") from None
    return _Outcomes(results(), lambda: pool.shutdown(wait=False, cancel_futures=True))


def dask_outcomes(plan: SweepPlan, tasks: list[list[int]], client) -> Iterator:
    """Run the chunks ``tasks`` as Dask tasks on ``client`` (a ``distributed.Client``);
    submitted at the call, gathered as they finish."""
    from distributed import as_completed

    plan_future = client.scatter(plan, broadcast=True, hash=False)
    futures = {client.submit(execute_dask_chunk, plan_future, chunk, pure=False,
                             key=f"gsh-lab-sweep-{plan.token}-{plan.run_id(chunk[0])}"
                                 f"+{len(chunk)}"): chunk
               for chunk in tasks}

    def results():
        for fut in as_completed(futures):
            chunk = futures[fut]
            try:
                yield fut.result()
            except Exception as exc:  # the task itself never raises; a lost worker does
                yield [error_outcome(plan, i, f"{type(exc).__name__}: {exc}") for i in chunk]
    return _Outcomes(results(), lambda: client.cancel(list(futures)))


def dask_workers(client) -> int:
    """The number of Dask worker threads (for the chunk size)."""
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:
        return 1


# --- progress ---------------------------------------------------------------------------------

class Progress:
    """``sweep: 120/1000 done (3 failed), 880 remaining, 12 s elapsed, ~1.5 min left`` on
    stderr: rewritten in place on a terminal, else a line every 10 % or 30 s."""

    def __init__(self, total: int, already: int, stream=None):
        self.total, self.done, self.failed = total, already, 0
        self.start_done = already
        self.stream = stream if stream is not None else sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.t0 = self.last = time.perf_counter()
        self.last_done = already

    def update(self, status: str) -> None:
        self.done += 1
        self.failed += status not in (OK,)
        now = time.perf_counter()
        step = max(1, self.total // 10)
        if (self.tty and now - self.last > 0.2) or (not self.tty and (
                self.done - self.last_done >= step or now - self.last > 30.0)):
            self.show(now)

    def line(self, now: float) -> str:
        ran = self.done - self.start_done
        elapsed = now - self.t0
        remaining = self.total - self.done
        eta = f", ~{_duration(elapsed / ran * remaining)} left" if ran and remaining else ""
        return (f"sweep: {self.done}/{self.total} done ({self.failed} not ok), {remaining} "
                f"remaining, {_duration(elapsed)} elapsed{eta}")

    def show(self, now: float | None = None, final: bool = False) -> None:
        if final and not self.tty and self.last_done == self.done and self.done:
            return  # the last line already says it
        now = time.perf_counter() if now is None else now
        self.last, self.last_done = now, self.done
        end = "\n" if (final or not self.tty) else ""
        self.stream.write(("\r" if self.tty else "") + self.line(now) + "\033[K" * self.tty
                          + end)
        self.stream.flush()


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


# --- the sweep file ---------------------------------------------------------------------------

def _copy_run(dst_runs, image: bytes, run_id: str) -> dict:
    """Copy a run image into ``/runs/<run_id>``; returns its sweep attributes."""
    import h5py

    with h5py.File(h5py.h5f.open_file_image(image)) as src:
        dst_runs.copy(src["/"], dst_runs, name=run_id)
        return {"status": str(src.attrs["sweep_status"]), "reason": str(src.attrs["sweep_reason"]),
                "summary": json.loads(src.attrs["summary"])}


def _value_column(plan: SweepPlan, key: str) -> tuple[np.ndarray, str]:
    """A varied key's column: SI floats (with the unit) if every value is a quantity of
    one dimension, else the values as JSON text."""
    from gsh_lab.units import SI_UNIT

    raw = [v[key] for v in plan.values]
    try:
        qs = [parse_value_quantity(r, key) for r in raw]
        dims = {q.dimension for q in qs}
        if dims <= {"strain", "dimensionless"} or len(dims) == 1:
            dim = dims.pop() if len(dims) == 1 else "dimensionless"
            unit = "Pa/s" if dim == "stress_rate" else SI_UNIT[dim]
            return np.array([q.si for q in qs], dtype=float), unit
    except InputError:
        pass
    return np.array([json.dumps(r) for r in raw], dtype=object), ""


def _metric_rows(summary: list[dict]) -> list[tuple]:
    """A run's summary rows as ``(sample, *METRICS)`` tuples (None -> NaN)."""
    return [(r["sample"], *(float(r[m]) if r[m] is not None else math.nan for m in METRICS))
            for r in summary]


def _value_columns(plan: SweepPlan) -> tuple[dict, list[tuple]]:
    """The varied keys' columns (:func:`_value_column`) and, per run, its values as a
    tuple (the summary table's value fields)."""
    columns = {k: _value_column(plan, k) for k in plan.spec.keys}
    per_run = list(zip(*(col.tolist() for col, _ in columns.values()))) if columns else \
        [()] * plan.spec.n_runs
    return columns, per_run


def _write_summary(f, plan: SweepPlan, entries: dict, values=None) -> None:
    """The summary table; ``values``: :func:`_value_columns` if computed already (the
    packed layout's draft computes them while the workers run)."""
    import h5py

    spec = plan.spec
    text = h5py.string_dtype()
    columns, per_run = values if values is not None else _value_columns(plan)
    fields = [("run_id", text), ("run_index", np.int64), ("sample", text), ("status", text),
              ("reason", text)]
    fields += [(k, float if col.dtype != object else text) for k, (col, _) in columns.items()]
    fields += [(m, float) for m in METRICS]
    rows = []
    for i in range(spec.n_runs):
        run_id = plan.run_id(i)
        e = entries[run_id]
        status, reason, vals = e["status"], e["reason"], per_run[i]
        for sample, *metrics in e.get("rows") or _metric_rows(e["summary"]):
            rows.append((run_id, i, sample, status, reason, *vals, *metrics))
    table = np.array(rows, dtype=np.dtype(fields))
    ds = f.create_dataset("summary", data=table)
    units = {"run_id": "", "run_index": "", "sample": "", "status": "", "reason": ""}
    units.update({k: u for k, (_, u) in columns.items()})
    units.update({m: u for m, (u, _) in METRICS.items()})
    ds.attrs["units"] = json.dumps(units)
    ds.attrs["descriptions"] = json.dumps({m: d for m, (_, d) in METRICS.items()})
    ds.attrs["keys"] = json.dumps(spec.keys)


def _write_root_attrs(f, plan: SweepPlan, counts: dict, wall_time: float, command: str):
    spec = plan.spec
    a = f.attrs
    a["format"] = SWEEP_FORMAT
    a["format_version"] = SWEEP_FORMAT_VERSION
    a["gsh_lab_version"] = __version__
    a["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    a["sweep_name"] = spec.name
    a["sweep_file"] = spec.source
    a["sweep_text"] = spec.text
    a["seed"] = spec.seed
    a["design"] = spec.design
    a["keys"] = json.dumps(spec.keys)
    a["n_runs"] = spec.n_runs
    a["layout"] = plan.layout
    a["protocol_file"] = spec.protocol_path.name
    a["protocol_text"] = spec.protocol_text
    a["command"] = command
    a["status"] = "ok" if counts.get(OK, 0) == spec.n_runs else "breakdown"
    for s in (OK, BREAKDOWN, INVALID, ERROR):
        a[f"n_{s}"] = counts.get(s, 0)
    a["wall_time"] = wall_time


def run_sweep(spec: SweepSpec, output: str | Path, *, workers: int | None = None,
              client=None, resume: bool = False, overwrite: bool = False,
              progress: bool = False, command: str | None = None, layout: str = "auto",
              chunk_size: int | None = None, stop_after: int | None = None) -> SweepReport:
    """Run every run of ``spec`` into the HDF5 file ``output`` (see the module docstring).

    ``workers``: local processes (default: every core); ``client``: a
    ``distributed.Client`` to run on instead. ``layout``: ``per-run``, ``packed`` or
    ``auto`` (packed from :data:`PACKED_FROM` runs on; docs/sweep.md). ``chunk_size``:
    runs per worker task (default: see :func:`chunks`). ``stop_after`` (tests): raise
    :class:`SweepInterrupted` once this invocation has that many runs in, as a kill
    would. Raises :class:`~gsh_lab.errors.InputError` if ``output`` exists without
    ``overwrite``, or the journal does not fit.
    """
    import h5py

    start = time.perf_counter()
    output = Path(output)
    command = command if command is not None else " ".join(["gsh-lab", *sys.argv[1:]])
    if output.exists() and not overwrite:
        raise InputError("output exists; pass --overwrite to replace it", str(output))
    if not output.parent.exists():
        raise InputError(f"folder {output.parent} does not exist", str(output))
    if chunk_size is not None and chunk_size < 1:
        raise InputError(f"the chunk size must be at least 1, got {chunk_size}", "--chunk")
    plan = make_plan(spec, command, layout)
    # packed: the chunks' columns, journalled or new, put together as they come in
    columns = PackedColumns(spec.n_runs)
    done = open_journal(plan, output, resume, overwrite, columns)
    jdir = journal_dir(output)
    ids = [plan.run_id(i) for i in range(spec.n_runs)]
    pending = [i for i, rid in enumerate(ids) if rid not in done]
    report = SweepReport(output, spec.n_runs, resumed=len(done), layout=plan.layout)
    bar = Progress(spec.n_runs, len(done)) if progress else None

    # start the workers before any HDF5 file is open (forked workers must not inherit one)
    if client is not None:
        stream = dask_outcomes(plan, chunks(pending, dask_workers(client), chunk_size), client)
    else:
        n_workers = workers or os.cpu_count() or 1
        stream = local_outcomes(plan, chunks(pending, n_workers, chunk_size), n_workers, jdir)
    entries: dict[str, dict] = {}  # run_id -> status, reason, summary rows
    tmp = jdir / ".partial.h5"
    f = None
    try:
        if plan.layout == PER_RUN:
            # inside the journal: a kill -9 leaves no stray file next to the output, and
            # a resume starts it afresh (same folder as the output: the rename is atomic)
            f = h5py.File(tmp, "w")
            runs = f.create_group("runs")
            for rid in ids:
                if rid in done:
                    entries[rid] = _copy_run(runs, done[rid], rid)
        else:
            for rid, outcome in done.items():
                entries[rid] = _entry(outcome)
        del done
        if bar:
            bar.failed = sum(e["status"] != OK for e in entries.values())
        draft_at = max(1, math.ceil(DRAFT_AT * spec.n_runs))
        packed = values = None
        for chunk in stream:
            t0 = time.perf_counter()
            if isinstance(chunk, Journalled):
                report.timing["worker_cpu"] = report.timing.get("worker_cpu", 0.0) + chunk.cpu
            outcomes, chunk_columns = _journal_chunk(jdir, plan, chunk)
            if chunk_columns is not None:
                columns.add(chunk_columns)
            for outcome in outcomes:
                if plan.layout == PER_RUN:
                    _copy_run(runs, outcome.image, outcome.run_id)
                entries[outcome.run_id] = _entry(outcome)
                report.ran += 1
                for k, v in outcome.timing.items():
                    report.timing[k] = report.timing.get(k, 0.0) + v
                if bar:
                    bar.update(outcome.status)
            if plan.layout == PACKED and packed is None and draft_at <= len(entries) < spec.n_runs:
                f = h5py.File(tmp, "w")  # the workers are started: none inherits it
                packed = f.create_group("packed")
                columns.sync(packed)
                values = _value_columns(plan)
            report.timing["parent"] = report.timing.get("parent", 0.0) + (
                time.perf_counter() - t0)
            if stop_after is not None and report.ran >= stop_after:
                raise SweepInterrupted(f"stopped after {report.ran} runs (stop_after)")
        missing = [rid for rid in ids if rid not in entries]
        if missing:  # an executor ended early (should not happen): keep the journal
            raise SweepInterrupted(f"{len(missing)} runs did not come back")
        t0 = time.perf_counter()
        if plan.layout == PACKED:
            if packed is None or not columns.sync(packed):  # no draft, or not in place
                if f is not None:
                    f.close()
                f = h5py.File(tmp, "w")
                columns.detach()
                columns.sync(f.create_group("packed"))
            columns.release()  # the journal's mappings go (Windows: before its removal)
            chunk_columns = packed = None
        for e in entries.values():
            report.counts[e["status"]] = report.counts.get(e["status"], 0) + 1
        _write_summary(f, plan, entries, values)
        report.wall_time = time.perf_counter() - start
        _write_root_attrs(f, plan, report.counts, report.wall_time, command)
        f.close()
        f = None
        os.replace(tmp, output)
        report.timing["write"] = time.perf_counter() - t0
    except BaseException:
        if f is not None:
            f.close()
        tmp.unlink(missing_ok=True)
        if bar:
            bar.show(final=True)
        raise
    finally:
        stream.close()
    if bar:
        bar.show(final=True)
    shutil.rmtree(jdir, ignore_errors=True)
    report.wall_time = time.perf_counter() - start
    return report


def _entry(outcome: RunOutcome) -> dict:
    return {"status": outcome.status, "reason": outcome.reason, "summary": outcome.rows,
            "rows": _metric_rows(outcome.rows)}


def read_run(source, run_id: str | int) -> Node:
    """One run of a sweep file, of either layout, as a :class:`~gsh_lab.sweep.tree.Node`.

    ``source``: a path or an open ``h5py.File``; ``run_id``: the run id (``'0042'``) or
    the run index (42). The node holds the run's attributes, datasets and groups as the
    per-run layout stores them under ``/runs/<run_id>`` (the layout of a ``gsh-lab run``
    file's root plus the sweep attributes); ``node.result()`` gives what
    :func:`gsh_lab.result.hdf5.read_result` gives for a result file. Raises ``KeyError``
    for an unknown run, ``ValueError`` for a file that is not a sweep file.
    """
    import h5py

    if not isinstance(source, (h5py.File, h5py.Group)):
        with h5py.File(source, "r") as f:
            return read_run(f, run_id)
    f = source
    if f.attrs.get("format") != SWEEP_FORMAT:
        raise ValueError(f"{f.filename}: not a gsh-lab sweep file")
    version = int(f.attrs.get("format_version", 1))
    if version > SWEEP_FORMAT_VERSION:
        raise ValueError(f"{f.filename}: sweep file format version {version}; this gsh-lab "
                         f"({__version__}) reads versions up to {SWEEP_FORMAT_VERSION}")
    layout = f.attrs.get("layout", PER_RUN)
    if layout == PER_RUN:
        if isinstance(run_id, int):
            run_id = run_id_for(run_id, int(f.attrs["n_runs"]))
        if not str(run_id).isdigit() or run_id not in f["runs"]:  # ('.' is the group)
            raise KeyError(f"no run {run_id!r} in {f.filename}")
        return read_tree(f["runs"][run_id])
    packed = f["packed"]
    if isinstance(run_id, int):
        row = run_id
        if not 0 <= row < len(packed["_present"]):
            raise KeyError(f"no run {run_id!r} in {f.filename}")
    else:
        found = np.flatnonzero(packed["_attrs/run_id"].asstr()[()] == str(run_id))
        if len(found) != 1:
            raise KeyError(f"no run {run_id!r} in {f.filename}")
        row = int(found[0])
    return read_packed(packed, row)


def read_run_result(path: str | Path, run: str) -> tuple[dict, dict]:
    """One run of the sweep file ``path`` as ``(runs, info)``: what
    :func:`gsh_lab.result.hdf5.read_result` and :func:`gsh_lab.result.export.provenance`
    give for a result file (``gsh-lab plot`` and ``gsh-lab export`` of a sweep run).

    ``run``: the run id (``'0042'``) or, if no run has that id, its index (``'42'``).
    Raises ``KeyError`` for an unknown run (the message names the ids there are) and
    ``ValueError`` for a run without a result (``invalid`` or ``error``: the message gives
    its status and reason) or a file that is not a sweep file.
    """
    import h5py

    from gsh_lab.result.export import provenance_of

    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != SWEEP_FORMAT:
            raise ValueError(f"{path}: not a gsh-lab sweep file")
        n = int(f.attrs["n_runs"])
        try:
            node = read_run(f, str(run))
        except KeyError:
            if not (str(run).isdigit() and int(run) < n):
                first, last = run_id_for(0, n), run_id_for(n - 1, n)
                raise KeyError(f"no run {run!r} in the sweep: its runs are {first} to {last} "
                               f"(or their index, 0 to {n - 1})") from None
            node = read_run(f, int(run))
    run_id = str(node.attrs["run_id"])
    runs = node.result()
    if not runs:
        raise ValueError(f"run {run_id} has no result ({node.attrs.get('sweep_status', '?')}: "
                         f"{node.attrs.get('sweep_reason', '')})")
    return runs, provenance_of(node, run_id)


def read_summary(path: str | Path) -> dict[str, np.ndarray]:
    """The summary table of a sweep file as ``{column: array}`` (text columns as str)."""
    import h5py

    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != SWEEP_FORMAT:
            raise ValueError(f"{path}: not a gsh-lab sweep file")
        table = f["summary"][()]
    out = {}
    for name in table.dtype.names:
        col = table[name]
        if col.dtype == object:
            col = np.array([c.decode() if isinstance(c, bytes) else c for c in col], dtype=object)
        out[name] = col
    return out
