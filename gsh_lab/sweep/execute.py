"""Run a sweep: workers, the journal, and the one HDF5 file that holds every run.

* Workers (local processes that die with the parent, :func:`die_with`, or Dask) build,
  solve and record chunks of runs (:mod:`gsh_lab.sweep.run`) and journal each as one
  entry ``OUT.journal/<first_run_id>+<n>.chunk`` (:func:`entry_parts`: no pickle; the
  sweep's token is checked before anything else is read). The parent maps each entry and
  files its columns (:class:`~gsh_lab.sweep.tree.Columns`). The journal folder is locked:
  a second sweep or resume of the same output is refused, naming the holder's pid.
* Then the file is built in memory (HDF5 core driver: a full disk cannot crash the
  writer), written under a temporary name, renamed, and the journal removed (a journal
  left beside a complete ``OUT`` of the same sweep is removed later, with a note).
* ``--resume`` takes the journalled runs of the same sweep (``manifest.json``) and runs
  the missing ones; foreign files are ignored with a warning, entries cut short run
  again. Runs are deterministic: the file equals an uninterrupted sweep's, run for run.
"""

from __future__ import annotations

import ctypes
import datetime as _dt
import hashlib
import json
import math
import mmap
import os
import shutil
import signal
import struct
import sys
import threading
import time
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gsh_lab import __version__, interrupt
from gsh_lab.errors import InputError, one_line
from gsh_lab.fileio import Locked, atomic_write, check_writable, hdf5_image, lock_folder
from gsh_lab.result.sweepfile import SWEEP_FORMAT, SWEEP_FORMAT_VERSION, numeric_dtype
from gsh_lab.sweep import run as one
from gsh_lab.sweep.run import OK, SweepPlan
from gsh_lab.sweep.spec import SweepSpec, parse_value_quantity
from gsh_lab.sweep.tree import Columns, Recorder, columns, dumps, loads
from gsh_lab.units import SI_UNIT

#: tasks: at most this many runs (a task costs milliseconds besides its runs: per column)
MAX_CHUNK = 100
#: ... at least this many (the last tasks of a large sweep) ...
MIN_CHUNK = 4
#: ... and about the runs left per worker over this
GUIDED_SHARE = 2
#: the journal's format (manifest, entry headers); an entry starts with it as a line, then
#: the sweep's token and a newline
JOURNAL_FORMAT = "gsh-lab sweep journal 5"
ENTRY_MAGIC = f"{JOURNAL_FORMAT}\n".encode()
STATUSES = (one.OK, one.BREAKDOWN, one.INVALID, one.ERROR)


class SweepInterrupted(Exception):
    """The sweep stopped before every run was in; the journal keeps the finished ones."""


class ForeignEntry(ValueError):
    """A file that is not a journal entry of this sweep (ignored, with a warning)."""


@dataclass
class SweepReport:
    path: Path
    n_runs: int
    counts: dict = field(default_factory=dict)  # status -> number of runs
    ran: int = 0  # runs executed by this invocation
    resumed: int = 0  # runs taken from the journal
    wall_time: float = 0.0
    #: summed timings [s] of the runs ran (build, solve, record, pack), "worker_cpu",
    #: "parent" (its time on the answers) and "write" (the file at the end)
    timing: Counter = field(default_factory=Counter)
    note: str = ""  # e.g. a leftover journal removed
    written: bool = False  # the file was written (not: found complete already)

    @property
    def ok(self) -> bool:
        return self.counts.get(OK, 0) == self.n_runs


def make_plan(spec: SweepSpec, command: str = "") -> SweepPlan:
    values = spec.design_values()
    digest = hashlib.sha256(json.dumps([spec.text, spec.protocol_text, spec.seed, values],
                                       sort_keys=True, default=str).encode()).hexdigest()
    return SweepPlan(spec, values, command, digest[:16])


def chunks(indices: list[int], workers: int, size: int | None = None) -> list[list[int]]:
    """``indices`` cut into tasks of ``size`` runs, or guided (:data:`MAX_CHUNK`: two tasks a
    worker at least; they shrink towards the end, so that the workers finish together)."""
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


# --- workers ---------------------------------------------------------------------------------

def execute_chunk(plan: SweepPlan, indices: list[int], journal: str | None = None):
    """One task: the runs ``indices`` as a journal entry, written into ``journal`` (local
    workers: returns ``(name, runs, CPU seconds)``) or returned as bytes (Dask)."""
    cpu, recorder = time.process_time(), Recorder()
    parts = chunk_entry(plan, one.record_task(plan, indices, recorder), recorder)
    if journal is None:
        return b"".join(parts)
    name = f"{plan.run_id(indices[0])}+{len(indices)}.chunk"
    atomic_write(os.path.join(journal, name), parts)
    return name, len(indices), time.process_time() - cpu


def chunk_entry(plan: SweepPlan, outcomes: list, recorder: Recorder) -> list:
    """The runs' journal entry (:func:`entry_parts`): their columns and outcomes (with the
    columns' cost spread over them)."""
    t0 = time.perf_counter()
    header, arrays = columns(recorder)
    pack = (time.perf_counter() - t0) / len(outcomes)
    header["outcomes"] = [[o.index, o.status, o.reason, o.rows, {**o.timing, "pack": pack}]
                          for o in outcomes]
    return entry_parts(plan.token, header, arrays)


def error_entry(plan: SweepPlan, indices: list[int], reason: str) -> bytes:
    """The journal entry of runs whose Dask worker was lost (status ``error``)."""
    rec = Recorder()
    lost = [one.finish_run(plan, i, one.ERROR, reason, None, [], {}, rec) for i in indices]
    return b"".join(chunk_entry(plan, lost, rec))


def die_with(parent: int) -> None:
    """Exit when the process ``parent`` dies, by any signal: ``prctl(PR_SET_PDEATHSIG)``
    (Linux), and a watchdog thread checking the parent every second (everywhere)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # not Linux
        pass

    def watch():
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)
    threading.Thread(target=watch, name="gsh-lab-watchdog", daemon=True).start()


_WORKER: dict = {}


def init_worker(plan: SweepPlan, journal: str, parent: int, lock_fd: int) -> None:
    """Process-pool initializer: die with the parent, close the inherited journal lock
    (the parent's alone), keep the plan, leave Ctrl-C to the parent."""
    die_with(parent)
    os.close(lock_fd) if lock_fd >= 0 else None
    _WORKER.update(plan=plan, journal=journal)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    interrupt.clear()  # a Ctrl-C the parent recorded before the fork is the parent's


def _in_worker(indices: list[int]):
    return execute_chunk(_WORKER["plan"], indices, _WORKER["journal"])


def local_stream(plan: SweepPlan, tasks: list, workers: int, journal: Path, lock_fd: int):
    """The tasks' answers on ``workers`` local processes (forked after the imports, the
    parameter set; in this process if 1), as they finish; closing it cancels the rest."""
    if workers <= 1 or len(tasks) <= 1:
        yield from (execute_chunk(plan, t, str(journal)) for t in tasks)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    fork = "fork" in mp.get_all_start_methods()
    if fork:  # the imports (about a second) and the parameter set, inherited by the forks
        import gsh_lab.lab  # noqa: F401
        import gsh_lab.result.hdf5  # noqa: F401

        one.build(plan, tasks[0][0])
    pool = ProcessPoolExecutor(min(workers, len(tasks)), mp.get_context("fork" if fork else None),
                               init_worker, (plan, str(journal), os.getpid(), lock_fd))
    futures = [pool.submit(_in_worker, t) for t in tasks]
    try:
        yield from (f.result() for f in as_completed(futures))
    except BrokenProcessPool as exc:
        raise SweepInterrupted(f"a worker process died ({exc})") from None
    finally:
        pool.shutdown(wait=all(f.done() for f in futures), cancel_futures=True)


def dask_stream(plan: SweepPlan, tasks: list, client):
    """The tasks' answers from a Dask ``client``: each an entry's bytes (a lost worker: an
    entry of ``error`` runs). Closing the generator cancels the rest."""
    from distributed import as_completed

    shared = client.scatter(plan, broadcast=True, hash=False)
    futures = {client.submit(execute_chunk, shared, t, pure=False, key=f"gsh-lab-sweep-"
                             f"{plan.token}-{plan.run_id(t[0])}+{len(t)}"): t for t in tasks}
    try:
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as exc:  # the task never raises; a lost worker does
                yield error_entry(plan, futures[fut], one_line(f"{type(exc).__name__}: {exc}"))
    finally:
        client.cancel(list(futures))


# --- the journal -------------------------------------------------------------------------------

def entry_parts(token: str, header: dict, arrays: list) -> list:
    """An entry as buffers: :data:`ENTRY_MAGIC`, token, newline, the header's length (uint64),
    the header (JSON; ``buffers``: offset, length, dtype, shape), the arrays (64-aligned)."""
    specs, body, offset = [], [], 0
    for a in map(np.ascontiguousarray, arrays):
        pad = -offset % 64
        body += [bytes(pad), memoryview(a).cast("B")]
        specs.append([offset + pad, a.nbytes, a.dtype.str, list(a.shape)])
        offset += pad + a.nbytes
    head = dumps({**header, "format": JOURNAL_FORMAT, "buffers": specs})
    prefix = ENTRY_MAGIC + token.encode() + b"\n" + struct.pack("<Q", len(head))
    return [prefix, head, bytes(-(len(prefix) + len(head)) % 64), *body]


def read_entry(data, token: str) -> tuple[dict, list]:
    """``(header, arrays)`` of an entry (arrays are views of it); ForeignEntry for another
    sweep's or program's file (the token checked first), ValueError for one cut short."""
    view, m = memoryview(data), len(ENTRY_MAGIC)
    if bytes(view[:m]) != ENTRY_MAGIC:
        raise ForeignEntry("not a gsh-lab sweep journal entry")
    if bytes(view[m:m + len(token) + 1]) != token.encode() + b"\n":
        raise ForeignEntry("a journal entry of another sweep")
    start = m + len(token) + 9
    end = start + (struct.unpack_from("<Q", view, start - 8)[0] if len(view) >= start else 0)
    if end > len(view) or end == start:
        raise ValueError("truncated journal entry")
    header = loads(view[start:end])
    base = end + (-end % 64)
    arrays, last = [], base
    for offset, nbytes, dtype, shape in header["buffers"]:
        dtype = numeric_dtype(dtype)
        if math.prod(shape) * dtype.itemsize != nbytes or base + offset + nbytes > len(view):
            raise ValueError("truncated journal entry")
        arrays.append(np.frombuffer(view, dtype, math.prod(shape), base + offset).reshape(shape))
        last = max(last, base + offset + nbytes)
    if last != len(view) or header.get("format") != JOURNAL_FORMAT or \
            [o[0] for o in header["outcomes"]] != header["rows"]:
        raise ValueError("truncated journal entry")
    return header, arrays


def _outcomes(header: dict) -> dict:
    return {int(i): {"status": str(s), "reason": str(r), "rows": rows, "timing": t}
            for i, s, r, rows, t in header["outcomes"]}


class Journal:
    """``OUT.journal/``: ``manifest.json`` (which sweep), ``owner`` (the pid holding the
    lock) and the chunks' entries."""

    def __init__(self, plan: SweepPlan, output: Path, warn):
        self.plan, self.dir, self.warn, self.fd = plan, journal_dir(output), warn, -1
        self.where = str(output)
        s = plan.spec
        self.manifest = {"format": JOURNAL_FORMAT, "token": plan.token, "seed": s.seed,
                         "sweep_file": s.source, "n_runs": s.n_runs, "sweep_text": s.text,
                         "protocol_text": s.protocol_text}

    def lock(self) -> None:
        """Take the folder's lock, or raise InputError naming the sweep that holds it."""
        try:
            self.fd = lock_folder(self.dir)
        except Locked as exc:
            raise InputError(f"{self.dir.name} is in use by another gsh-lab sweep (pid "
                             f"{exc.pid}): wait for it, or stop it first", self.where) from None

    def has_runs(self) -> bool:
        return (self.dir / "manifest.json").exists()

    def clear(self) -> None:
        """Remove every entry (the locked folder stays)."""
        for p in self.dir.iterdir():
            if p.name != "owner":
                shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()

    def open(self, resume: bool, overwrite: bool, columns: Columns) -> dict:
        """Check or start the journal; its runs ``{index: outcome}`` (columns filed)."""
        if self.has_runs() and not resume:
            if not overwrite:
                raise InputError(f"{self.dir.name} holds an interrupted sweep: pass --resume "
                                 "to continue it, or --overwrite to start afresh", self.where)
            self.clear()
        if not self.has_runs():
            atomic_write(self.dir / "manifest.json", json.dumps(self.manifest))
            return {}
        try:
            same = json.loads((self.dir / "manifest.json").read_text()) == self.manifest
        except (OSError, ValueError):
            same = False
        if not same:
            raise InputError(f"{self.dir.name} belongs to a different sweep (sweep file, base "
                             "protocol or seed changed, or an older gsh-lab): pass "
                             "--overwrite to start afresh", self.where)
        done: dict = {}
        for p in sorted(self.dir.iterdir()):
            if p.name in ("manifest.json", "owner"):
                continue
            try:
                if p.name.startswith("."):  # a temporary file of an interrupted write
                    raise ValueError(p.name)
                got = self.read(p)
                if columns.add(*got):
                    done.update(_outcomes(got[0]))
                    continue
            except ForeignEntry as exc:
                self.warn(f"{p}: {exc}; ignored")
                continue
            except Exception:  # noqa: BLE001 -- cut short (an OS crash): run again
                pass
            p.unlink(missing_ok=True)  # (or its runs journalled twice: the first kept)
        return done

    def read(self, path: Path) -> tuple[dict, list]:
        """An entry's header and arrays, mapped (the arrays are views of its pages)."""
        if not path.name.endswith(".chunk") or not path.is_file() or path.is_symlink():
            raise ForeignEntry("not a journal entry of gsh-lab")
        with open(path, "rb") as fh:
            empty = os.fstat(fh.fileno()).st_size == 0
            return read_entry(b"" if empty else mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ),
                              self.plan.token)

    def add(self, answer, columns: Columns) -> tuple[dict, float]:
        """A worker's answer journalled and filed: ``(header, worker CPU seconds)``."""
        if isinstance(answer, tuple):  # a local worker wrote the entry: (name, runs, cpu)
            header, arrays = self.read(self.dir / answer[0])
        else:  # Dask: the entry's bytes
            header, arrays = read_entry(answer, self.plan.token)
            rows = header["rows"]
            atomic_write(self.dir / f"{self.plan.run_id(rows[0])}+{len(rows)}.chunk", answer)
        if not columns.add(header, arrays):
            raise SweepInterrupted("a worker answered for runs that are in already")
        return header, answer[2] if isinstance(answer, tuple) else 0.0

    def remove(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)

    def close(self) -> None:
        """Release the lock; a folder without runs (just locked) goes."""
        if self.fd >= 0:
            self.remove() if not self.has_runs() else None
            os.close(self.fd)
            self.fd = -1


# --- the sweep file ----------------------------------------------------------------------------

def _value_column(plan: SweepPlan, key: str) -> tuple[np.ndarray, str]:
    """A varied key's column: SI floats (and unit) if the values share a dimension, else JSON."""
    raw = [v[key] for v in plan.values]
    try:
        qs = [parse_value_quantity(r, key) for r in raw]
        dims = {q.dimension for q in qs}
        if dims <= {"strain", "dimensionless"} or len(dims) == 1:
            dim = dims.pop() if len(dims) == 1 else "dimensionless"
            return np.array([q.si for q in qs]), "Pa/s" if dim == "stress_rate" else SI_UNIT[dim]
    except InputError:
        pass
    return np.array([json.dumps(r) for r in raw], dtype=object), ""


def _write_summary(f, plan: SweepPlan, entries: dict) -> None:
    """The summary table: one row per run and sample, in run order."""
    from h5py import string_dtype

    text, metrics = string_dtype(), one.METRICS
    columns = {k: _value_column(plan, k) for k in plan.spec.keys}
    fields = [("run_id", text), ("run_index", np.int64), ("sample", text), ("status", text),
              ("reason", text), *((k, float if c.dtype != object else text)
                                  for k, (c, _) in columns.items()), *((m, float) for m in metrics)]
    rows = [(plan.run_id(i), i, r["sample"], e["status"], e["reason"],
             *(c[i] for c, _ in columns.values()),
             *(math.nan if r.get(m) is None else float(r[m]) for m in metrics))
            for i, e in sorted(entries.items()) for r in e["rows"]]
    ds = f.create_dataset("summary", data=np.array(rows, dtype=np.dtype(fields)))
    ds.attrs["units"] = json.dumps({**dict.fromkeys(
        ("run_id", "run_index", "sample", "status", "reason"), ""),
        **{k: u for k, (_, u) in columns.items()}, **{m: u for m, (u, _) in metrics.items()}})
    ds.attrs["descriptions"] = json.dumps({m: d for m, (_, d) in metrics.items()})
    ds.attrs["keys"] = json.dumps(plan.spec.keys)


def file_image(plan: SweepPlan, columns: Columns, entries: dict, counts: dict,
               wall_time: float, command: str) -> bytes:
    """The sweep file's bytes, built in memory (:func:`gsh_lab.fileio.hdf5_image`)."""
    spec = plan.spec

    def fill(f):
        columns.write(f.create_group("packed"))
        _write_summary(f, plan, entries)
        f.attrs.update({
            "format": SWEEP_FORMAT, "format_version": SWEEP_FORMAT_VERSION,
            "gsh_lab_version": __version__,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "sweep_name": spec.name, "sweep_file": spec.source, "sweep_text": spec.text,
            "sweep_token": plan.token, "seed": spec.seed, "design": spec.design,
            "keys": json.dumps(spec.keys), "n_runs": spec.n_runs, "layout": "packed",
            "protocol_file": spec.protocol_path.name, "protocol_text": spec.protocol_text,
            "command": command, "status": "ok" if counts.get(OK) == spec.n_runs else "breakdown",
            **{f"n_{s}": counts.get(s, 0) for s in STATUSES}, "wall_time": wall_time})
    return hdf5_image(fill, 1 << 22)


def run_sweep(spec: SweepSpec, output: str | Path, *, workers: int | None = None, client=None,
              resume: bool = False, overwrite: bool = False, progress=None,
              command: str | None = None, chunk_size: int | None = None,
              stop_after: int | None = None, warn=None) -> SweepReport:
    """Run every run of ``spec`` into the HDF5 file ``output`` (the module docstring):
    ``workers`` local processes (default every core) or a Dask ``client``; ``chunk_size``
    runs a task (:func:`chunks`); ``stop_after`` (tests) runs, then SweepInterrupted;
    ``progress(done, total, not_ok)``; ``warn(message)`` for foreign journal files. Raises
    InputError (an output without ``overwrite``, a journal in use or of another sweep) and
    WriteError (a file cannot be written)."""
    start, output = time.perf_counter(), Path(output)
    command = command if command is not None else " ".join(["gsh-lab", *sys.argv[1:]])
    if chunk_size is not None and chunk_size < 1:
        raise InputError(f"the chunk size must be at least 1, got {chunk_size}", "--chunk")
    check_writable(output)
    plan = make_plan(spec, command)
    report = SweepReport(output, spec.n_runs)
    journal = Journal(plan, output, warn or (lambda m: warnings.warn(m, stacklevel=2)))
    journal.lock()
    try:
        counts = _finished(output, plan.token) if journal.has_runs() else None
        if counts is not None:  # killed between the file's rename and the journal's removal
            journal.clear()
            report.note = f"removed the journal {journal.dir.name} left by the finished sweep"
            if resume:
                report.counts = {s: n for s, n in counts.items() if n}
                report.resumed = spec.n_runs
                return report
        if output.exists() and not overwrite:
            raise InputError("output exists; pass --overwrite to replace it" + (
                f" ({report.note})" if report.note else ""), str(output))
        columns = Columns(spec.n_runs)
        entries = journal.open(resume, overwrite, columns)
        report.resumed = len(entries)
        pending = [i for i in range(spec.n_runs) if i not in entries]
        failed = sum(e["status"] != OK for e in entries.values())
        if progress:
            progress(len(entries), spec.n_runs, failed)
        n = workers or os.cpu_count() or 1
        stream = dask_stream(plan, chunks(pending, sum(client.nthreads().values()) or 1,
                                          chunk_size), client) if client is not None else \
            local_stream(plan, chunks(pending, n, chunk_size), n, journal.dir, journal.fd)
        try:
            for answer in stream:
                interrupt.check()  # a Ctrl-C the interpreter dropped (gsh_lab.interrupt)
                t0 = time.perf_counter()
                header, cpu = journal.add(answer, columns)
                report.timing.update(worker_cpu=cpu)
                for index, e in _outcomes(header).items():
                    entries[index], report.ran = e, report.ran + 1
                    report.timing.update(e["timing"])
                    failed += e["status"] != OK
                    if progress:
                        progress(len(entries), spec.n_runs, failed)
                report.timing["parent"] += time.perf_counter() - t0
                if stop_after is not None and report.ran >= stop_after:
                    raise SweepInterrupted(f"stopped after {report.ran} runs (stop_after)")
        finally:
            stream.close()
        if len(entries) < spec.n_runs:  # an executor ended early (should not happen)
            raise SweepInterrupted(f"{spec.n_runs - len(entries)} runs did not come back")
        t0 = time.perf_counter()
        report.counts = dict(Counter(e["status"] for e in entries.values()))
        image = file_image(plan, columns, entries, report.counts, time.perf_counter() - start,
                           command)
        del columns  # the journal's mappings go (Windows: before its removal)
        atomic_write(output, image)
        report.timing["write"], report.written = time.perf_counter() - t0, True
        journal.remove()
    finally:
        journal.close()
    report.wall_time = time.perf_counter() - start
    return report


def _finished(output: Path, token: str) -> dict | None:
    """The run counts of ``output`` if it is a complete sweep file of the sweep ``token``."""
    import h5py

    try:
        with h5py.File(output, "r") as f:
            if f.attrs.get("sweep_token") == token:
                return {s: int(f.attrs[f"n_{s}"]) for s in STATUSES}
    except (OSError, ValueError, KeyError):
        pass
    return None


