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
    fast_path: bool = True  # use the axisymmetric closed-form path where it applies
    #: stop an explicit method's stage when Hairer's test finds the problem stiff
    #: (gsh_lab.solver.stiffness)
    stiffness_check: bool = True
    #: stop a Radau stage whose Newton iterations fail at every step and whose pace has
    #: collapsed, where it could not reach its exactly known end within ten times the steps
    #: its cap leaves (gsh_lab.solver.pace)
    pace_check: bool = True


@dataclass(frozen=True)
class DensitySpec:
    kind: str  # "void_ratio" | "density_ratio" | "relative_density"
    value: float


@dataclass(frozen=True)
class SampleSpec:
    name: str
    density: DensitySpec
    stress: tuple[float, float, float]  # principal xx, yy, zz [Pa], compression-positive
    #: "consolidated", "at_rest" (relaxational level) or "unjammed" (hypoplastic level: no
    #: elastic strain, ``stress`` all zero)
    preparation: str = "consolidated"
    T_g0: float | None = None  # initial granular temperature (relaxational level), units of f0/s


@dataclass(frozen=True)
class ComponentControl:
    """``kind``: ``strain_rate`` [1/s], ``stress`` (hold; ``value`` None = hold current)
    [Pa], ``stress_rate`` [Pa/s], or ``spring`` (a soft spring to a loading device:
    ``value`` the device's strain rate [1/s], ``stiffness`` the spring's [Pa per unit
    strain])."""

    kind: str
    value: float | None
    stiffness: float | None = None


@dataclass(frozen=True)
class MeasureControl:
    """One of the two controls of a triaxial stage given by measures (docs/protocol.md,
    "Combined controls"): ``measure`` is ``axial`` (``sigma_a`` or ``eps_a``), ``radial``
    (``sigma_r`` or ``eps_r``, both radial components alike), ``p``, ``q``, ``sigma_s``
    (stress measures: ``control.kind`` ``stress`` or ``stress_rate``) or ``volume``
    (``eps_v``: ``control.kind`` ``strain_rate``); ``control`` as for a component
    (compression-positive, SI)."""

    measure: str
    control: ComponentControl


@dataclass(frozen=True)
class ShearControl:
    """Simple shear in the xy plane (y the normal direction), run on the tensor element
    (:mod:`gsh_lab.models.tensor`). ``rate``: engineering shear strain rate
    ``dgamma_xy/dt = 2 deps_xy/dt`` [1/s]; ``normal``: ``stress`` (``sigma_yy`` held at
    ``normal_stress``, None = its value at the stage start) or ``height`` (``eps_yy`` rate 0).
    ``eps_xx``, ``eps_zz``, ``eps_yz``, ``eps_xz`` are kept at rate 0."""

    rate: float
    normal: str
    normal_stress: float | None = None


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
    #: loading device of the stage: None (stiff), "spring", or "step_motor" (a pulse or a
    #: pause of a step-motor block, expanded by the parser)
    device: str | None = None
    #: simple shear (tensor element); ``controls`` then holds the principal rates of the
    #: imposed shear rate tensor (+-rate/2, 0: what the level rule reads), not the controls
    shear: ShearControl | None = None
    #: a triaxial stage given by two measures (``{q: hold, volume: hold}``, ...); ``controls``
    #: then holds what is known per component (``axial``/``radial`` controls, strain rates
    #: that follow from two strain measures) and kind ``mixed`` for the components the
    #: measures set jointly
    measures: tuple[MeasureControl, ...] = ()
    #: optional output groups written at every output point (``outputs: [waves]``: the wave
    #: speeds and damping of :mod:`gsh_lab.material.waves`), the protocol's and the stage's
    outputs: tuple[str, ...] = ()
    #: the stage's own model level (``level:`` key; None or "auto": the level rule picks the
    #: least level this stage needs, see :mod:`gsh_lab.scene.build`)
    level: str | None = None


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
    outputs: tuple[str, ...] = ()  # output groups requested for every stage (top level)
