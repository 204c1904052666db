"""A run's HDF5 tree in memory, and the two ways a sweep file stores it.

:func:`gsh_lab.result.hdf5.write_result_group` writes a run into anything that looks
like an h5py group. :class:`Node` is such a thing, in memory: the worker records the
run's tree once (attributes, datasets with their attributes, sub-groups), and the
parent stores it

* **per run** (:func:`write_tree`): the tree as HDF5 groups ``/runs/<run_id>/...``,
  attribute for attribute and dataset for dataset; or
* **packed** (:func:`write_packed`): every run's tree column-wise under ``/packed``, one
  HDF5 object per tree position for all runs together (``docs/sweep.md``, "Packed
  layout"): an attribute becomes a 1-D column (runs), a dataset of ``N`` output points a
  ``(runs, N_max, ...)`` array padded with NaN, with an ``n_points`` column.

:func:`read_tree` and :func:`read_packed` read one run back into a :class:`Node`; the
two give equal nodes for the same run (``tests/test_sweep.py`` checks it).

Packed layout, for every group path ``G`` of the per-run tree ('' is the run's root;
e.g. ``parameters``, ``runs/dense``, ``runs/dense/stages/00_shear``)::

    /packed/G/_present            (R) uint8: 1 for the runs that have the group G
    /packed/G/_attrs/<a>          (R, ...) the attribute a of every run (text, float,
                                  int, bool; an array attribute of shape S: (R, *S));
                                  0 / '' / NaN where a run lacks it; a value the
                                  same for every run having G is stored once (a
                                  dataset of the value's shape, attr constant = 1)
    /packed/G/_attrs_present/<a>  (R) uint8, only if some runs having G lack a
    /packed/G/n_points            (R) int: the run's number of rows of G's datasets
                                  (only if G holds datasets; 0 where G is absent)
    /packed/G/<d>                 (R, N_max, ...) the dataset d of every run, rows past
                                  the run's n_points NaN; attrs: d's attributes
    /packed/G/_data_present/<d>   (R) uint8, only if some runs having G lack d
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

PRESENT, ATTRS, ATTRS_PRESENT, DATA_PRESENT, N_POINTS = (
    "_present", "_attrs", "_attrs_present", "_data_present", "n_points")
#: a packed column whose values had no common type holds JSON text (attribute ``encoding``)
MIXED = "json-tagged"


@dataclass
class Dataset:
    """A recorded dataset: its array and attributes (``h5py.Dataset``-like)."""

    data: np.ndarray
    attrs: dict = field(default_factory=dict)

    def __eq__(self, other) -> bool:
        return (isinstance(other, Dataset) and _same_value(self.data, other.data)
                and _same_attrs(self.attrs, other.attrs))


@dataclass
class Node:
    """A recorded HDF5 group: ``attrs``, ``datasets`` and sub-``groups``.

    Offers the part of the h5py group interface that ``write_result_group`` uses
    (``attrs[...] =``, ``create_group``, ``create_dataset``).
    """

    attrs: dict = field(default_factory=dict)
    datasets: dict = field(default_factory=dict)  # name -> Dataset
    groups: dict = field(default_factory=dict)  # name -> Node

    def create_group(self, name: str) -> Node:
        if name in self.groups or name in self.datasets:
            raise ValueError(f"name already exists: {name!r}")
        node = self.groups[name] = Node()
        return node

    def create_dataset(self, name: str, data) -> Dataset:
        if name in self.groups or name in self.datasets:
            raise ValueError(f"name already exists: {name!r}")
        ds = self.datasets[name] = Dataset(np.asarray(data))
        return ds

    def __getstate__(self):
        """Pickle the float datasets as one block (the journal and the worker -> parent
        transfer): one array per group instead of one per dataset, several times faster
        to pickle and unpickle; :meth:`__setstate__` restores them as views of it."""
        ds = self.datasets
        if ds and all(d.data.dtype == np.float64 for d in ds.values()):
            names = list(ds)
            shapes = [ds[k].data.shape for k in names]
            block = np.concatenate([ds[k].data.ravel() for k in names])
            return self.attrs, self.groups, None, (names, shapes, [ds[k].attrs for k in names],
                                                   block)
        return self.attrs, self.groups, ds, None

    def __setstate__(self, state) -> None:
        self.attrs, self.groups, datasets, packed = state
        if packed is not None:
            names, shapes, attrs, block = packed
            datasets, start = {}, 0
            for name, shape, a in zip(names, shapes, attrs):
                stop = start + int(np.prod(shape, dtype=np.int64))
                datasets[name] = Dataset(block[start:stop].reshape(shape), a)
                start = stop
        self.datasets = datasets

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
        """``{sample: [(stage_name, attrs, {dataset: array})]}``, as
        :func:`gsh_lab.result.hdf5.read_result` returns for a result file (empty for a
        run without a result)."""
        out: dict = {}
        for sample, rg in sorted(self.groups.get("runs", Node()).groups.items()):
            stages = rg.groups.get("stages", Node()).groups
            out[sample] = [(name, dict(st.attrs), {k: d.data for k, d in st.datasets.items()})
                           for name, st in sorted(stages.items())]
        return out


def _same_value(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.shape != b.shape or a.dtype.kind != b.dtype.kind:
            return False
        return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
    if type(a) is not type(b):
        return False
    if isinstance(a, (float, np.floating)) and np.isnan(a):
        return bool(np.isnan(b))
    return bool(a == b)


def _same_attrs(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(_same_value(a[k], b[k]) for k in a)


# --- per run: the tree as HDF5 groups -------------------------------------------------------

def write_tree(group, node: Node) -> None:
    """Write ``node`` into the open h5py ``group`` (attributes, datasets, sub-groups)."""
    for k, v in node.attrs.items():
        group.attrs[k] = v
    for name, ds in node.datasets.items():
        d = group.create_dataset(name, data=ds.data)
        for k, v in ds.attrs.items():
            d.attrs[k] = v
    for name, child in node.groups.items():
        write_tree(group.create_group(name), child)


def read_tree(group) -> Node:
    """An h5py group (a run of a per-run sweep file, or a result file's root) as a Node."""
    import h5py

    node = Node(attrs=dict(group.attrs))
    for name, obj in group.items():
        if isinstance(obj, h5py.Group):
            node.groups[name] = read_tree(obj)
        else:
            node.datasets[name] = Dataset(obj[()], dict(obj.attrs))
    return node


def encode_image(node: Node, name: str) -> bytes:
    """``node`` as the bytes of an HDF5 file (its root = the node); ``name`` must be unique
    in the process (HDF5 in-memory files are named)."""
    import h5py

    f = h5py.File(name, "w", driver="core", backing_store=False)
    try:
        write_tree(f, node)
        f.flush()
        return f.id.get_file_image()
    finally:
        f.close()


# --- packed: every run's tree column-wise ----------------------------------------------------

_SCALAR_KINDS = {str: "s", bool: "b", np.bool_: "b", int: "i", np.int64: "i", float: "f",
                 np.float64: "f"}


def _kind(v):
    """A value's column type: ('s',), ('b',), ('i',), ('f',) (text, bool, int64, float64 and
    Python's) or ('a', shape, dtype) (an array, or a numpy scalar of another dtype)."""
    k = _SCALAR_KINDS.get(type(v))
    if k is not None:
        return (k,)
    if isinstance(v, str):
        return ("s",)
    if isinstance(v, (np.ndarray, np.generic)) and v.dtype.kind in "biuf":
        return ("a", v.shape, v.dtype.str)
    return None


_FILL = {"s": "", "b": False, "i": 0, "f": np.nan}
_DTYPE = {"b": np.bool_, "i": np.int64, "f": np.float64}


def _tagged(v):
    """JSON of a value with its type, for a column without a common type."""
    kind = _kind(v)
    if kind is None:
        raise TypeError(f"cannot store {type(v).__name__} in a packed column")
    if kind[0] == "a":
        return json.dumps(["a", v.dtype.str, list(v.shape), v.ravel().tolist()])
    return json.dumps([kind[0], v.item() if isinstance(v, np.generic) else v])


def _untagged(text: str):
    tag, *rest = json.loads(text)
    if tag == "a":
        dtype, shape, flat = rest
        return np.array(flat, dtype=np.dtype(dtype)).reshape(shape)
    value = rest[0]
    return {"s": str, "b": np.bool_, "i": np.int64, "f": np.float64}[tag](value)


def _all_same(values: list) -> bool:
    first = values[0][1]
    return all(v is first or _same_value(v, first) for _, v in values)


def _write_column(group, name: str, values: list, n: int, members: int) -> None:
    """A column of ``n`` rows: ``values`` is a list of (row, value), one per run that has
    the attribute; ``members``: the number of runs that have the group. A value that is
    the same for every run having the group is stored once (a dataset of the value's
    shape, attribute ``constant`` = 1)."""
    import h5py

    types = {type(v) for _, v in values}
    if len(types) == 1 and next(iter(types)) in _SCALAR_KINDS:
        kinds = {(_SCALAR_KINDS[types.pop()],)}
    else:
        kinds = {_kind(v) for _, v in values}
    if len(kinds) == 1 and None not in kinds:
        (kind,) = kinds
        if len(values) == members and _all_same(values):
            v = values[0][1]
            ds = (group.create_dataset(name, data=v, dtype=h5py.string_dtype())
                  if kind[0] == "s" else group.create_dataset(name, data=v))
            ds.attrs["constant"] = np.uint8(1)
            return
        if kind[0] == "s":
            col = np.full(n, "", dtype=object)
            for r, v in values:
                col[r] = v
            group.create_dataset(name, data=col, dtype=h5py.string_dtype())
            return
        if kind[0] == "a":
            shape, dtype = kind[1], np.dtype(kind[2])
            col = np.zeros((n, *shape), dtype=dtype)
            if dtype.kind == "f":
                col.fill(np.nan)
        else:
            col = np.full(n, _FILL[kind[0]], dtype=_DTYPE[kind[0]])
        for r, v in values:
            col[r] = v
        group.create_dataset(name, data=col)
        return
    col = np.full(n, "", dtype=object)
    for r, v in values:
        col[r] = _tagged(v)
    ds = group.create_dataset(name, data=col, dtype=h5py.string_dtype())
    ds.attrs["encoding"] = MIXED


def _read_cell(ds, row: int):
    v = ds[()] if ds.attrs.get("constant") else ds[row]
    if _is_text(ds):
        text = v.decode() if isinstance(v, bytes) else str(v)
        return _untagged(text) if ds.attrs.get("encoding") == MIXED else text
    return v


def _is_text(ds) -> bool:
    import h5py

    return h5py.check_string_dtype(ds.dtype) is not None


def _gather(trees: list[Node | None]) -> dict:
    """Group positions: path -> [(row, Node)] over every run that has the group."""
    out: dict[str, list] = {}

    def walk(path, node, row):
        out.setdefault(path, []).append((row, node))
        for name, child in node.groups.items():
            walk(f"{path}/{name}" if path else name, child, row)

    for row, tree in enumerate(trees):
        if tree is not None:
            walk("", tree, row)
    return out


def write_packed(group, trees: list[Node]) -> None:
    """Write every run's tree (``trees[i]`` is run ``i``'s) column-wise into ``group``."""
    n = len(trees)
    positions = _gather(trees)
    for path, members in positions.items():
        g = group.require_group(path) if path else group
        present = np.zeros(n, dtype=np.uint8)
        present[[r for r, _ in members]] = 1
        g.create_dataset(PRESENT, data=present)
        _write_attr_columns(g, members, n, ATTRS, ATTRS_PRESENT)
        names = list(dict.fromkeys(k for _, node in members for k in node.datasets))
        if not names:
            continue
        n_points = np.zeros(n, dtype=np.int64)
        for r, node in members:
            lengths = {len(ds.data) for ds in node.datasets.values()}
            if len(lengths) > 1:
                raise ValueError(f"run {r}, {path}: datasets of different lengths {lengths}")
            n_points[r] = lengths.pop() if lengths else 0
        g.create_dataset(N_POINTS, data=n_points)
        width = int(n_points.max())
        for name in names:
            have = [(r, node.datasets[name]) for r, node in members if name in node.datasets]
            tail = have[0][1].data.shape[1:]
            dtype = np.result_type(*[ds.data.dtype for _, ds in have])
            if any(ds.data.shape[1:] != tail for _, ds in have):
                raise ValueError(f"{path}/{name}: runs differ in the shape of a point")
            col = np.zeros((n, width, *tail), dtype=dtype)
            if dtype.kind == "f":
                col.fill(np.nan)
            for r, ds in have:
                col[r, :len(ds.data)] = ds.data
            d = g.create_dataset(name, data=col)
            first = have[0][1].attrs
            if all(ds.attrs is first or _same_attrs(ds.attrs, first) for _, ds in have):
                for k, v in first.items():
                    d.attrs[k] = v
            else:  # never the case for write_result_group's datasets; kept exact anyway
                _write_attr_columns(g.require_group(f"_dataset_attrs/{name}"),
                                    [(r, Node(attrs=ds.attrs)) for r, ds in have], n,
                                    ATTRS, ATTRS_PRESENT)
            if len(have) < len(members):
                mask = np.zeros(n, dtype=np.uint8)
                mask[[r for r, _ in have]] = 1
                g.require_group(DATA_PRESENT).create_dataset(name, data=mask)


def _write_attr_columns(g, members, n, where, where_present) -> None:
    names = list(dict.fromkeys(k for _, node in members for k in node.attrs))
    if not names:
        return
    cols = g.create_group(where)
    for name in names:
        values = [(r, node.attrs[name]) for r, node in members if name in node.attrs]
        _write_column(cols, name, values, n, len(members))
        if len(values) < len(members):
            mask = np.zeros(n, dtype=np.uint8)
            mask[[r for r, _ in values]] = 1
            g.require_group(where_present).create_dataset(name, data=mask)


def read_packed(group, row: int) -> Node:
    """Run ``row`` of a packed group (written by :func:`write_packed`) as a Node."""
    import h5py

    def attrs_of(g) -> dict:
        out = {}
        if ATTRS not in g:
            return out
        have = g[ATTRS_PRESENT] if ATTRS_PRESENT in g else {}
        for name, ds in g[ATTRS].items():
            if name in have and not have[name][row]:
                continue
            out[name] = _read_cell(ds, row)
        return out

    def read(g) -> Node:
        node = Node(attrs=attrs_of(g))
        n_points = int(g[N_POINTS][row]) if N_POINTS in g else 0
        have = g[DATA_PRESENT] if DATA_PRESENT in g else {}
        for name, obj in g.items():
            if name.startswith("_") or name == N_POINTS:
                continue
            if isinstance(obj, h5py.Group):
                if obj[PRESENT][row]:
                    node.groups[name] = read(obj)
                continue
            if name in have and not have[name][row]:
                continue
            extra = f"_dataset_attrs/{name}"
            ds_attrs = attrs_of(g[extra]) if extra in g else dict(obj.attrs)
            node.datasets[name] = Dataset(obj[row, :n_points], ds_attrs)
        return node

    if not group[PRESENT][row]:
        raise KeyError(f"row {row} is not in the packed group")
    return read(group)
