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
  ``(runs, N_max, ...)`` array padded with NaN, with an ``n_points`` column (tensors of
  fixed principal axes: their diagonals). In two steps: a worker records its chunk of
  runs column-wise (:class:`ChunkRecorder`, or :func:`pack_chunk` for trees; a
  :class:`ChunkColumns`: per attribute a :class:`Column`, constant inside the chunk or
  one value per run; per dataset a ``(runs, width, ...)`` block), and the parent puts
  the chunks together (:class:`PackedColumns`: files them as they come in, and writes
  or completes the HDF5 group; the values constant over the whole sweep are stored
  once). ``write_packed(group, trees)`` is both at once.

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
                                  the run's n_points NaN; attrs: d's attributes; a
                                  (3, 3) tensor with off-diagonal +0.0 in every run:
                                  (R, N_max, 3), its diagonals (attr _packed =
                                  'diagonal'); a bitwise copy of another dataset of G
                                  in every run (a tensor's diagonal: of three): an
                                  HDF5 virtual dataset of it (:func:`_mark_copies`)
    /packed/G/_data_present/<d>   (R) uint8, only if some runs having G lack d
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field

import numpy as np

PRESENT, ATTRS, ATTRS_PRESENT, DATA_PRESENT, N_POINTS = (
    "_present", "_attrs", "_attrs_present", "_data_present", "n_points")
#: attribute of a packed tensor dataset stored as its diagonals (value ``diagonal``)
DIAGONAL = "_packed"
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
        journal does not pickle trees: it holds a chunk's columns,
        :class:`ChunkRecorder`.)"""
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
    """Whether two attribute values are the same: of one type, equal, NaN equal to NaN,
    and -0.0 not equal to +0.0 (a packed column keeps a value once if it is the same in
    every run: the sign of a zero must come back)."""
    if a is b and type(a) in _PLAIN:
        return True
    if type(a) in _PLAIN and type(b) in _PLAIN:
        return type(a) is type(b) and a == b
    if type(a) is float and type(b) is float:
        return (a == b and (a != 0.0 or math.copysign(1.0, a) == math.copysign(1.0, b))) \
            or (a != a and b != b)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.shape != b.shape or a.dtype.kind != b.dtype.kind:
            return False
        return _same_array(a, b)
    if type(a) is not type(b):
        return False
    if isinstance(a, (float, np.floating)):
        if np.isnan(a):
            return bool(np.isnan(b))
        return bool(a == b) and bool(np.signbit(a) == np.signbit(b))
    return bool(a == b)


def _same_array(a: np.ndarray, b) -> bool:
    """Element for element equal (NaN equal to NaN, the sign of zeros compared)."""
    if a.dtype.kind not in "fc":
        return bool(np.array_equal(a, b))
    if not np.array_equal(a, b, equal_nan=True):
        return False
    zero = a == 0
    return not zero.any() or bool(np.array_equal(np.signbit(a.real[zero]),
                                                 np.signbit(np.asarray(b).real[zero])))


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
    """Whether a list of scalars of one Python type are all equal (NaN equals NaN; -0.0 is
    not +0.0)."""
    first = values[0]
    if values.count(first) == len(values):  # identity or ==, in C
        if kind == "f" and first == 0.0:  # -0.0 == +0.0: the signs too
            sign = math.copysign(1.0, first)
            return all(math.copysign(1.0, v) == sign for v in values)
        return True
    return kind == "f" and first != first and all(v != v for v in values)


@dataclass
class Column:
    """One attribute of the runs of a chunk that have its group (:class:`ChunkRecorder`).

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
    if _same_array(col, np.broadcast_to(col[0], col.shape)):
        return Column(kind, have, True, first)
    return Column(kind, have, False, col)


@dataclass
class DataColumn:
    """One dataset of the runs of a chunk that have it: ``have`` (chunk rows), ``data``
    ``(len(have), width, ...)`` padded (NaN for floats, else 0), and the datasets'
    attributes as :class:`Column` s."""

    have: np.ndarray
    data: np.ndarray
    attrs: dict
    #: ``data`` holds the diagonals ``(len(have), width, 3)`` of tensors ``(3, 3)`` whose
    #: off-diagonal components are all zero (fixed principal axes)
    diagonal: bool = False
    #: ``data`` is a bitwise copy of another dataset of the group in every row (the same
    #: runs): its name (``data`` is then that dataset's array, the same object); for a
    #: diagonal tensor, the names of the three datasets its components are copies of
    #: (:func:`_mark_copies`). The file stores such a dataset as a virtual dataset of them.
    same_as: str | tuple | None = None


#: the flat indices of a 3x3 tensor's off-diagonal components
_OFF_DIAGONAL = np.array([1, 2, 3, 5, 6, 7])


def _is_diagonal(a: np.ndarray) -> bool:
    """Whether every point ``(3, 3)`` of ``a`` has off-diagonal components that are all
    +0.0 (compared bit for bit: a -0.0 or a NaN off the diagonal keeps the full tensor,
    so that the packed file gives back exactly what the run recorded)."""
    flat = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 9)
    return not flat[:, _OFF_DIAGONAL].view(np.uint64).any()


@dataclass
class GroupColumns:
    """One group path of a chunk: ``present`` (the chunk rows that have it), ``attrs``
    ``{name: Column}``, ``n_points`` (per chunk row; ``None`` if no run of the chunk has
    a dataset there), ``data`` ``{name: DataColumn}``."""

    present: np.ndarray
    attrs: dict
    n_points: np.ndarray | None
    data: dict

    def __getstate__(self):
        """Pickled without the blocks of the diagonal tensors that are copies of three
        datasets of the group (:func:`_mark_copies`): :meth:`__setstate__` puts them
        together again from those (a scalar copy is the same array as its original,
        which pickle writes once)."""
        data = {name: (dataclasses.replace(dc, data=None) if isinstance(dc.same_as, tuple)
                       else dc) for name, dc in self.data.items()}
        return self.present, self.attrs, self.n_points, data

    def __setstate__(self, state) -> None:
        self.present, self.attrs, self.n_points, data = state
        for dc in data.values():
            if dc.data is None:
                dc.data = np.stack([data[src].data for src in dc.same_as], axis=-1)
        self.data = data


@dataclass
class ChunkColumns:
    """The packed columns of a chunk of runs: ``rows`` (the runs' rows of the sweep, one
    per chunk row) and ``groups`` ``{group path: GroupColumns}``. Built by the worker
    (:class:`ChunkRecorder`), journalled as a pickle, and put together by the parent
    (:class:`PackedColumns`)."""

    rows: np.ndarray
    groups: dict


class _RecordedDataset:
    __slots__ = ("attrs",)

    def __init__(self, attrs: dict):
        self.attrs = attrs


class _GroupRecord:
    """One group path over a chunk's runs: per run having it, its chunk row and its
    attribute dict; per dataset, ``[(row, array, attribute dict)]``."""

    __slots__ = ("runs", "data")

    def __init__(self):
        self.runs: list = []  # [(row, attrs)]
        self.data: dict = {}  # name -> [(row, array, attrs)]


class RecordedGroup:
    """A group of one run inside a :class:`ChunkRecorder`: the part of the h5py group
    interface that :func:`gsh_lab.result.hdf5.write_result_group` uses (``attrs[...] =``,
    ``create_group``, ``create_dataset``); ``attrs`` is a plain dict."""

    __slots__ = ("_recorder", "_path", "_row", "_record", "attrs")

    def __init__(self, recorder: ChunkRecorder, path: str, row: int):
        self._recorder, self._path, self._row = recorder, path, row
        self._record = record = recorder._group(path)
        runs = record.runs
        if runs and runs[-1][0] == row:
            raise ValueError(f"name already exists: {path!r}")
        self.attrs: dict = {}
        runs.append((row, self.attrs))

    def create_group(self, name: str) -> RecordedGroup:
        return RecordedGroup(self._recorder, f"{self._path}/{name}" if self._path else name,
                             self._row)

    def create_dataset(self, name: str, data) -> _RecordedDataset:
        table = self._record.data
        entries = table.get(name)
        if entries is None:
            entries = table[name] = []
        elif entries[-1][0] == self._row:
            raise ValueError(f"name already exists: {name!r}")
        attrs: dict = {}
        entries.append((self._row, np.asarray(data), attrs))
        return _RecordedDataset(attrs)

    def create_datasets(self, items: dict) -> None:
        """Several datasets at once: ``{name: (array, attributes)}``. The attribute dicts
        are kept as given, not copied (the result writer passes one shared dict per
        dataset name; the columns then see them identical across runs)."""
        table, row = self._record.data, self._row
        for name, (data, attrs) in items.items():
            entries = table.get(name)
            if entries is None:
                entries = table[name] = []
            elif entries[-1][0] == row:
                raise ValueError(f"name already exists: {name!r}")
            entries.append((row, data, attrs))


class ChunkRecorder:
    """The runs of a chunk recorded group by group, for the packed layout.

    ``recorder.run(sweep_row)`` gives the run's root group (:class:`RecordedGroup`), which
    ``write_result_group`` writes into as into an h5py group; :meth:`columns` then gives
    the chunk as :class:`ChunkColumns` (per group path, attribute and dataset, one array
    over the chunk's runs). Every group path keeps its runs' attribute dicts and
    datasets in one list: no tree is built and walked per run. :func:`pack_chunk`
    records trees the same way.
    """

    def __init__(self):
        self.rows: list[int] = []  # the chunk's sweep rows (chunk row j: rows[j])
        self._groups: dict[str, _GroupRecord] = {}

    def _group(self, path: str) -> _GroupRecord:
        g = self._groups.get(path)
        if g is None:
            g = self._groups[path] = _GroupRecord()
        return g

    def run(self, sweep_row: int) -> RecordedGroup:
        """The root group of the next run of the chunk (sweep row ``sweep_row``)."""
        self.rows.append(int(sweep_row))
        return RecordedGroup(self, "", len(self.rows) - 1)

    def skip(self, sweep_row: int) -> None:
        """A run of the chunk without a tree (nothing recorded)."""
        self.rows.append(int(sweep_row))

    def replay(self, tree: Node, into) -> None:
        """Record the tree ``tree`` into the group ``into`` (a recorded run's group)."""
        into.attrs.update(tree.attrs)
        for name, ds in tree.datasets.items():
            into.create_dataset(name, ds.data).attrs.update(ds.attrs)
        for name, child in tree.groups.items():
            self.replay(child, into.create_group(name))

    def columns(self) -> ChunkColumns:
        k = len(self.rows)
        groups = {}
        for path, g in self._groups.items():
            rows = [r for r, _ in g.runs]
            local = np.asarray(rows, dtype=np.int64)  # shared by the columns
            attrs = _pack_attrs([a for _, a in g.runs], local)
            n_points, data = None, {}
            if g.data:
                points = [-1] * k
                last = None  # (rows, lengths) of the dataset checked last
                for entries in g.data.values():
                    here = [e[0] for e in entries]
                    lengths = [len(e[1]) for e in entries]
                    if last is not None and here == last[0] and lengths == last[1]:
                        continue  # the usual case: the same runs and lengths
                    for r, n in zip(here, lengths):
                        if points[r] >= 0 and points[r] != n:
                            raise ValueError(f"run {self.rows[r]}, {path}: datasets of "
                                             f"different lengths {{{points[r]}, {n}}}")
                        points[r] = n
                    last = (here, lengths)
                n_points = np.maximum(np.asarray(points, dtype=np.int64), 0)
                width = int(n_points.max())
                for name, entries in g.data.items():
                    have = local if len(entries) == len(rows) else np.asarray(
                        [e[0] for e in entries], dtype=np.int64)
                    block, diagonal = _stack([e[1] for e in entries], width, f"{path}/{name}")
                    data[name] = DataColumn(have, block,
                                            _pack_attrs([e[2] for e in entries], have),
                                            diagonal)
                _mark_copies(data)
            groups[path] = GroupColumns(local, attrs, n_points, data)
        return ChunkColumns(np.asarray(self.rows, dtype=np.int64), groups)


def _bits(a: np.ndarray) -> np.ndarray:
    return a.view(np.uint64)


def _mark_copies(data: dict) -> None:
    """Mark the datasets of one group of a chunk (``{name: DataColumn}``, in place) that
    are bitwise copies of another (in fixed principal axes ``sigma_a`` is ``sigma_zz``,
    ``eps_r`` is ``eps_xx``, the stress tensor's diagonal is ``(sigma_xx, sigma_xx,
    sigma_zz)``): a float dataset ``(k, width)`` equal, bit for bit and in the same runs,
    to one recorded before it takes that one's array (pickled once) and its name as
    ``same_as``; a diagonal tensor whose three components each equal such a dataset gets
    their names. ``-0.0`` and ``+0.0``, or two NaNs of different bits, differ."""
    buckets: dict = {}  # key() -> names of originals

    def key(block: np.ndarray) -> tuple:  # the shape and the middle point of every run
        return block.shape, block[:, block.shape[1] // 2].tobytes()

    def original(block: np.ndarray, have: np.ndarray):
        for other in buckets.get(key(block), ()):
            o = data[other]
            if (o.have is have or np.array_equal(o.have, have)) and np.array_equal(
                    _bits(o.data), _bits(block)):
                return other
        return None

    for name, dc in data.items():
        b = dc.data
        if dc.diagonal or b.dtype != np.float64 or b.ndim != 2 or b.shape[1] == 0:
            continue
        found = original(b, dc.have)
        if found is None:
            buckets.setdefault(key(b), []).append(name)
        else:
            data[name] = DataColumn(dc.have, data[found].data, dc.attrs, False, found)
    for name, dc in data.items():
        b = dc.data
        if not dc.diagonal or b.dtype != np.float64 or b.shape[1] == 0:
            continue
        sources = []
        for j in range(3):
            found = original(b[:, :, j], dc.have)
            if found is None:
                break
            sources.append(found)
        else:
            data[name] = DataColumn(dc.have, b, dc.attrs, True, tuple(sources))


def _pack_attrs(dicts: list, have: np.ndarray) -> dict[str, Column]:
    """``{attribute: Column}`` of the attribute dicts ``dicts`` (of the chunk rows
    ``have``)."""
    if not dicts:
        return {}
    first = dicts[0]
    keys = first.keys()
    if all(a is first for a in dicts) or (
            all(type(v) is str for v in first.values()) and all(a == first for a in dicts)):
        # one dict, or equal dicts of text: every value constant
        out = {}
        for name, v in first.items():
            kind = (_SCALAR_KINDS[type(v)],) if type(v) in _SCALAR_KINDS else _kind(v)
            out[name] = Column(kind, have, True, v)
        return out
    if all(a.keys() == keys for a in dicts):  # the usual case: the same attributes
        return {name: _pack_column([a[name] for a in dicts], have) for name in keys}
    out = {}
    rows = have.tolist()
    for name in dict.fromkeys(k for a in dicts for k in a):
        pairs = [(r, a[name]) for r, a in zip(rows, dicts) if name in a]
        out[name] = _pack_column([v for _, v in pairs], [r for r, _ in pairs])
    return out


def _stack(arrays: list, width: int, where: str) -> tuple[np.ndarray, bool]:
    """The runs' arrays of one dataset as one block ``(runs, width, ...)`` padded with NaN
    (floats, else 0), and whether it holds the diagonals ``(runs, width, 3)`` of tensors
    ``(3, 3)`` whose off-diagonal components are all +0.0 (fixed principal axes)."""
    tail = arrays[0].shape[1:]
    shapes = {a.shape for a in arrays}
    if len({sh[1:] for sh in shapes}) > 1:
        raise ValueError(f"{where}: runs differ in the shape of a point")
    dtypes = {a.dtype for a in arrays}
    one_dtype = len(dtypes) == 1
    dtype = next(iter(dtypes)) if one_dtype else np.result_type(*dtypes)
    if one_dtype and shapes == {(width, *tail)}:  # every run has every point
        block = np.concatenate(arrays).reshape(len(arrays), width, *tail)
        if tail == (3, 3) and dtype == np.float64 and _is_diagonal(block):
            return np.ascontiguousarray(np.diagonal(block, axis1=2, axis2=3)), True
        return block, False
    diagonal = tail == (3, 3) and dtype == np.float64 and _is_diagonal(
        arrays[0] if len(arrays) == 1 else np.concatenate(arrays))
    if diagonal:  # a third of the bytes
        arrays = [np.diagonal(a, axis1=1, axis2=2) for a in arrays]
        tail = (3,)
    block = np.full((len(arrays), width, *tail), np.nan if dtype.kind == "f" else 0,
                    dtype=dtype)
    for j, a in enumerate(arrays):
        block[j, :len(a)] = a
    return block, diagonal


def pack_chunk(trees: list[Node | None], rows) -> ChunkColumns:
    """The trees of a chunk of runs (``trees[j]`` is the run of sweep row ``rows[j]``;
    ``None``: no tree) as columns, one per tree position (:class:`ChunkColumns`), as a
    :class:`ChunkRecorder` records them."""
    rec = ChunkRecorder()
    for row, tree in zip(rows, trees):
        if tree is None:
            rec.skip(row)
        else:
            rec.replay(tree, rec.run(row))
    return rec.columns()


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


def _same_form(a: tuple, b: tuple) -> bool:
    """Whether two column forms (:meth:`_AttrAcc.form`) are stored alike."""
    return a[:2] == b[:2] and (a[0] != "const" or _same_value(a[2], b[2]))


def _column_cells(form: tuple, parts: list, n: int) -> np.ndarray:
    """The ``n`` rows of a typed or mixed column, from ``parts`` (rows not in them: the
    fill value)."""
    if form[0] == "mixed":
        col = np.full(n, "", dtype=object)
        every = np.arange(n)
        for at, c in parts:
            for r, v in zip(every[at], _cells(c)):
                col[r] = _tagged(v)
        return col
    kind = form[1]
    if kind[0] == "s":
        col = np.full(n, "", dtype=object)
    elif kind[0] == "a":
        shape, dtype = kind[1], np.dtype(kind[2])
        col = np.zeros((n, *shape), dtype=dtype)
        if dtype.kind == "f":
            col.fill(np.nan)
    else:
        col = np.full(n, _FILL[kind[0]], dtype=_DTYPE[kind[0]])
    for at, c in parts:
        _put(col, at, c, kind)
    return col


def _put(col: np.ndarray, at, c: Column, kind: tuple) -> None:
    if c.const or kind[0] != "s":
        col[at] = c.value
    else:
        sub = np.empty(len(c.have), dtype=object)
        sub[:] = c.value
        col[at] = sub


def _create_column(group, name: str, form: tuple, parts: list, n: int):
    """Create the column ``name`` in ``group`` in the ``form`` (:meth:`_AttrAcc.form`): a
    value the same for every run having the group is stored once (a dataset of the
    value's shape, attribute ``constant`` = 1)."""
    import h5py

    if form[0] == "const":
        kind, first = form[1], form[2]
        ds = (group.create_dataset(name, data=first, dtype=h5py.string_dtype())
              if kind[0] == "s" else group.create_dataset(name, data=first))
        ds.attrs["constant"] = np.uint8(1)
        return ds
    col = _column_cells(form, parts, n)
    if form[0] == "mixed" or form[1][0] == "s":
        ds = group.create_dataset(name, data=col, dtype=h5py.string_dtype())
        if form[0] == "mixed":
            ds.attrs["encoding"] = MIXED
        return ds
    return group.create_dataset(name, data=col)


def _patch_column(ds, form: tuple, parts: list) -> None:
    """Write the rows of ``parts`` into the typed or mixed column ``ds`` (in place): one
    selection per run of consecutive parts."""
    for at, group in _runs_of(parts):
        if isinstance(at, slice):
            k = at.stop - at.start
            local = [(_local(p[0], at.start), p[1]) for p in group]
        else:
            k = len(at)
            local = [(np.arange(k), group[0][1])]
        _assign(ds, at, _column_cells(form, local, k))


def _assign(ds, at, values) -> None:
    """``ds[at] = values``, ``at`` a slice or sweep rows (h5py takes an index array only
    in increasing order: the rows, and the values with them, are sorted first)."""
    if not isinstance(at, slice) and len(at) > 1 and not bool((np.diff(at) > 0).all()):
        order = np.argsort(at, kind="stable")
        at, values = at[order], values[order]
    ds[at] = values


def _mask(n: int, positions: list) -> np.ndarray:
    mask = np.zeros(n, dtype=np.uint8)
    for at in positions:
        mask[at] = 1
    return mask


def _positions(rows: np.ndarray, local: np.ndarray, memo: dict):
    """``rows[local]``: the sweep rows of a column's chunk rows; a slice if they are
    consecutive (cheaper to assign). ``memo`` (one per chunk): the columns of a group
    share their ``have`` arrays."""
    found = memo.get(id(local))
    if found is not None and found[0] is local:
        return found[1]
    picked = rows[local]
    out = picked
    if len(picked) and picked[-1] - picked[0] == len(picked) - 1 and \
            bool((picked[1:] > picked[:-1]).all()):
        out = slice(int(picked[0]), int(picked[-1]) + 1)
    memo[id(local)] = (local, out)
    return out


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
                           if (c := _subset(a, keep)) is not None}, col.diagonal,
                          col.same_as)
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


def _expand_diagonal(block: np.ndarray, points) -> np.ndarray:
    """Diagonals ``(k, width, 3)`` as the tensors ``(k, width, 3, 3)``: off-diagonal 0 in a
    row's first ``points[j]`` points, NaN (the padding) after."""
    k, width = block.shape[:2]
    full = np.full((k, width, 3, 3), np.nan, dtype=block.dtype)
    full[np.arange(width)[None, :] < np.asarray(points)[:, None]] = 0.0
    i = np.arange(3)
    full[:, :, i, i] = block
    return full


class _AttrAcc:
    """One attribute column of one group path over the sweep: the chunks' :class:`Column`
    s with their sweep positions (``dirty``: those not yet in the file), and what
    :meth:`form` needs, kept up to date as they come in."""

    __slots__ = ("parts", "dirty", "total", "kinds", "const", "first")

    def __init__(self):
        self.parts: list = []
        self.dirty: list = []
        self.total = 0
        self.kinds: set = set()
        self.const = True  # every part constant, with the first part's value
        self.first = None

    def add(self, at, col: Column) -> None:
        if not self.parts:
            self.first = col.value
        self.parts.append((at, col))
        self.dirty.append((at, col))
        self.total += len(col.have)
        self.kinds.add(col.kind)
        if self.const and not (col.const and (col.value is self.first
                                              or _same_value(col.value, self.first))):
            self.const = False

    def form(self, members: int) -> tuple:
        """How the column is stored: ``('const', kind, value)`` (every run having the
        group, ``members`` of them, has the same value), ``('typed', kind)`` (one value
        per run, of one type) or ``('mixed',)`` (JSON text with the type)."""
        if len(self.kinds) != 1 or None in self.kinds:
            return ("mixed",)
        (kind,) = self.kinds
        if self.const and self.total == members:
            return ("const", kind, self.first)
        return ("typed", kind)


def _runs_of(parts: list) -> list:
    """``parts`` (``[(sweep positions, item, ...)]``) in groups to write one HDF5
    selection each: consecutive slices merged, ``[(slice or index array, [parts])]``."""
    slices = sorted((p for p in parts if isinstance(p[0], slice)), key=lambda p: p[0].start)
    out: list = []
    for p in slices:
        if out and isinstance(out[-1][0], slice) and out[-1][0].stop == p[0].start:
            out[-1] = (slice(out[-1][0].start, p[0].stop), out[-1][1] + [p])
        else:
            out.append((p[0], [p]))
    out.extend((p[0], [p]) for p in parts if not isinstance(p[0], slice))
    return out


def _local(at, base: int):
    """Sweep positions ``at`` relative to the row ``base``."""
    if isinstance(at, slice):
        return slice(at.start - base, at.stop - base)
    return at - base


class _DataAcc:
    """One dataset of one group path over the sweep, as the chunks come in: the chunks'
    :class:`DataColumn` s (blocks ``(k, width, ...)``, diagonals ``(k, width, 3)`` of
    tensors in fixed axes) with their sweep positions and points, the storage they add up
    to (the widest block, the common dtype, diagonal while every block is), and
    ``dirty``: the parts not yet in the file."""

    def __init__(self, n: int, where: str):
        self.n, self.where = n, where
        self.tail: tuple | None = None  # a point's shape as the tree has it
        self.width = 0
        self.dtype = None
        self.diagonal = True
        self.parts: list = []  # [(sweep positions, DataColumn, the chunk's rows, points)]
        self.dirty: list = []
        self.total = 0
        self._attrs: dict | None = None  # the attributes every run has, or None
        self._uniform = True
        self.same_as = None  # every part a copy of the same datasets: their names

    def add(self, at, dc: DataColumn, points: np.ndarray, rows: np.ndarray) -> None:
        diagonal = dc.diagonal
        if not self.parts:
            self.same_as = dc.same_as
        elif self.same_as != dc.same_as:
            self.same_as = None
        tail = (3, 3) if diagonal else dc.data.shape[2:]
        if self.tail is None:
            self.tail, self.dtype = tail, dc.data.dtype
        elif tail != self.tail:
            raise ValueError(f"{self.where}: runs differ in the shape of a point")
        else:
            self.dtype = np.result_type(self.dtype, dc.data.dtype)
        self.width = max(self.width, dc.data.shape[1])
        self.diagonal = self.diagonal and diagonal
        part = (at, dc, rows, points)
        self.parts.append(part)
        self.dirty.append(part)
        self.total += len(dc.have)
        if self._uniform:
            mine = _uniform_ds_attrs([dc])
            if mine is None or (self._attrs is not None and not _same_attrs(mine, self._attrs)):
                self._uniform, self._attrs = False, None
            elif self._attrs is None:
                self._attrs = mine

    def shape(self, width: int) -> tuple:
        return (self.n, max(width, self.width), *((3,) if self.diagonal else self.tail))

    def block(self, parts: list, start: int, stop: int, width: int) -> np.ndarray:
        """Rows ``start:stop`` of the stored array from ``parts`` (the rest padding: NaN
        for floats, else 0)."""
        shape = self.shape(width)
        fill = np.nan if np.dtype(self.dtype).kind == "f" else 0
        out = np.full((stop - start, *shape[1:]), fill, dtype=self.dtype)
        for at, dc, _, points in parts:
            b = dc.data
            if dc.diagonal and not self.diagonal:
                b = _expand_diagonal(b, points)
            if out.dtype.kind == "f" and b.dtype.kind != "f":  # padding: 0 -> NaN
                b = b.astype(out.dtype)
                b[np.arange(b.shape[1])[None, :] >= points[:, None]] = np.nan
            out[_local(at, start), :b.shape[1]] = b
        return out

    def attrs(self):
        """The dataset's attributes if every run has the same, else None."""
        return self._attrs if self._uniform else None


class _GroupAcc:
    """One group path over the sweep, as the chunks come in."""

    def __init__(self, n: int):
        self.present = np.zeros(n, dtype=np.uint8)
        self.attrs: dict = {}  # name -> _AttrAcc
        self.n_points: np.ndarray | None = None
        self.data: dict = {}  # name -> _DataAcc


class PackedColumns:
    """The packed columns of ``n`` runs (``/packed``), put together as the chunks come in.

    :meth:`add` takes a chunk (:func:`pack_chunk` or a :class:`ChunkRecorder`'s): its
    dataset blocks and attribute columns are filed (the blocks stay views of the
    journal entry until a sync puts them into the sweep-wide arrays it writes).
    :meth:`sync` brings an HDF5 group in line with what has been added: the first call
    creates the objects; a later call on the same group writes only the rows added
    since, and replaces a small object whose form changed (an attribute that stopped
    being constant; HDF5 does not reclaim the few bytes of the old one). A sweep's
    parent adds the chunks while the workers run, syncs a draft of the file once most
    runs are in (the workers still busy with the last ones) and again at the end, which
    then only writes the last runs' rows.

    A sweep row in several chunks holds the same run, journalled twice: the last chunk
    that has it wins (the distinct chunks are put together afresh, and only a fresh
    group can be synced).
    """

    def __init__(self, n: int):
        self.n = n
        self._seen = np.zeros(n, dtype=bool)
        self._chunks: list[ChunkColumns] = []
        self._repeated = False
        self._groups: dict[str, _GroupAcc] = {}
        self._synced = None  # the h5py group synced last, and its objects' forms
        self._forms: dict = {}

    @property
    def runs(self) -> int:
        """The number of distinct runs added."""
        return int(self._seen.sum())

    def add(self, chunk: ChunkColumns) -> None:
        self._chunks.append(chunk)
        if self._seen[chunk.rows].any():
            self._repeated = True
        self._seen[chunk.rows] = True
        if not self._repeated:
            self._add(chunk)

    def _add(self, chunk: ChunkColumns) -> None:
        rows, n = chunk.rows, self.n
        for path, gc in chunk.groups.items():
            acc = self._groups.get(path)
            if acc is None:
                acc = self._groups[path] = _GroupAcc(n)
            memo: dict = {}
            acc.present[rows[gc.present]] = 1
            for name, col in gc.attrs.items():
                a = acc.attrs.get(name)
                if a is None:
                    a = acc.attrs[name] = _AttrAcc()
                a.add(_positions(rows, col.have, memo), col)
            if gc.n_points is None:
                continue
            if acc.n_points is None:
                acc.n_points = np.zeros(n, dtype=np.int64)
            acc.n_points[rows[gc.present]] = gc.n_points[gc.present]
            for name, dc in gc.data.items():
                d = acc.data.get(name)
                if d is None:
                    d = acc.data[name] = _DataAcc(n, f"{path}/{name}")
                d.add(_positions(rows, dc.have, memo), dc, gc.n_points[dc.have], rows)

    def _fresh_groups(self) -> dict:
        if not self._repeated:
            return self._groups
        fresh = PackedColumns(self.n)
        for chunk in _distinct(self._chunks):
            fresh._add(chunk)
        return fresh._groups

    def sync(self, group) -> bool:
        """Bring ``group`` (an empty h5py group, or the one synced last) in line with the
        columns added so far. Returns False, writing nothing, if that cannot be done in
        place: a dataset of the group synced before changed shape, dtype or attributes,
        or a run came twice (then sync a fresh group)."""
        again = self._synced is not None and group == self._synced
        if again and (self._repeated or not self._in_place()):
            return False
        if not again:
            self._forms = {}
        groups = self._fresh_groups()
        for path, acc in groups.items():
            g = group.require_group(path) if path else group
            _put_mask(g, PRESENT, acc.present)
            members = int(acc.present.sum())
            self._sync_attrs(g, path, acc.attrs, members)
            if acc.n_points is None:
                continue
            _put_mask(g, N_POINTS, acc.n_points)
            width = int(acc.n_points.max())
            for name, d in acc.data.items():
                self._sync_data(g, path, name, d, width, members, acc)
        for acc in groups.values():
            for a in acc.attrs.values():
                a.dirty = []
            for d in acc.data.values():
                d.dirty = []
        self._synced = group
        return True

    def _in_place(self) -> bool:
        """Whether every dataset written by the last sync keeps its shape, dtype and
        attributes, the same in every run (else the group is written afresh: a dataset
        whose attributes differ between runs keeps them in a side group, which is
        written with the dataset)."""
        for path, acc in self._groups.items():
            width = int(acc.n_points.max()) if acc.n_points is not None else 0
            for name, d in acc.data.items():
                old = self._forms.get((path, name))
                if old is not None and (old[0][3] is None or not _same_data_form(
                        old[0], _data_form(d, width, acc))):
                    return False
        return True

    def _sync_attrs(self, g, path: str, attrs: dict, members: int) -> None:
        if not attrs:
            return
        cols = self._forms.get((path, ATTRS))
        if cols is None:
            cols = self._forms[(path, ATTRS)] = g.require_group(ATTRS)
        for name, a in attrs.items():
            key = (path, ATTRS, name)
            form = a.form(members)
            old = self._forms.get(key)
            if old is not None and _same_form(old[0], form):
                if form[0] != "const":
                    _patch_column(old[1], form, a.dirty)
            else:
                if old is not None:
                    del cols[name]
                self._forms[key] = (form, _create_column(cols, name, form, a.parts, self.n))
            if a.total < members:  # (a run lacking it keeps lacking it: no mask goes)
                _put_mask(g.require_group(ATTRS_PRESENT), name,
                          _mask(self.n, [at for at, _ in a.parts]))

    def _sync_data(self, g, path: str, name: str, d: _DataAcc, width: int,
                   members: int, acc: _GroupAcc) -> None:
        key = (path, name)
        old = self._forms.get(key)
        form = _data_form(d, width, acc)
        if old is not None and old[0][4] is None:
            form = (*form[:4], None)  # stored itself: it stays so
        if old is not None and old[0][4] == form[4]:  # the same form (_in_place)
            ds = old[1]
            # a virtual dataset has no rows of its own: its sources get the new ones
            for at, parts in (_runs_of(d.dirty) if form[4] is None else ()):
                if isinstance(at, slice):
                    ds[at] = d.block(parts, at.start, at.stop, width)
                else:
                    _assign(ds, at, d.block([(np.arange(len(at)), *p[1:]) for p in parts],
                                            0, len(at), width))
        else:
            if old is not None:  # a virtual dataset that is no longer a copy of its sources
                del g[name]
            if form[4] is not None:
                ds = _create_virtual(g, name, d.shape(width), d.dtype, form[4], d.diagonal)
            else:
                ds = g.create_dataset(name, data=d.block(d.parts, 0, self.n, width))
            attrs = d.attrs()
            if d.diagonal:
                ds.attrs[DIAGONAL] = "diagonal"
            if attrs is not None:
                for k, v in attrs.items():
                    ds.attrs[k] = v
            else:  # never the case for write_result_group's datasets; kept exact anyway
                extra = f"_dataset_attrs/{name}"  # (a fresh group: see _in_place)
                self._sync_attrs(g.require_group(extra), f"{path}/{extra}",
                                 _by_name([(rows, dc.attrs) for _, dc, rows, _ in d.parts]),
                                 d.total)
            self._forms[key] = (form, ds)
        if d.total < members:
            _put_mask(g.require_group(DATA_PRESENT), name,
                      _mask(self.n, [p[0] for p in d.parts]))

    def detach(self) -> None:
        """Forget the group synced last (the next :meth:`sync` writes a fresh group)."""
        self._synced, self._forms = None, {}

    def write(self, group) -> None:
        """Create the packed group's HDF5 objects in the empty ``group``; the columns are
        released."""
        self.detach()
        self.sync(group)
        self.release()

    def release(self) -> None:
        """Let the chunks go (their arrays map the journal's files)."""
        self._chunks, self._groups, self._synced, self._forms = [], {}, None, {}


def _data_form(d: _DataAcc, width: int, acc: _GroupAcc) -> tuple:
    """How a dataset is stored: ``(shape, dtype, diagonal, attributes or None, sources)``,
    ``sources`` the names of the datasets of the group it is a virtual dataset of (every
    run's rows a copy of theirs: :func:`_mark_copies`), or None (stored itself)."""
    return (d.shape(width), np.dtype(d.dtype).str, d.diagonal, d.attrs(),
            _copy_sources(d, width, acc))


def _copy_sources(d: _DataAcc, width: int, acc: _GroupAcc):
    """``d.same_as`` as a tuple of source names if ``d`` can be stored as a virtual
    dataset of them: float64, the same attributes in every run, each source stored
    itself (not a copy) as a float64 ``(n, width)`` array of the same runs; else None."""
    if d.same_as is None or d.attrs() is None or np.dtype(d.dtype) != np.float64:
        return None
    names = d.same_as if isinstance(d.same_as, tuple) else (d.same_as,)
    if len(names) != (3 if d.diagonal else 1):
        return None
    for name in names:
        s = acc.data.get(name)
        if (s is None or s.same_as is not None or s.diagonal or s.tail != ()
                or np.dtype(s.dtype) != np.float64 or s.total != d.total
                or s.shape(width) != d.shape(width)[:2]):
            return None
    return names


def _create_virtual(g, name: str, shape: tuple, dtype, sources: tuple, diagonal: bool):
    """The dataset ``name`` of ``g`` as an HDF5 virtual dataset of its sources (datasets of
    the same group, in the same file: the mapping survives renaming the file)."""
    import h5py

    layout = h5py.VirtualLayout(shape=shape, dtype=dtype)
    if diagonal:
        for j, src in enumerate(sources):
            layout[:, :, j] = h5py.VirtualSource(".", f"{g.name}/{src}", shape=shape[:2])
    else:
        layout[...] = h5py.VirtualSource(".", f"{g.name}/{sources[0]}", shape=shape)
    return g.create_virtual_dataset(name, layout, fillvalue=np.nan)


def _same_data_form(a: tuple, b: tuple) -> bool:
    """Whether a dataset stored in the form ``a`` can take rows in the form ``b`` in place
    (a virtual dataset that stops being a copy is replaced: :meth:`PackedColumns.sync`)."""
    if a[:3] != b[:3] or (a[3] is None) != (b[3] is None):
        return False
    return a[3] is None or _same_attrs(a[3], b[3])


def _put_mask(g, name: str, values: np.ndarray) -> None:
    """A small (n,) dataset, created or overwritten in place."""
    if name in g:
        g[name][...] = values
    else:
        g.create_dataset(name, data=values)


def _by_name(parts: list) -> dict:
    """``[(the chunk's sweep rows, {name: Column})]`` as ``{name: _AttrAcc}``."""
    out: dict = {}
    for rows, cols in parts:
        memo: dict = {}
        for name, c in cols.items():
            acc = out.get(name)
            if acc is None:
                acc = out[name] = _AttrAcc()
            acc.add(_positions(rows, c.have, memo), c)
    return out


def write_chunks(group, n: int, chunks: list[ChunkColumns]) -> None:
    """Write the packed columns of ``n`` runs into ``group``: the chunks
    (:func:`pack_chunk`) cover every run's row (a row in several chunks holds the same
    run: its last chunk wins). :class:`PackedColumns` does the same as the chunks come
    in."""
    columns = PackedColumns(n)
    for chunk in chunks:
        columns.add(chunk)
    columns.write(group)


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
            cell = obj[row, :n_points]
            if obj.attrs.get(DIAGONAL) == "diagonal":
                ds_attrs.pop(DIAGONAL, None)
                cell = _expand_diagonal(cell[None], [n_points])[0]
            node.datasets[name] = Dataset(cell, ds_attrs)
        return node

    if not group[PRESENT][row]:
        raise KeyError(f"row {row} is not in the packed group")
    return read(group)
