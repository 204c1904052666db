"""Calibration: adjust chosen material parameters to measured tests by least squares.

The model runs through the library, as ``gsh-lab run`` does: the tests'
initial states become a protocol (:mod:`gsh_lab.experiments.protocol`), and
every evaluation builds the scene with the trial values as parameter overrides
(:func:`gsh_lab.scene.build.build_scene`) and runs it
(:func:`gsh_lab.lab.run_scene`), by default on the hypoplastic level.

Residuals (what is minimised)
-----------------------------
For each test, on ``grid_points`` (default 41) equally spaced logarithmic
axial strains over the test's **measured** range, both curves interpolated
linearly::

    r_q     = (q_sim - q_meas) / q_scale                          (q_scale default 100 kPa)
    r_eps_v = eps_v_weight (eps_v_sim - eps_v_meas) / eps_v_scale  (eps_v_scale 1 %, weight 1)

``cost = 1/2 sum r^2`` over all tests (``scipy.optimize.least_squares``,
``trf`` with the bounds). A simulation that stops early (yield surface,
``rho_lp``) is held at its last value beyond the strain it reached, so the
misfit of the missing part still counts and the residual vector keeps its
length; the stage's status is reported. Trial values the scene refuses (an
initial state outside the density window, ``alpha >= 1``) give the residuals
of a zero simulated curve, a large but finite cost.

The parameters are fitted in units of their start values (``x = value /
start``), so ``B0`` in Pa and a ratio of order 1 are scaled alike; the
Jacobian is by forward differences with relative step ``diff_step`` (default
1e-3: well above the integration noise of ``rtol`` 1e-5).

Uncertainty
-----------
``cov = s^2 (J^T J)^-1`` with ``s^2 = 2 cost/(m - n)`` (``m`` residuals, ``n``
parameters) and ``J`` the Jacobian at the solution, converted back to the
parameters' units; the standard uncertainty is ``sqrt(diag(cov))``. The grid
residuals of neighbouring strains are correlated (smooth model error,
digitised curves), so this is a lower bound, and it means nothing for a value
that ends on a bound (flagged ``at_bound``).
"""

from __future__ import annotations

import datetime as _dt
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from gsh_lab.errors import InputError
from gsh_lab.experiments.data import Dataset, LabTest, load_column_mapping, read_dataset
from gsh_lab.experiments.metrics import (
    CurveMetrics,
    SimulatedCurve,
    compare_curves,
    curves_from_run,
    interpolate,
    overall,
)
from gsh_lab.experiments.protocol import DENSITY_FROM, protocol_for_tests, sample_name
from gsh_lab.material.parameters import SPECS, ParameterSet, canonical_name
from gsh_lab.units import SI_UNIT, format_quantity, parse_quantity

DEFAULTS = {
    "grid_points": 41,
    "q_scale": 100e3,
    "eps_v_scale": 1e-2,
    "eps_v_weight": 1.0,
    "rtol": 1e-5,
    "level": "hypoplastic",
    "method": "LSODA",  # see gsh_lab.experiments.protocol.DEFAULT_METHOD
    "density_from": "void_ratio",
    "max_nfev": 40,
    "diff_step": 1e-3,
    "ftol": 1e-6,
    "xtol": 1e-6,
}


@dataclass(frozen=True)
class FitParameter:
    """A parameter to adjust: start value and bounds in SI."""

    name: str
    start: float
    lower: float
    upper: float

    @property
    def unit(self) -> str:
        return SI_UNIT[SPECS[self.name].dimension]


@dataclass
class FitSpec:
    """What to fit to what (a ``fits/*.yaml`` file, see :func:`parse_fit_spec`)."""

    data: str
    tests: list[str]
    parameter_set: str
    parameters: list[FitParameter]
    fixed: dict[str, object] = field(default_factory=dict)
    columns: str | None = None
    name: str | None = None
    source: str = "fit"
    base_dir: Path | None = None
    options: dict = field(default_factory=lambda: dict(DEFAULTS))


_TOP = ("data", "columns", "tests", "parameter_set", "fixed", "parameters", "residuals",
        "solver", "least_squares", "density_from", "name", "description")


def _resolve(path: str, base_dir: Path | None) -> str:
    p = Path(path)
    if base_dir is not None and not p.is_absolute() and (base_dir / p).exists():
        return str(base_dir / p)
    return path


def parse_fit_spec(data: object, source: str = "fit", base_dir: Path | None = None) -> FitSpec:
    """Validate a fit file (parsed YAML). Example (``fits/karlsruhe_set_I.yaml``)::

        data: karlsruhe_fine_sand_drained   # shipped data file, or a path (relative to here)
        tests: [TMD4, TMD9, TMD14]
        parameter_set: I
        parameters:
          B0: {lower: 0.2 GPa, upper: 20 GPa}          # start: the set's value
          lambda_over_lambda1: {start: 3.8, lower: 0.5, upper: 20}
        residuals: {grid_points: 41, q_scale: 100 kPa, eps_v_scale: 1 %, eps_v_weight: 1}
        solver: {rtol: 1e-5, level: hypoplastic}
        least_squares: {max_nfev: 40, diff_step: 1e-3}
    """
    if not isinstance(data, dict):
        raise InputError("a fit file must be a mapping", source)
    for key in data:
        if key not in _TOP:
            raise InputError(f"unknown key '{key}'; expected one of: {', '.join(_TOP)}",
                             source, str(key))
    for key in ("data", "parameters"):
        if key not in data:
            raise InputError(f"missing '{key}'", source)
    opts = dict(DEFAULTS)
    pset = str(data.get("parameter_set", "I"))
    from gsh_lab.material.parameters import load_parameter_set

    try:
        base = load_parameter_set(pset, base_dir)
    except InputError as exc:
        raise InputError(exc.message, source, "parameter_set") from None
    fixed = data.get("fixed") or {}
    if not isinstance(fixed, dict):
        raise InputError("expected a mapping {name: value}", source, "fixed")
    try:
        if fixed:
            base = base.with_overrides(fixed, source)
    except InputError as exc:
        raise InputError(exc.message, source, f"fixed.{exc.path}" if exc.path else "fixed") \
            from None
    params_node = data["parameters"]
    if not isinstance(params_node, dict) or not params_node:
        raise InputError("expected a mapping {name: {start, lower, upper}}", source, "parameters")
    parameters = []
    for key, node in params_node.items():
        path = f"parameters.{key}"
        name = canonical_name(str(key), source, path)
        if name in fixed or any(p.name == name for p in parameters):
            raise InputError(f"'{name}' is given twice (parameters or fixed)", source, path)
        node = node or {}
        if not isinstance(node, dict) or set(node) - {"start", "lower", "upper"}:
            raise InputError("expected {start: ..., lower: ..., upper: ...}", source, path)
        dim = SPECS[name].dimension
        if name not in base.values and "start" not in node:
            raise InputError(f"set '{base.name}' has no {name}: give 'start'", source, path)
        start = (parse_quantity(node["start"], dim, f"{path}.start") if "start" in node
                 else base.values[name])
        try:
            lower = parse_quantity(node["lower"], dim, f"{path}.lower")
            upper = parse_quantity(node["upper"], dim, f"{path}.upper")
        except KeyError as exc:
            raise InputError(f"missing bound '{exc.args[0]}'", source, path) from None
        except InputError as exc:
            raise InputError(exc.message, source, exc.path) from None
        if not lower < start < upper:
            raise InputError(f"start {start:g} must lie strictly inside (lower, upper) = "
                             f"({lower:g}, {upper:g})", source, path)
        if start == 0.0:
            raise InputError("start must not be 0 (the fit works in units of the start "
                             "value)", source, path)
        parameters.append(FitParameter(name, start, lower, upper))
    res = data.get("residuals") or {}
    sol = data.get("solver") or {}
    lsq = data.get("least_squares") or {}
    for block, node, allowed in (("residuals", res, ("grid_points", "q_scale", "eps_v_scale",
                                                     "eps_v_weight")),
                                 ("solver", sol, ("rtol", "level", "method")),
                                 ("least_squares", lsq, ("max_nfev", "diff_step", "ftol",
                                                         "xtol"))):
        if not isinstance(node, dict):
            raise InputError("expected a mapping", source, block)
        for k in node:
            if k not in allowed:
                raise InputError(f"unknown key '{k}'; expected one of: {', '.join(allowed)}",
                                 source, f"{block}.{k}")
    try:
        if "grid_points" in res:
            opts["grid_points"] = int(res["grid_points"])
            if opts["grid_points"] < 2:
                raise InputError("needs at least 2 points", path="residuals.grid_points")
        if "q_scale" in res:
            opts["q_scale"] = parse_quantity(res["q_scale"], "pressure", "residuals.q_scale")
        if "eps_v_scale" in res:
            opts["eps_v_scale"] = parse_quantity(res["eps_v_scale"], "strain",
                                                 "residuals.eps_v_scale")
        if "eps_v_weight" in res:
            opts["eps_v_weight"] = parse_quantity(res["eps_v_weight"], "dimensionless",
                                                  "residuals.eps_v_weight")
        for k in ("q_scale", "eps_v_scale"):
            if not opts[k] > 0:
                raise InputError("must be positive", path=f"residuals.{k}")
        if not opts["eps_v_weight"] >= 0:
            raise InputError("must not be negative", path="residuals.eps_v_weight")
        if "rtol" in sol:
            opts["rtol"] = parse_quantity(sol["rtol"], "dimensionless", "solver.rtol")
        for k in ("level", "method"):
            if k in sol:
                opts[k] = str(sol[k])
        for k in ("diff_step", "ftol", "xtol"):
            if k in lsq:
                opts[k] = parse_quantity(lsq[k], "dimensionless", f"least_squares.{k}")
        if "max_nfev" in lsq:
            opts["max_nfev"] = int(lsq["max_nfev"])
    except (TypeError, ValueError) as exc:
        raise InputError(f"bad value: {exc}", source) from None
    except InputError as exc:
        raise InputError(exc.message, source, exc.path) from None
    dens = data.get("density_from", DEFAULTS["density_from"])
    if dens not in DENSITY_FROM:
        raise InputError(f"expected one of {', '.join(DENSITY_FROM)}", source, "density_from")
    opts["density_from"] = dens
    tests = data.get("tests") or []
    if not isinstance(tests, list) or not all(isinstance(t, (str, int)) for t in tests):
        raise InputError("expected a list of test ids", source, "tests")
    columns = data.get("columns")
    return FitSpec(
        data=_resolve(str(data["data"]), base_dir), tests=[str(t) for t in tests],
        parameter_set=pset, parameters=parameters, fixed=dict(fixed),
        columns=_resolve(str(columns), base_dir) if columns else None,
        name=data.get("name"), source=source, base_dir=base_dir, options=opts)


def load_fit_spec(path: str | Path) -> FitSpec:
    from gsh_lab.yamlio import read_yaml_file

    path = Path(path)
    data, _ = read_yaml_file(path)
    return parse_fit_spec(data, str(path), path.parent)


# ---------------------------------------------------------------------------------------------
# the model as a function of the parameters
# ---------------------------------------------------------------------------------------------

def _override_value(name: str, value: float):
    dim = SPECS[name].dimension
    if dim in ("dimensionless", "strain"):
        return float(value)
    return f"{float(value)!r} {SI_UNIT[dim]}"


def simulate(protocol, values: dict[str, float], fixed: dict | None = None,
             level: str = "hypoplastic", rtol: float = 1e-5) -> dict[str, SimulatedCurve]:
    """Run ``protocol`` with parameter ``values`` (SI) set; ``{sample: SimulatedCurve}``.

    Raises InputError if the scene refuses the values.
    """
    from gsh_lab.lab import run_scene
    from gsh_lab.scene.build import build_scene

    overrides = dict(fixed or {})
    overrides.update({n: _override_value(n, v) for n, v in values.items()})
    scene = build_scene(protocol, overrides=overrides, level=level, rtol=rtol)
    return curves_from_run(run_scene(scene))


def grid_residuals(test: LabTest, sim: SimulatedCurve | None, grid_points: int,
                   q_scale: float, eps_v_scale: float, eps_v_weight: float):
    """``(r_q, r_eps_v)`` of one test on its measured grid (module docstring)."""
    grid = np.linspace(test.eps_a[0], test.eps_a[-1], grid_points)
    q_meas = interpolate(grid, test.eps_a, test.q)
    v_meas = interpolate(grid, test.eps_a, test.eps_v)
    if sim is None:
        q_sim = v_sim = np.zeros(grid_points)
    else:
        q_sim = interpolate(grid, sim.eps_a, sim.q)
        v_sim = interpolate(grid, sim.eps_a, sim.eps_v)
    r_q = (q_sim - q_meas) / q_scale
    r_v = eps_v_weight * (v_sim - v_meas) / eps_v_scale
    return r_q, np.where(np.isfinite(r_v), r_v, 0.0)  # a missing eps_v counts nothing


@dataclass
class FittedParameter:
    name: str
    value: float
    std: float
    start: float
    lower: float
    upper: float
    at_bound: bool

    @property
    def unit(self) -> str:
        return SI_UNIT[SPECS[self.name].dimension]


@dataclass
class FitResult:
    spec: FitSpec
    dataset: Dataset
    tests: list[LabTest]
    parameters: list[FittedParameter]
    correlation: np.ndarray
    cost: float
    start_cost: float
    n_residuals: int
    evaluations: int
    success: bool
    message: str
    wall_time: float
    per_test: dict[str, dict]  # test_id -> rms of the grid residuals, in kPa / %
    metrics: list[CurveMetrics]
    curves: dict[str, SimulatedCurve]
    params: ParameterSet | None = None

    @property
    def warnings(self) -> list[str]:
        """What makes the numbers less than they seem (stated in the report)."""
        out = []
        stopped = [t for t, r in self.per_test.items() if r["simulation_status"] != "completed"]
        if stopped:
            out.append(
                f"the simulations of {', '.join(stopped)} stop early at the fitted values (held "
                "at their last value beyond): the residuals jump where the stop strain moves, "
                "so the Jacobian uncertainties of the fit are unreliable (likely too small)")
        if any(p.at_bound for p in self.parameters):
            out.append("a parameter ended on a bound: its uncertainty means nothing")
        if not self.success:
            out.append(f"the optimiser did not converge: {self.message}")
        return out

    def to_dict(self) -> dict:
        return {
            "data": self.dataset.source, "tests": [t.test_id for t in self.tests],
            "parameter_set": self.spec.parameter_set, "fixed": {k: str(v) for k, v in
                                                                self.spec.fixed.items()},
            "parameters": [{"name": p.name, "value": p.value, "std": p.std, "unit": p.unit,
                            "start": p.start, "lower": p.lower, "upper": p.upper,
                            "at_bound": p.at_bound} for p in self.parameters],
            "correlation": self.correlation.tolist(),
            "cost": self.cost, "start_cost": self.start_cost, "n_residuals": self.n_residuals,
            "model_evaluations": self.evaluations, "success": self.success,
            "message": self.message, "wall_time_s": self.wall_time,
            "options": {k: v for k, v in self.spec.options.items()},
            "per_test_residuals": self.per_test,
            "metrics": [m.to_dict() for m in self.metrics],
            "overall": overall(self.metrics),
            "warnings": self.warnings,
        }

    def table(self) -> str:
        lines = [f"fit of {', '.join(p.name for p in self.parameters)} to "
                 f"{', '.join(t.test_id for t in self.tests)} ({self.n_residuals} residuals, "
                 f"{self.evaluations} model evaluations, {self.wall_time:.1f} s)",
                 f"  cost {self.start_cost:.6g} -> {self.cost:.6g}; {self.message}"]
        for p in self.parameters:
            dim = SPECS[p.name].dimension
            flag = "  (at a bound: uncertainty meaningless)" if p.at_bound else ""
            lines.append(f"  {p.name:<34s} {format_quantity(p.value, dim):>14s} +- "
                         f"{format_quantity(p.std, dim):<12s} (start "
                         f"{format_quantity(p.start, dim)}){flag}")
        lines.append("  per test (rms of the grid residuals): ")
        for tid, r in self.per_test.items():
            lines.append(f"    {tid:<8s} q {r['rms_q_kPa']:8.2f} kPa   eps_v "
                         f"{r['rms_eps_v_percent']:7.3f} %   {r['simulation_status']}")
        lines += [f"  note: {w}" for w in self.warnings]
        return "\n".join(lines)


def run_fit(spec: FitSpec, progress=None, dataset: Dataset | None = None) -> FitResult:
    """Least-squares fit of ``spec`` (module docstring)."""
    from scipy.optimize import least_squares

    from gsh_lab.material.parameters import load_parameter_set

    opts = spec.options
    if dataset is None:
        mapping = load_column_mapping(spec.columns) if spec.columns else None
        dataset = read_dataset(spec.data, mapping)
    tests = dataset.select(spec.tests)
    protocol = protocol_for_tests(tests, dataset, parameter_set=spec.parameter_set,
                                  density_from=opts["density_from"], rtol=opts["rtol"],
                                  level=opts["level"], method=opts["method"])
    if spec.base_dir is not None:  # a parameter-set path in the fit file is relative to it
        from dataclasses import replace

        protocol = replace(protocol, material=replace(protocol.material,
                                                      base_dir=spec.base_dir))
    names = [p.name for p in spec.parameters]
    scale = np.array([abs(p.start) for p in spec.parameters])
    x0 = np.array([p.start for p in spec.parameters]) / scale
    lo = np.array([p.lower for p in spec.parameters]) / scale
    hi = np.array([p.upper for p in spec.parameters]) / scale
    counter = {"n": 0}
    sample_of = {t.test_id: sample_name(t.test_id) for t in tests}

    def curves_at(x):
        values = dict(zip(names, x * scale))
        try:
            return simulate(protocol, values, spec.fixed, opts["level"], opts["rtol"])
        except InputError:
            return {}

    def residuals(x, keep=None):
        counter["n"] += 1
        curves = curves_at(x)
        parts = []
        for t in tests:
            r_q, r_v = grid_residuals(t, curves.get(sample_of[t.test_id]), opts["grid_points"],
                                      opts["q_scale"], opts["eps_v_scale"], opts["eps_v_weight"])
            parts += [r_q, r_v]
            if keep is not None:
                keep[t.test_id] = (r_q, r_v)
        if keep is not None:
            keep["_curves"] = curves
        if progress:
            progress(counter["n"], dict(zip(names, x * scale)), 0.5 * float(
                np.sum(np.concatenate(parts) ** 2)))
        return np.concatenate(parts)

    start = time.perf_counter()
    r0 = residuals(x0)
    sol = least_squares(residuals, x0, bounds=(lo, hi), method="trf", jac="2-point",
                        diff_step=opts["diff_step"], x_scale=1.0, ftol=opts["ftol"],
                        xtol=opts["xtol"], max_nfev=opts["max_nfev"])
    keep: dict = {}
    r = residuals(sol.x, keep)
    wall = time.perf_counter() - start
    m, n = r.size, len(names)
    J = sol.jac
    s2 = float(r @ r) / max(m - n, 1)
    cov_x = s2 * np.linalg.pinv(J.T @ J)
    std = np.sqrt(np.clip(np.diag(cov_x), 0.0, None)) * scale
    d = np.sqrt(np.clip(np.diag(cov_x), 1e-300, None))
    corr = cov_x / np.outer(d, d)
    fitted = []
    for i, p in enumerate(spec.parameters):
        v = float(sol.x[i] * scale[i])
        at_bound = bool(sol.active_mask[i] != 0) or not (
            p.lower * (1 + 1e-6) < v < p.upper * (1 - 1e-6))
        fitted.append(FittedParameter(p.name, v, float(std[i]), p.start, p.lower, p.upper,
                                      at_bound))
    curves = keep.pop("_curves")
    per_test, metrics = {}, []
    for t in tests:
        r_q, r_v = keep[t.test_id]
        sim = curves.get(sample_of[t.test_id])
        per_test[t.test_id] = {
            "rms_q_kPa": float(np.sqrt(np.mean(r_q ** 2)) * opts["q_scale"] / 1e3),
            "rms_eps_v_percent": float(np.sqrt(np.mean(r_v ** 2)) * opts["eps_v_scale"] * 100
                                       / opts["eps_v_weight"]) if opts["eps_v_weight"] else
            float("nan"),
            "simulation_status": sim.status if sim else "no output",
        }
        if sim is not None:
            metrics.append(compare_curves(t, sim))
    base = load_parameter_set(spec.parameter_set, spec.base_dir)
    if spec.fixed:
        base = base.with_overrides(spec.fixed, spec.source)
    result = FitResult(spec, dataset, tests, fitted, corr, float(sol.cost),
                       0.5 * float(r0 @ r0), m, counter["n"],
                       bool(sol.success), str(sol.message), wall, per_test, metrics, curves)
    result.params = base
    return result


# ---------------------------------------------------------------------------------------------
# the fitted parameter set, in the format of parameter_sets/I.yaml
# ---------------------------------------------------------------------------------------------

def _plain(value):
    """A value string that is a plain number -> the number (YAML then shows it unquoted)."""
    if isinstance(value, str):
        try:
            return float(value) if "." in value or "e" in value.lower() else int(value)
        except ValueError:
            return value
    return value


def _entry(prov: dict) -> dict:
    entry = {"value": _plain(prov.get("value")), "origin": prov.get("origin", "paper")}
    if prov.get("origin") == "override":
        entry["reason"] = prov.get("reason", "override")
        if prov.get("was"):
            entry["note"] = f"was {prov['was']}"
    else:
        for k in ("reason", "note"):
            if prov.get(k):
                entry[k] = prov[k]
    return entry


def parameter_set_data(result: FitResult, name: str | None = None,
                       date: str | None = None) -> dict:
    """The fitted parameter set as YAML-ready data (``parameter_sets/I.yaml`` format)."""
    base = result.params
    date = date or _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    tests = ", ".join(t.test_id for t in result.tests)
    data_name = Path(result.dataset.source).name
    provenance = (
        f"Fitted by gsh-lab fit on {date} from set {base.name} ({base.source}) to the "
        f"drained triaxial tests {tests} of {data_name} "
        f"({result.dataset.info.get('material_name', 'measured data')}); "
        f"parameters {', '.join(p.name for p in result.parameters)}; cost "
        f"{result.start_cost:.6g} -> {result.cost:.6g} over {result.n_residuals} residuals "
        f"(q_scale {result.spec.options['q_scale'] / 1e3:g} kPa, eps_v_scale "
        f"{100 * result.spec.options['eps_v_scale']:g} %, eps_v_weight "
        f"{result.spec.options['eps_v_weight']:g}, {result.spec.options['grid_points']} grid "
        f"points per test, rtol {result.spec.options['rtol']:g}, level "
        f"{result.spec.options['level']}, density from {result.spec.options['density_from']}); "
        f"{result.message}")
    if result.dataset.info.get("license"):
        provenance += (f" Data licence: {result.dataset.info['license']} (cite the sources "
                       "listed in the data file).")
    for w in result.warnings:
        provenance += f" Note: {w}."
    fitted = {p.name: p for p in result.parameters}
    blocks: dict[str, dict] = {"parameters": {}, "illustrative": {}}
    for pname, spec in SPECS.items():
        if pname not in base.values:
            continue
        if pname in fitted:
            p = fitted[pname]
            dim = spec.dimension
            unit = SI_UNIT[dim]
            value = f"{p.value:.8g}" if unit == "1" else f"{p.value:.8g} {unit}"
            was = base.provenance.get(pname, {}).get("value", "unset")
            bound = "; AT A BOUND" if p.at_bound else ""
            entry = {
                "value": float(value) if unit == "1" else value,
                "origin": "fit",
                "reason": (f"least-squares fit to {tests} of {data_name} ({date}); standard "
                           f"uncertainty {format_quantity(p.std, dim)} from (J^T J)^-1 s^2"
                           f"{bound}"),
                "note": (f"start {format_quantity(p.start, dim)} (set {base.name}: {was}), "
                         f"bounds [{format_quantity(p.lower, dim)}, "
                         f"{format_quantity(p.upper, dim)}]"),
            }
        else:
            entry = _entry(base.provenance.get(pname, {"value": base.values[pname]}))
        blocks[spec.block][pname] = entry
    out = {
        "name": name or result.spec.name or f"{base.name}_fit",
        "title": f"Set {base.name} with {', '.join(fitted)} fitted to {data_name}",
        "citation": base.meta.get("citation", f"parameter set {base.name}"),
        "compared_to": f"{tests} of {data_name}",
        "notes": provenance,
        "parameters": blocks["parameters"],
    }
    if blocks["illustrative"]:
        out["illustrative"] = blocks["illustrative"]
    return out


def write_parameter_set(path: str | Path, result: FitResult, name: str | None = None) -> Path:
    """Write the fitted set (atomically) and check that it loads back."""
    from gsh_lab.material.parameters import parse_parameter_set

    path = Path(path)
    data = parameter_set_data(result, name)
    text = ("# GSH material parameter set written by gsh-lab fit (origin: fit marks the fitted\n"
            "# values; the others are copied from the start set with their provenance).\n"
            + yaml.safe_dump(data, sort_keys=False, width=100, allow_unicode=True))
    parse_parameter_set(yaml.safe_load(text), text, path.name)  # loads back, or raises
    from gsh_lab.fileio import atomic_write

    return atomic_write(path, text)

