"""The sweep file (format ``gsh-lab sweep``), read: one run as a tree, the summary table.

A sweep file (written by :mod:`gsh_lab.sweep`; layout in ``docs/sweep.md``) holds every
run of a sweep, column-wise under ``/packed`` (format version 3; version 1 and 2 files
of the per-run layout, ``/runs/<run_id>``, are read too), and the ``/summary`` table.
:func:`read_run` gives one run of either layout as a :class:`Node` -- what a run is
(the layout of a ``gsh-lab run`` file's root plus the sweep attributes);
:func:`read_run_result` as what :func:`gsh_lab.result.hdf5.read_result` gives a result
file; :func:`read_summary` the table. Every reader checks the format and its version.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gsh_lab import __version__
from gsh_lab.errors import one_line

SWEEP_FORMAT = "gsh-lab sweep"
#: 2: the root attribute ``layout`` and the packed layout (version 1 files are per-run);
#: 3: packed tensors of fixed principal axes may be stored as their diagonals
SWEEP_FORMAT_VERSION = 3
PRESENT, ATTRS, ATTRS_PRESENT, DATA_PRESENT, N_POINTS = (
    "_present", "_attrs", "_attrs_present", "_data_present", "n_points")
DIAGONAL = "_packed"  # attribute (value 'diagonal') of a tensor stored as its diagonals
MIXED = "json-tagged"  # encoding of a column whose values have no common type
DATASET_ATTRS = "_dataset_attrs"  # side group of a dataset whose attributes differ by run
KINDS = {str: "s", bool: "b", np.bool_: "b", int: "i", np.int64: "i", float: "f",
          np.float64: "f"}


def run_id_for(index: int, n_runs: int) -> str:
    """Run ``index``'s id in a sweep of ``n_runs`` runs: the index with at least 4 digits,
    as many as the last index has (``0042``)."""
    return f"{index:0{max(4, len(str(n_runs - 1)))}d}"


def value_kind(v):
    """A value's type as HDF5 stores it: 's', 'b', 'i', 'f' (text, bool, int64, float64),
    or ``('a', shape, dtype)`` for an array or a numpy scalar of another dtype."""
    k = KINDS.get(type(v))
    if k is None:
        if not isinstance(v, (np.ndarray, np.generic)) or v.dtype.kind not in "biuf":
            raise TypeError(f"cannot store a {type(v).__name__} in a sweep file")
        k = ("a", v.shape, v.dtype.str)
    return k


def numeric_dtype(dtype) -> np.dtype:
    """A dtype named in a journal entry or a file: numeric only, never objects."""
    dtype = np.dtype(str(dtype))
    if dtype.kind not in "biuf":
        raise ValueError(f"not a numeric dtype: {dtype}")
    return dtype


def tagged(v) -> str:
    """A value as JSON text with its type: a mixed column's cell, and the identity of a
    value (equal texts: the same type and value, NaN equal to NaN, -0.0 not +0.0)."""
    k = value_kind(v)
    if k[0] == "a":
        return json.dumps(["a", v.dtype.str, list(v.shape), np.ravel(v).tolist()])
    return json.dumps([k, v.item() if isinstance(v, np.generic) else v])


def untagged(text: str):
    tag, *rest = json.loads(text)
    if tag == "a":
        return np.array(rest[2], dtype=numeric_dtype(rest[0])).reshape(rest[1])
    return {"s": str, "b": np.bool_, "i": np.int64, "f": np.float64}[tag](rest[0])


def _same_attrs(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(tagged(a[k]) == tagged(b[k]) for k in a)


@dataclass
class Dataset:
    """A recorded dataset: its array and attributes (``h5py.Dataset``-like)."""

    data: np.ndarray
    attrs: dict = field(default_factory=dict)

    def __eq__(self, other) -> bool:  # bit for bit
        a, b = np.asarray(self.data), np.asarray(getattr(other, "data", None))
        return (isinstance(other, Dataset) and a.dtype == b.dtype and a.shape == b.shape
                and a.tobytes() == b.tobytes() and _same_attrs(self.attrs, other.attrs))


@dataclass
class Node:
    """A recorded HDF5 group: ``attrs``, ``datasets`` and sub-``groups``; offers the part of
    the h5py group interface ``write_result_group`` uses."""

    attrs: dict = field(default_factory=dict)
    datasets: dict = field(default_factory=dict)  # name -> Dataset
    groups: dict = field(default_factory=dict)  # name -> Node

    def create_group(self, name: str) -> Node:
        if name in self:
            raise ValueError(f"name already exists: {name!r}")
        node = self.groups[name] = Node()
        return node

    def create_dataset(self, name: str, data) -> Dataset:
        self.create_datasets({name: (np.asarray(data), {})})
        return self.datasets[name]

    def create_datasets(self, items: dict) -> None:
        """Several datasets at once: ``{name: (array, attributes)}`` (the dicts are kept:
        the result writer shares one per dataset name)."""
        for name, (data, attrs) in items.items():
            if name in self:
                raise ValueError(f"name already exists: {name!r}")
            self.datasets[name] = Dataset(data, attrs)

    def __contains__(self, name: str) -> bool:
        return name in self.groups or name in self.datasets

    def __getitem__(self, path: str):
        node = self
        for part in path.strip("/").split("/"):
            node = node.groups[part] if part in node.groups else node.datasets[part]
        return node

    def __eq__(self, other) -> bool:
        return (isinstance(other, Node) and _same_attrs(self.attrs, other.attrs)
                and self.datasets == other.datasets and self.groups == other.groups)

    def result(self) -> dict:
        """``{sample: [(stage_name, attrs, {dataset: array})]}`` as
        :func:`gsh_lab.result.hdf5.read_result` gives (empty for a run without a result)."""
        return {sample: [(name, dict(st.attrs), {k: d.data for k, d in st.datasets.items()})
                         for name, st in sorted(rg.groups.get("stages", Node()).groups.items())]
                for sample, rg in sorted(self.groups.get("runs", Node()).groups.items())}


def read_tree(group) -> Node:
    """An h5py group (a run of a per-run sweep file, a result file's root) as a Node."""
    import h5py

    node = Node(attrs=dict(group.attrs))
    for name, obj in group.items():
        if isinstance(obj, h5py.Group):
            node.groups[name] = read_tree(obj)
        else:
            node.datasets[name] = Dataset(obj[()], dict(obj.attrs))
    return node


def expand_diagonal(block: np.ndarray, points) -> np.ndarray:
    """Diagonals ``(k, width, 3)`` as tensors ``(k, width, 3, 3)``: off-diagonal 0 in a
    row's first ``points[j]`` points, NaN (the padding) after."""
    k, width = block.shape[:2]
    full = np.full((k, width, 3, 3), np.nan, dtype=block.dtype)
    full[np.arange(width)[None, :] < np.asarray(points)[:, None]] = 0.0
    full[:, :, [0, 1, 2], [0, 1, 2]] = block
    return full


def read_packed(group, row: int) -> Node:
    """Run ``row`` of a packed group as a Node (what the per-run layout holds for it)."""
    import h5py

    def attrs_of(g) -> dict:
        out, have = {}, g.get(ATTRS_PRESENT, {})
        for name, ds in g[ATTRS].items() if ATTRS in g else ():
            if name not in have or have[name][row]:
                v = ds[()] if ds.attrs.get("constant") else ds[row]
                if h5py.check_string_dtype(ds.dtype) is not None:
                    v = v.decode() if isinstance(v, bytes) else str(v)
                    v = untagged(v) if ds.attrs.get("encoding") == MIXED else v
                out[name] = v
        return out

    def read(g) -> Node:
        node = Node(attrs=attrs_of(g))
        n_points = int(g[N_POINTS][row]) if N_POINTS in g else 0
        have = g.get(DATA_PRESENT, {})
        for name, obj in g.items():
            if name.startswith("_") or name == N_POINTS:
                continue
            if isinstance(obj, h5py.Group):
                if obj[PRESENT][row]:
                    node.groups[name] = read(obj)
            elif name not in have or have[name][row]:
                side = f"{DATASET_ATTRS}/{name}"
                attrs = attrs_of(g[side]) if side in g else dict(obj.attrs)
                cell = obj[row, :n_points]
                attrs.pop(DIAGONAL, None)
                if obj.attrs.get(DIAGONAL) == "diagonal":
                    cell = expand_diagonal(cell[None], [n_points])[0]
                node.datasets[name] = Dataset(cell, attrs)
        return node

    if not group[PRESENT][row]:
        raise KeyError(f"row {row} is not in the packed group")
    return read(group)


def check_format(f, name) -> None:
    """``f`` must be a sweep file of a format version this gsh-lab reads."""
    if f.attrs.get("format") != SWEEP_FORMAT:
        raise ValueError(f"{name}: not a gsh-lab sweep file")
    version = f.attrs.get("format_version", 1)
    if not isinstance(version, (int, np.integer)) or not 1 <= version <= SWEEP_FORMAT_VERSION:
        shown = version.item() if isinstance(version, np.generic) else version
        raise ValueError(f"{name}: sweep file format version {one_line(repr(shown), 40)}; "
                         f"this gsh-lab ({__version__}) reads versions 1 up to "
                         f"{SWEEP_FORMAT_VERSION}")


def read_run(source, run_id: str | int) -> Node:
    """One run of a sweep file, of either layout, as a :class:`~gsh_lab.result.sweepfile.Node`
    (what the per-run layout holds under ``/runs/<run_id>``: a result file's root plus
    the sweep attributes; ``node.result()`` is what ``read_result`` gives a result file).

    ``source``: a path or an open ``h5py.File``; ``run_id``: the id (``'0042'``) or the
    index (42). ``KeyError`` for an unknown run, ``ValueError`` for a file that is not a
    sweep file this version reads.
    """
    import h5py

    if not isinstance(source, (h5py.File, h5py.Group)):
        with h5py.File(source, "r") as f:
            return read_run(f, run_id)
    f = source
    check_format(f, f.filename)
    missing = KeyError(f"no run {one_line(repr(run_id), 40)} in {f.filename}")
    if f.attrs.get("layout", "per-run") == "per-run":
        if isinstance(run_id, int):
            run_id = run_id_for(run_id, int(f.attrs["n_runs"]))
        if not str(run_id).isdigit() or run_id not in f["runs"]:  # ('.' is the group)
            raise missing
        return read_tree(f["runs"][run_id])
    packed = f["packed"]
    if isinstance(run_id, int):
        if not 0 <= run_id < len(packed["_present"]):
            raise missing
        return read_packed(packed, run_id)
    found = np.flatnonzero(packed["_attrs/run_id"].asstr()[()] == str(run_id))
    if len(found) != 1:
        raise missing
    return read_packed(packed, int(found[0]))


def find_run(f, run: str | int) -> Node:
    """Run ``run`` of the open sweep file ``f`` (:func:`read_run`): by its id (``'0042'``)
    or, if no run has that id, by its index (``42`` or ``'42'``). ``KeyError`` (one line,
    ``run`` as given, and the runs there are) for an unknown run; ``ValueError`` for a file
    that is not a sweep file this version reads."""
    n = int(f.attrs.get("n_runs", 0))
    try:
        return read_run(f, int(run) if isinstance(run, np.integer) else run)
    except KeyError:
        if str(run).isdigit() and int(run) < n:
            return read_run(f, int(run))
    span = (f": its runs are {run_id_for(0, n)} to {run_id_for(n - 1, n)} (or their index, 0 "
            f"to {n - 1})") if n else ""
    raise KeyError(f"no run {one_line(repr(run), 40)} in the sweep{span}")


def read_run_result(path: str | Path, run: str) -> tuple[dict, dict]:
    """One run of the sweep file ``path`` as ``(runs, info)``: what ``read_result`` and
    ``provenance`` give for a result file (``gsh-lab plot``/``export``/``compare --run``).

    ``run``: the run id (``'0042'``) or, if no run has that id, its index (``'42'``).
    ``KeyError`` for an unknown run (naming the ids there are), ``ValueError`` for a run
    without a result (its status and reason), a file that is not a sweep file, or data
    that are not a result's (:func:`~gsh_lab.result.hdf5.check_runs`).
    """
    import h5py

    from gsh_lab.result.export import provenance_of
    from gsh_lab.result.hdf5 import check_runs

    with h5py.File(path, "r") as f:
        check_format(f, path)
        node = find_run(f, run)
    run_id, runs = str(node.attrs["run_id"]), node.result()
    if not runs:
        raise ValueError(f"run {run_id} has no result ({node.attrs.get('sweep_status', '?')}: "
                         f"{node.attrs.get('sweep_reason', '')})")
    check_runs(runs, f"run {run_id}")
    return runs, provenance_of(node, run_id)


def read_summary(source) -> dict[str, np.ndarray]:
    """The summary table of a sweep file (a path or an open ``h5py.File``) as
    ``{column: array}`` (text columns as str)."""
    import h5py

    if not isinstance(source, (h5py.File, h5py.Group)):
        with h5py.File(source, "r") as f:
            return read_summary(f)
    check_format(source, source.filename)
    table = source["summary"][()]
    return {name: np.array([c.decode() if isinstance(c, bytes) else c for c in table[name]],
                           dtype=object) if table[name].dtype == object else table[name]
            for name in table.dtype.names}
