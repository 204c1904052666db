"""HDF5 result files: one file per invocation, written atomically.

The layout (also printed by ``gsh-lab --help`` and in ``docs/hdf5-layout.md``)
is the :data:`gsh_lab.result.layout.LAYOUT` text; a test keeps the three in step.
"""

from __future__ import annotations

import datetime as _dt
import json
import sys
from pathlib import Path

import numpy as np

from gsh_lab import __version__
from gsh_lab.observables import VARIABLES
from gsh_lab.result.layout import FORMAT, FORMAT_VERSION, LAYOUT  # noqa: F401


def _json(obj) -> str:
    return json.dumps(obj, sort_keys=True, default=str)


def _stage_attrs(stage) -> dict:
    spec = stage.spec
    return {
        "status": stage.status,
        "message": stage.message,
        "event": stage.event or "",
        "controls": _json(
            {c: {"kind": ctl.kind, "value": ctl.value,
                 **({"stiffness": ctl.stiffness} if getattr(ctl, "stiffness", None) else {})}
             for c, ctl in (((m.measure, m.control) for m in spec.measures)
                            if getattr(spec, "measures", ()) else zip("xyz", spec.controls))}
        ),
        "duration": spec.duration if spec.duration is not None else np.nan,
        "until": _json([vars(c) for c in spec.until]),
        "T_a": spec.T_a,
        "shear": _json(vars(spec.shear) if getattr(spec, "shear", None) else None),
        "outputs": _json(list(getattr(spec, "outputs", ()))),
    }


_PARAMETER_JSON: list = [None, None]  # the last ParameterSet written, and its JSON texts


def _parameter_json(params) -> tuple[str, str, str]:
    """The JSON texts of a parameter set's units, provenance and meta. A sweep writes
    the same (immutable) set for many runs: the last one's texts are kept."""
    if _PARAMETER_JSON[0] is not params:
        info = json.loads(params.to_json())
        _PARAMETER_JSON[:] = [params, (_json(info["units"]), _json(info["provenance"]),
                                       _json(params.meta))]
    return _PARAMETER_JSON[1]


def _element(scene) -> str:
    """``tensor`` if the scene runs on the full-tensor element (simple shear), else
    ``principal`` (fixed principal axes)."""
    from gsh_lab.models.tensor import uses_tensor_element

    return "tensor" if uses_tensor_element(scene.stages) else "principal"


def write_result(path: str | Path, result, command: list[str] | None = None,
                 comparison: dict | None = None) -> Path:
    """Write ``result`` (a :class:`gsh_lab.lab.RunResult`) to ``path`` atomically.

    The file is built in memory (the HDF5 core driver) and its bytes written to a
    temporary name in the same folder and renamed (:func:`gsh_lab.fileio.write_hdf5`):
    an interrupted run never leaves a broken file under ``path``, and a full disk gives
    a :class:`~gsh_lab.errors.WriteError` (HDF5 writing to a real file would crash the
    process). It costs a copy of the file's bytes in memory (see docs/hdf5-layout.md).
    """
    from gsh_lab.fileio import write_hdf5

    return write_hdf5(path, lambda f: write_result_group(f, result, command, comparison))


def write_result_group(f, result, command: list[str] | None = None,
                       comparison: dict | None = None) -> None:
    """Write ``result`` into the open h5py group ``f`` with the layout of a result file.

    :func:`write_result` calls it on the root of a new file; ``gsh-lab sweep`` calls it
    on one group per run, so every run of a sweep has the layout of a standalone file.
    """
    scene = result.scene
    f.attrs["format"] = FORMAT
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["gsh_lab_version"] = __version__
    f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    f.attrs["protocol_name"] = scene.protocol.name
    f.attrs["protocol_file"] = scene.protocol.source
    f.attrs["protocol_text"] = scene.protocol.text
    f.attrs["command"] = " ".join(command if command is not None else sys.argv)
    f.attrs["status"] = "ok" if result.ok else "breakdown"
    f.attrs["warnings"] = _json(scene.warnings)
    f.attrs["wall_time"] = result.wall_time

    g = f.create_group("parameters")
    g.attrs.update(scene.params.values)  # one call: a dict-like sink takes it at once
    units, provenance, meta = _parameter_json(scene.params)
    g.attrs["units"] = units
    g.attrs["provenance"] = provenance
    g.attrs["set_name"] = scene.params.name
    g.attrs["set_source"] = scene.params.source
    g.attrs["set_meta"] = meta
    g.attrs["set_text"] = scene.params.text
    g.attrs["rho_lp_over_rho_cp"] = scene.params.rho_lp_ratio

    g = f.create_group("model")
    g.attrs["level"] = scene.level.name
    g.attrs["level_reason"] = scene.level_reason
    stage_levels = getattr(scene, "stage_levels", None) or ()
    g.attrs["levels"] = _json([sl.name for sl in stage_levels] if stage_levels
                              else [scene.level.name] * len(scene.stages))
    g.attrs["levels_at_start"] = _json([sl.at_start for sl in stage_levels] if stage_levels
                                       else [False] * len(scene.stages))
    g.attrs["element"] = _element(scene)
    g.attrs["description"] = scene.level.description
    g.attrs["options"] = _json(scene.level.options)

    g = f.create_group("solver")
    g.attrs.update(scene.solver_settings)

    if comparison is not None:
        g = f.create_group("comparison")
        g.attrs["lean_level"] = comparison["lean"]
        g.attrs["rich_level"] = comparison["rich"] or ""
        g.attrs["wall_ratio"] = comparison["wall_ratio"]
        g.attrs["nfev_ratio"] = comparison["nfev_ratio"]
        g.attrs["note"] = comparison["note"]
        g.attrs["differences"] = _json(comparison["differences"])
        g.attrs["stages"] = _json(comparison.get("stages", []))

    runs = f.create_group("runs")
    for sample in result.samples:
        plan = sample.plan
        rg = runs.create_group(plan.spec.name)
        rg.attrs["status"] = "ok" if sample.ok else "breakdown"
        rg.attrs["preparation"] = plan.spec.preparation
        rg.attrs["density_spec"] = _json(vars(plan.spec.density))
        rg.attrs["density_ratio0"] = plan.x0
        rg.attrs["void_ratio0"] = plan.void_ratio0
        rg.attrs["stress0"] = np.array(plan.spec.stress)
        rg.attrs["T_g0"] = float(plan.y0[6]) if len(plan.y0) > 6 else np.nan
        sg = rg.create_group("stages")
        for stage in sample.stages:
            name = f"{stage.index:02d}_{stage.spec.name}"
            st = sg.create_group(name)
            st.attrs.update(_stage_attrs(stage))
            st.attrs.update({k: v if not isinstance(v, (list, dict)) else _json(v)
                             for k, v in stage.stats.items()})
            many = getattr(st, "create_datasets", None)  # a sweep's recorder: all at once
            if many is not None:
                many({k: (np.asarray(arr, dtype=float), _dataset_attrs(k))
                      for k, arr in stage.data.items()})
                continue
            for k, arr in stage.data.items():
                ds = st.create_dataset(k, data=np.asarray(arr, dtype=float))
                attrs = _dataset_attrs(k)
                if attrs:
                    ds.attrs.update(attrs)


def _dataset_attrs(name: str) -> dict:
    """A result dataset's attributes (units, description), one dict per name."""
    found = _DATASET_ATTRS.get(name)
    if found is None:
        if name in VARIABLES:
            found = {"units": VARIABLES[name][1], "description": VARIABLES[name][2]}
        elif name in _TENSORS:
            found = dict(zip(("units", "description"), _TENSORS[name]))
        else:
            found = {}
        _DATASET_ATTRS[name] = found
    return found


_DATASET_ATTRS: dict = {}

_TENSORS = {
    "strain": ("1", "log strain tensor (diagonal in fixed principal axes; the integral of "
               "-v_ij on the tensor element), compression-positive"),
    "stress": ("Pa", "total stress tensor (diagonal in fixed principal axes), "
               "compression-positive"),
    "elastic_strain": ("1", "principal elastic strain tensor -u_ij, compression-positive"),
    "strain_rate": ("1/s", "principal rate of deformation -v_ij, compression-positive"),
}


def read_result(path: str | Path) -> dict:
    """Read a result file into ``{sample: [(stage_name, attrs, {dataset: array})]}``.

    Raises ``ValueError`` (one line) for a file that is not a result file this version
    reads, or whose datasets are not a result's (:func:`check_runs`).
    """
    import h5py

    with h5py.File(path, "r") as f:
        check_result_file(f, path)
        runs = read_result_group(f)
    check_runs(runs, str(path))
    return runs


def check_result_file(f, name) -> None:
    """The open h5py file ``f`` must be a result file of a format version this gsh-lab
    reads, with its ``/runs`` group; ``ValueError`` (one line naming ``name``) if not.
    Every reader of result files calls it first, then :func:`check_runs` on what it read."""
    import h5py

    if f.attrs.get("format") != FORMAT:
        raise ValueError(f"{name}: not a gsh-lab result file")
    version = f.attrs.get("format_version")
    if not isinstance(version, (int, np.integer)) or not 1 <= version <= FORMAT_VERSION:
        shown = version.item() if isinstance(version, np.generic) else version
        raise ValueError(f"{name}: result file format version {shown!r}; this gsh-lab "
                         f"({__version__}) reads version {FORMAT_VERSION}")
    if "runs" not in f or not isinstance(f["runs"], h5py.Group):
        raise ValueError(f"{name}: a result file without its /runs group")


def read_result_group(f) -> dict:
    """Like :func:`read_result`, for an open group with the layout of a result file
    (the root of a result file, or ``/runs/<id>`` of a sweep file)."""
    out: dict = {}
    for sample, rg in f["runs"].items():
        stages = []
        if "stages" not in rg:
            raise ValueError(f"runs/{sample}: no stages group")
        for name in sorted(rg["stages"]):
            st = rg["stages"][name]
            stages.append((name, dict(st.attrs), {k: st[k][()] for k in st}))
        out[sample] = stages
    return out


#: datasets every stage of a result holds
REQUIRED = ("time", "q")


def check_runs(runs: dict, where: str) -> None:
    """Check what :func:`read_result` read before anyone uses it: every stage that ran
    (all but the skipped ones, which hold no dataset) holds :data:`REQUIRED`; every
    dataset is a float array with one row per output time
    (scalars ``(n,)``, tensors ``(n, 3, 3)``); ``time`` and ``q`` are not all NaN (a stage
    with output points). Raises ``ValueError`` naming the sample, stage and dataset."""
    for sample, stages in runs.items():
        for name, attrs, data in stages:
            here = f"{where}: runs/{sample}/stages/{name}"
            if not data and attrs.get("status") == "skipped":
                continue
            for k in REQUIRED:
                if k not in data:
                    raise ValueError(f"{here}: no '{k}' dataset")
            n = np.shape(data["time"])[0] if np.ndim(data["time"]) == 1 else -1
            for k, arr in data.items():
                arr = np.asarray(arr)
                shape_ok = arr.shape == (n,) or (arr.ndim == 3 and arr.shape == (n, 3, 3))
                if arr.dtype.kind != "f" or not shape_ok or n < 1:
                    raise ValueError(f"{here}/{k}: {arr.dtype} array of shape {arr.shape}; a "
                                     f"result holds float64 arrays of {max(n, 1)} output "
                                     "points ((n,) or (n, 3, 3))")
            for k in REQUIRED:
                if not np.isfinite(data[k]).any():
                    raise ValueError(f"{here}/{k}: no finite value")
