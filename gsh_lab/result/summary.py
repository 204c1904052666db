"""Reading sweep files in Python and on the command line: :class:`Sweep`, :class:`Summary`.

A sweep file's ``/summary`` table (one row per run and sample: the run's id, status and
reason, one column per varied key, the metrics; ``docs/sweep.md``) is read through
:func:`gsh_lab.sweep.read_summary` and the dataset's ``units`` attribute, so both
layouts read alike::

    sw = open_sweep("lhs.h5")
    sw.counts                          # {'ok': 943, 'breakdown': 57}
    s = sw.summary                     # a Summary
    s["peak_q"], s["peak_q"].units     # a UnitArray: 'Pa'
    s.keys                             # the varied keys
    s.failures()                       # runs not ok, grouped by status and reason
    s.to_dataframe()                   # pandas (gsh-lab[pandas])
    sw.run(42)                         # one run as a gsh_lab.result.reader.Result

``gsh-lab summary`` (:mod:`gsh_lab.cli.summary`) prints, exports and plots it with the
functions here.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.result.reader import Result, UnitArray, open_result, require

#: the identifying columns of the table (the rest: varied keys, then metrics)
ID_COLUMNS = ("run_id", "run_index", "sample", "status", "reason")


@dataclass
class FailureGroup:
    """Runs that did not end ``ok`` for the same reason (numbers in it aside)."""

    status: str
    reason: str  # the reason, or its pattern with '<n>' where the runs' numbers differ
    runs: list[str] = field(default_factory=list)  # run ids

    @property
    def count(self) -> int:
        return len(self.runs)


_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def _pattern(reason: str) -> str:
    """A reason with every number but equation labels (``[2b-3]``) masked as ``<n>``."""
    parts = re.split(r"(\[[^\]]*\])", reason)
    return "".join(p if p.startswith("[") else _NUMBER.sub("<n>", p) for p in parts)


class Summary:
    """The ``/summary`` table of a sweep file: columns by name, with units.

    ``summary[column]`` is a :class:`~gsh_lab.result.reader.UnitArray` (text columns:
    an object array); ``columns`` in file order; ``keys`` the varied keys; ``metrics``
    the metric columns; ``units`` and ``descriptions`` per column.
    """

    def __init__(self, columns: dict, units: dict, descriptions: dict, keys: list[str],
                 source: str = ""):
        self._columns = columns
        self.units = {c: units.get(c, "") for c in columns}
        self.descriptions = descriptions
        self.keys = [k for k in keys if k in columns]
        self.metrics = [c for c in columns if c not in ID_COLUMNS and c not in self.keys]
        self.source = source

    @classmethod
    def read(cls, path: str | Path) -> Summary:
        import h5py

        from gsh_lab.result.sweepfile import read_summary

        with h5py.File(path, "r") as f:
            columns = read_summary(f)
            attrs = f["summary"].attrs
            units = json.loads(attrs.get("units", "{}"))
            descriptions = json.loads(attrs.get("descriptions", "{}"))
            keys = json.loads(attrs.get("keys", "[]"))
        return cls(columns, units, descriptions, keys, str(path))

    def __repr__(self) -> str:
        return (f"<Summary of {Path(self.source).name}: {len(self)} rows, keys "
                f"{', '.join(self.keys)}; metrics {', '.join(self.metrics)}>")

    @property
    def columns(self) -> list[str]:
        return list(self._columns)

    def __len__(self) -> int:
        first = next(iter(self._columns.values()), ())
        return len(first)

    def __contains__(self, column: str) -> bool:
        return column in self._columns

    def __getitem__(self, column: str):
        try:
            col = self._columns[column]
        except KeyError:
            raise KeyError(f"no column {column!r}; columns: {', '.join(self._columns)}") from None
        if col.dtype == object:
            return col
        return UnitArray(col, column, self.units.get(column, ""),
                         self.descriptions.get(column, ""))

    def rows(self) -> list[dict]:
        """One dict per row (Python values)."""
        names = self.columns
        cols = [self._columns[n].tolist() for n in names]
        return [dict(zip(names, values)) for values in zip(*cols)]

    def failures(self) -> list[FailureGroup]:
        """The runs that are not ``ok``, grouped by status and reason (numbers in the
        reason aside: the group's ``reason`` is then the pattern, ``<n>`` for them);
        largest group first. A run counts once however many samples it has."""
        groups: dict[tuple, FailureGroup] = {}
        reasons: dict[tuple, set] = {}
        seen = set()
        for run_id, status, reason in zip(self._columns["run_id"], self._columns["status"],
                                          self._columns["reason"]):
            if status == "ok" or run_id in seen:
                continue
            seen.add(run_id)
            key = (status, _pattern(reason))
            group = groups.setdefault(key, FailureGroup(status, reason))
            group.runs.append(run_id)
            reasons.setdefault(key, set()).add(reason)
        for key, group in groups.items():
            if len(reasons[key]) > 1:
                group.reason = key[1]
        return sorted(groups.values(), key=lambda g: (-g.count, g.status, g.reason))

    def to_dataframe(self):
        """The table as a pandas DataFrame (``df.attrs['units']``); needs gsh-lab[pandas]."""
        pd = require("pandas", "pandas")
        df = pd.DataFrame({c: self._columns[c] for c in self._columns})
        df.attrs["units"] = dict(self.units)
        df.attrs["source"] = self.source
        return df

    # --- files -------------------------------------------------------------------------
    def csv_text(self) -> str:
        """The table as CSV: a header row ``column [unit]``, one row per table row, SI
        values as the shortest text that reads back to the same double."""
        import csv
        import io

        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow([f"{c} [{u}]" if u else c for c, u in self.units.items()])
        for row in self.rows():
            writer.writerow([repr(float(v)) if isinstance(v, float) else v for v in
                             row.values()])
        return buf.getvalue()

    def json_data(self) -> dict:
        """The table as JSON-ready data: units, descriptions, keys, rows (NaN -> null)."""

        def clean(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v

        return {"source": Path(self.source).name, "units": self.units,
                "descriptions": self.descriptions, "keys": self.keys,
                "failures": [{"status": g.status, "reason": g.reason, "count": g.count,
                              "runs": g.runs} for g in self.failures()],
                "rows": [{k: clean(v) for k, v in row.items()} for row in self.rows()]}


class Sweep:
    """A sweep file: its attributes, its :class:`Summary` and its runs.

    ``sweep.summary``; ``sweep.run(42)`` or ``sweep.run("0042")`` (a
    :class:`~gsh_lab.result.reader.Result`); ``sweep.run_ids``; ``counts``, ``status``.
    """

    def __init__(self, path: Path, attrs: dict):
        self.path = path
        self.attrs = attrs
        self._summary: Summary | None = None

    def __repr__(self) -> str:
        counts = ", ".join(f"{n} {s}" for s, n in self.counts.items() if n)
        return (f"<Sweep {self.name} ({self.path.name}): {self.n_runs} runs ({counts}), "
                f"{self.design} over {', '.join(self.keys)}; {self.layout} layout>")

    @property
    def name(self) -> str:
        return str(self.attrs.get("sweep_name", ""))

    @property
    def n_runs(self) -> int:
        return int(self.attrs.get("n_runs", 0))

    def __len__(self) -> int:
        return self.n_runs

    @property
    def layout(self) -> str:
        return str(self.attrs.get("layout", "per-run"))

    @property
    def design(self) -> str:
        return str(self.attrs.get("design", ""))

    @property
    def keys(self) -> list[str]:
        try:
            return json.loads(self.attrs.get("keys", "[]"))
        except ValueError:
            return []

    @property
    def status(self) -> str:
        return str(self.attrs.get("status", ""))

    @property
    def counts(self) -> dict[str, int]:
        """Runs per status: ``ok``, ``breakdown``, ``invalid``, ``error``."""
        return {s: int(self.attrs.get(f"n_{s}", 0)) for s in ("ok", "breakdown", "invalid",
                                                             "error")}

    @property
    def summary(self) -> Summary:
        if self._summary is None:
            self._summary = Summary.read(self.path)
        return self._summary

    @property
    def run_ids(self) -> list[str]:
        return list(dict.fromkeys(self.summary["run_id"]))

    def run(self, run: str | int) -> Result:
        """One run as a :class:`~gsh_lab.result.reader.Result` (by id or index)."""
        return open_result(self.path, run=run)

    def __iter__(self):
        return (self.run(i) for i in range(self.n_runs))


def open_sweep(path: str | Path) -> Sweep:
    """Open a sweep file (either layout); InputError (one line) for a missing or foreign
    file."""
    from gsh_lab.result.reader import open_hdf5
    from gsh_lab.result.sweepfile import SWEEP_FORMAT

    path = Path(path)
    with open_hdf5(path, "a gsh-lab sweep file") as f:
        attrs = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
        has_summary = "summary" in f
    if attrs.get("format") != SWEEP_FORMAT:
        what = ("a result file (gsh-lab run): read it with open_result (Python) or gsh-lab "
                "plot/export; a summary table is a sweep file's"
                if attrs.get("format") == "gsh-lab result" else
                f"not a gsh-lab sweep file (format {attrs.get('format')!r})")
        raise InputError(what, str(path))
    if not has_summary:
        raise InputError("a sweep file without its /summary table", str(path))
    return Sweep(path, attrs)


# --- display (gsh-lab summary) ---------------------------------------------------------------

def display_scale(column: str, unit: str, values=None) -> tuple[float, str]:
    """Factor and unit a reader wants: stresses in kPa (a column of moduli -- ``values`` of
    1e7 Pa and more, e.g. a swept ``B0`` -- in MPa or GPa), strains in %, times in ms."""
    if unit == "Pa":
        try:
            finite = np.abs(np.asarray(values, dtype=float))
            finite = finite[np.isfinite(finite)]
            peak = float(finite.max()) if finite.size else 0.0
        except (TypeError, ValueError):
            peak = 0.0
        if peak >= 1e8:
            return 1e-9, "GPa"
        if peak >= 1e7:
            return 1e-6, "MPa"
        return 1e-3, "kPa"
    if unit == "Pa/s":
        return 1e-3, "kPa/s"
    if unit == "1/s":
        return 1.0, "/s"
    if column.startswith("eps_") or column.split(".")[-1].startswith("eps_"):
        return 100.0, "%"
    if unit == "s":
        return 1e3, "ms"
    return 1.0, "" if unit in ("1", "") else unit


def short_name(column: str) -> str:
    """A varied key as a column heading: ``samples.dense.stress.isotropic`` -> its last
    two parts (``stress.isotropic``)."""
    parts = column.split(".")
    return ".".join(parts[-2:]) if len(parts) > 2 else column


DEFAULT_METRICS = ("peak_q", "eps_a_at_peak_q", "q_end", "void_ratio_end", "eps_v_end",
                   "critical_state_reached")


def format_table(summary: Summary, columns: list[str] | None = None, limit: int | None = None,
                 status: str | None = None) -> list[str]:
    """The table as text lines: run, sample, status, the varied keys, the metrics
    (default :data:`DEFAULT_METRICS`), in display units (kPa, %, ms); ``limit`` rows at
    most (the first ones), only rows of ``status`` if given."""
    metrics = list(columns) if columns else [m for m in DEFAULT_METRICS if m in summary]
    shown = ["run_id", "sample", "status", *summary.keys, *metrics]
    heads, formats = [], []
    for c in shown:
        f, unit = display_scale(c, summary.units.get(c, ""),
                                summary[c] if summary.units.get(c) == "Pa" else None)
        name = {"run_id": "run", "critical_state_reached": "critical"}.get(c, short_name(c))
        heads.append(f"{name} [{unit}]" if unit else name)
        formats.append(f)
    rows = summary.rows()
    if status is not None:
        rows = [r for r in rows if r["status"] == status]
    total = len(rows)
    if limit is not None:
        rows = rows[:limit]
    cells = []
    for r in rows:
        line = []
        for c, f in zip(shown, formats):
            v = r[c]
            if isinstance(v, float):
                if not math.isfinite(v):
                    line.append("-")
                elif c == "critical_state_reached":
                    line.append("yes" if v else "no")
                else:
                    line.append(f"{v * f:.5g}")
            else:
                line.append(str(v))
        cells.append(line)
    widths = [max([len(h)] + [len(row[i]) for row in cells]) for i, h in enumerate(heads)]
    text = ["  ".join(h.rjust(w) if i > 2 else h.ljust(w) for i, (h, w) in
                      enumerate(zip(heads, widths)))]
    for row in cells:
        text.append("  ".join(v.rjust(w) if i > 2 else v.ljust(w) for i, (v, w) in
                              enumerate(zip(row, widths))))
    if limit is not None and total > limit:
        text.append(f"... {total - limit} more rows (--rows to show more, --csv for all)")
    return text


def failure_lines(failures: list[FailureGroup], n_runs: int, top: int = 8) -> list[str]:
    """``N of M runs not ok:`` and one line per group (count, status, reason)."""
    if not failures:
        return []
    n_bad = sum(g.count for g in failures)
    lines = [f"{n_bad} of {n_runs} runs not ok:"]
    for g in failures[:top]:
        example = f" (e.g. run {g.runs[0]})" if g.count > 1 else f" (run {g.runs[0]})"
        lines.append(f"  {g.count:>5d} {g.status}: {g.reason}{example}")
    if len(failures) > top:
        rest = sum(g.count for g in failures[top:])
        lines.append(f"  {rest:>5d} more, for {len(failures) - top} other reasons")
    return lines
