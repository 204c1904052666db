"""Typed protocol objects: what a lab protocol says, validated, in SI units.

Produced by :func:`gsh_lab.protocol.parse.parse_protocol` from YAML; nothing
downstream reads YAML. All stresses, strains and rates are
**compression-positive** here, as the user wrote them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class MaterialSpec:
    parameter_set: str  # name or path
    overrides: dict[str, Any] = field(default_factory=dict)
    base_dir: Path | None = None  # folder of the protocol, for relative parameter paths


@dataclass(frozen=True)
class ModelSpec:
    level: str = "auto"
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SolverSpec:
    method: str = "auto"
    rtol: float = 1e-6
    atol: float | None = None  # None: rtol * 1e-3 (strain units)
    max_steps: int = 200_000
    constraint_stabilization: float = 0.0  # kappa [1/s] of the mixed-control drift correction


@dataclass(frozen=True)
class DensitySpec:
    kind: str  # "void_ratio" | "density_ratio" | "relative_density"
    value: float


@dataclass(frozen=True)
class SampleSpec:
    name: str
    density: DensitySpec
    stress: tuple[float, float, float]  # principal xx, yy, zz [Pa], compression-positive
    preparation: str = "consolidated"
    T_g0: float | None = None  # initial granular temperature (relaxational level), units of f0/s


@dataclass(frozen=True)
class ComponentControl:
    """``kind``: ``strain_rate`` [1/s], ``stress`` (hold; ``value`` None = hold current)
    [Pa], or ``stress_rate`` [Pa/s]."""

    kind: str
    value: float | None


@dataclass(frozen=True)
class Condition:
    """``variable`` crossing ``value``: ``rises_to``, ``falls_to`` or ``reaches``; or
    ``kind == "stationary"``: every variable of ``variables`` changes, per unit of
    ``variable`` (e.g. ``eps_a``), by less than ``value`` times its own size."""

    variable: str
    kind: str
    value: float
    variables: tuple[str, ...] = ()


@dataclass(frozen=True)
class OutputSpec:
    points: int | None = 201
    every: float | None = None  # s
    log_from: float | None = None  # s after the stage start: log-spaced output from there


@dataclass(frozen=True)
class StageSpec:
    name: str
    controls: tuple[ComponentControl, ComponentControl, ComponentControl]
    duration: float | None
    until: tuple[Condition, ...]
    output: OutputSpec
    path: str  # key path, e.g. "stages[0]"
    T_a: float = 0.0  # ambient granular temperature during the stage (vibration, tapping)


@dataclass(frozen=True)
class Protocol:
    name: str
    description: str
    material: MaterialSpec
    model: ModelSpec
    solver: SolverSpec
    samples: tuple[SampleSpec, ...]
    stages: tuple[StageSpec, ...]
    source: str  # file name (for messages)
    text: str  # the YAML text as read (stored in results)
