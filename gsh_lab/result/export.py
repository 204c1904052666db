"""Flatten a result file to CSV for spreadsheets.

Layout of a CSV written by :func:`export_csv`:

* a header comment block, every line starting with ``#``: the exporting and
  the writing gsh-lab version, the protocol (name, file), the parameter set
  (name, source, title and every resolved value with its unit), the model
  level, the solver settings, the command that wrote the result, the sign
  convention, and one line per stage with its status and message;
* one header row: ``sample,stage,<variable> [<unit>],...`` -- every scalar
  variable of the result (the ``(N)`` datasets; the ``(N,3,3)`` tensors are
  left out, their principal components are the ``sigma_xx``/``eps_xx`` ...
  columns), in the order of :data:`gsh_lab.observables.VARIABLES`, with the
  unit from there (``1`` = dimensionless);
* one row per output point; ``stage`` is the stage's group name in the file
  (``00_shear``), so stages stay ordered and repeated stages distinct.
  Values are SI, compression-positive as in the file, written as the
  shortest text that reads back to the same double (Python's ``repr``);
  ``nan`` where a variable is not defined.

``export_csv(result, "out.csv")`` writes every sample and stage into one
file; ``export_csv(result, "folder")`` (a path without the ``.csv`` suffix)
writes one file per sample and stage, ``<sample>__<NN>_<stage>.csv``, each
with the same header block. Stages that produced no output (``skipped``)
get no rows (and no file) but keep their line in the header block. Files are
written to a temporary name and renamed, so nothing is left half-written.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from gsh_lab import __version__
from gsh_lab.observables import VARIABLES


def provenance(result_path: str | Path) -> dict:
    """The file-level attributes a reader wants to know: protocol, parameter set,
    model level, solver, version, command (strings; missing ones are ``''``)."""
    import h5py

    with h5py.File(result_path, "r") as f:
        return provenance_of(f)


def provenance_of(root, run_id: str = "") -> dict:
    """:func:`provenance` of an open result group: the root of a result file, or a run of a
    sweep file (an ``h5py`` group or the :class:`~gsh_lab.result.sweepfile.Node` that
    ``gsh_lab.sweep.read_run`` gives; ``run_id``: its id, kept as ``info['run_id']``)."""
    top = dict(root.attrs)
    par = dict(root["parameters"].attrs) if "parameters" in root else {}
    mod = dict(root["model"].attrs) if "model" in root else {}
    sol = dict(root["solver"].attrs) if "solver" in root else {}
    try:
        units = json.loads(par.get("units", "{}"))
    except ValueError:
        units = {}
    try:
        title = json.loads(par.get("set_meta", "{}")).get("title", "")
    except (ValueError, AttributeError):
        title = ""
    try:
        prov = json.loads(par.get("provenance", "{}"))
    except ValueError:
        prov = {}
    try:
        options = json.loads(mod.get("options", "{}"))
    except ValueError:
        options = {}
    try:
        sweep_values = json.loads(top.get("sweep_values", "{}"))
    except ValueError:
        sweep_values = {}
    skip = {"units", "provenance", "set_name", "set_source", "set_meta", "set_text"}
    values = {k: v for k, v in par.items() if k not in skip}
    return {
        "gsh_lab_version": str(top.get("gsh_lab_version", "")),
        "created": str(top.get("created", "")),
        "protocol_name": str(top.get("protocol_name", "")),
        "protocol_file": str(top.get("protocol_file", "")),
        "command": str(top.get("command", "")),
        "status": str(top.get("status", "")),
        "set_name": str(par.get("set_name", "")),
        "set_source": str(par.get("set_source", "")),
        "set_title": str(title),
        "parameters": {k: (float(v), units.get(k, "")) for k, v in sorted(values.items())
                       if np.ndim(v) == 0},
        "level": str(mod.get("level", "")),
        "level_reason": str(mod.get("level_reason", "")),
        "solver": {k: (v.item() if hasattr(v, "item") else v) for k, v in sol.items()},
        "run_id": str(run_id),
        # parameters set on top of the set (--set, material.overrides): {name: value text}
        "overrides": {k: str(v.get("value", "")) for k, v in sorted(prov.items())
                      if isinstance(v, dict) and v.get("origin") == "override"},
        "model_options": options if isinstance(options, dict) else {},
        "sweep_values": sweep_values if isinstance(sweep_values, dict) else {},
    }


def scalar_columns(runs: dict) -> list[str]:
    """The scalar variables of a result: VARIABLES order first, then any others (sorted)."""
    present: set = set()
    for stages in runs.values():
        for _, _, data in stages:
            present |= {k for k, v in data.items() if np.ndim(v) == 1}
    return [k for k in VARIABLES if k in present] + sorted(present - set(VARIABLES))


def header_lines(info: dict, runs: dict, result_path) -> list[str]:
    """The ``#`` comment block of an exported CSV."""
    params = ", ".join(f"{k}={v!r}" + (f" {u}" if u and u != "1" else "")
                       for k, (v, u) in info["parameters"].items())
    solver = ", ".join(f"{k}={v}" for k, v in sorted(info["solver"].items()))
    lines = [
        f"gsh-lab export {__version__} of {Path(result_path).name}"
        + (f", sweep run {info['run_id']}" if info.get("run_id") else "") + " "
        f"(written by gsh-lab {info['gsh_lab_version']} at {info['created']})",
        f"protocol: {info['protocol_name']} ({info['protocol_file']})",
        f"parameter set: {info['set_name']} ({info['set_source']}) {info['set_title']}".rstrip(),
        f"parameters (SI): {params}",
        f"model level: {info['level']} -- {info['level_reason']}",
        f"solver: {solver}",
        f"command: {info['command']}",
        "signs: compression-positive stresses and strains (eps_v > 0 = contraction); "
        "strains are logarithmic from the initial state; SI units",
        f"run status: {info['status']}",
    ]
    for sample, stages in runs.items():
        for name, attrs, _ in stages:
            lines.append(f"stage {sample}/{name}: {attrs.get('status', '')} -- "
                         f"{attrs.get('message', '')}")
    return ["# " + ln.replace("\n", " ") for ln in lines]


def _rows(sample: str, stage, columns: list[str]):
    name, _, data = stage
    n = len(data.get("time", ()))
    cols = [np.asarray(data[c], dtype=float) if c in data and np.ndim(data[c]) == 1
            else np.full(n, np.nan) for c in columns]
    for i in range(n):
        yield [sample, name] + [repr(float(c[i])) for c in cols]


def _csv_text(header: list[str], columns: list[str], blocks) -> str:
    buf = io.StringIO()
    buf.write("\n".join(header) + "\n")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["sample", "stage"] + [
        f"{c} [{VARIABLES[c][1] if c in VARIABLES else '?'}]" for c in columns])
    for sample, stage in blocks:
        writer.writerows(_rows(sample, stage, columns))
    return buf.getvalue()


def _write_atomic(path: Path, text: str) -> None:
    from gsh_lab.fileio import atomic_write

    atomic_write(path, text, newline="")


def csv_targets(runs: dict, out: str | Path) -> list[Path]:
    """The files :func:`export_csv` would write for ``out`` (one file, or one per stage)."""
    out = Path(out)
    if out.suffix.lower() == ".csv":
        return [out]
    return [out / f"{sample}__{name}.csv" for sample, stages in runs.items()
            for name, _, data in stages if len(data.get("time", ()))]


def export_csv(result_path: str | Path, out: str | Path, runs: dict | None = None,
               info: dict | None = None) -> list[Path]:
    """Write the CSV(s) of a result file; returns the paths written.

    ``out`` ending in ``.csv``: one file, every sample and stage. Otherwise a
    folder (created if missing), one file per sample and stage. Existing
    files are replaced (the CLI refuses that without ``--overwrite``). ``runs`` and
    ``info`` (:func:`gsh_lab.result.hdf5.read_result` and :func:`provenance` of the
    result): given, they are used instead of reading ``result_path`` (e.g. one run of a
    sweep file).
    """
    from gsh_lab.result.hdf5 import read_result

    if runs is None:
        runs = read_result(result_path)
    if info is None:
        info = provenance(result_path)
    header = header_lines(info, runs, result_path)
    columns = scalar_columns(runs)
    out = Path(out)
    blocks = [(sample, st) for sample, stages in runs.items() for st in stages]
    if out.suffix.lower() == ".csv":
        _write_atomic(out, _csv_text(header, columns, blocks))
        return [out]
    out.mkdir(exist_ok=True)
    written = []
    for (sample, st), target in zip([b for b in blocks if len(b[1][2].get("time", ()))],
                                    csv_targets(runs, out)):
        _write_atomic(target, _csv_text(header, columns, [(sample, st)]))
        written.append(target)
    return written
