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
  ``(runs, N_max, ...)`` array padded with NaN, with an ``n_points`` column. In two
  steps: a worker packs its chunk of runs into columns (:func:`pack_chunk`, a
  :class:`ChunkColumns`: per attribute a :class:`Column`, constant inside the chunk or
  one value per run; per dataset a ``(runs, width, ...)`` block), and the parent puts
  the chunks together (:func:`write_chunks`: concatenates the arrays, and finds the
  values that are constant over the whole sweep). ``write_packed(group, trees)`` is
  both at once.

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
        """Pickle the float datasets as one block (a tree sent between processes): one
        array per group instead of one per dataset, several times faster to pickle and
        unpickle; :meth:`__setstate__` restores them as views of it. (The packed
        journal does not pickle trees: it holds a chunk's columns, :func:`pack_chunk`.)"""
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


_PLAIN = (str, int, bool)


def _same_value(a, b) -> bool:
    if a is b and type(a) in _PLAIN:
        return True
    if type(a) in _PLAIN and type(b) in _PLAIN:
        return type(a) is type(b) and a == b
    if type(a) is float and type(b) is float:
        return a == b or (a != a and b != b)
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


def _read_cell(ds, row: int):
    v = ds[()] if ds.attrs.get("constant") else ds[row]
    if _is_text(ds):
        text = v.decode() if isinstance(v, bytes) else str(v)
        return _untagged(text) if ds.attrs.get("encoding") == MIXED else text
    return v


def _is_text(ds) -> bool:
    import h5py

    return h5py.check_string_dtype(ds.dtype) is not None


def _same_scalars(values: list, kind: str) -> bool:
    """Whether a list of scalars of one Python type are all equal (NaN equals NaN)."""
    first = values[0]
    if values.count(first) == len(values):  # identity or ==, in C
        return True
    return kind == "f" and first != first and all(v != v for v in values)


@dataclass
class Column:
    """One attribute of the runs of a chunk that have its group (see :func:`pack_chunk`).

    ``kind``: the values' column type (:func:`_kind`), ``None`` if they have none in
    common; ``have``: the chunk rows (0 .. k-1) that have the attribute; ``const``: every
    one of them holds the same value, ``value`` (else ``value`` holds one entry per row
    of ``have``: a list of text, a typed array ``(len(have), ...)``, or a list of the raw
    values if ``kind`` is ``None``).
    """

    kind: tuple | None
    have: np.ndarray
    const: bool
    value: object


def _pack_column(values: list, have) -> Column:
    types = set(map(type, values))
    single = types.pop() if len(types) == 1 else None
    if single in _SCALAR_KINDS:
        kind = (_SCALAR_KINDS[single],)
    else:
        kinds = {_kind(v) for v in values}
        kind = kinds.pop() if len(kinds) == 1 else None
    have = np.asarray(have, dtype=np.int64)
    first = values[0]
    if kind is None:
        if all(v is first or _same_value(v, first) for v in values):
            return Column(kind, have, True, first)
        return Column(kind, have, False, list(values))
    k = kind[0]
    if k in "sbif":
        if single is not None:
            if _same_scalars(values, k):
                return Column(kind, have, True, first)
        elif all(_same_value(v, first) for v in values):
            return Column(kind, have, True, first)
        if k == "s":
            return Column(kind, have, False, list(values))
        return Column(kind, have, False, np.array(values, dtype=_DTYPE[k]))
    col = np.array(values, dtype=np.dtype(kind[2]))  # an array kind: (rows, *shape)
    if np.array_equal(col, np.broadcast_to(col[0], col.shape), equal_nan=col.dtype.kind in "fc"):
        return Column(kind, have, True, first)
    return Column(kind, have, False, col)


def _pack_attrs(nodes: list, rows: list[int]) -> dict[str, Column]:
    """``{attribute: Column}`` of the attribute dicts ``nodes`` (of the chunk rows
    ``rows``)."""
    first = nodes[0]
    keys = first.keys()
    have = np.asarray(rows, dtype=np.int64)  # one array for the columns (pickled once)
    if all(a is first for a in nodes) or (
            all(type(v) is str for v in first.values()) and all(a == first for a in nodes)):
        # one dict, or equal dicts of text: every value constant
        out = {}
        for name, v in first.items():
            kind = (_SCALAR_KINDS[type(v)],) if type(v) in _SCALAR_KINDS else _kind(v)
            out[name] = Column(kind, have, True, v)
        return out
    if all(a.keys() == keys for a in nodes):  # the usual case: the same attributes
        return {name: _pack_column([a[name] for a in nodes], have) for name in keys}
    out = {}
    for name in dict.fromkeys(k for a in nodes for k in a):
        pairs = [(r, a[name]) for r, a in zip(rows, nodes) if name in a]
        out[name] = _pack_column([v for _, v in pairs], [r for r, _ in pairs])
    return out


@dataclass
class DataColumn:
    """One dataset of the runs of a chunk that have it: ``have`` (chunk rows), ``data``
    ``(len(have), width, ...)`` padded (NaN for floats, else 0), and the datasets'
    attributes as :class:`Column` s."""

    have: np.ndarray
    data: np.ndarray
    attrs: dict


@dataclass
class RowBlock:
    """A dataset block ``(runs, width, ...)`` of ``dtype`` not yet stacked: ``rows`` are
    the runs' arrays (``len <= width`` points each; the rest is padding: NaN for floats,
    else 0)."""

    rows: list
    shape: tuple
    dtype: np.dtype

    def _fill(self):
        return np.nan if self.dtype.kind == "f" else 0

    def array(self) -> np.ndarray:
        width = self.shape[1]
        if all(len(r) == width for r in self.rows):
            return np.stack(self.rows).astype(self.dtype, copy=False)
        block = np.full(self.shape, self._fill(), dtype=self.dtype)
        for j, r in enumerate(self.rows):
            block[j, :len(r)] = r
        return block

    def buffers(self) -> list:
        """The block's bytes (C order) as a list of buffers, without a copy of the rows."""
        width, tail = self.shape[1], self.shape[2:]
        out = []
        for r in self.rows:
            out.append(np.ascontiguousarray(r, dtype=self.dtype))
            if len(r) < width:
                out.append(np.full((width - len(r), *tail), self._fill(), dtype=self.dtype))
        return out

    @property
    def nbytes(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64)) * self.dtype.itemsize


@dataclass
class BlockRef:
    """A placeholder for a :class:`RowBlock` in a journal entry's pickle: the block is
    stored after it, as the entry's block number ``index``."""

    index: int
    shape: tuple
    dtype: str


@dataclass
class GroupColumns:
    """One group path of a chunk: ``present`` (the chunk rows that have it), ``attrs``
    ``{name: Column}``, ``n_points`` (per chunk row; ``None`` if no run of the chunk has
    a dataset there), ``data`` ``{name: DataColumn}``."""

    present: np.ndarray
    attrs: dict
    n_points: np.ndarray | None
    data: dict


@dataclass
class ChunkColumns:
    """The packed columns of a chunk of runs: ``rows`` (the runs' rows of the sweep, one
    per chunk row) and ``groups`` ``{group path: GroupColumns}``. Built by the worker
    (:func:`pack_chunk`), journalled as a pickle, and put together by the parent
    (:func:`write_chunks`)."""

    rows: np.ndarray
    groups: dict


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


def pack_chunk(trees: list[Node | None], rows, lazy: bool = False) -> ChunkColumns:
    """The trees of a chunk of runs (``trees[j]`` is the run of sweep row ``rows[j]``;
    ``None``: no tree) as columns, one per tree position (:class:`ChunkColumns`).
    ``lazy``: the datasets' blocks as :class:`RowBlock` s (the journal writes their rows
    one after the other, never stacking them in memory)."""
    k = len(trees)
    groups = {}
    for path, members in _gather(trees).items():
        local = np.asarray([r for r, _ in members], dtype=np.int64)  # shared by the columns
        attrs = _pack_attrs([node.attrs for _, node in members], local)
        names = list(dict.fromkeys(name for _, node in members for name in node.datasets))
        n_points, data = None, {}
        if names:
            n_points = np.zeros(k, dtype=np.int64)
            for r, node in members:
                lengths = {len(ds.data) for ds in node.datasets.values()}
                if len(lengths) > 1:
                    raise ValueError(f"run {rows[r]}, {path}: datasets of different "
                                     f"lengths {lengths}")
                n_points[r] = lengths.pop() if lengths else 0
            width = int(n_points.max())
            for name in names:
                have = [(r, node.datasets[name]) for r, node in members
                        if name in node.datasets]
                tail = have[0][1].data.shape[1:]
                if any(ds.data.shape[1:] != tail for _, ds in have):
                    raise ValueError(f"{path}/{name}: runs differ in the shape of a point")
                dtype = np.result_type(*{ds.data.dtype for _, ds in have})
                block = RowBlock([ds.data for _, ds in have], (len(have), width, *tail), dtype)
                if not lazy:
                    block = block.array()
                rows_here = local if len(have) == len(members) else np.asarray(
                    [r for r, _ in have], dtype=np.int64)
                data[name] = DataColumn(rows_here, block,
                                        _pack_attrs([ds.attrs for _, ds in have], rows_here))
        groups[path] = GroupColumns(local, attrs, n_points, data)
    return ChunkColumns(np.asarray(rows, dtype=np.int64), groups)


def write_packed(group, trees: list[Node]) -> None:
    """Write every run's tree (``trees[i]`` is run ``i``'s) column-wise into ``group``."""
    write_chunks(group, len(trees), [pack_chunk(trees, range(len(trees)))])


def _cells(col: Column) -> list:
    """A chunk column's values, one per row of ``col.have``."""
    if col.const:
        return [col.value] * len(col.have)
    if col.kind is not None and col.kind[0] != "s":
        return list(col.value)  # numpy scalars / arrays of the column's dtype
    return col.value


def _write_column(group, name: str, parts: list, n: int, members: int) -> None:
    """A column of ``n`` rows from ``parts``, ``[(the chunk's sweep rows, Column)]`` over
    the chunks that have the attribute; ``members``: the number of runs that have the
    group. A value that is the same for every run having the group is stored once (a
    dataset of the value's shape, attribute ``constant`` = 1)."""
    import h5py

    kinds = {c.kind for _, c in parts}
    total = sum(len(c.have) for _, c in parts)
    if len(kinds) == 1 and None not in kinds:
        (kind,) = kinds
        first = parts[0][1].value
        if total == members and all(c.const and (c.value is first or _same_value(c.value, first))
                                    for _, c in parts):
            ds = (group.create_dataset(name, data=first, dtype=h5py.string_dtype())
                  if kind[0] == "s" else group.create_dataset(name, data=first))
            ds.attrs["constant"] = np.uint8(1)
            return
        if kind[0] == "s":
            col = np.full(n, "", dtype=object)
        elif kind[0] == "a":
            shape, dtype = kind[1], np.dtype(kind[2])
            col = np.zeros((n, *shape), dtype=dtype)
            if dtype.kind == "f":
                col.fill(np.nan)
        else:
            col = np.full(n, _FILL[kind[0]], dtype=_DTYPE[kind[0]])
        for rows, c in parts:
            at = _at(rows, c.have)
            if c.const or kind[0] != "s":
                col[at] = c.value
            else:
                sub = np.empty(len(c.have), dtype=object)
                sub[:] = c.value
                col[at] = sub
        if kind[0] == "s":
            group.create_dataset(name, data=col, dtype=h5py.string_dtype())
        else:
            group.create_dataset(name, data=col)
        return
    col = np.full(n, "", dtype=object)
    every = np.arange(n)
    for rows, c in parts:
        for r, v in zip(every[_at(rows, c.have)], _cells(c)):
            col[r] = _tagged(v)
    ds = group.create_dataset(name, data=col, dtype=h5py.string_dtype())
    ds.attrs["encoding"] = MIXED


def _mask(n: int, rows: list) -> np.ndarray:
    mask = np.zeros(n, dtype=np.uint8)
    for r in rows:
        mask[r] = 1
    return mask


_AT: dict = {}  # write_chunks: (id(rows), id(local)) -> rows[local] (the arrays are shared)


def _at(rows: np.ndarray, local: np.ndarray):
    """``rows[local]``: a slice if the rows are consecutive (cheaper to assign); memoised
    while :func:`write_chunks` runs (the columns of a group share their row arrays)."""
    key = (id(rows), id(local))
    found = _AT.get(key)
    if found is not None and found[0] is rows and found[1] is local:
        return found[2]
    picked = rows[local]
    out = picked
    if len(picked) and picked[-1] - picked[0] == len(picked) - 1 and \
            bool((picked[1:] > picked[:-1]).all()):
        out = slice(int(picked[0]), int(picked[-1]) + 1)
    _AT[key] = (rows, local, out)
    return out


def _write_attr_columns(g, parts: list, n: int, members: int) -> None:
    """``parts``: ``[(sweep rows of the chunk, {name: Column})]``."""
    names = list(dict.fromkeys(name for _, cols in parts for name in cols))
    if not names:
        return
    cols_group = g.create_group(ATTRS)
    for name in names:
        have = [(rows, c) for rows, cols in parts if (c := cols.get(name)) is not None]
        _write_column(cols_group, name, have, n, members)
        total = sum(len(c.have) for _, c in have)
        if total < members:
            g.require_group(ATTRS_PRESENT).create_dataset(
                name, data=_mask(n, [_at(rows, c.have) for rows, c in have]))


def _uniform_ds_attrs(dcs: list):
    """The one attribute dict of a dataset in every run having it, or None."""
    first = None
    for dc in dcs:
        if not all(c.const and len(c.have) == len(dc.have) for c in dc.attrs.values()):
            return None
        attrs = {name: c.value for name, c in dc.attrs.items()}
        if first is None:
            first = attrs
        elif not _same_attrs(attrs, first):
            return None
    return first


def _subset(col, keep: np.ndarray):
    """A :class:`Column` or :class:`DataColumn` restricted to the chunk rows ``keep``
    (a boolean mask over the chunk's rows); None if none of its rows is kept."""
    sel = keep[col.have]
    if not sel.any():
        return None
    if isinstance(col, DataColumn):
        return DataColumn(col.have[sel], col.data[sel],
                          {k: c for k, a in col.attrs.items()
                           if (c := _subset(a, keep)) is not None})
    if col.const:
        value = col.value
    elif isinstance(col.value, np.ndarray):
        value = col.value[sel]
    else:
        value = [v for v, s in zip(col.value, sel) if s]
    return Column(col.kind, col.have[sel], col.const, value)


def _without(chunk: ChunkColumns, keep: np.ndarray) -> ChunkColumns:
    """``chunk`` with only the rows ``keep`` (a boolean mask over its rows)."""
    groups = {}
    for path, gc in chunk.groups.items():
        present = gc.present[keep[gc.present]]
        if not len(present):
            continue
        attrs = {k: c for k, a in gc.attrs.items() if (c := _subset(a, keep)) is not None}
        data = {k: c for k, d in gc.data.items() if (c := _subset(d, keep)) is not None}
        groups[path] = GroupColumns(present, attrs, gc.n_points, data)
    return ChunkColumns(chunk.rows, groups)


def _distinct(chunks: list[ChunkColumns]) -> list[ChunkColumns]:
    """The chunks with every sweep row in one chunk only (the last one that has it: a
    row in several chunks is the same run, journalled twice)."""
    seen: set = set()
    out = []
    for chunk in reversed(chunks):
        rows = chunk.rows.tolist()
        keep = np.array([r not in seen for r in rows], dtype=bool)
        seen.update(rows)
        if keep.all():
            out.append(chunk)
        elif keep.any():
            out.append(_without(chunk, keep))
    return out[::-1]


def write_chunks(group, n: int, chunks: list[ChunkColumns]) -> None:
    """Write the packed columns of ``n`` runs into ``group``: the chunks
    (:func:`pack_chunk`) cover every run's row (a row in several chunks holds the same
    run: its last chunk wins)."""
    chunks = _distinct(chunks)
    _AT.clear()
    try:
        _write_chunks(group, n, chunks)
    finally:
        _AT.clear()


def _write_chunks(group, n: int, chunks: list[ChunkColumns]) -> None:
    paths = list(dict.fromkeys(p for ch in chunks for p in ch.groups))
    for path in paths:
        g = group.require_group(path) if path else group
        here = [(ch.rows, ch.groups[path]) for ch in chunks if path in ch.groups]
        present = np.zeros(n, dtype=np.uint8)
        for rows, gc in here:
            present[rows[gc.present]] = 1
        g.create_dataset(PRESENT, data=present)
        members = int(present.sum())
        _write_attr_columns(g, [(rows, gc.attrs) for rows, gc in here], n, members)
        names = list(dict.fromkeys(name for _, gc in here for name in gc.data))
        if not names:
            continue
        n_points = np.zeros(n, dtype=np.int64)
        for rows, gc in here:
            if gc.n_points is not None:
                n_points[rows[gc.present]] = gc.n_points[gc.present]
        g.create_dataset(N_POINTS, data=n_points)
        width = int(n_points.max())
        for name in names:
            have = [(_at(rows, dc.have), dc) for rows, gc in here
                    if (dc := gc.data.get(name)) is not None]
            total = sum(len(dc.have) for _, dc in have)
            tail = have[0][1].data.shape[2:]
            if any(dc.data.shape[2:] != tail for _, dc in have):
                raise ValueError(f"{path}/{name}: runs differ in the shape of a point")
            dtype = np.result_type(*{dc.data.dtype for _, dc in have})
            if total == n and all(dc.data.shape[1] == width for _, dc in have):
                col = np.empty((n, width, *tail), dtype=dtype)  # every cell is written
            else:
                col = np.zeros((n, width, *tail), dtype=dtype)
                if dtype.kind == "f":
                    col.fill(np.nan)
            for rows, dc in have:
                col[rows, :dc.data.shape[1]] = dc.data
            d = g.create_dataset(name, data=col)
            attrs = _uniform_ds_attrs([dc for _, dc in have])
            if attrs is not None:
                for k, v in attrs.items():
                    d.attrs[k] = v
            else:  # never the case for write_result_group's datasets; kept exact anyway
                _write_attr_columns(g.require_group(f"_dataset_attrs/{name}"),
                                    [(rows, gc.data[name].attrs) for rows, gc in here
                                     if name in gc.data],
                                    n, total)
            if total < members:
                g.require_group(DATA_PRESENT).create_dataset(
                    name, data=_mask(n, [rows for rows, _ in have]))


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
