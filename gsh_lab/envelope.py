"""Response envelopes: small probes in every direction of the Rendulic plane.

From a given state of a sample (its initial state, or the end of a protocol
stage), :func:`response_envelope` applies ``N`` small probes of fixed size in
the triaxial (Rendulic) plane and records the response of each:

* ``space="strain"``: strain increments ``(d eps_a, sqrt(2) d eps_r) =
  size (cos theta, sin theta)`` (fixed Frobenius norm ``size`` of the strain
  increment tensor), each imposed at a constant strain rate; the response is
  the stress increment ``(d sigma_a, sqrt(2) d sigma_r)``.
* ``space="stress"``: stress increments of fixed norm ``size`` [Pa], imposed as
  stress ramps (mixed control solves the strain rates); the response is the
  strain increment.

Every probe is its own stage from the same state (``ElementSystem`` +
``integrate_stage``, the level's breakdown events included). An ellipse is
fitted to the response points (direct least squares, Fitzgibbon et al.
1999): centre, semi-axes, orientation, and the fit residual.

What to expect on the hypoplastic level: the stress rate is positively
homogeneous of degree one in the strain rate, ``d sigma/dt = L v + N |v_s|``
exactly ([2c-7, 2c-8]: every term is linear in ``v`` except those with
``|v_s|``), so the response to a small strain probe ``d`` is
``L d + N |d_s|``. Responses to opposite probes do not cancel: their mean is
``N |d_s|``, the centre of the envelope is offset from the origin (the
incremental nonlinearity of hypoplasticity). Because ``|d_s|`` is the norm of
the *deviatoric* part only, not of the whole probe, the envelope consists of
two half-ellipses (``(L + N g) d`` and ``(L - N g) d`` for probes on either side
of the isotropic direction, ``g = d|v_s|/dv``) joined on the isotropic axis;
the fitted single ellipse is an approximation whose residual says how good.

Levels: hypoplastic and relaxational. The dense-flow level is refused: its stress
depends on the strain rate (viscous stress [2c-2, 2c-2a]), which the probes' read-out
from the state stress would omit.

Coordinates: compression-positive; the Rendulic plane's horizontal axis is
``sqrt(2)`` times the radial component, the vertical axis the axial one;
``theta`` and the orientation are measured from the horizontal axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.fileio import save_figure
from gsh_lab.models.element import STRAIN_RATE, STRESS, Drive, ElementSystem
from gsh_lab.solver.methods import METHODS
from gsh_lab.solver.stage import COMPLETED, Event, integrate_stage

SPACES = ("strain", "stress")
#: default probe rates: strain probes at 1e-4 /s, stress probes at 10 kPa/s (the
#: hypoplastic level is rate-independent; on the relaxational level the rate matters)
DEFAULT_RATE = {"strain": 1e-4, "stress": 1e4}
SQRT2 = math.sqrt(2.0)


class EnvelopeBreakdown(RuntimeError):
    """The state the envelope starts from could not be reached (a stage broke down)."""


@dataclass
class EllipseFit:
    """An ellipse in the Rendulic plane (horizontal: sqrt(2) radial, vertical: axial)."""

    centre: tuple[float, float]
    semi_axes: tuple[float, float]  # major, minor
    orientation: float  # angle of the major axis from the horizontal axis [rad], in [0, pi)
    residual: float  # RMS radial distance of the points from the ellipse / mean semi-axis

    def radius(self, direction) -> float:
        """Distance from the centre to the ellipse along the unit vector ``direction``."""
        c, s = math.cos(self.orientation), math.sin(self.orientation)
        a, b = self.semi_axes
        x = direction[0] * c + direction[1] * s
        y = -direction[0] * s + direction[1] * c
        return 1.0 / math.sqrt((x / a) ** 2 + (y / b) ** 2)


@dataclass
class Envelope:
    """The response envelope of one sample at one state."""

    sample: str
    after: str | None  # stage whose end state was probed (None: the initial state)
    level: str
    space: str
    size: float
    rate: float
    theta: np.ndarray  # (N,) probe directions [rad]
    probe: np.ndarray  # (N, 2) the increments imposed: (axial, radial), compression-positive
    response: np.ndarray  # (N, 2) the increments obtained: (axial, radial)
    status: list[str] = field(default_factory=list)  # per probe
    messages: list[str] = field(default_factory=list)
    start_stress: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_state: np.ndarray | None = None  # the level's state vector at the probed state
    ellipse: EllipseFit | None = None

    @property
    def ok(self) -> bool:
        return all(s == COMPLETED for s in self.status)

    @property
    def rendulic(self) -> np.ndarray:
        """Responses in Rendulic coordinates ``(sqrt(2) radial, axial)``."""
        return np.column_stack([SQRT2 * self.response[:, 1], self.response[:, 0]])


def fit_ellipse(points) -> EllipseFit:
    """Direct least-squares ellipse fit (Fitzgibbon, Pilu & Fisher 1999) to ``(N, 2)`` points.

    Raises ``ValueError`` if fewer than 5 points are given or no ellipse fits.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 5:
        raise ValueError("an ellipse fit needs at least 5 points in the plane")
    shift = pts.mean(axis=0)
    scale = np.abs(pts - shift).max() or 1.0
    x, y = ((pts - shift) / scale).T
    D = np.column_stack([x * x, x * y, y * y, x, y, np.ones_like(x)])
    S = D.T @ D
    C = np.zeros((6, 6))
    C[0, 2] = C[2, 0] = 2.0
    C[1, 1] = -1.0
    # minimise a^T S a subject to a^T C a = 4AC - B^2 = 1: an eigenvector of S^-1 C; of
    # those with a^T C a > 0 (ellipses), the one of least algebraic error a^T S a / a^T C a
    _, V = np.linalg.eig(np.linalg.solve(S, C))
    best, best_err = None, np.inf
    for k in range(6):
        a = np.real(V[:, k])
        constraint = 4 * a[0] * a[2] - a[1] ** 2
        if constraint > 0 and (a @ S @ a) / constraint < best_err:
            best, best_err = a, (a @ S @ a) / constraint
    if best is None:
        raise ValueError("no ellipse fits these points")
    A, B, Cc, Dd, E, F = best
    M2 = np.array([[2 * A, B], [B, 2 * Cc]])
    c0 = np.linalg.solve(M2, [-Dd, -E])
    F0 = F + 0.5 * (Dd * c0[0] + E * c0[1])
    Q = np.array([[A, B / 2], [B / 2, Cc]]) / (-F0)
    evals, evecs = np.linalg.eigh(Q)
    if not np.all(evals > 0):
        raise ValueError("no ellipse fits these points")
    semi = 1.0 / np.sqrt(evals)  # ascending eigenvalues: major axis first
    major = evecs[:, 0]
    orientation = math.atan2(major[1], major[0]) % math.pi
    fit = EllipseFit(tuple(shift + scale * c0), (scale * semi[0], scale * semi[1]),
                     orientation, 0.0)
    rel = []
    for p in pts:
        d = p - np.array(fit.centre)
        r = float(np.hypot(*d))
        rel.append((r - fit.radius(d / r)) if r > 0 else -fit.semi_axes[1])
    fit.residual = float(np.sqrt(np.mean(np.square(rel))) / np.mean(fit.semi_axes))
    return fit


def state_after(scene, plan, after: str | None):
    """The level's state vector of ``plan``'s sample at the end of stage ``after``
    (``None``: the initial state), by running the protocol up to it."""
    if after is None:
        return np.array(plan.y0, dtype=float)
    names = [s.name for s in scene.stages]
    if after not in names:
        raise InputError(f"no stage named {after!r} (stages: {', '.join(names)})",
                         scene.protocol.source, "--after")
    from gsh_lab.lab import run_sample

    k = names.index(after)
    sample = run_sample(replace(scene, stages=scene.stages[: k + 1]), plan)
    last = sample.stages[-1]
    if not all(st.ok for st in sample.stages):
        bad = next(st for st in sample.stages if not st.ok)
        raise EnvelopeBreakdown(f"sample '{plan.spec.name}': stage {bad.spec.name} "
                                f"{bad.status}: {bad.message}")
    return _state_from_outputs(scene.level, last.data)


def _state_from_outputs(level, data) -> np.ndarray:
    """Rebuild the state vector from the last output point of a stage (tension-positive)."""
    out = []
    for name in level.state_names:
        if name.startswith("eps_") and name[-1] in "123":
            i = int(name[-1]) - 1
            out.append(-data["strain"][-1, i, i])
        elif name.startswith("u_") and name[-1] in "123":
            i = int(name[-1]) - 1
            out.append(-data["elastic_strain"][-1, i, i])
        elif name == "T_g":
            out.append(data["T_g"][-1])
        else:
            raise InputError(f"response envelopes are not available on the "
                             f"'{level.name}' level (state component {name!r})")
    return np.array(out, dtype=float)


def _probe_drives(space, d_axial, d_radial, duration, stress_now):
    if space == "strain":
        return [Drive(STRAIN_RATE, rate=d_radial / duration)] * 2 + [
            Drive(STRAIN_RATE, rate=d_axial / duration)]
    return [Drive(STRESS, rate=d_radial / duration, target=stress_now[0]),
            Drive(STRESS, rate=d_radial / duration, target=stress_now[1]),
            Drive(STRESS, rate=d_axial / duration, target=stress_now[2])]


def probe(scene, kernel, y0, space: str, d_axial: float, d_radial: float, rate: float,
          events=()):
    """One probe from state ``y0``: returns ``(response_axial, response_radial, status,
    message)``. Increments are compression-positive; ``rate`` [1/s or Pa/s] sets the
    probe's duration, ``norm(increment)/rate``."""
    norm = math.sqrt(d_axial**2 + 2 * d_radial**2)
    duration = norm / rate
    s0 = [float(s) for s in kernel.stress(kernel.prepare(list(y0)))]
    system = ElementSystem(kernel, _probe_drives(space, d_axial, d_radial, duration, s0), 0.0)
    method = METHODS[scene.method]
    name = method.fallback if getattr(method, "grid", False) else method.name
    integ = integrate_stage(system, np.array(y0, dtype=float), 0.0, duration, name,
                            scene.rtol, scene.atol, list(events),
                            max_steps=scene.protocol.solver.max_steps,
                            stiffness_check=scene.protocol.solver.stiffness_check,
                            pace_check=scene.protocol.solver.pace_check,
                            stop_message="probe completed",
                            residual_limit=max(1e-3, 10.0 * scene.rtol))
    y1 = integ.y_end
    if space == "strain":
        s1 = [float(s) for s in kernel.stress(kernel.prepare(list(y1)))]
        ra, rr = s1[2] - s0[2], 0.5 * (s1[0] + s1[1] - s0[0] - s0[1])
    else:  # strains are tension-positive inside
        ra = -(y1[2] - y0[2])
        rr = -0.5 * (y1[0] + y1[1] - y0[0] - y0[1])
    return ra, rr, integ.status, integ.message


def response_envelope(scene, sample: str | None = None, after: str | None = None,
                      directions: int = 36, size: float | None = None,
                      space: str = "strain", rate: float | None = None) -> Envelope:
    """Probe one sample of ``scene`` in ``directions`` directions of the Rendulic plane.

    ``size``: norm of the probe increments (strain, default 1e-4; stress [Pa], default
    1 percent of the mean stress). ``after``: the stage whose end state is probed.
    """
    if scene.level.name == "dense_flow":  # refused before anything runs
        why = ("response envelopes are not available on the dense-flow level (a probe reads the "
               "state stress, not the viscous stress its rate adds): probe on the relaxational "
               "level (--level relaxational)")
        if scene.level_reason.startswith("requested explicitly"):  # forced: name where
            on_cli = "command line" in scene.level_reason
            raise InputError(why, None if on_cli else scene.protocol.source,
                             "--level" if on_cli else "model.level")
        # chosen by the level rule: name the protocol and the reason
        raise InputError(f"{why}; the level rule chose dense flow ({scene.level_reason})",
                         scene.protocol.source, "model.level")
    if space not in SPACES:
        raise InputError(f"unknown probe space {space!r}; expected one of: {', '.join(SPACES)}",
                         path="--space")
    if not isinstance(directions, int) or directions < 5:
        raise InputError(f"need at least 5 directions for an ellipse, got {directions!r}",
                         path="--directions")
    plans = {p.spec.name: p for p in scene.samples}
    if sample is None:
        plan = scene.samples[0]
    elif sample in plans:
        plan = plans[sample]
    else:
        raise InputError(f"no sample named {sample!r} (samples: {', '.join(plans)})",
                         scene.protocol.source, "--sample")
    rate = DEFAULT_RATE[space] if rate is None else rate
    if not rate > 0:
        raise InputError(f"the probe rate must be positive, got {rate:g}", path="--rate")
    y0 = state_after(scene, plan, after)
    level = scene.level
    kernel = level.kernel(plan.x0)
    s0 = tuple(float(s) for s in kernel.stress(kernel.prepare(list(y0))))
    if size is None:
        size = 1e-4 if space == "strain" else 0.01 * sum(s0) / 3.0
    if not size > 0:
        raise InputError(f"the probe size must be positive, got {size:g}", path="--size")
    events = [Event(b.name, (lambda t_, y_, f=b.function: f(list(map(float, y_)))), -1,
                    "breakdown", b.reason) for b in level.breakdown_events(kernel)]
    theta = np.linspace(0.0, 2 * math.pi, directions, endpoint=False)
    # (horizontal, vertical) = (sqrt(2) radial, axial) = size (cos, sin)
    probes = np.column_stack([size * np.sin(theta), size * np.cos(theta) / SQRT2])
    env = Envelope(plan.spec.name, after, level.name, space, float(size), float(rate), theta,
                   probes, np.zeros_like(probes), start_stress=s0, start_state=y0)
    for n, (da, dr) in enumerate(probes):
        ra, rr, status, message = probe(scene, kernel, y0, space, da, dr, rate, events)
        env.response[n] = (ra, rr)
        env.status.append(status)
        env.messages.append(message)
    if env.ok:
        try:
            env.ellipse = fit_ellipse(env.rendulic)
        except (ValueError, np.linalg.LinAlgError):
            env.ellipse = None
    return env


def write_envelopes(path, envelopes, scene, command=None):
    """Write envelopes to an HDF5 file atomically (layout: ``/envelopes/<sample>``; built in
    memory: :func:`gsh_lab.fileio.write_hdf5`)."""
    import datetime as _dt
    import json
    import sys

    from gsh_lab import __version__
    from gsh_lab.fileio import write_hdf5

    unit_in, unit_out = ("1", "Pa") if envelopes[0].space == "strain" else ("Pa", "1")

    def fill(f):
        f.attrs["format"] = "gsh-lab envelope"
        f.attrs["format_version"] = 1
        f.attrs["gsh_lab_version"] = __version__
        f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        f.attrs["protocol_name"] = scene.protocol.name
        f.attrs["protocol_text"] = scene.protocol.text
        f.attrs["command"] = " ".join(command if command is not None else sys.argv)
        f.attrs["parameter_set"] = scene.params.name
        f.attrs["level"] = scene.level.name
        f.attrs["level_reason"] = scene.level_reason
        g = f.create_group("envelopes")
        for env in envelopes:
            e = g.create_group(env.sample)
            e.attrs["after_stage"] = env.after or ""
            e.attrs["space"] = env.space
            e.attrs["size"] = env.size
            e.attrs["rate"] = env.rate
            e.attrs["start_stress"] = np.array(env.start_stress)
            e.attrs["status"] = json.dumps(env.status)
            e.attrs["messages"] = json.dumps(env.messages)
            e.attrs["coordinates"] = ("compression-positive; Rendulic plane: horizontal "
                                      "sqrt(2) radial, vertical axial")
            for name, arr, unit, what in (
                ("theta", env.theta, "rad", "probe direction from the horizontal axis"),
                ("probe_axial", env.probe[:, 0], unit_in, "imposed axial increment"),
                ("probe_radial", env.probe[:, 1], unit_in, "imposed radial increment"),
                ("response_axial", env.response[:, 0], unit_out, "axial response"),
                ("response_radial", env.response[:, 1], unit_out, "radial response"),
            ):
                ds = e.create_dataset(name, data=np.asarray(arr, dtype=float))
                ds.attrs["units"], ds.attrs["description"] = unit, what
            if env.ellipse is not None:
                el = env.ellipse
                e.attrs["ellipse_centre"] = np.array(el.centre)
                e.attrs["ellipse_semi_axes"] = np.array(el.semi_axes)
                e.attrs["ellipse_orientation_deg"] = math.degrees(el.orientation)
                e.attrs["ellipse_fit_residual"] = el.residual
    return write_hdf5(path, fill)


def plot_envelopes(path, envelopes, title=""):
    """Draw the probes and responses in the Rendulic plane (one panel each)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.8))
    strain = envelopes[0].space == "strain"
    for env in envelopes:
        p = np.column_stack([SQRT2 * env.probe[:, 1], env.probe[:, 0]])
        r = env.rendulic
        sp, sr = (1e2, 1e-3) if strain else (1e-3, 1e2)  # strain in %, stress in kPa
        a1.plot(*(sp * np.vstack([p, p[:1]])).T, "o-", ms=3, label=env.sample)
        (line,) = a2.plot(*(sr * np.vstack([r, r[:1]])).T, "o", ms=3, label=env.sample)
        if env.ellipse is not None:
            el = env.ellipse
            t = np.linspace(0, 2 * math.pi, 200)
            c, s = math.cos(el.orientation), math.sin(el.orientation)
            x = el.semi_axes[0] * np.cos(t)
            y = el.semi_axes[1] * np.sin(t)
            a2.plot(sr * (el.centre[0] + c * x - s * y), sr * (el.centre[1] + s * x + c * y),
                    "-", color=line.get_color(), lw=0.8,
                    label=f"fit (residual {el.residual:.1e})")
            a2.plot([sr * el.centre[0]], [sr * el.centre[1]], "+", color=line.get_color())
    names = ("strain [%]", "stress [kPa]") if strain else ("stress [kPa]", "strain [%]")
    for ax, what, head in ((a1, names[0], "probes"), (a2, names[1], "responses")):
        ax.set_xlabel(f"sqrt(2) radial {what}")
        ax.set_ylabel(f"axial {what}")
        ax.set_title(head)
        ax.axhline(0, color="0.7", lw=0.5)
        ax.axvline(0, color="0.7", lw=0.5)
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path, close=True)
