"""Material parameter sets: data files with units and provenance, lookup, overrides.

A parameter set is a YAML file in ``parameter_sets/`` (see ``I.yaml`` for the
format). Every value carries a unit (or is dimensionless) and an ``origin``:
``paper`` (printed in the seed paper), or ``project choice`` (the paper leaves
it open; the file states the reason). Values are converted to SI on loading.

Names follow the note's parameter table, spelled as identifiers so they can be
typed on a command line (``--set B_over_A=8``); the table's own spellings
(``B/A``, ``rho_bar/rho_cp``, ...) are accepted as aliases.

Bounds (``ParameterSpec.lower``/``upper``, checked for every set and override; a value
outside is bad input, exit code 2). Two kinds, each stated in its spec's ``why``:

* **physical** -- what the paper's equations or the material allow: ``B0`` below the
  bulk modulus of diamond (0.44 TPa: no grain skeleton is stiffer than its grains),
  ``B/A`` such that the angle of stability ``tan(phi_st) = sqrt(A/B)`` [sb12] lies
  between 1 and 89 degrees, ``rho_bar/rho_cp`` and ``rho_cp/rho_g`` between 0 and 1,
  void ratios below 10, rates and coefficients non-negative where [DD], [2b-5] and
  [2c-6] make them so;
* **numerical** -- where physics sets no sharp limit: exponents of r = 1 - rho/rho_cp
  within +-20, the scales of r^a (alpha_bar0, alpha1_bar0, lambda f) up to 1e15 (a
  fitted set pairs large scales with large exponents: 2.6e9 with 9.35), the other
  coefficients within 3 to 6 decades around the shipped sets and illustrative values.
  Every derived quantity (B, A, alpha, lambda f, T_g, ...) then stays finite in
  float64 over the elastic window, where an unbounded value (``B_exponent = 1e10``,
  ``B/A = 1e300``) overflowed or ran on meaningless numbers.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gsh_lab.errors import InputError
from gsh_lab.resources import shipped_files
from gsh_lab.units import SI_UNIT, parse_quantity
from gsh_lab.yamlio import read_yaml_file


@dataclass(frozen=True)
class ParameterSpec:
    """What a parameter is: dimension, paper symbol, equation, admissible range."""

    name: str
    dimension: str
    symbol: str
    description: str
    equation: str
    lower: float | None = None  # exclusive bound (inclusive if lower_inclusive)
    upper: float | None = None  # inclusive bound (exclusive if upper_exclusive)
    lower_inclusive: bool = False
    aliases: tuple[str, ...] = ()
    required: bool = True
    #: YAML block: "parameters" (sets I-III give it) or "illustrative" (they lack it; note Sec. 9)
    block: str = "parameters"
    upper_exclusive: bool = False
    why: str = "numerical: keeps every derived quantity finite, decades beyond sets I-III"


_PHI_ST = "physical: the angle of stability tan(phi_st) = sqrt(A/B) [sb12] within 1-89 deg"
_EXPONENT = ("numerical: an exponent of r = 1 - rho/rho_cp in (0, 1); sets I-III within +-1.6, "
             "the Karlsruhe critical-state fit 9.35")
_SCALE = ("numerical: the scale of r^a (sets I-III up to 2375, the Karlsruhe critical-state "
          "fit 2.6e9 with a = 9.35)")


SPECS: dict[str, ParameterSpec] = {
    s.name: s
    for s in [
        ParameterSpec("B0", "pressure", "B_0", "stiffness scale of B(rho)", "2b-4", lower=0.0,
                      upper=1e12, why="physical: below the bulk modulus of diamond, 0.44 TPa"),
        ParameterSpec(
            "B_over_A", "dimensionless", "B/A", "ratio of compressional to shear stiffness",
            "2b-2, 2b-3", lower=3.05e-4, upper=3.28e3, aliases=("B/A",), why=_PHI_ST,
        ),
        ParameterSpec(
            "rho_bar_over_rho_cp", "dimensionless", "rho_bar/rho_cp",
            "density where B(rho) vanishes; fixes rho_lp = (9 rho_bar + 11 rho_cp)/20",
            "2b-4", lower=0.0, upper=1.0, upper_exclusive=True, aliases=("rho_bar/rho_cp",),
            why="physical: rho_bar lies below rho_cp (B(rho) vanishes there)",
        ),
        ParameterSpec(
            "B_exponent", "dimensionless", "0.15", "exponent of B(rho)", "2b-4", lower=0.0,
            upper=5.0, why="numerical: 33 times the paper's 0.15; B stays finite near rho_cp",
        ),
        ParameterSpec(
            "alpha_bar0", "dimensionless", "alpha_bar_0", "softening coefficient scale",
            "DD", lower=0.0, upper=1e15, why=_SCALE,
        ),
        ParameterSpec(
            "alpha1_bar0", "dimensionless", "alpha1_bar_0", "dilatancy coefficient scale",
            "DD", lower=0.0, lower_inclusive=True, upper=1e15, why=_SCALE,
        ),
        ParameterSpec(
            "lambda0_sqrt_eta10_over_gamma10", "dimensionless", "lambda_0 sqrt(eta_10/gamma_10)",
            "elastic-strain relaxation coefficient times f at r = 1 (lambda f)", "DD, Tcf",
            lower=0.0, upper=1e15, aliases=("lambda0 sqrt(eta10/gamma10)", "lambda_f0"),
            why=_SCALE,
        ),
        ParameterSpec(
            "lambda_over_lambda1", "dimensionless", "lambda/lambda_1",
            "ratio of shear to compressional relaxation coefficients", "DD", lower=1e-3,
            lower_inclusive=True, upper=1e3, aliases=("lambda/lambda1",),
        ),
        *(ParameterSpec(name, "dimensionless", sym, what, "DD", lower=-20.0,
                        lower_inclusive=True, upper=20.0, why=_EXPONENT)
          for name, sym, what in (
              ("a_alpha", "a_1", "exponent of alpha_bar(r)"),
              ("a_alpha1", "a_2", "exponent of alpha1_bar(r)"),
              ("a_lambda", "a_3", "exponent of lambda(r)"),
              ("a_eta", "a_4", "exponent of eta_1 = eta_10 r^-a_4"),
              ("a_gamma", "a_5", "exponent of gamma_1 = gamma_10 r^-a_5"))),
        ParameterSpec(
            "rho_cp_over_rho_g", "dimensionless", "rho_cp/rho_g",
            "random-close packing fraction (converts rho/rho_cp to void ratio)", "-",
            lower=0.0, upper=1.0, upper_exclusive=True, aliases=("rho_cp/rho_g",),
            why="physical: a packing fraction",
        ),
        ParameterSpec(
            "grain_density", "density", "rho_g",
            "mass density of the grains: rho = rho_g/(1 + e) = rho_g (rho_cp/rho_g)(rho/rho_cp) "
            "(the mass density of the wave speeds, gsh_lab.material.waves)", "ew1",
            lower=0.0, required=False, aliases=("rho_g",),
        ),
        ParameterSpec(
            "void_ratio_min", "dimensionless", "e_min",
            "minimum void ratio of the index tests (for relative density)", "-",
            lower=0.0, upper=10.0, required=False, aliases=("e_min",),
            why="physical: granular void ratios lie below 3, clays' below 10",
        ),
        ParameterSpec(
            "void_ratio_max", "dimensionless", "e_max",
            "maximum void ratio of the index tests (for relative density)", "-",
            lower=0.0, upper=10.0, required=False, aliases=("e_max",),
            why="physical: granular void ratios lie below 3, clays' below 10",
        ),
        # -- not in sets I-III: needed only by the relaxational and dense-flow levels --------
        ParameterSpec(
            "f0", "time", "f_0 = sqrt(eta_10/gamma_10)",
            "unit of T_g: T_c = f |v_s| with f = f0 r^((a5 - a4)/2)/h", "Tcf",
            lower=0.0, upper=1e6, required=False, block="illustrative",
        ),
        ParameterSpec(
            "R_T0", "rate", "gamma_10/(b_0 rho_cp)",
            "T_g relaxation coefficient: R_T = R_T0 h^2 r^-(a5 + a_b) rho_cp/rho", "Tg2, Tcf",
            lower=0.0, upper=1e15, required=False, block="illustrative",
        ),
        ParameterSpec(
            "a_b", "dimensionless", "a", "exponent of the dense term b0 (1 - rho/rho_cp)^a of b",
            "2b-5", lower=0.0, lower_inclusive=True, upper=10.0, required=False,
            block="illustrative", why=_EXPONENT,
        ),
        ParameterSpec(
            "gamma0_over_gamma1", "dimensionless", "gamma_0/gamma_1",
            "T_g (in its unit) below which relaxation is linear: h^2 = 1 + gamma0/(gamma1 T_g)",
            "2c-6", lower=0.0, lower_inclusive=True, upper=1e6, required=False,
            block="illustrative",
        ),
        ParameterSpec(
            "T_alpha", "dimensionless", "T_alpha",
            "T_g (in its unit) at which alpha, alpha1 are half saturated", "2c-3",
            lower=0.0, lower_inclusive=True, upper=1e6, required=False, block="illustrative",
        ),
        ParameterSpec(
            "zeta1_over_eta1", "dimensionless", "zeta_1/eta_1",
            "compressional relative to shear heating of T_g", "2c-4, Tg1",
            lower=0.0, lower_inclusive=True, upper=1e6, required=False, block="illustrative",
        ),
        # -- not in sets I-III: needed only by the dense-flow level ----------------------------
        ParameterSpec(
            "b0_rho_cp", "pressure", "b_0 rho_cp",
            "dense coefficient of rho b(rho) (w_T = rho b T_g^2/2); sets the kinetic pressure "
            "P_T = g_p T_g^2", "2b-2, 2b-5", lower=0.0, lower_inclusive=True, upper=1e12,
            required=False, block="illustrative",
        ),
        ParameterSpec(
            "b1_rho_cp", "pressure", "b_1 rho_cp^(a_1 + 1)",
            "rarefied coefficient of rho b(rho) = b1 rho^(a1 + 1) + b0 rho (1 - rho/rho_cp)^a",
            "2b-5", lower=0.0, lower_inclusive=True, upper=1e12, required=False,
            block="illustrative",
        ),
        ParameterSpec(
            "a_b1", "dimensionless", "a_1 (of b)",
            "exponent of the rarefied term b1 rho^a1 of b (-1 in three dimensions)", "2b-5",
            lower=-10.0, lower_inclusive=True, upper=10.0, required=False, block="illustrative",
            why="numerical: an exponent of the density, -1 in three dimensions",
        ),
        ParameterSpec(
            "eta10_over_b0_rho_cp", "time", "eta_10/(b_0 rho_cp)",
            "viscosity scale: eta1 = eta10 r^-a_eta with eta10 = this times b0_rho_cp [Pa s]",
            "2c-3, DD", lower=0.0, lower_inclusive=True, upper=1e6, required=False,
            block="illustrative",
        ),
    ]
}

_ALIASES = {alias: spec.name for spec in SPECS.values() for alias in spec.aliases}
ORIGINS = ("paper", "project choice", "illustrative", "override", "fit")


def canonical_name(key: str, source: str | None = None, path: str | None = None) -> str:
    """Map a parameter name or alias to its canonical name, or raise InputError."""
    if key in SPECS:
        return key
    if key in _ALIASES:
        return _ALIASES[key]
    from difflib import get_close_matches

    hint = get_close_matches(key, list(SPECS), n=1, cutoff=0.5)
    hint_text = f" (did you mean '{hint[0]}'?)" if hint else ""
    raise InputError(
        f"unknown parameter '{key}'{hint_text}; known: {', '.join(SPECS)}", source, path
    )


@dataclass(frozen=True)
class ParameterSet:
    """A resolved, validated material parameter set (values in SI)."""

    name: str
    source: str
    values: dict[str, float]
    provenance: dict[str, dict[str, str]]
    meta: dict[str, Any] = field(default_factory=dict)
    text: str = ""

    def __getitem__(self, key: str) -> float:
        return self.values[canonical_name(key)]

    def get(self, key: str, default: float | None = None) -> float | None:
        return self.values.get(canonical_name(key), default)

    # -- derived quantities -------------------------------------------------
    @property
    def rho_lp_ratio(self) -> float:
        """``rho_lp/rho_cp`` [2b-4]."""
        return (9.0 * self.values["rho_bar_over_rho_cp"] + 11.0) / 20.0

    def void_ratio(self, x):
        """Void ratio ``e = rho_g/rho - 1`` from ``x = rho/rho_cp``."""
        return 1.0 / (x * self.values["rho_cp_over_rho_g"]) - 1.0

    def density_ratio_from_void_ratio(self, e):
        """``rho/rho_cp`` from the void ratio ``e``."""
        return 1.0 / ((1.0 + e) * self.values["rho_cp_over_rho_g"])

    def with_overrides(self, overrides: dict[str, object], source: str) -> ParameterSet:
        """Return a copy with ``overrides`` (``{name: value-with-unit}``) applied and validated."""
        if not overrides:
            return self
        values = dict(self.values)
        provenance = {k: dict(v) for k, v in self.provenance.items()}
        for key, raw in overrides.items():
            name = canonical_name(key, source, key)
            spec = SPECS[name]
            try:
                values[name] = parse_quantity(raw, spec.dimension, key)
            except InputError as exc:
                raise InputError(exc.message, source, exc.path) from None
            provenance[name] = {
                "origin": "override",
                "reason": f"set from {source}",
                "was": provenance.get(name, {}).get("value", "unset"),
                "value": str(raw),
            }
        try:
            _validate(values, source)
        except InputError as exc:
            path = exc.path.removeprefix("parameters.") if exc.path else exc.path
            raise InputError(exc.message, source, path) from None
        return ParameterSet(self.name, self.source, values, provenance, dict(self.meta), self.text)

    def to_json(self) -> str:
        """Everything needed to rebuild the set (values in SI, units, provenance)."""
        return json.dumps(
            {
                "name": self.name,
                "source": self.source,
                "values": self.values,
                "units": {k: SI_UNIT[SPECS[k].dimension] for k in self.values},
                "provenance": self.provenance,
                "meta": self.meta,
            },
            sort_keys=True,
        )


def _validate(values: dict[str, float], source: str) -> None:
    for name, spec in SPECS.items():
        if name not in values:
            if spec.required:
                raise InputError(f"missing required parameter '{name}'", source, "parameters")
            continue
        v = values[name]
        where = f"parameters.{name}"
        if not math.isfinite(v):
            raise InputError(f"{name} must be finite, got {v}", source, where)
        if spec.lower is not None:
            ok = v >= spec.lower if spec.lower_inclusive else v > spec.lower
            if not ok:
                op = ">=" if spec.lower_inclusive else ">"
                raise InputError(f"{name} must be {op} {spec.lower:g} ({spec.why}), got {v:g}",
                                 source, where)
        if spec.upper is not None and not (v < spec.upper if spec.upper_exclusive
                                           else v <= spec.upper):
            op = "<" if spec.upper_exclusive else "<="
            raise InputError(f"{name} must be {op} {spec.upper:g} ({spec.why}), got {v:g}",
                             source, where)
    e_min, e_max = values.get("void_ratio_min"), values.get("void_ratio_max")
    if e_min is not None and e_max is not None and not e_max > e_min:
        raise InputError(
            f"void_ratio_max ({e_max:g}) must exceed void_ratio_min ({e_min:g})",
            source, "parameters.void_ratio_max",
        )


_TOP_KEYS = {"name", "title", "citation", "compared_to", "notes", "parameters", "illustrative"}
_ENTRY_KEYS = {"value", "origin", "reason", "note"}


def parse_parameter_set(data: object, text: str, source: str) -> ParameterSet:
    """Build a :class:`ParameterSet` from parsed YAML ``data``; errors name ``source``."""
    if not isinstance(data, dict):
        raise InputError("a parameter set must be a mapping", source)
    for key in data:
        if key not in _TOP_KEYS:
            raise InputError(
                f"unknown key '{key}'; expected one of: {', '.join(sorted(_TOP_KEYS))}", source, key
            )
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise InputError("missing or empty 'name'", source, "name")
    params = data.get("parameters")
    if not isinstance(params, dict):
        raise InputError("missing mapping 'parameters'", source, "parameters")
    illustrative = data.get("illustrative") or {}
    if not isinstance(illustrative, dict):
        raise InputError("'illustrative' must be a mapping", source, "illustrative")
    values: dict[str, float] = {}
    provenance: dict[str, dict[str, str]] = {}
    entries = [("parameters", k, e) for k, e in params.items()]
    entries += [("illustrative", k, e) for k, e in illustrative.items()]
    for block, key, entry in entries:
        path = f"{block}.{key}"
        pname = canonical_name(str(key), source, path)
        if pname in values:
            raise InputError(f"'{key}' given twice (as '{pname}')", source, path)
        spec = SPECS[pname]
        if spec.block != block:
            raise InputError(
                f"'{pname}' belongs in the '{spec.block}' block", source, path
            )
        default_origin = "illustrative" if block == "illustrative" else "paper"
        if not isinstance(entry, dict):
            entry = {"value": entry, "origin": default_origin}
        for k in entry:
            if k not in _ENTRY_KEYS:
                raise InputError(
                    f"unknown key '{k}'; expected one of: {', '.join(sorted(_ENTRY_KEYS))}",
                    source, f"{path}.{k}",
                )
        if "value" not in entry:
            raise InputError("missing 'value'", source, path)
        origin = entry.get("origin", default_origin)
        if origin not in ORIGINS:
            raise InputError(
                f"origin must be one of {', '.join(ORIGINS)}, got {origin!r}", source,
                f"{path}.origin",
            )
        if origin in ("project choice", "illustrative") and not entry.get("reason"):
            article = "an" if origin == "illustrative" else "a"
            raise InputError(f"{article} {origin} value needs a 'reason'", source,
                             f"{path}.reason")
        try:
            values[pname] = parse_quantity(entry["value"], spec.dimension, f"{path}.value")
        except InputError as exc:
            raise InputError(exc.message, source, exc.path) from None
        provenance[pname] = {k: str(v) for k, v in entry.items()}
        provenance[pname].setdefault("origin", origin)
    _validate(values, source)
    meta = {k: data[k] for k in ("title", "citation", "compared_to", "notes") if k in data}
    return ParameterSet(name, source, values, provenance, meta, text)


def list_parameter_sets() -> dict[str, Path]:
    """Shipped parameter sets, ``{name: path}``."""
    return shipped_files("parameter_sets")


def load_parameter_set(name_or_path: str, base_dir: Path | None = None) -> ParameterSet:
    """Load a shipped set by name (``I``, ``II``, ``III``) or a YAML file by path.

    A relative path is resolved against ``base_dir`` (the protocol's folder)
    first, then the working directory. An unknown name lists the valid ones.
    """
    candidates = []
    p = Path(name_or_path)
    if base_dir is not None and not p.is_absolute():
        candidates.append(base_dir / p)
    candidates.append(p)
    for c in candidates:
        if c.suffix in (".yaml", ".yml") and c.is_file():
            data, text = read_yaml_file(c)
            return parse_parameter_set(data, text, c.name)
    shipped = list_parameter_sets()
    if name_or_path in shipped:
        path = shipped[name_or_path]
        data, text = read_yaml_file(path)
        return parse_parameter_set(data, text, path.name)
    if p.suffix in (".yaml", ".yml"):
        raise InputError(f"parameter file '{name_or_path}' not found")
    raise InputError(
        f"unknown parameter set '{name_or_path}'; valid: {', '.join(shipped)} "
        "(or a path to a .yaml file)"
    )
