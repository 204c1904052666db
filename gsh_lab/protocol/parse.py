"""Protocol YAML -> validated :class:`~gsh_lab.protocol.schema.Protocol`.

Every error is one line naming the file and the key path, e.g.
``drained_triaxial.yaml: stages[0].control.radial: unknown unit 'kpa'``.
Unknown keys are errors (with a suggestion), never ignored. See
``docs/protocol.md`` for the language.
"""

from __future__ import annotations

from dataclasses import replace
from difflib import get_close_matches
from pathlib import Path
from typing import Any

from gsh_lab.errors import InputError
from gsh_lab.observables import VARIABLES, WAVE_VARIABLES
from gsh_lab.protocol.schema import (
    ComponentControl,
    Condition,
    DensitySpec,
    MaterialSpec,
    MeasureControl,
    ModelSpec,
    OutputSpec,
    Protocol,
    SampleSpec,
    ShearControl,
    SolverSpec,
    StageSpec,
)
from gsh_lab.units import parse_quantity, parse_stress_rate
from gsh_lab.yamlio import load_yaml_text, read_yaml_file

TOP_KEYS = ("name", "description", "material", "model", "solver", "samples", "stages",
            "outputs")
#: optional output groups (``outputs: [waves]``, at the top level or per stage)
OUTPUT_GROUPS = ("waves",)
CONTROL_KINDS = {"strain_rate": "rate", "stress": "pressure", "stress_rate": None}
CONDITION_KINDS = ("rises_to", "falls_to", "reaches")
DENSITY_KINDS = ("void_ratio", "density_ratio", "relative_density")
PREPARATIONS = ("consolidated", "at_rest", "unjammed")
#: largest T_g0 and T_a accepted [units of f0/s]: the granular temperature of shear at 1e5 /s,
#: above the dense-flow scenes' rates (up to 2e4 /s)
MAX_TEMPERATURE = 1e5


def _check_keys(node: dict, allowed, path: str | None, required=()):
    for key in node:
        if key not in allowed:
            hint = get_close_matches(str(key), list(allowed), n=1, cutoff=0.6)
            hint_text = f" (did you mean '{hint[0]}'?)" if hint else ""
            where = f"{path}.{key}" if path else str(key)
            raise InputError(
                f"unknown key '{key}'{hint_text}; expected one of: {', '.join(allowed)}", path=where
            )
    for key in required:
        if key not in node:
            raise InputError(f"missing required key '{key}'", path=path)


def _mapping(value, path: str) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"expected a mapping, got {_kind(value)}", path=path)
    return value


def _kind(value) -> str:
    if value is None:
        return "nothing"
    return {dict: "a mapping", list: "a list", str: f"the text {value!r}"}.get(
        type(value), repr(value)
    )


def _positive(value: float, path: str, what: str) -> float:
    if not value > 0.0:
        raise InputError(f"{what} must be positive, got {value:g}", path=path)
    return value


def _material(node, path="material") -> MaterialSpec:
    if isinstance(node, str):
        return MaterialSpec(parameter_set=node)
    node = _mapping(node, path)
    _check_keys(node, ("parameter_set", "overrides"), path, required=("parameter_set",))
    name = node["parameter_set"]
    if not isinstance(name, str) or not name:
        raise InputError("expected a set name or a file path", path=f"{path}.parameter_set")
    overrides = node.get("overrides") or {}
    overrides = _mapping(overrides, f"{path}.overrides")
    return MaterialSpec(parameter_set=name, overrides={str(k): v for k, v in overrides.items()})


def _model(node, path="model") -> ModelSpec:
    if node is None:
        return ModelSpec()
    if isinstance(node, str):
        return ModelSpec(level=node)
    node = _mapping(node, path)
    _check_keys(node, ("level", "options"), path)
    level = node.get("level", "auto")
    if not isinstance(level, str):
        raise InputError(f"expected a level name, got {_kind(level)}", path=f"{path}.level")
    options = _mapping(node.get("options") or {}, f"{path}.options")
    return ModelSpec(level=level, options=dict(options))


def _solver(node, path="solver") -> SolverSpec:
    if node is None:
        return SolverSpec()
    node = _mapping(node, path)
    keys = ("method", "rtol", "atol", "max_steps", "constraint_stabilization", "fast_path",
            "stiffness_check", "pace_check")
    _check_keys(node, keys, path)
    method = node.get("method", "auto")
    if not isinstance(method, str):
        raise InputError(f"expected a method name, got {_kind(method)}", path=f"{path}.method")
    rtol = parse_quantity(node.get("rtol", 1e-6), "dimensionless", f"{path}.rtol")
    if not 1e-14 <= rtol < 1.0:
        raise InputError(f"rtol must lie in [1e-14, 1), got {rtol:g}", path=f"{path}.rtol")
    atol = node.get("atol")
    if atol is not None:
        atol = parse_quantity(atol, "dimensionless", f"{path}.atol")
        atol = _positive(atol, f"{path}.atol", "atol")
    max_steps = node.get("max_steps", 200_000)
    if not isinstance(max_steps, int) or isinstance(max_steps, bool) or not \
            1 <= max_steps <= MAX_STEPS:
        raise InputError(f"max_steps must be an integer in [1, {MAX_STEPS:.0e}] (a billion "
                         f"steps take days), got {max_steps!r}", path=f"{path}.max_steps")
    kappa = node.get("constraint_stabilization", "0 /s")
    kappa = parse_quantity(kappa, "rate", f"{path}.constraint_stabilization")
    if kappa < 0:
        raise InputError("must not be negative", path=f"{path}.constraint_stabilization")
    fast_path = node.get("fast_path", True)
    if not isinstance(fast_path, bool):
        raise InputError(f"expected true or false, got {fast_path!r}", path=f"{path}.fast_path")
    stiffness_check = node.get("stiffness_check", True)
    if not isinstance(stiffness_check, bool):
        raise InputError(f"expected true or false, got {stiffness_check!r}",
                         path=f"{path}.stiffness_check")
    pace_check = node.get("pace_check", True)
    if not isinstance(pace_check, bool):
        raise InputError(f"expected true or false, got {pace_check!r}",
                         path=f"{path}.pace_check")
    return SolverSpec(method, rtol, atol, max_steps, kappa, fast_path, stiffness_check,
                      pace_check)


def _stress_state(node, path: str, allow_zero: bool = False) -> tuple[float, float, float]:
    """Principal stresses [Pa]; each must be positive (or zero where ``allow_zero``)."""
    node = _mapping(node, path)
    if "isotropic" in node:
        _check_keys(node, ("isotropic",), path)
        s = parse_quantity(node["isotropic"], "pressure", f"{path}.isotropic")
        values = {"xx": s, "yy": s, "zz": s}
        paths = dict.fromkeys(values, f"{path}.isotropic")
    elif "axial" in node or "radial" in node:
        _check_keys(node, ("axial", "radial"), path, required=("axial", "radial"))
        a = parse_quantity(node["axial"], "pressure", f"{path}.axial")
        r = parse_quantity(node["radial"], "pressure", f"{path}.radial")
        values = {"xx": r, "yy": r, "zz": a}
        paths = {"xx": f"{path}.radial", "yy": f"{path}.radial", "zz": f"{path}.axial"}
    else:
        _check_keys(node, ("xx", "yy", "zz", "isotropic", "axial", "radial"), path)
        _check_keys(node, ("xx", "yy", "zz"), path, required=("xx", "yy", "zz"))
        values = {c: parse_quantity(node[c], "pressure", f"{path}.{c}") for c in ("xx", "yy", "zz")}
        paths = {c: f"{path}.{c}" for c in values}
    for c, v in values.items():
        if not (v > 0.0 or (allow_zero and v == 0.0)):
            raise InputError(
                f"stress must be positive (compression), got {v:g} Pa; a granular sample "
                "cannot hold tension",
                path=paths[c],
            )
    return values["xx"], values["yy"], values["zz"]


def _sample(name: str, node, path: str) -> SampleSpec:
    node = _mapping(node, path)
    unjammed = node.get("preparation") == "unjammed"  # holds no stress: 'stress' optional
    _check_keys(node, ("density", "stress", "preparation", "T_g0"), path,
                required=("density",) if unjammed else ("density", "stress"))
    dnode = _mapping(node["density"], f"{path}.density")
    _check_keys(dnode, DENSITY_KINDS, f"{path}.density")
    if len(dnode) != 1:
        raise InputError(
            f"give exactly one of {', '.join(DENSITY_KINDS)}", path=f"{path}.density"
        )
    (kind, raw), = dnode.items()
    dpath = f"{path}.density.{kind}"
    value = parse_quantity(raw, "strain" if kind == "relative_density" else "dimensionless", dpath)
    if kind == "void_ratio":
        _positive(value, dpath, "void ratio")
    if kind == "relative_density" and not 0.0 <= value <= 1.0:
        raise InputError(
            f"relative density must lie in [0, 100 %], got {value:g} (write e.g. '70 %')",
            path=dpath,
        )
    if kind == "density_ratio" and not 0.0 < value < 1.0:
        raise InputError(f"rho/rho_cp must lie in (0, 1), got {value:g}", path=dpath)
    if unjammed:  # Delta0 = u0 = 0: no elastic stress (stress omitted, or zero)
        stress = (_stress_state(node["stress"], f"{path}.stress", allow_zero=True)
                  if "stress" in node else (0.0, 0.0, 0.0))
        if any(stress):
            raise InputError(
                "an unjammed sample holds no stress (Delta0 = u0 = 0): omit 'stress' or give "
                "zero", path=f"{path}.stress")
    else:
        stress = _stress_state(node["stress"], f"{path}.stress")
    prep = node.get("preparation", "consolidated")
    if prep not in PREPARATIONS:
        raise InputError(
            f"unknown preparation {prep!r}; expected one of: {', '.join(PREPARATIONS)}",
            path=f"{path}.preparation",
        )
    T_g0 = None
    if "T_g0" in node:
        T_g0 = parse_quantity(node["T_g0"], "dimensionless", f"{path}.T_g0")
        if not 0.0 <= T_g0 <= MAX_TEMPERATURE:
            raise InputError(
                f"T_g0 must lie in [0, {MAX_TEMPERATURE:g}] (units of f0/s: 1 is a shear rate "
                f"of 1/s), got {T_g0:g}",
                path=f"{path}.T_g0")
    return SampleSpec(name=name, density=DensitySpec(kind, value), stress=stress,
                      preparation=prep, T_g0=T_g0)


def _component(node, path: str) -> ComponentControl:
    node = _mapping(node, path)
    _check_keys(node, tuple(CONTROL_KINDS), path)
    if len(node) != 1:
        raise InputError(f"give exactly one of {', '.join(CONTROL_KINDS)}", path=path)
    (kind, raw), = node.items()
    kpath = f"{path}.{kind}"
    if kind == "strain_rate":
        return ComponentControl(kind, parse_quantity(raw, "rate", kpath))
    if kind == "stress":
        if raw == "hold":
            return ComponentControl(kind, None)
        value = parse_quantity(raw, "pressure", kpath)
        if not value > 0.0:
            raise InputError(
                f"stress must be positive (compression), got {value:g} Pa", path=kpath
            )
        return ComponentControl(kind, value)
    return ComponentControl(kind, parse_stress_rate(raw, kpath))


def _spring(node, path: str) -> ComponentControl:
    """``axial: {spring: {stiffness: 5 MPa, rate: 1e-6 /s}}``: a soft spring of stiffness
    ``K`` [Pa per unit strain] between the sample and a device moving at ``rate``."""
    node = _mapping(node, path)
    _check_keys(node, ("stiffness", "rate"), path, required=("stiffness", "rate"))
    K = _positive(parse_quantity(node["stiffness"], "pressure", f"{path}.stiffness"),
                  f"{path}.stiffness", "spring stiffness")
    return ComponentControl("spring", parse_quantity(node["rate"], "rate", f"{path}.rate"), K)


DEVICE_KINDS = ("spring", "step_motor")


def _step_motor_stages(node, path: str, names: set, suffix: str, index: int) -> list[StageSpec]:
    """``axial: {step_motor: {rate, pulse, pause, steps}}``: ``steps`` times a pulse at the
    strain rate ``rate`` for ``pulse`` seconds, then a pause (rate 0) for ``pause`` seconds,
    expanded to stages ``<name>_pulse_k``, ``<name>_pause_k`` (each restarts the integrator,
    so the kinks of the rate cost no accuracy). The other components keep their control."""
    node = _mapping(node, path)
    for key in ("duration", "until"):
        if key in node:
            raise InputError("a step_motor stage ends after its 'steps' pulses and pauses; "
                             f"remove '{key}'", path=f"{path}.{key}")
    _check_keys(node, ("name", "control", "output", "T_a", "outputs", "level"), path,
                required=("control",))
    control = _mapping(node["control"], f"{path}.control")
    axial_key = "axial" if "axial" in control else "zz"
    apath = f"{path}.control.{axial_key}"
    axial = _mapping(control[axial_key], apath)
    _check_keys(axial, ("step_motor",), apath)
    mpath = f"{apath}.step_motor"
    motor = _mapping(axial["step_motor"], mpath)
    _check_keys(motor, ("rate", "pulse", "pause", "steps"), mpath,
                required=("rate", "pulse", "pause", "steps"))
    parse_quantity(motor["rate"], "rate", f"{mpath}.rate")
    for key in ("pulse", "pause"):
        _positive(parse_quantity(motor[key], "time", f"{mpath}.{key}"), f"{mpath}.{key}", key)
    steps = motor["steps"]
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
        raise InputError(f"steps must be a positive integer, got {steps!r}",
                         path=f"{mpath}.steps")
    if 2 * steps > MAX_STAGES:
        raise InputError(f"the step motor expands to more than {MAX_STAGES} stages",
                         path=f"{mpath}.steps")
    base = node.get("name", f"stage{index}")
    if not isinstance(base, str):
        raise InputError(f"stage name must be text, got {base!r}", path=f"{path}.name")
    out = []
    for k in range(1, steps + 1):
        for part, rate, key in (("pulse", motor["rate"], "pulse"), ("pause", "0 /s", "pause")):
            sub = {"name": f"{base}_{part}_{k}",
                   "control": {**control, axial_key: {"strain_rate": rate}},
                   "duration": motor[key], "output": node.get("output", {"points": 21})}
            for key in ("T_a", "outputs", "level"):
                if key in node:
                    sub[key] = node[key]
            out.append(replace(_stage(sub, path, names, suffix, index), device="step_motor"))
    return out


def _is_step_motor(node) -> bool:
    control = node.get("control") if isinstance(node, dict) else None
    if not isinstance(control, dict):
        return False
    axial = control.get("axial", control.get("zz"))
    return isinstance(axial, dict) and "step_motor" in axial


RADIAL_KINDS = ("p", "volume")
MAX_POINTS = 100_000  # output points per stage
MAX_STAGES = 10_000  # stages after expanding repeat blocks
MAX_STEPS = 10**9  # solver.max_steps
#: a stage's duration [s]: shorter than any time scale of the model (R_T T_g is of order
#: 1e3 /s), longer than any laboratory test (30 000 years)
MIN_DURATION, MAX_DURATION = 1e-12, 1e12


def _radial_invariant(node, path: str) -> ComponentControl | None:
    """``radial: {p: hold | <pressure>}`` or ``radial: {volume: hold}``, else None."""
    if not isinstance(node, dict) or not any(k in node for k in RADIAL_KINDS):
        return None
    _check_keys(node, (*CONTROL_KINDS, *RADIAL_KINDS), path)
    if len(node) != 1:
        raise InputError(f"give exactly one of {', '.join((*CONTROL_KINDS, *RADIAL_KINDS))}",
                         path=path)
    (kind, raw), = node.items()
    if raw == "hold":
        return ComponentControl(kind, None)
    if kind == "volume":
        raise InputError("volume takes 'hold' (the radial strain rate is then -axial/2)",
                         path=f"{path}.{kind}")
    value = parse_quantity(raw, "pressure", f"{path}.{kind}")
    if not value > 0.0:
        raise InputError(f"p must be positive (compression), got {value:g} Pa",
                         path=f"{path}.{kind}")
    return ComponentControl(kind, value)


#: the measures a triaxial stage may be controlled by (two of them; docs/protocol.md)
STRESS_MEASURES = ("p", "q", "sigma_s")
MEASURES = ("axial", "radial", *STRESS_MEASURES, "volume")


def _measure(key: str, node, path: str) -> MeasureControl:
    """One measure control: ``axial``/``radial`` as a component; ``p``, ``q``, ``sigma_s``:
    ``hold``, ``{stress: hold | <pressure>}`` or ``{stress_rate: <pressure/time>}``;
    ``volume``: ``hold`` or ``{strain_rate: <rate>}``."""
    if key in ("axial", "radial"):
        if isinstance(node, dict) and any(k in node for k in (*RADIAL_KINDS, *DEVICE_KINDS)):
            raise InputError(f"with {', '.join(STRESS_MEASURES)} or volume as a control, "
                             f"'{key}' takes strain_rate, stress or stress_rate", path=path)
        return MeasureControl(key, _component(node, path))
    if node == "hold":
        return MeasureControl(key, ComponentControl(
            "strain_rate" if key == "volume" else "stress", 0.0 if key == "volume" else None))
    node = _mapping(node, path)
    allowed = ("strain_rate",) if key == "volume" else ("stress", "stress_rate")
    what = "a strain measure" if key == "volume" else "a stress measure"
    _check_keys(node, allowed, path)
    if len(node) != 1:
        raise InputError(f"{key} is {what}: give 'hold' or exactly one of "
                         f"{', '.join(allowed)}", path=path)
    (kind, raw), = node.items()
    kpath = f"{path}.{kind}"
    if kind == "strain_rate":
        return MeasureControl(key, ComponentControl(kind, parse_quantity(raw, "rate", kpath)))
    if kind == "stress_rate":
        return MeasureControl(key, ComponentControl(kind, parse_stress_rate(raw, kpath)))
    if raw == "hold":
        return MeasureControl(key, ComponentControl(kind, None))
    value = parse_quantity(raw, "pressure", kpath)
    if key == "p" and not value > 0.0:
        raise InputError(f"p must be positive (compression), got {value:g} Pa", path=kpath)
    if key == "sigma_s" and not value >= 0.0:
        raise InputError(f"sigma_s (a norm) cannot be negative, got {value:g} Pa", path=kpath)
    return MeasureControl(key, ComponentControl(kind, value))


def _measure_controls(node: dict, path: str):
    """``control: {q: hold, volume: hold}`` and the like: two measures of a triaxial stage
    -> (per-component summary, measures); see :class:`~gsh_lab.protocol.schema.StageSpec`."""
    _check_keys(node, MEASURES, path)
    if len(node) != 2:
        raise InputError(f"a triaxial stage controlled by measures takes exactly two of "
                         f"{', '.join(MEASURES)} (got {', '.join(map(str, node)) or 'none'})",
                         path=path)
    if "q" in node and "sigma_s" in node:
        raise InputError("q and sigma_s are one measure in a triaxial stage "
                         "(sigma_s = sqrt(2/3) |q|): hold one of them and another measure",
                         path=path)
    measures = tuple(_measure(k, sub, f"{path}.{k}") for k, sub in node.items())
    by = {m.measure: m.control for m in measures}
    mixed = ComponentControl("mixed", None)
    radial = by.get("radial", mixed)
    axial = by.get("axial", mixed)
    vol = by.get("volume")
    if vol is not None:  # two strain measures fix every rate
        if axial.kind == "strain_rate":
            radial = ComponentControl("strain_rate", 0.5 * (vol.value - axial.value))
        elif radial.kind == "strain_rate":
            axial = ComponentControl("strain_rate", vol.value - 2.0 * radial.value)
    return (radial, radial, axial), measures


def _controls(node, path: str):
    node = _mapping(node, path)
    if any(k in node for k in (*STRESS_MEASURES, "volume")):
        return _measure_controls(node, path)
    _check_keys(node, ("axial", "radial", "xx", "yy", "zz", "simple_shear"), path)
    assigned: dict[str, tuple[ComponentControl, str]] = {}
    for key, sub in node.items():
        targets = {"axial": ("zz",), "radial": ("xx", "yy")}.get(key, (key,))
        ctl = _radial_invariant(sub, f"{path}.{key}") if key == "radial" else None
        if isinstance(sub, dict) and any(k in sub for k in DEVICE_KINDS):
            if key not in ("axial", "zz"):
                raise InputError("loading devices (spring, step_motor) drive the axial "
                                 "component only", path=f"{path}.{key}")
            if "step_motor" in sub:  # only reached if the stage was not expanded
                raise InputError("step_motor is a stage of its own", path=f"{path}.{key}")
            _check_keys(sub, ("spring",), f"{path}.{key}")
            ctl = _spring(sub["spring"], f"{path}.{key}.spring")
        if ctl is None:
            ctl = _component(sub, f"{path}.{key}")
        for comp in targets:
            if comp in assigned:
                raise InputError(
                    f"component {comp} is controlled twice (by '{assigned[comp][1]}' and '{key}')",
                    path=f"{path}.{key}",
                )
            assigned[comp] = (ctl, key)
    for comp in ("xx", "yy", "zz"):
        if comp not in assigned:
            raise InputError(
                f"component {comp} has no control (give axial + radial, or xx, yy and zz)",
                path=path,
            )
    controls = tuple(assigned[c][0] for c in ("xx", "yy", "zz"))
    if controls[0].kind == "volume" and controls[2].kind != "strain_rate":
        raise InputError("radial volume: hold needs a strain-rate controlled axial component",
                         path=f"{path}.radial")
    return controls, ()


def _variable(var, path: str) -> str:
    if isinstance(var, str) and var in WAVE_VARIABLES:
        raise InputError(f"{var!r} is a wave output (outputs: [waves]), computed at the output "
                         "points only; it cannot end a stage", path=path)
    if not isinstance(var, str) or var not in VARIABLES:
        hint = get_close_matches(str(var), list(VARIABLES), n=1, cutoff=0.6)
        hint_text = f" (did you mean '{hint[0]}'?)" if hint else ""
        raise InputError(
            f"unknown variable {var!r}{hint_text}; known: {', '.join(VARIABLES)}", path=path
        )
    return var


def _condition(node, path: str) -> Condition:
    node = _mapping(node, path)
    if "stationary" in node:
        _check_keys(node, ("stationary", "per", "below"), path,
                    required=("stationary", "per", "below"))
        names = node["stationary"]
        names = [names] if isinstance(names, str) else names
        if not isinstance(names, list) or not names:
            raise InputError("expected a variable name or a list of them",
                             path=f"{path}.stationary")
        names = tuple(_variable(v, f"{path}.stationary[{i}]") for i, v in enumerate(names))
        per = _variable(node["per"], f"{path}.per")
        tol = _positive(parse_quantity(node["below"], "dimensionless", f"{path}.below"),
                        f"{path}.below", "tolerance")
        return Condition(per, "stationary", tol, names)
    _check_keys(node, ("variable", *CONDITION_KINDS), path, required=("variable",))
    var = _variable(node["variable"], f"{path}.variable")
    kinds = [k for k in CONDITION_KINDS if k in node]
    if len(kinds) != 1:
        raise InputError(f"give exactly one of {', '.join(CONDITION_KINDS)}", path=path)
    kind = kinds[0]
    value = parse_quantity(node[kind], VARIABLES[var][0], f"{path}.{kind}")
    return Condition(var, kind, value)


def _output(node, path: str) -> OutputSpec:
    if node is None:
        return OutputSpec()
    node = _mapping(node, path)
    _check_keys(node, ("points", "every", "log_from"), path)
    if "points" in node and "every" in node:
        raise InputError("give either 'points' or 'every', not both", path=path)
    if "log_from" in node and "every" in node:
        raise InputError("'log_from' spaces 'points' logarithmically; it excludes 'every'",
                         path=path)
    if "every" in node:
        every = _positive(parse_quantity(node["every"], "time", f"{path}.every"), f"{path}.every",
                          "output spacing")
        return OutputSpec(points=None, every=every)
    points = node.get("points", 201)
    if not isinstance(points, int) or isinstance(points, bool) or not 2 <= points <= MAX_POINTS:
        raise InputError(f"points must be an integer in [2, {MAX_POINTS}], got {points!r}",
                         path=f"{path}.points")
    log_from = None
    if "log_from" in node:
        log_from = _positive(parse_quantity(node["log_from"], "time", f"{path}.log_from"),
                             f"{path}.log_from", "log_from")
    return OutputSpec(points=points, log_from=log_from)


def _output_groups(node, path: str) -> tuple[str, ...]:
    """``outputs: [waves]`` (a list of output groups, or one name) -> a tuple of names."""
    if node is None:
        return ()
    items = [node] if isinstance(node, str) else node
    if not isinstance(items, list):
        raise InputError(f"expected a list of output groups ({', '.join(OUTPUT_GROUPS)}), got "
                         f"{_kind(node)}", path=path)
    out = []
    for i, item in enumerate(items):
        if item not in OUTPUT_GROUPS:
            hint = get_close_matches(str(item), OUTPUT_GROUPS, n=1, cutoff=0.6)
            hint_text = f" (did you mean '{hint[0]}'?)" if hint else ""
            raise InputError(f"unknown output group {item!r}{hint_text}; known: "
                             f"{', '.join(OUTPUT_GROUPS)}", path=f"{path}[{i}]")
        if item not in out:
            out.append(item)
    return tuple(out)


def with_outputs(protocol: Protocol, groups) -> Protocol:
    """``protocol`` with the output ``groups`` (e.g. ``("waves",)``, ``gsh-lab run --waves``)
    requested at the top level, i.e. for every stage."""
    def merged(have):
        return tuple(dict.fromkeys((*have, *groups)))

    return replace(protocol, outputs=merged(protocol.outputs),
                   stages=tuple(replace(st, outputs=merged(st.outputs))
                                for st in protocol.stages))


def _stages(nodes, path: str, names: set, suffix: str = "") -> list[StageSpec]:
    """Flatten a stage list; ``{repeat: N, stages: [...]}`` blocks repeat their stages N
    times, the k-th copy's names getting the suffix ``_k`` (nested blocks: ``_k_j``)."""
    if not isinstance(nodes, list) or not nodes:
        raise InputError("expected a non-empty list of stages", path=path)
    out: list[StageSpec] = []
    for i, node in enumerate(nodes):
        here = f"{path}[{i}]"
        if isinstance(node, dict) and "repeat" in node:
            _check_keys(node, ("repeat", "stages"), here, required=("repeat", "stages"))
            n = node["repeat"]
            if not isinstance(n, int) or isinstance(n, bool) or n < 1:
                raise InputError(f"repeat must be a positive integer, got {n!r}",
                                 path=f"{here}.repeat")
            for k in range(1, n + 1):
                out.extend(_stages(node["stages"], f"{here}.stages", names, f"{suffix}_{k}"))
                if len(out) > MAX_STAGES:
                    raise InputError(f"the protocol expands to more than {MAX_STAGES} stages",
                                     path=f"{here}.repeat")
        elif _is_step_motor(node):
            out.extend(_step_motor_stages(node, here, names, suffix, len(out)))
            if len(out) > MAX_STAGES:
                raise InputError(f"the protocol expands to more than {MAX_STAGES} stages",
                                 path=here)
        else:
            out.append(_stage(node, here, names, suffix, len(out)))
    return out


SHEAR_NORMALS = ("normal_stress", "height")


def _simple_shear(node, path: str):
    """``control: {simple_shear: {rate: <rate>, normal_stress: hold | <pressure>}}`` or
    ``{rate: .., height: hold}`` -> (principal rates for the level rule, ShearControl)."""
    _check_keys(node, ("simple_shear",), path)
    spath = f"{path}.simple_shear"
    sub = _mapping(node["simple_shear"], spath)
    _check_keys(sub, ("rate", *SHEAR_NORMALS), spath, required=("rate",))
    rate = parse_quantity(sub["rate"], "rate", f"{spath}.rate")
    normals = [k for k in SHEAR_NORMALS if k in sub]
    if len(normals) != 1:
        raise InputError(f"give exactly one of {', '.join(SHEAR_NORMALS)}", path=spath)
    key = normals[0]
    raw = sub[key]
    value = None
    if key == "height" and raw != "hold":
        raise InputError("height takes 'hold' (eps_yy is then kept at rate 0)",
                         path=f"{spath}.height")
    if key == "normal_stress" and raw != "hold":
        value = parse_quantity(raw, "pressure", f"{spath}.normal_stress")
        if not value > 0.0:
            raise InputError(f"normal stress must be positive (compression), got {value:g} Pa",
                             path=f"{spath}.normal_stress")
    shear = ShearControl(rate, "stress" if key == "normal_stress" else "height", value)
    half = ComponentControl("strain_rate", 0.5 * rate)
    principal = (half, ComponentControl("strain_rate", -0.5 * rate),
                 ComponentControl("strain_rate", 0.0))
    return principal, shear


def _stage_level(node, path: str) -> str | None:
    """A stage's own ``level:`` (``auto`` or a level name), or None."""
    if "level" not in node:
        return None
    from gsh_lab.models import LEVELS

    level = node["level"]
    if not isinstance(level, str) or level not in ("auto", *LEVELS):
        raise InputError(f"unknown model level {level!r}; known: auto, {', '.join(LEVELS)}",
                         path=f"{path}.level")
    return None if level == "auto" else level


def _stage(node, path: str, names: set, suffix: str = "", index: int = 0) -> StageSpec:
    node = _mapping(node, path)
    _check_keys(node, ("name", "control", "duration", "until", "output", "T_a", "outputs",
                       "level"), path,
                required=("control",))
    name = node.get("name", f"stage{index}")
    if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
        raise InputError(
            f"stage name must be letters, digits, '_' or '-', got {name!r}", path=f"{path}.name"
        )
    name += suffix
    if name in names:
        raise InputError(f"duplicate stage name {name!r}", path=f"{path}.name")
    names.add(name)
    shear, measures = None, ()
    if isinstance(node["control"], dict) and "simple_shear" in node["control"]:
        controls, shear = _simple_shear(node["control"], f"{path}.control")
    else:
        controls, measures = _controls(node["control"], f"{path}.control")
    duration = node.get("duration")
    if duration is not None:
        duration = parse_quantity(duration, "time", f"{path}.duration")
        if not MIN_DURATION <= duration <= MAX_DURATION:
            raise InputError(f"duration must lie in [{MIN_DURATION:g} s, {MAX_DURATION:g} s] (no "
                             f"time scale of the model is shorter, no test longer), got "
                             f"{duration:g} s", path=f"{path}.duration")
    until_node = node.get("until") or []
    if isinstance(until_node, dict):
        until_node = [until_node]
    if not isinstance(until_node, list):
        raise InputError(f"expected a list of conditions, got {_kind(until_node)}",
                         path=f"{path}.until")
    until = tuple(_condition(c, f"{path}.until[{i}]") for i, c in enumerate(until_node))
    if duration is None and not until:
        raise InputError("a stage needs a 'duration' or an 'until' condition", path=path)
    output = _output(node.get("output"), f"{path}.output")
    if output.every is not None and duration is not None and duration / output.every > MAX_POINTS:
        raise InputError(f"every {output.every:g} s over the stage's {duration:g} s gives "
                         f"{duration / output.every:.3g} output points, more than {MAX_POINTS}",
                         path=f"{path}.output.every")
    T_a = parse_quantity(node.get("T_a", 0.0), "dimensionless", f"{path}.T_a")
    if not 0.0 <= T_a <= MAX_TEMPERATURE:
        raise InputError(
            f"T_a must lie in [0, {MAX_TEMPERATURE:g}] (units of f0/s: 1 is a shear rate of "
            f"1/s), got {T_a:g}",
            path=f"{path}.T_a")
    device = "spring" if any(c.kind == "spring" for c in controls) else None
    outputs = _output_groups(node.get("outputs"), f"{path}.outputs")
    return StageSpec(name, controls, duration, until, output, path, T_a, device, shear,
                     measures, outputs, _stage_level(node, path))


def parse_protocol_data(
    data: Any, text: str, source: str, base_dir: Path | None = None
) -> Protocol:
    """Validate parsed YAML ``data``; every error names ``source`` and a key path."""
    try:
        data = _mapping(data, None) if data is not None else None
        if data is None:
            raise InputError("empty protocol")
        _check_keys(data, TOP_KEYS, None, required=("material", "samples", "stages"))
        name = data.get("name", Path(source).stem)
        description = data.get("description", "")
        if not isinstance(name, str) or not isinstance(description, str):
            raise InputError("name and description must be text", path="name")
        material = _material(data["material"])
        material = MaterialSpec(material.parameter_set, material.overrides, base_dir)
        model = _model(data.get("model"))
        solver = _solver(data.get("solver"))
        samples_node = _mapping(data["samples"], "samples")
        if not samples_node:
            raise InputError("at least one sample is needed", path="samples")
        samples = []
        for sname, snode in samples_node.items():
            if not isinstance(sname, str):
                raise InputError(
                    f"sample name must be text, got {sname!r} (quote it in the YAML)",
                    path=f"samples.{sname}",
                )
            if not sname.replace("_", "").replace("-", "").isalnum():
                raise InputError(
                    f"sample name must be letters, digits, '_' or '-', got {sname!r}",
                    path=f"samples.{sname}",
                )
            samples.append(_sample(sname, snode, f"samples.{sname}"))
        outputs = _output_groups(data.get("outputs"), "outputs")
        stages = tuple(replace(st, outputs=tuple(dict.fromkeys((*outputs, *st.outputs))))
                       for st in _stages(data["stages"], "stages", set()))
        if any(st.shear for st in stages):  # the tensor element has no loading devices
            for st in stages:
                if st.device:
                    raise InputError(f"a loading device ({st.device}) cannot be combined with "
                                     "simple shear in one protocol (the tensor element has "
                                     "none)", path=f"{st.path}.control")
                if st.measures:
                    raise InputError("controls by measures (p, q, sigma_s, volume) cannot be "
                                     "combined with simple shear in one protocol (the tensor "
                                     "element holds components only)", path=f"{st.path}.control")
    except InputError as exc:
        raise InputError(exc.message, source, exc.path) from None
    return Protocol(
        name=name, description=description, material=material, model=model, solver=solver,
        samples=tuple(samples), stages=stages, source=source, text=text, outputs=outputs,
    )


def parse_protocol_text(text: str, source: str = "<protocol>", base_dir: Path | None = None):
    return parse_protocol_data(load_yaml_text(text, source), text, source, base_dir)


def load_protocol(path: str | Path) -> Protocol:
    """Read and validate a protocol file (a path, or the name of a shipped protocol)."""
    from gsh_lab.resources import shipped_files

    p = Path(path)
    if not p.exists():
        shipped = shipped_files("protocols")
        if str(path) in shipped:
            p = shipped[str(path)]
        else:  # the likely name first (the line is capped): a typo, or a shipped file's path
            hint = get_close_matches(p.stem, list(shipped), n=1, cutoff=0.6)
            mean = (f"; did you mean the shipped protocol '{hint[0]}'?" if hint else
                    "; 'gsh-lab protocols list' shows the shipped ones")
            raise InputError(f"no such file, and not a shipped protocol{mean}",
                             source=str(path))
    data, text = read_yaml_file(p)
    return parse_protocol_data(data, text, p.name, p.resolve().parent)
