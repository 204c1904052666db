"""Sweep file YAML -> a validated :class:`SweepSpec`, and its expansion into runs.

A sweep file (``docs/sweep.md``) names a base protocol, the ``design`` (list, grid,
latin_hypercube, random) and the key paths to ``vary`` (into the protocol,
``stages[0].control.axial.strain_rate``, or its parameters: ``parameters.B0`` is short
for ``material.overrides.B0``). Every error is one line naming the sweep file and the key
path. Values go into the protocol as text its parser reads: list values as given,
sampled values in SI with the SI unit of the bounds' dimension (``'512345.678 Pa'``).
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass
from difflib import get_close_matches
from pathlib import Path
from typing import Any

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.result.sweepfile import run_id_for
from gsh_lab.units import SI_UNIT, UNITS, parse_quantity, parse_stress_rate, suggest_unit

DESIGNS = ("list", "grid", "latin_hypercube", "random")
SWEEP_KEYS = ("name", "description", "protocol", "samples", "set", "design", "runs", "seed",
              "vary", "critical_state")
RANGE_KEYS = ("from", "to", "num", "scale")
SCALES = ("linear", "log")
#: default of ``critical_state.below``: the end-of-run relative slopes of q and of the void
#: ratio per unit axial strain below which the critical state counts as reached
CRITICAL_STATE_BELOW = 1e-2
#: the axial-strain window over which those end slopes are taken
CRITICAL_STATE_WINDOW = 1e-2
MAX_RUNS = 10_000_000

_KEY_PART = re.compile(r"^([A-Za-z0-9_\-]+)((?:\[\d+\])*)$")
_NUMBER = re.compile(r"^\s*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def _hint(word: str, known) -> str:
    found = get_close_matches(str(word), [str(k) for k in known], n=1, cutoff=0.6)
    return f" (did you mean '{found[0]}'?)" if found else ""


@dataclass(frozen=True)
class Quantity:
    """A value with a unit: SI value, dimension (of ``gsh_lab.units.UNITS``, ``stress_rate``)."""

    si: float
    dimension: str

    def text(self, si_value: float) -> Any:
        """``si_value`` as protocol text in SI units (a plain float where no unit is needed)."""
        unit = {"stress_rate": "Pa/s", "rate": "/s"}.get(self.dimension) or SI_UNIT[self.dimension]
        return float(si_value) if unit == "1" else f"{float(si_value)!r} {unit}"


def parse_value_quantity(raw, path: str) -> Quantity:
    """A bound such as ``500 kPa``, ``1e-4 /s``, ``25 %``, ``2 kPa/s`` or ``0.7``."""
    if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
        raise InputError(f"expected a number or a number with a unit, got {raw!r}", path=path)
    if not isinstance(raw, str):
        return Quantity(parse_quantity(raw, "dimensionless", path), "dimensionless")
    m = _NUMBER.match(raw)
    if not m:
        raise InputError(f"expected a number with a unit, got {raw!r}", path=path)
    unit = raw[m.end():].strip()
    dims = ["dimensionless"] if unit == "" else ["strain"] if unit == "%" else [
        d for d, units in UNITS.items() if unit in units and d not in ("strain", "dimensionless")]
    per, _, tail = unit.rpartition("/")
    if not dims and per.strip() in UNITS["pressure"] and tail.strip() in UNITS["time"]:
        return Quantity(parse_stress_rate(raw, path), "stress_rate")  # a pressure over a time
    if not dims:
        hint = next(filter(None, (suggest_unit(unit, d) for d in UNITS)), None)
        raise InputError(f"unknown unit {unit!r}{hint and f' (did you mean {hint!r}?)' or ''}",
                         path=path)
    return Quantity(parse_quantity(raw, dims[0], path), dims[0])


# --- key paths -------------------------------------------------------------------------

def split_key(key: str, path: str) -> list[str | int]:
    """``'stages[0].control.axial'`` -> ``['stages', 0, 'control', 'axial']``."""
    if not isinstance(key, str) or not key:
        raise InputError(f"a key path must be text such as 'samples.dense.density.void_ratio', "
                         f"got {key!r}", path=path)
    out: list[str | int] = []
    for part in key.split("."):
        m = _KEY_PART.match(part)
        if not m:
            raise InputError(f"malformed key path {key!r} (parts are names, optionally with "
                             "[index], joined by '.')", path=path)
        out += [m.group(1), *(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))]
    return out


def protocol_key(key: str) -> str:
    """Resolve the ``parameters.<name>`` shorthand to ``material.overrides.<name>``."""
    return "material.overrides." + key[11:] if key.startswith("parameters.") else key


def _describe(parts) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in parts).lstrip(".")


def check_key(data: dict, key: str, path: str) -> None:
    """The key path must lead into the base protocol: every part but the last must
    exist; the last may be new in a mapping (the protocol parser then judges it)."""
    parts = split_key(protocol_key(key), path)
    if parts[:2] == ["material", "overrides"]:
        if len(parts) != 3 or not isinstance(parts[2], str):
            raise InputError("a parameter key is 'parameters.<name>' or "
                             "'material.overrides.<name>'", path=path)
        return
    node: Any = data
    for i, part in enumerate(parts):
        here, up = _describe(parts[:i + 1]), _describe(parts[:i])
        if isinstance(part, int):
            if not isinstance(node, list):
                raise InputError(f"'{up}' of the base protocol is not a list", path=path)
            if not 0 <= part < len(node):
                raise InputError(f"'{here}': the base protocol has {len(node)} entries there",
                                 path=path)
        elif not isinstance(node, dict):
            raise InputError(f"'{up or 'the protocol'}' of the base protocol is not a mapping",
                             path=path)
        elif part not in node:
            if i == len(parts) - 1:
                return
            raise InputError(f"the base protocol has no '{here}'{_hint(part, node)}", path=path)
        node = node[part]


def set_key(data: dict, key: str, value) -> None:
    """Set ``value`` at ``key`` in the protocol mapping ``data`` (in place)."""
    parts = split_key(protocol_key(key), key)
    if parts[:2] == ["material", "overrides"]:
        if isinstance(data.get("material"), str):
            data["material"] = {"parameter_set": data["material"]}
        if not isinstance(data["material"].get("overrides"), dict):
            data["material"]["overrides"] = {}
        data["material"]["overrides"][parts[2]] = value
        return
    node = data
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = value


# --- the sweep -------------------------------------------------------------------------

@dataclass(frozen=True)
class Variable:
    """One varied key: explicit values, or a range to sample."""

    key: str  # as written in the sweep file
    values: tuple | None = None  # list / grid: the values as written (protocol text)
    low: Quantity | None = None
    high: Quantity | None = None
    num: int | None = None  # grid over a range: this many points
    scale: str = "linear"

    @property
    def count(self) -> int:
        return len(self.values) if self.values is not None else self.num

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map ``u`` in [0, 1] onto the range (SI), linearly or logarithmically."""
        lo, hi, u = self.low.si, self.high.si, np.asarray(u, dtype=float)
        if self.scale == "log":
            out = np.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
        else:
            out = lo + u * (hi - lo)
        return np.where(u == 0.0, lo, np.where(u == 1.0, hi, out))  # the bounds exactly

    def grid_values(self) -> list:
        """The values a grid (or list) takes, as protocol text."""
        if self.values is not None:
            return list(self.values)
        u = np.linspace(0.0, 1.0, self.num) if self.num > 1 else np.array([0.0])
        return [self.low.text(v) for v in self.from_unit(u)]


@dataclass(frozen=True)
class SweepSpec:
    name: str
    description: str
    source: str  # the sweep file's name (for messages)
    text: str  # the sweep file as read
    protocol_path: Path
    protocol_text: str
    protocol_data: dict  # the base protocol, samples selected and 'set' applied
    design: str
    variables: tuple[Variable, ...]
    n_runs: int
    seed: int
    critical_state_below: float = CRITICAL_STATE_BELOW

    keys = property(lambda self: [v.key for v in self.variables])

    def run_id(self, index: int) -> str:
        return run_id_for(index, self.n_runs)

    def design_values(self) -> list[dict[str, Any]]:
        """Every run's values ``{key: protocol value}``, in run order (deterministic)."""
        vs = self.variables
        if self.design == "list":
            return [{v.key: v.values[i] for v in vs} for i in range(self.n_runs)]
        if self.design == "grid":
            return [dict(zip(self.keys, combo))
                    for combo in itertools.product(*(v.grid_values() for v in vs))]
        u = unit_design(self.design, self.n_runs, len(vs), self.seed)
        columns = [v.from_unit(u[:, j]) for j, v in enumerate(vs)]
        return [{v.key: v.low.text(columns[j][i]) for j, v in enumerate(vs)}
                for i in range(self.n_runs)]

    def protocol_for(self, values: dict[str, Any]) -> dict:
        """A copy of the base protocol data with ``values`` applied."""
        data = copy_data(self.protocol_data)
        for key, value in values.items():
            set_key(data, key, value)
        return data


def copy_data(node):
    """A deep copy of YAML data, about 4 times faster than ``copy.deepcopy`` (once a run)."""
    if isinstance(node, dict):
        return {k: copy_data(v) for k, v in node.items()}
    if isinstance(node, list):
        return [copy_data(v) for v in node]
    return node if isinstance(node, (str, int, float, bool, type(None))) else copy.deepcopy(node)


def unit_design(design: str, n: int, d: int, seed: int) -> np.ndarray:
    """``(n, d)`` points in [0, 1), ``default_rng(seed)``: Latin hypercube (each of the ``n``
    strata of every dimension holds one point, uniform in it) or uniform random points."""
    rng = np.random.default_rng(seed)
    if design == "random":
        return rng.random((n, d))
    u = np.empty((n, d))
    for j in range(d):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return u


def _positive_int(raw, path: str, what: str) -> int:
    if isinstance(raw, int) and not isinstance(raw, bool) and raw >= 1:
        return raw
    raise InputError(f"{what} must be a positive integer, got {raw!r}", path=path)


def _variable(key, node, design: str, path: str) -> Variable:
    if isinstance(node, list):
        if design in ("latin_hypercube", "random"):
            raise InputError(f"design '{design}' samples a range: give {{from: .., to: .., "
                             "scale: linear|log}, not a list", path=path)
        if not node:
            raise InputError("expected a non-empty list of values", path=path)
        return Variable(key, values=tuple(node))
    if not isinstance(node, dict):
        raise InputError("expected a list of values or a range {from: .., to: ..}", path=path)
    for k in node:
        if k not in RANGE_KEYS:
            raise InputError(f"unknown key '{k}'{_hint(k, RANGE_KEYS)}; expected one of: "
                             f"{', '.join(RANGE_KEYS)}", path=f"{path}.{k}")
    for k in ("from", "to"):
        if k not in node:
            raise InputError(f"missing required key '{k}'", path=path)
    if design == "list":
        raise InputError("design 'list' takes a list of values per key", path=path)
    low = parse_value_quantity(node["from"], f"{path}.from")
    high = parse_value_quantity(node["to"], f"{path}.to")
    if {low.dimension, high.dimension} <= {"strain", "dimensionless"}:
        low, high = Quantity(low.si, "dimensionless"), Quantity(high.si, "dimensionless")
    if low.dimension != high.dimension:
        raise InputError(f"'from' and 'to' have different units ({node['from']!r}, "
                         f"{node['to']!r})", path=path)
    if not low.si < high.si:
        raise InputError(f"'from' must be below 'to', got {node['from']!r} and {node['to']!r}",
                         path=path)
    if not math.isfinite(high.si - low.si):
        raise InputError("the range is wider than any float ('to' - 'from' overflows)",
                         path=path)
    scale = node.get("scale", "linear")
    if scale not in SCALES:
        raise InputError(f"scale must be one of {', '.join(SCALES)}, got {scale!r}",
                         path=f"{path}.scale")
    if scale == "log" and not low.si > 0.0:
        raise InputError("a log scale needs positive bounds", path=path)
    if design != "grid" and "num" in node:
        raise InputError(f"'num' belongs to a grid; design '{design}' takes 'runs' at the top",
                         path=f"{path}.num")
    if design == "grid" and "num" not in node:
        raise InputError("a grid over a range needs 'num' (the number of points)", path=path)
    num = _positive_int(node["num"], f"{path}.num", "num") if design == "grid" else None
    return Variable(key, low=low, high=high, num=num, scale=scale)


def _load_base_protocol(ref, sweep_dir: Path | None, path: str):
    from gsh_lab.resources import shipped_files
    from gsh_lab.yamlio import read_yaml_file

    if not isinstance(ref, str) or not ref:
        raise InputError("expected a protocol file path or a shipped protocol name", path=path)
    candidates = [Path(ref)] if Path(ref).is_absolute() else (
        [sweep_dir / ref] if sweep_dir is not None else []) + [Path(ref)]
    for c in candidates:
        if c.is_file():
            try:
                return (c.resolve(), *read_yaml_file(c))
            except InputError as exc:
                raise InputError(exc.one_line(), path=path) from None
    shipped = shipped_files("protocols")
    if ref in shipped:
        return (shipped[ref], *read_yaml_file(shipped[ref]))
    raise InputError(f"no such protocol file, and not a shipped protocol "
                     f"(shipped: {', '.join(shipped)})", path=path)


def parse_sweep_data(data, text: str, source: str, sweep_dir: Path | None = None,
                     seed: int | None = None) -> SweepSpec:
    """Validate a parsed sweep file; every error names ``source`` and a key path.
    ``seed`` (from the command line) takes precedence over the file's."""
    try:
        return _parse_sweep(data, text, source, sweep_dir, seed)
    except InputError as exc:
        raise InputError(exc.message, source, exc.path) from None


def _parse_sweep(data, text, source, sweep_dir, seed_override) -> SweepSpec:
    from gsh_lab.protocol.parse import parse_protocol_data

    if not isinstance(data, dict):
        raise InputError("a sweep file is a mapping with 'protocol', 'design' and 'vary'")
    for k in data:
        if k not in SWEEP_KEYS:
            raise InputError(f"unknown key '{k}'{_hint(k, SWEEP_KEYS)}; expected one of: "
                             f"{', '.join(SWEEP_KEYS)}", path=str(k))
    for k in ("protocol", "design", "vary"):
        if k not in data:
            raise InputError(f"missing required key '{k}'")
    name, description = data.get("name", Path(source).stem), data.get("description", "")
    if not isinstance(name, str) or not isinstance(description, str):
        raise InputError("name and description must be text", path="name")
    design = data["design"]
    if design not in DESIGNS:
        raise InputError(f"unknown design {design!r}; expected one of: {', '.join(DESIGNS)}",
                         path="design")
    protocol_path, pdata, ptext = _load_base_protocol(data["protocol"], sweep_dir, "protocol")
    if not isinstance(pdata, dict) or not isinstance(pdata.get("samples"), dict):
        raise InputError("the base protocol has no 'samples' mapping", path="protocol")
    if isinstance(pdata.get("material"), str):  # 'material: I' is short for this
        pdata["material"] = {"parameter_set": pdata["material"]}
    samples = data.get("samples")
    if samples is not None:
        samples = [samples] if isinstance(samples, str) else samples
        if not isinstance(samples, list) or not samples:
            raise InputError("expected a list of sample names of the base protocol",
                             path="samples")
        for i, s in enumerate(samples):
            if s not in pdata["samples"]:
                raise InputError(f"the base protocol has no sample {s!r} (it has: "
                                 f"{', '.join(map(str, pdata['samples']))})", path=f"samples[{i}]")
        pdata["samples"] = {k: v for k, v in pdata["samples"].items() if k in samples}
    fixed = data.get("set") or {}
    if not isinstance(fixed, dict):
        raise InputError("expected a mapping {key.path: value}", path="set")
    for key, value in fixed.items():
        check_key(pdata, key, f"set.{key}")
        set_key(pdata, key, value)
    try:
        parse_protocol_data(copy.deepcopy(pdata), ptext, protocol_path.name, protocol_path.parent)
    except InputError as exc:
        raise InputError(f"the base protocol{' with set' if fixed else ''}: {exc.one_line()}",
                         path="set" if fixed else "protocol") from None

    vary = data["vary"]
    if not isinstance(vary, dict) or not vary:
        raise InputError("expected a mapping {key.path: values or range}", path="vary")
    variables, seen = [], {protocol_key(str(k)) for k in fixed}
    for key, node in vary.items():
        path = f"vary.{key}"
        check_key(pdata, key, path)
        if protocol_key(str(key)) in seen:
            raise InputError("this key is given twice (in 'vary' or in 'set')", path=path)
        seen.add(protocol_key(str(key)))
        variables.append(_variable(str(key), node, design, path))
    runs = data.get("runs")
    if design == "list":
        lengths = {v.count for v in variables}
        if len(lengths) != 1:
            raise InputError("design 'list' zips the lists: they need the same length, got "
                             + ", ".join(f"{v.key}: {v.count}" for v in variables), path="vary")
        n_runs = lengths.pop()
    elif design == "grid":
        n_runs = math.prod(v.count for v in variables)  # (exact: Python integers)
    elif "runs" not in data:
        raise InputError(f"design '{design}' needs 'runs' (the number of samples)")
    else:
        n_runs = _positive_int(runs, "runs", "runs")
    if runs is not None and runs != n_runs:
        raise InputError(f"the {design} gives {n_runs} runs, not {runs!r}", path="runs")
    if n_runs > MAX_RUNS:
        raise InputError(f"the sweep has {n_runs:.3g} runs, more than {MAX_RUNS}", path="vary")

    seed = data.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}", path="seed")
    cs = data.get("critical_state") or {}
    if not isinstance(cs, dict) or set(cs) - {"below"}:
        raise InputError("expected {below: <relative slope per unit eps_a>}",
                         path="critical_state")
    below = parse_quantity(cs.get("below", CRITICAL_STATE_BELOW), "dimensionless",
                           "critical_state.below")
    if not below > 0.0:
        raise InputError("must be positive", path="critical_state.below")
    spec = SweepSpec(name, description, source, text, protocol_path, ptext, pdata, design,
                     tuple(variables), n_runs, seed if seed_override is None else seed_override,
                     below)
    _check_values(spec)
    return spec


def _check_values(spec: SweepSpec) -> None:
    """Every value a key takes must read as a protocol value there (lists one by one, ranges
    at both bounds); a combination the physics refuses is an ``invalid`` run, found per run."""
    from gsh_lab.material.parameters import load_parameter_set
    from gsh_lab.protocol.parse import parse_protocol_data

    src, base_dir, params = spec.protocol_path.name, spec.protocol_path.parent, None
    for v in spec.variables:
        key = protocol_key(v.key)
        for value in v.values if v.values is not None else (v.low.text(v.low.si),
                                                             v.low.text(v.high.si)):
            try:
                prot = parse_protocol_data(spec.protocol_for({v.key: value}), "", src, base_dir)
                if key.startswith("material.overrides."):
                    params = params or load_parameter_set(prot.material.parameter_set, base_dir)
                    params.with_overrides(prot.material.overrides, src)
            except InputError as exc:
                at = f" at {exc.path}" if exc.path and exc.path not in (
                    key, key.rpartition(".")[2]) else ""
                raise InputError(f"value {value!r}{at}: {exc.message}", path=f"vary.{v.key}") \
                    from None


def load_sweep(path: str | Path, seed: int | None = None) -> SweepSpec:
    """Read and validate a sweep file."""
    from gsh_lab.yamlio import read_yaml_file

    p = Path(path)
    data, text = read_yaml_file(p)
    return parse_sweep_data(data, text, p.name, p.resolve().parent, seed)
