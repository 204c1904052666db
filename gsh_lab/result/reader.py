"""Reading results in Python: :class:`Result`, :class:`Sample`, :class:`Stage`.

A :class:`Result` holds one result in memory -- a ``gsh-lab run`` file, or one run of a
``gsh-lab sweep`` file of either layout -- with its samples and stages by name, every
array with its unit, and every attribute of the file (layout:
``docs/hdf5-layout.md``)::

    res = open_result("out.h5")                 # or open_result("lhs.h5", run=42)
    res.status, res.level, res.parameters["B0"], res.parameters.units["B0"]
    dense = res["dense"]                        # a Sample
    shear = dense["shear"]                      # a Stage: by name, group name or index
    shear.status, shear.message, shear.level
    q = shear["q"]                              # a UnitArray: q.units == 'Pa'
    df = res.to_dataframe()                     # pandas (gsh-lab[pandas]), long format
    ds = res.to_xarray()                        # xarray (gsh-lab[xarray])

Values are as the file stores them: SI, compression-positive, strains logarithmic.
pandas and xarray are optional (the ``pandas`` and ``xarray`` extras); without them
``to_dataframe``/``to_xarray`` raise :class:`MissingExtra` with a one-line message.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from gsh_lab.errors import GshLabError, InputError


class MissingExtra(GshLabError, ImportError):
    """An optional dependency is not installed (one line: what to ``pip install``)."""


def require(module: str, extra: str):
    """Import ``module`` or raise :class:`MissingExtra` naming the extra that brings it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(f"{module} is not installed: pip install 'gsh-lab[{extra}]'") from None


class UnitArray(np.ndarray):
    """A numpy array that knows its variable's ``name``, ``units`` and ``description``.

    It is an ``ndarray`` in every respect (plot it, slice it, pass it to numpy); slices
    keep the unit, while the result of any arithmetic or numpy function is a plain
    ``ndarray`` (``q / 1e3`` is no longer in Pa, so it no longer says so).
    """

    def __new__(cls, data, name: str = "", units: str = "", description: str = ""):
        obj = np.asarray(data).view(cls)
        obj.name, obj.units, obj.description = name, units, description
        return obj

    def __array_finalize__(self, obj):
        self.name = getattr(obj, "name", "")
        self.units = getattr(obj, "units", "")
        self.description = getattr(obj, "description", "")

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        inputs = tuple(x.view(np.ndarray) if isinstance(x, UnitArray) else x for x in inputs)
        if "out" in kwargs:
            kwargs["out"] = tuple(o.view(np.ndarray) if isinstance(o, UnitArray) else o
                                  for o in kwargs["out"])
        return getattr(ufunc, method)(*inputs, **kwargs)

    def __array_wrap__(self, arr, context=None, return_scalar=False):
        arr = np.asarray(arr)
        return arr[()] if return_scalar else arr

    def __reduce__(self):
        base = super().__reduce__()
        return base[0], base[1], (base[2], self.name, self.units, self.description)

    def __setstate__(self, state):
        super().__setstate__(state[0])
        self.name, self.units, self.description = state[1:]

    def __repr__(self) -> str:
        body = np.array2string(self.view(np.ndarray), separator=", ", threshold=8)
        return f"UnitArray({body}, name={self.name!r}, units={self.units!r})"


def _python(value):
    """An HDF5 attribute value as a Python value (numpy scalars -> int/float/bool/str)."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray) and value.dtype.kind in "OSU":
        return [_python(v) for v in value.tolist()]
    return value


def _json(text, default=None):
    try:
        return json.loads(text) if isinstance(text, str) and text else default
    except ValueError:
        return default


class _Tree:
    """A group read into memory: ``attrs``, ``datasets`` ``{name: (array, attrs)}``,
    ``groups``. Made from an h5py group or from the node ``gsh_lab.sweep.read_run``
    gives (both expose attrs / datasets / groups)."""

    __slots__ = ("attrs", "datasets", "groups")

    def __init__(self, attrs=None, datasets=None, groups=None):
        self.attrs = attrs or {}
        self.datasets = datasets or {}
        self.groups = groups or {}

    @classmethod
    def from_h5(cls, group) -> _Tree:
        from gsh_lab.result.sweepfile import read_tree

        return cls.from_node(read_tree(group))

    @classmethod
    def from_node(cls, node) -> _Tree:
        tree = cls({k: _python(v) for k, v in node.attrs.items()})
        for name, ds in node.datasets.items():
            tree.datasets[name] = (np.asarray(ds.data), {k: _python(v)
                                                          for k, v in ds.attrs.items()})
        for name, sub in node.groups.items():
            tree.groups[name] = cls.from_node(sub)
        return tree

    def group(self, name: str) -> _Tree:
        return self.groups.get(name) or _Tree()


class Parameters(dict):
    """The resolved material parameters ``{name: SI value}``, with ``units``,
    ``provenance`` (origin, reason, ... per parameter), ``set_name`` and ``set_source``."""

    units: dict
    provenance: dict
    set_name: str
    set_source: str


class Stage:
    """One stage of one sample: attributes, status and the output arrays.

    ``stage["q"]`` is the dataset ``q`` as a :class:`UnitArray` (``KeyError`` naming the
    variables there are otherwise); ``variables`` lists them, scalars first.
    """

    def __init__(self, sample: Sample, group: str, tree: _Tree):
        self.sample = sample
        self.group = group  # the HDF5 group name, e.g. '00_shear'
        head, _, tail = group.partition("_")
        self.index = int(head) if head.isdigit() else None
        self.name = tail if head.isdigit() and tail else group
        self.attrs: dict = tree.attrs
        self._data = tree.datasets

    def __repr__(self) -> str:
        return (f"<Stage {self.sample.name}/{self.name} ({self.group}): {self.status}, "
                f"{self.n_points} points>")

    @property
    def status(self) -> str:
        """``completed``, ``stopped``, ``failed``, ``incomplete`` or ``skipped``."""
        return str(self.attrs.get("status", ""))

    @property
    def ok(self) -> bool:
        return self.status == "completed"

    @property
    def message(self) -> str:
        return str(self.attrs.get("message", ""))

    @property
    def event(self) -> str:
        """The event that ended the stage (``''`` if none)."""
        return str(self.attrs.get("event", ""))

    @property
    def level(self) -> str:
        """The model level that ran this stage: the stage's own ``level`` attribute
        where the file records one per stage, else the file's (``/model``)."""
        return str(self.attrs.get("level") or self.sample.result.level)

    @property
    def controls(self) -> dict:
        """The stage's controls per axis (from the ``controls`` JSON attribute)."""
        return _json(self.attrs.get("controls"), {})

    @property
    def until(self) -> list:
        return _json(self.attrs.get("until"), [])

    @property
    def variables(self) -> list[str]:
        """The datasets of the stage: the scalar series first, then the (N,3,3) tensors."""
        scalars = [k for k, (v, _) in self._data.items() if np.ndim(v) == 1]
        return _ordered(scalars) + sorted(k for k in self._data if k not in scalars)

    @property
    def n_points(self) -> int:
        time = self._data.get("time")
        return 0 if time is None else len(time[0])

    def __contains__(self, name: str) -> bool:
        return name in self._data

    def __getitem__(self, name: str) -> UnitArray:
        try:
            data, attrs = self._data[name]
        except KeyError:
            raise KeyError(f"stage {self.sample.name}/{self.name} has no variable {name!r}; "
                           f"it has: {', '.join(self.variables) or 'none (skipped)'}") from None
        return UnitArray(data, name, str(attrs.get("units", "")),
                         str(attrs.get("description", "")))

    def units(self, name: str) -> str:
        return self[name].units

    @property
    def time(self) -> UnitArray:
        return self["time"]

    def to_dataframe(self):
        """This stage's rows of :meth:`Result.to_dataframe`."""
        return self.sample.result.to_dataframe(samples=[self.sample.name], stages=[self.group])


class Sample:
    """One sample: its attributes and its stages, in order.

    ``sample["shear"]`` (the stage's name, if no other stage has it), ``sample["00_shear"]``
    (its group name) or ``sample[0]`` (its index) give a :class:`Stage`; iterating gives
    the stages in order; :meth:`concat` joins one variable over the stages that ran.
    """

    def __init__(self, result: Result, name: str, tree: _Tree):
        self.result = result
        self.name = name
        self.attrs: dict = tree.attrs
        stages = tree.group("stages")
        self.stages: list[Stage] = [Stage(self, g, stages.groups[g]) for g in sorted(stages.groups)]

    def __repr__(self) -> str:
        return f"<Sample {self.name}: {self.status}, stages {', '.join(self.stage_names)}>"

    @property
    def status(self) -> str:
        return str(self.attrs.get("status", ""))

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def stage_names(self) -> list[str]:
        return [st.name for st in self.stages]

    def __iter__(self) -> Iterator[Stage]:
        return iter(self.stages)

    def __len__(self) -> int:
        return len(self.stages)

    def __getitem__(self, key) -> Stage:
        if isinstance(key, (int, np.integer)):
            return self.stages[key]
        for st in self.stages:
            if st.group == key:
                return st
        found = [st for st in self.stages if st.name == key]
        if len(found) == 1:
            return found[0]
        groups = ", ".join(st.group for st in self.stages)
        if found:
            raise KeyError(f"sample {self.name} has {len(found)} stages named {key!r}: name "
                           f"one by its group ({groups}) or index")
        raise KeyError(f"sample {self.name} has no stage {key!r}; its stages: {groups}")

    def concat(self, name: str) -> UnitArray:
        """Variable ``name`` over every stage that produced output, joined in order (the
        last point of a stage and the first of the next are the same state)."""
        ran = [st for st in self.stages if st.n_points and name in st]
        if not ran:
            raise KeyError(f"sample {self.name}: no stage has {name!r}")
        first = ran[0][name]
        return UnitArray(np.concatenate([np.asarray(st[name]) for st in ran]), first.name,
                         first.units, first.description)


#: the order of scalar columns (the package's list of outputs first)
def _ordered(names) -> list[str]:
    from gsh_lab.observables import VARIABLES

    names = set(names)
    return [k for k in VARIABLES if k in names] + sorted(names - set(VARIABLES))


class Result:
    """One result in memory: a ``gsh-lab run`` file or one run of a sweep file.

    Samples by name (``res["dense"]``, ``res.samples``), file attributes (``attrs``, and
    the groups' as ``parameters``, ``model``, ``solver``), status, and views as a
    pandas DataFrame or an xarray Dataset. Made by :func:`open_result` and
    :func:`gsh_lab.run`.
    """

    def __init__(self, tree: _Tree, path: Path | None = None, run_id: str | None = None,
                 image: bytes | None = None):
        self._tree = tree
        self.path = path
        self.run_id = run_id
        self._image = image  # the HDF5 file image of a result made in memory (gsh_lab.run)
        self.attrs: dict = tree.attrs
        self.model: dict = tree.group("model").attrs
        self.solver: dict = tree.group("solver").attrs
        par = tree.group("parameters").attrs
        meta = {"units", "provenance", "set_name", "set_source", "set_meta", "set_text",
                "rho_lp_over_rho_cp"}
        self.parameters = Parameters({k: v for k, v in par.items() if k not in meta})
        self.parameters.units = _json(par.get("units"), {})
        self.parameters.provenance = _json(par.get("provenance"), {})
        self.parameters.set_name = str(par.get("set_name", ""))
        self.parameters.set_source = str(par.get("set_source", ""))
        runs = tree.group("runs")
        self.samples: dict[str, Sample] = {n: Sample(self, n, runs.groups[n]) for n in runs.groups}

    def __repr__(self) -> str:
        where = f"{self.path.name}" if self.path else "in memory"
        if self.run_id:
            where += f", run {self.run_id}"
        return (f"<Result {self.protocol_name} ({where}): {self.status}; set "
                f"{self.parameters.set_name}, level {self.level}; samples "
                f"{', '.join(self.samples) or 'none'}>")

    # --- attributes --------------------------------------------------------------------
    @property
    def status(self) -> str:
        """``ok`` or ``breakdown`` (a sweep run without a result: ``invalid``/``error``,
        see ``attrs['sweep_reason']``)."""
        return str(self.attrs.get("sweep_status") if not self.samples and
                   "sweep_status" in self.attrs else self.attrs.get("status", ""))

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def protocol_name(self) -> str:
        return str(self.attrs.get("protocol_name", ""))

    @property
    def protocol_text(self) -> str:
        return str(self.attrs.get("protocol_text", ""))

    @property
    def level(self) -> str:
        """The model level (``/model`` level); :attr:`Stage.level` per stage."""
        return str(self.model.get("level", ""))

    @property
    def level_reason(self) -> str:
        return str(self.model.get("level_reason", ""))

    @property
    def warnings(self) -> list[str]:
        return _json(self.attrs.get("warnings"), [])

    @property
    def sweep_values(self) -> dict:
        """A sweep run's varied values ``{key: value as put into the protocol}``."""
        return _json(self.attrs.get("sweep_values"), {})

    # --- samples -----------------------------------------------------------------------
    def __getitem__(self, name: str) -> Sample:
        try:
            return self.samples[name]
        except KeyError:
            raise KeyError(f"no sample {name!r}; samples: {', '.join(self.samples)}") from None

    def __iter__(self) -> Iterator[Sample]:
        return iter(self.samples.values())

    def __len__(self) -> int:
        return len(self.samples)

    def stages(self) -> Iterator[Stage]:
        """Every stage of every sample, sample by sample."""
        for sample in self.samples.values():
            yield from sample.stages

    # --- views -------------------------------------------------------------------------
    def _columns(self, stages: list[Stage]) -> list[str]:
        names = set()
        for st in stages:
            names |= {k for k, (v, _) in st._data.items() if np.ndim(v) == 1}
        return _ordered(names)

    def _select(self, samples=None, stages=None) -> list[Stage]:
        out = []
        for sample in self.samples.values():
            if samples is not None and sample.name not in samples:
                continue
            for st in sample.stages:
                if st.n_points and (stages is None or st.group in stages or st.name in stages):
                    out.append(st)
        return out

    def to_dataframe(self, samples=None, stages=None):
        """A pandas DataFrame in long format: one row per output point, columns
        ``sample``, ``stage`` (its name), ``stage_index``, then ``time`` and every other
        scalar output (NaN where a stage lacks one), SI and compression-positive.

        ``df.attrs['units']`` maps each column to its unit. ``samples``/``stages``:
        only these (names; stages also by group name). Needs ``gsh-lab[pandas]``.
        """
        pd = require("pandas", "pandas")
        chosen = self._select(samples, stages)
        columns = self._columns(chosen)
        blocks = []
        for st in chosen:
            n = st.n_points
            block = {"sample": np.full(n, st.sample.name, dtype=object),
                     "stage": np.full(n, st.name, dtype=object),
                     "stage_index": np.full(n, st.index if st.index is not None else -1)}
            for c in columns:
                block[c] = np.asarray(st._data[c][0], dtype=float) if c in st else np.full(n,
                                                                                        np.nan)
            blocks.append(pd.DataFrame(block))
        df = (pd.concat(blocks, ignore_index=True) if blocks else
              pd.DataFrame({c: [] for c in ["sample", "stage", "stage_index", *columns]}))
        df.attrs["units"] = {"sample": "", "stage": "", "stage_index": "",
                             **{c: self._unit(c, chosen) for c in columns}}
        df.attrs["source"] = str(self.path) if self.path else "in memory"
        if self.run_id:
            df.attrs["run_id"] = self.run_id
        return df

    def _unit(self, name: str, stages: list[Stage]) -> str:
        for st in stages:
            if name in st:
                return st[name].units
        return ""

    def to_xarray(self):
        """An xarray Dataset: every output point along one dimension ``point``, indexed
        by ``(sample, stage_index, step)`` (``ds.sel(sample="dense")``), with the
        coordinates ``stage`` (name) and ``time``; every scalar output a ``(point,)``
        variable and every tensor a ``(point, row, col)`` one, each with its ``units``
        and ``description``; the file's scalar attributes as the Dataset's. Needs
        ``gsh-lab[xarray]``."""
        xr = require("xarray", "xarray")
        pd = require("pandas", "xarray")
        chosen = self._select()
        scalars = self._columns(chosen)
        tensors = sorted({k for st in chosen for k, (v, _) in st._data.items() if np.ndim(v) == 3})
        sample_l, stage_i, step, stage_n = [], [], [], []
        for st in chosen:
            n = st.n_points
            sample_l += [st.sample.name] * n
            stage_i += [st.index if st.index is not None else -1] * n
            stage_n += [st.name] * n
            step += list(range(n))
        index = pd.MultiIndex.from_arrays([sample_l, stage_i, step],
                                          names=("sample", "stage_index", "step"))
        coords = xr.Coordinates.from_pandas_multiindex(index, "point")
        data_vars = {}
        for name in scalars:
            if name == "time":
                continue
            values = np.concatenate([np.asarray(st._data[name][0], dtype=float) if name in st
                                     else np.full(st.n_points, np.nan) for st in chosen]) \
                if chosen else np.zeros(0)
            data_vars[name] = ("point", values, self._var_attrs(name, chosen))
        for name in tensors:
            values = np.concatenate([np.asarray(st._data[name][0], dtype=float) if name in st
                                     else np.full((st.n_points, 3, 3), np.nan) for st in chosen])
            data_vars[name] = (("point", "row", "col"), values, self._var_attrs(name, chosen))
        ds = xr.Dataset(data_vars, coords=coords)
        time = (np.concatenate([np.asarray(st._data["time"][0], dtype=float) for st in chosen])
                if chosen else np.zeros(0))
        ds = ds.assign_coords(stage=("point", np.array(stage_n, dtype=object)),
                              time=("point", time, self._var_attrs("time", chosen)))
        if tensors:
            ds = ds.assign_coords(row=["x", "y", "z"], col=["x", "y", "z"])
        for key, value in self.attrs.items():
            if isinstance(value, (str, int, float, bool)):
                ds.attrs[key] = value
        ds.attrs["level"] = self.level
        ds.attrs["parameter_set"] = self.parameters.set_name
        if self.run_id:
            ds.attrs["run_id"] = self.run_id
        return ds

    def _var_attrs(self, name: str, stages: list[Stage]) -> dict:
        for st in stages:
            if name in st:
                a = st._data[name][1]
                return {"units": str(a.get("units", "")),
                        "description": str(a.get("description", ""))}
        return {}

    # --- files and plots ---------------------------------------------------------------
    def save(self, path: str | Path, overwrite: bool = False) -> Path:
        """Write a result made in memory (``gsh_lab.run`` without ``output``) to ``path``:
        the file ``output=path`` would have written (atomically; an existing file only with
        ``overwrite``)."""
        from gsh_lab.fileio import atomic_write

        path = Path(path)
        if self._image is None:
            raise InputError("only a result made in memory (gsh_lab.run without output=) "
                             "can be saved; this one is read from a file already", str(path))
        if path.exists() and not overwrite:
            raise InputError("exists; pass overwrite=True to replace it", str(path))
        atomic_write(path, self._image)
        return path

    def _runs(self) -> dict:
        """What ``gsh_lab.result.hdf5.read_result`` gives: ``{sample: [(group, attrs, data)]}``."""
        return {sample.name: [(st.group, dict(st.attrs), {k: v for k, (v, _) in st._data.items()})
                              for st in sample.stages] for sample in self.samples.values()}

    def runs_and_info(self) -> tuple[dict, dict]:
        """The result as ``(runs, info)``, what ``gsh_lab.result.hdf5.read_result`` and
        ``gsh_lab.result.export.provenance`` give (the plotting and export functions' input)."""
        from gsh_lab.result.export import provenance_of

        return self._runs(), provenance_of(_AttrView(self._tree), self.run_id or "")

    def plot(self, path: str | Path, kind: str = "auto", **options) -> Path:
        """Draw the standard plots to ``path`` (as ``gsh-lab plot``; options: ``x``, ``y``,
        ``title``, ``logx``, ``logy``, ``dpi``)."""
        from gsh_lab.result.plot import draw

        runs, info = self.runs_and_info()
        return draw(runs, info, path, kind=kind, **options)


class _AttrView:
    """``root.attrs`` and ``root[group].attrs`` of a :class:`_Tree`, as
    :func:`gsh_lab.result.export.provenance_of` reads them."""

    def __init__(self, tree: _Tree):
        self.attrs = tree.attrs
        self._tree = tree

    def __contains__(self, name):
        return name in self._tree.groups

    def __getitem__(self, name):
        return _AttrView(self._tree.groups[name])


@contextmanager
def open_hdf5(path: Path, expected: str):
    """``with open_hdf5(path, "a gsh-lab result file") as f:`` the HDF5 file ``path``, open
    for reading; InputError (one line naming the file) for a missing file, a folder, a file
    that is not HDF5, or one that cannot be read (``expected``: what it should have been)."""
    import h5py

    path = Path(path)
    if not path.exists():
        raise InputError("no such file", str(path))
    if path.is_dir():
        raise InputError(f"is a folder, not {expected}", str(path))
    if not h5py.is_hdf5(path):
        raise InputError(f"not an HDF5 file (expected {expected})", str(path))
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise InputError(f"not a readable HDF5 file ({exc})", str(path)) from None
    with f:
        try:
            yield f
        except OSError as exc:
            raise InputError(f"not a readable HDF5 file ({exc})", str(path)) from None


def open_result(path: str | Path, run: str | int | None = None) -> Result:
    """Read a result file (``gsh-lab run``, or :func:`gsh_lab.run` with ``output``), or
    with ``run`` one run of a sweep file (either layout; the id ``'0042'`` or the index
    ``42``), into a :class:`Result`.

    Raises :class:`~gsh_lab.errors.InputError` (one line naming the file) for a missing,
    foreign or unreadable file, a format version this gsh-lab does not read, datasets
    that are not a result's (:func:`gsh_lab.result.hdf5.check_runs`, as every reader
    checks them), a sweep file without ``run``, or an unknown run.
    """
    from gsh_lab.result.hdf5 import check_result_file
    from gsh_lab.result.layout import FORMAT
    from gsh_lab.result.sweepfile import SWEEP_FORMAT, find_run

    path = Path(path)
    with open_hdf5(path, "a gsh-lab result or sweep file") as f:
        fmt = f.attrs.get("format")
        if fmt == FORMAT:
            if run is not None:
                raise InputError("only a sweep file has runs to choose from; this is a "
                                 "result file", str(path), "run")
            try:
                check_result_file(f, path)
            except ValueError as exc:
                raise InputError(str(exc)) from None
            return _checked(Result(_Tree.from_h5(f), path), str(path))
        if fmt != SWEEP_FORMAT:
            raise InputError(f"not a gsh-lab result or sweep file (format {fmt!r})", str(path))
        if run is None:
            raise InputError(f"a sweep file of {f.attrs.get('n_runs')} runs: name one with "
                             "run=ID (or read the whole sweep with gsh_lab.open_sweep)",
                             str(path))
        try:
            node = find_run(f, run)
        except KeyError as exc:
            raise InputError(str(exc.args[0]), str(path), "run") from None
        except ValueError as exc:
            raise InputError(str(exc), str(path), "run") from None
    tree = _Tree.from_node(node)
    run_id = str(tree.attrs.get("run_id", run))
    return _checked(Result(tree, path, run_id), f"{path}: run {run_id}")


def _checked(result: Result, where: str) -> Result:
    """``result``, once its datasets are checked as every reader checks them."""
    from gsh_lab.result.hdf5 import check_runs

    try:
        check_runs(result._runs(), where)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    return result


def result_from_run(run_result, command: list[str] | None = None,
                    comparison: dict | None = None) -> Result:
    """A :class:`Result` of a :class:`gsh_lab.lab.RunResult` made in memory: written by
    the same :func:`~gsh_lab.result.hdf5.write_result_group` as a result file (into an
    in-memory HDF5 file, kept for :meth:`Result.save`) and read back."""
    from gsh_lab.fileio import hdf5_image
    from gsh_lab.result.hdf5 import write_result_group

    trees = []

    def fill(f):
        write_result_group(f, run_result, command, comparison)
        trees.append(_Tree.from_h5(f))

    image = hdf5_image(fill)  # the bytes gsh_lab.result.hdf5.write_result writes
    return Result(trees[0], None, None, image)
