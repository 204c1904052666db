"""A chunk of runs as columns (the journal entry), and the packed layout's writer.

Workers record runs into a :class:`Recorder`; :func:`columns` gives the chunk as one
column per group path and attribute or dataset (JSON and numeric arrays; no pickle). The
parent files the chunks (:class:`Columns`) and writes ``/packed`` once (``docs/sweep.md``).
A column's schema is fixed by its values: the type every run having it shares, else
JSON text with each value's type (``json-tagged``); one value of every run stored once
(``constant``); datasets ``(runs, N_max, ...)`` NaN-padded; tensors of fixed principal
axes as diagonals; a bitwise copy of another dataset of its group in every run an HDF5
virtual dataset of it (not journalled).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from gsh_lab.result import sweepfile as fmt

_DTYPE = {"b": np.bool_, "i": np.int64, "f": np.float64}
_FILL = {"b": False, "i": 0, "f": np.nan}


def _same(values: list) -> bool:
    """All the same: one type, equal (NaN equal to NaN, -0.0 not +0.0, arrays bitwise)."""
    first, types = values[0], set(map(type, values))
    if len(types) == 1 and type(first) in (str, int, bool, float):
        if values.count(first) == len(values):  # == and identity, in C
            return first != 0.0 or len({math.copysign(1.0, v) for v in values}) == 1
        return isinstance(first, float) and all(v != v for v in values)  # all NaN
    if len(types) == 1 and isinstance(first, np.ndarray):
        return len({(v.dtype.str, v.shape, v.tobytes()) for v in values}) == 1
    return len(types) == 1 and len(set(map(fmt.tagged, values))) == 1


def dumps(obj) -> bytes:
    """JSON of a journal header, numpy values as ``{"__t": fmt.tagged(value)}``."""
    return json.dumps(obj, default=lambda v: {"__t": fmt.tagged(v)}, separators=(",", ":")).encode()


def loads(data):
    return json.loads(bytes(data),
                      object_hook=lambda o: fmt.untagged(o["__t"]) if "__t" in o else o)


# --- a worker's chunk of runs ------------------------------------------------------------------

def _stack(arrays: list, width: int, where: str) -> tuple[np.ndarray, bool]:
    """One dataset of the runs as a block ``(runs, width, ...)`` (NaN padding; 0 for ints),
    as diagonals ``(runs, width, 3)`` for tensors whose off-diagonals are all +0.0."""
    shapes, lengths = {a.shape[1:] for a in arrays}, [len(a) for a in arrays]
    if len(shapes) > 1:
        raise ValueError(f"{where}: runs differ in the shape of a point")
    tail, dtype = shapes.pop(), np.result_type(*arrays)
    if min(lengths) == width and all(a.dtype == dtype for a in arrays):
        block = np.concatenate(arrays).reshape(len(arrays), width, *tail)  # the usual case
    else:
        block = np.full((len(arrays), width, *tail), np.nan if dtype.kind == "f" else 0, dtype)
        for j, a in enumerate(arrays):
            block[j, :len(a)] = a
    if tail == (3, 3) and dtype == np.float64:
        real = np.concatenate(arrays) if min(lengths) == width else block[
            np.arange(width)[None, :] < np.array(lengths)[:, None]]
        if not real.reshape(-1, 9)[:, [1, 2, 3, 5, 6, 7]].view(np.uint64).any():
            return np.ascontiguousarray(np.diagonal(block, axis1=2, axis2=3)), True
    return block, False


def _attr_columns(dicts: list, rows: list) -> dict:
    """The attribute dicts of the chunk rows ``rows`` as ``{name: ["c", value]}`` (every
    row has it, one value) or ``{name: ["v", rows having it (None: all), values]}``."""
    out, first = {}, dicts[0]
    same_keys = all(d.keys() == first.keys() for d in dicts)
    for name in first if same_keys else dict.fromkeys(k for d in dicts for k in d):
        have = None if same_keys else [r for r, d in zip(rows, dicts) if name in d]
        values = [d[name] for d in dicts if same_keys or name in d]
        if have is not None and len(have) == len(rows):
            have = None
        out[name] = ["c", values[0]] if have is None and _same(values) else ["v", have, values]
    return out


class Recorder:
    """A chunk of runs as ``write_result_group`` records them into ``recorder.run(row)``: per
    group path the runs' attribute dicts and datasets in one list; :func:`columns` reads it."""

    def __init__(self):
        self.rows, self.groups = [], {}  # path -> ([(row, attrs)], {name: [(row, array, attrs)]})

    def run(self, sweep_row: int):
        """The next run's root group."""
        self.rows.append(int(sweep_row))
        return _Recorded(self, "", len(self.rows) - 1)


class _Recorded:
    """One run's group in a :class:`Recorder`: what ``write_result_group`` uses of an h5py
    group (``attrs``, a plain dict; ``create_group``; ``create_datasets``, its fast path)."""

    __slots__ = ("rec", "path", "row", "attrs")

    def __init__(self, rec: Recorder, path: str, row: int):
        self.rec, self.path, self.row, self.attrs = rec, path, row, {}
        rec.groups.setdefault(path, ([], {}))[0].append((row, self.attrs))

    def create_group(self, name: str):
        return _Recorded(self.rec, f"{self.path}/{name}" if self.path else name, self.row)

    def create_datasets(self, items: dict) -> None:
        data = self.rec.groups[self.path][1]
        for name, (array, attrs) in items.items():
            data.setdefault(name, []).append((self.row, array, attrs))


def columns(recorder: Recorder) -> tuple[dict, list[np.ndarray]]:
    """``(header, arrays)``: ``rows``, and per group path ``present`` (chunk rows), ``attrs``
    (:func:`_attr_columns`), ``points``, ``data``: per dataset ``have`` (None: all),
    ``diagonal``, attributes, ``buf`` (index in ``arrays``) or ``copies`` (its originals)."""
    rows, groups = recorder.rows, recorder.groups
    arrays, header = [], {"rows": rows, "groups": {}}
    for path, (runs, data) in groups.items():
        present = [r for r, _ in runs]
        g = header["groups"][path] = {"present": present,
                                      "attrs": _attr_columns([a for _, a in runs], present)}
        if not data:
            continue
        points: dict = {}
        seen = None
        for entries in data.values():
            here = [(r, len(a)) for r, a, _ in entries]
            if here == seen:
                continue  # the usual case: the same runs and lengths as the last dataset
            for r, n in here:
                if points.setdefault(r, n) != n:
                    raise ValueError(f"run {rows[r]}, {path}: datasets of different lengths "
                                     f"{{{points[r]}, {n}}}")
            seen = here
        g["points"], g["data"] = [points.get(r, 0) for r in present], {}
        originals: dict = {}  # (chunk rows, bytes) -> the name of a plain float block
        for name, entries in data.items():
            have = [e[0] for e in entries]
            block, diagonal = _stack([e[1] for e in entries], max(points.values()),
                                     f"{path}/{name}")
            d = g["data"][name] = {"have": None if have == present else have,
                                   "diagonal": diagonal,
                                   "attrs": _attr_columns([e[2] for e in entries], have)}
            if block.dtype == np.float64 and block.size and (diagonal or block.ndim == 2):
                keys = [(tuple(have), p.tobytes()) for p in
                        ([block[..., j] for j in range(3)] if diagonal else [block])]
                found = [originals.get(k) for k in keys]
                if None not in found:
                    d["copies"] = found
                    continue
                if not diagonal:
                    originals[keys[0]] = name
            d["buf"] = len(arrays)
            arrays.append(block)
    return header, arrays


# --- the parent: the chunks put together, written once ----------------------------------------

#: the types an attribute value of a journal entry may have (what a file stores)
_TYPES = {str, int, float, bool, np.ndarray, *(np.dtype(c).type for c in "?bhilqBHILQefd")}


def _valid(columns: dict, n: int) -> list:
    """Attribute columns of an entry: of the values a file stores, one per row having them."""
    for c in columns.values():
        vs = [c[1]] if c[0] == "c" else c[2]
        if not set(map(type, vs)) <= _TYPES or (c[0] != "c" and len(vs) != (
                n if c[1] is None else len(c[1]))):
            raise ValueError("an attribute column of the wrong kind")
    return list(columns.items())


def _block(data: dict, d: dict, arrays: list) -> np.ndarray:
    """A dataset's block in its chunk (a copy's: put together from its originals)."""
    if "buf" in d:
        return arrays[d["buf"]]
    parts = [arrays[data[src]["buf"]] for src in d["copies"]]
    return np.stack(parts, axis=-1) if d["diagonal"] else parts[0]


@dataclass
class _Group:
    present: np.ndarray
    attrs: dict = field(default_factory=dict)  # name -> [(sweep rows, chunk rows, column)]
    points: np.ndarray | None = None
    data: dict = field(default_factory=dict)  # name -> [(sweep rows, d, block, chunk rows)]


class Columns:
    """The packed columns of ``n`` runs: :meth:`add` files a chunk (its arrays stay views
    of the journal entry), :meth:`write` writes ``/packed``."""

    def __init__(self, n: int):
        self.n, self.seen, self.groups = n, np.zeros(n, dtype=bool), {}

    def add(self, header: dict, arrays: list) -> bool:
        """File a chunk; False (nothing filed) if one of its runs is in already. Raises
        (nothing filed) if the header and the arrays do not fit together."""
        rows = np.asarray(header["rows"], dtype=np.int64)
        if rows.ndim != 1 or len(set(rows.tolist())) != len(rows) or (
                len(rows) and not 0 <= rows.min() <= rows.max() < self.n):
            raise ValueError("the chunk's rows are not runs of this sweep")
        if self.seen[rows].any():
            return False
        filed = []  # everything looked up and checked first, then filed
        for path, g in header["groups"].items():
            at = rows[np.asarray(g["present"], dtype=np.int64)]
            points = np.asarray(g.get("points", []), dtype=np.int64)
            by_row = dict(zip(at.tolist(), points.tolist()))
            data = []
            for name, d in g.get("data", {}).items():
                have = at if d["have"] is None else rows[np.asarray(d["have"], np.int64)]
                b = _block(g["data"], d, arrays)
                if b.shape[0] != len(have) or b.shape[1] < max(map(by_row.__getitem__,
                                                                   have.tolist()), default=0) \
                        or (d["diagonal"] and b.shape[2:] != (3,)):
                    raise ValueError(f"{path}/{name}: a block of the wrong shape")
                _valid(d["attrs"], len(have))
                data.append((name, (have, d, b, rows)))
            if "points" in g and points.shape != at.shape:
                raise ValueError(f"{path}: points of the wrong shape")
            filed.append((str(path), at, [(k, (at, rows, c)) for k, c in _valid(g["attrs"],
                                                                                  len(at))],
                          points if "points" in g else None, data))
        self.seen[rows] = True
        for path, at, attrs, points, data in filed:
            acc = self.groups.get(path) or self.groups.setdefault(
                path, _Group(np.zeros(self.n, dtype=np.uint8)))
            acc.present[at] = 1
            for name, part in attrs:
                acc.attrs.setdefault(name, []).append(part)
            if points is not None:
                if acc.points is None:
                    acc.points = np.zeros(self.n, dtype=np.int64)
                acc.points[at] = points
                for name, part in data:
                    acc.data.setdefault(name, []).append(part)
        return True

    def write(self, group) -> None:
        """Create the packed objects in the empty h5py ``group``."""
        for path, acc in self.groups.items():
            g = group.require_group(path) if path else group
            g.create_dataset(fmt.PRESENT, data=acc.present)
            members = int(acc.present.sum())
            _write_attrs(g, acc.attrs, members, self.n)
            if acc.points is None:
                continue
            g.create_dataset(fmt.N_POINTS, data=acc.points)
            virtual = []
            for name, parts in acc.data.items():
                sources = {tuple(d.get("copies", ())) for _, d, _, _ in parts}
                sources = sources.pop() if len(sources) == 1 else ()
                if sources and all("buf" in d and not d["diagonal"] for s in sources
                                   for _, d, _, _ in acc.data[s]):
                    virtual.append((name, parts, sources))  # after its sources
                else:
                    _write_data(g, name, parts, acc.points, members, ())
            for name, parts, sources in virtual:
                _write_data(g, name, parts, acc.points, members, sources)


def _write_data(g, name: str, parts: list, points, members: int, sources: tuple) -> None:
    """One dataset of every run (a virtual dataset of ``sources`` if given)."""
    import h5py

    n, diagonal = len(points), all(d["diagonal"] for _, d, _, _ in parts)
    tails = {(3, 3) if d["diagonal"] and not diagonal else b.shape[2:] for _, d, b, _ in parts}
    if len(tails) > 1:
        raise ValueError(f"{g.name}/{name}: runs differ in the shape of a point")
    shape = (n, int(points.max()), *tails.pop())
    dtype = np.result_type(*(b.dtype for _, _, b, _ in parts))
    if sources:
        layout = h5py.VirtualLayout(shape=shape, dtype=dtype)
        for j, src in enumerate(sources):
            layout[(slice(None), slice(None), j) if diagonal else ...] = h5py.VirtualSource(
                ".", f"{g.name}/{src}", shape=shape[:2])
        ds = g.create_virtual_dataset(name, layout, fillvalue=np.nan)
    else:
        full = np.full(shape, np.nan if dtype.kind == "f" else 0, dtype=dtype)
        for have, d, b, _ in parts:
            if d["diagonal"] and not diagonal:  # diagonals in a column of full tensors
                b = fmt.expand_diagonal(b, points[have])
            elif dtype.kind == "f" and b.dtype.kind != "f":  # integer padding -> NaN
                b = b.astype(dtype)
                b[np.arange(b.shape[1])[None, :] >= points[have][:, None]] = np.nan
            full[have, :b.shape[1]] = b
        ds = g.create_dataset(name, data=full)
    if diagonal:
        ds.attrs[fmt.DIAGONAL] = "diagonal"
    columns: dict = {}
    for have, d, _, rows in parts:
        for a, col in d["attrs"].items():
            columns.setdefault(a, []).append((have, rows, col))
    total = sum(len(p[0]) for p in parts)
    values = {a: [c[1] for _, _, c in cs] for a, cs in columns.items()}
    if all(c[0] == "c" for cs in columns.values() for _, _, c in cs) and all(
            sum(len(h) for h, _, _ in cs) == total and _same(values[a])
            for a, cs in columns.items()):
        ds.attrs.update({a: v[0] for a, v in values.items()})
    else:  # never the case for write_result_group's datasets; kept exact anyway
        _write_attrs(g.require_group(f"{fmt.DATASET_ATTRS}/{name}"), columns, total, n)
    if total < members:
        _mask(g, fmt.DATA_PRESENT, name, [p[0] for p in parts], n)


def _mask(g, where: str, name: str, rows: list, n: int) -> None:
    mask = np.zeros(n, dtype=np.uint8)
    mask[np.concatenate([np.asarray(r).ravel() for r in rows])] = 1
    g.require_group(where).create_dataset(name, data=mask)


def _write_attrs(g, attrs: dict, members: int, n: int) -> None:
    """One column per attribute (see the module docstring)."""
    import h5py

    text = h5py.string_dtype()
    for name, parts in attrs.items():
        cells = [(at if c[0] == "c" or c[1] is None else rows[c[1]],
                  [c[1]] * len(at) if c[0] == "c" else c[2]) for at, rows, c in parts]
        total = sum(len(r) for r, _ in cells)
        values = [c[1] for _, _, c in parts] if all(c[0] == "c" for _, _, c in parts) else \
            [v for _, vs in cells for v in vs]
        types = set(map(type, values))
        kinds = {fmt.KINDS[t] for t in types} if types <= fmt.KINDS.keys() else \
            set(map(fmt.value_kind, values))
        kind = kinds.pop() if len(kinds) == 1 else None
        cols = g.require_group(fmt.ATTRS)
        if kind is not None and total == members and _same(values):
            ds = cols.create_dataset(name, data=values[0], dtype=text if kind == "s" else None)
            ds.attrs["constant"] = np.uint8(1)
        elif kind in (None, "s"):
            col = np.full(n, "", dtype=object)
            for rows, vs in cells:
                col[rows] = vs if kind == "s" else [fmt.tagged(v) for v in vs]
            ds = cols.create_dataset(name, data=col, dtype=text)
            if kind is None:
                ds.attrs["encoding"] = fmt.MIXED
        else:
            dtype = np.dtype(_DTYPE[kind] if kind in _DTYPE else kind[2])
            col = np.full((n, *(() if kind in _DTYPE else kind[1])),
                          _FILL.get(kind, np.nan if dtype.kind == "f" else 0), dtype=dtype)
            for rows, vs in cells:
                col[rows] = np.array(vs, dtype=dtype).reshape(-1, *col.shape[1:])
            cols.create_dataset(name, data=col)
        if total < members:
            _mask(g, fmt.ATTRS_PRESENT, name, [r for r, _ in cells], n)
