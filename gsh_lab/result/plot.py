"""Standard soil-mechanics plots of a result file.

Every function reads a result file with :func:`gsh_lab.result.hdf5.read_result`
(layout: ``docs/hdf5-layout.md``) and draws every sample overlaid, one colour
per sample, its stages joined. A stage that did not complete (``stopped``,
``failed``, ``incomplete``) is marked with a cross at its last point; the
legend names the sample, stage and status, and a footnote gives the reason
(the stage's ``message``).

Kinds (:data:`KINDS`), all compression-positive (contraction and
compression up), strains in %, stresses in kPa:

``triaxial``
    ``q``, ``eps_v``, void ratio and the mobilised friction angle
    ``phi_mob`` (right axis: the stress ratio ``q/p``) against ``eps_a``;
    the stress path ``q``-``p``; ``e``-``ln p``. :func:`plot_triaxial` (used
    by ``gsh-lab run --plot``) draws this kind.
``stress-path``
    ``q``-``p``, ``sigma_r``-``sigma_a`` and ``e``-``ln p``.
``cyclic``
    ``q``-``eps_a`` (hysteresis), ``sigma_r``-``sigma_a``, ``eps_r``-``eps_a`` and
    ``e - e0``-``eps_q`` (the paper's butterfly plots, Fig. "butterfly1").
``creep``
    the stages that hold every stress, against the time since the stage
    started on a log axis: the creep strain ``eps_a - eps_a(0)``, ``eps_v -
    eps_v(0)``, ``T_g`` (log) and ``T_g t`` (levels off near ``1/r_T``, Eq.
    3b-10); with ``q``-``eps_a`` of the whole run for context.
``time``
    ``q``, ``p``, ``eps_a``, ``eps_v``, void ratio and ``T_g`` against the
    time (vibration, tapping).
``shear``
    simple shear (the tensor element): the shear stress ``tau = sigma_xy``,
    the stress ratio ``tau/sigma_n`` (``sigma_n = sigma_yy``), ``eps_v``, the
    void ratio, ``sigma_n`` and the principal-stress angle against the
    engineering shear strain ``gamma_xy``.
``waves``
    the wave outputs of a run with ``--waves`` (:func:`draw_waves`): speeds
    against ``p`` with the Hardin-Richart line, against ``eps_a``, anisotropy,
    ``omega_0`` and the decay lengths.

``auto`` (:func:`auto_kind`) picks a kind from what the stages control (read
from the file's stage attributes): a result with ``gamma_xy`` -> ``shear``;
a rate that changes sign between stages
-> ``cyclic``; a stage that holds every component without a driving rate ->
``creep`` (``time`` if an ambient temperature ``T_a`` acts there); any
``T_a`` -> ``time``; otherwise ``triaxial``.

Besides the datasets of the file, these derived variables can be plotted
(:data:`DERIVED`): ``phi_mob`` (mobilised friction angle, ``sin phi_mob =
(sigma_a - sigma_r)/(sigma_a + sigma_r) = q/(2 sigma_r + q)``, as in the
paper's triaxial figure; negative in extension), ``stage_time`` (time since
the stage started), ``void_ratio_change`` (``e - e0``), ``eps_s`` and
``u_s_signed`` (the Frobenius norms of the strain and elastic-strain
deviators, signed by ``eps_a - eps_r`` and ``u_a - u_r``: the paper's
``eps_s`` and ``u_s`` of Fig. 2), ``v_s`` (the shear rate, the Frobenius
norm of the strain-rate deviator [1/s]).

matplotlib is imported inside the functions (Agg backend), so importing this
module is cheap.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np

from gsh_lab.fileio import save_figure
from gsh_lab.observables import VARIABLES

KINDS = ("triaxial", "stress-path", "cyclic", "creep", "time", "shear", "waves")

#: derived variable -> (unit, description)
DERIVED: dict[str, tuple[str, str]] = {
    "phi_mob": ("deg", "mobilised friction angle, sin phi = (sigma_a - sigma_r)/(sigma_a + "
                "sigma_r)"),
    "stage_time": ("s", "time since the stage started"),
    "void_ratio_change": ("1", "e - e0 (change of void ratio since the start)"),
    "eps_s": ("1", "signed shear strain sqrt(2/3) (eps_a - eps_r) (Frobenius norm of the "
              "deviator)"),
    "u_s_signed": ("1", "deviatoric elastic strain sqrt(2/3) (u_a - u_r), signed"),
    "v_s": ("1/s", "shear rate, Frobenius norm of the strain-rate deviator"),
}

#: statuses that count as a normal end of a stage (others are marked)
_OK = ("completed",)


# ---------------------------------------------------------------------------- data access


def ran_stages(stages):
    """The stages of one sample that produced output (skipped stages have none)."""
    return [s for s in stages if "time" in s[2] and len(s[2]["time"])]


def _deviator_norm_signed(tensor: np.ndarray) -> np.ndarray:
    diag = np.einsum("nii->ni", tensor)
    radial = 0.5 * (diag[:, 0] + diag[:, 1])
    return np.sqrt(2.0 / 3.0) * (diag[:, 2] - radial)


def values(stage, name: str, sample_stages=None) -> np.ndarray:
    """Variable ``name`` of one stage ``(stage_name, attrs, data)`` as an array (SI).

    ``name`` is a dataset or one of :data:`DERIVED`; ``sample_stages`` (all
    stages of the sample) is needed for ``void_ratio_change``.
    """
    _, attrs, data = stage
    if name in data and np.ndim(data[name]) == 1:
        return np.asarray(data[name], dtype=float)
    if name == "phi_mob":
        sa, sr = data["sigma_a"], data["sigma_r"]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.degrees(np.arcsin(np.clip((sa - sr) / (sa + sr), -1.0, 1.0)))
    if name == "stage_time":
        return data["time"] - float(attrs.get("t_start", data["time"][0]))
    if name == "void_ratio_change":
        first = ran_stages(sample_stages or [stage])[0]
        return data["void_ratio"] - first[2]["void_ratio"][0]
    if name == "eps_s":
        return _deviator_norm_signed(data["strain"])
    if name == "u_s_signed":
        return _deviator_norm_signed(data["elastic_strain"])
    if name == "v_s":
        rate = data["strain_rate"]
        dev = rate - np.einsum("nii->n", rate)[:, None, None] / 3.0 * np.eye(3)
        return np.sqrt(np.einsum("nij,nij->n", dev, dev))
    raise KeyError(name)


def variables_in(runs: dict) -> list[str]:
    """Names that :func:`values` can give for every ran stage of ``runs`` (sorted)."""
    names = None
    for stages in runs.values():
        for st in ran_stages(stages):
            here = {k for k, v in st[2].items() if np.ndim(v) == 1}
            have = set(st[2])
            if {"sigma_a", "sigma_r"} <= have:
                here.add("phi_mob")
            if "void_ratio" in have:
                here.add("void_ratio_change")
            if "strain" in have:
                here.add("eps_s")
            if "elastic_strain" in have:
                here.add("u_s_signed")
            if "strain_rate" in have:
                here.add("v_s")
            here.add("stage_time")
            names = here if names is None else names & here
    return sorted(names or ())


def unit_of(name: str) -> str:
    if name in VARIABLES:
        return VARIABLES[name][1]
    if name in DERIVED:
        return DERIVED[name][0]
    return ""


def _scale(name: str) -> tuple[float, str]:
    """Plot factor and unit: strains in %, stresses in kPa, the rest as stored."""
    dim = VARIABLES.get(name, ("",))[0]
    if dim == "strain" or name in ("eps_s", "u_s_signed", "Delta", "u_s"):
        return 100.0, "%"
    if dim == "pressure":
        return 1e-3, "kPa"
    return 1.0, unit_of(name)


_LABELS = {
    "q": "deviator stress q", "p": "mean stress p", "eps_a": "axial strain eps_a",
    "eps_v": "volumetric strain eps_v (contraction +)", "void_ratio": "void ratio e",
    "phi_mob": "mobilised friction angle phi_mob", "stress_ratio": "stress ratio q/p",
    "sigma_a": "axial stress sigma_a", "sigma_r": "radial stress sigma_r",
    "eps_r": "radial strain eps_r", "eps_q": "shear strain eps_q",
    "void_ratio_change": "e - e0", "T_g": "granular temperature T_g",
    "q_over_sigma_r": "q / sigma_r", "stage_time": "time in stage t",
    "gamma_xy": "shear strain gamma_xy", "sigma_xy": "shear stress tau = sigma_xy",
    "tau_over_sigma_n": "stress ratio tau / sigma_n",
    "sigma_yy": "normal stress sigma_n = sigma_yy",
    "principal_stress_angle": "principal stress angle",
}


def _relative_label(name: str) -> str:
    unit = _scale(name)[1]
    return f"{name} - {name}(stage start)" + (f" [{unit}]" if unit and unit != "1" else "")


def axis_label(name: str) -> str:
    unit = _scale(name)[1]
    text = _LABELS.get(name, name)
    return f"{text} [{unit}]" if unit and unit != "1" else text


def read_runs(result_path: str | Path) -> tuple[dict, dict]:
    """``(runs, info)``: what :func:`read_result` gives of the file, and its provenance
    (:func:`gsh_lab.result.export.provenance`), read in one opening of the file."""
    import h5py

    from gsh_lab.result.export import provenance_of
    from gsh_lab.result.hdf5 import check_result_file, check_runs, read_result_group

    with h5py.File(result_path, "r") as f:
        check_result_file(f, result_path)
        runs, info = read_result_group(f), provenance_of(f)
    check_runs(runs, str(result_path))
    return runs, info


# ---------------------------------------------------------------------------- choosing a kind


def _controls(attrs) -> dict:
    try:
        return json.loads(attrs.get("controls", "{}"))
    except (TypeError, ValueError):
        return {}


def auto_kind(runs: dict) -> tuple[str, str]:
    """``(kind, reason)``: the plot kind that suits what the protocol controls."""
    if any("gamma_xy" in st[2] for stages in runs.values() for st in ran_stages(stages)):
        return "shear", "simple shear (the result has gamma_xy)"
    signs: dict[str, set] = {}
    held, held_ta, any_ta = False, False, False
    for stages in runs.values():
        for _, attrs, _ in stages:
            ctl = _controls(attrs)
            t_a = float(attrs.get("T_a", 0.0) or 0.0)
            any_ta |= t_a > 0
            driven = False
            for axis, c in ctl.items():
                if c.get("kind") in ("strain_rate", "stress_rate") and c.get("value"):
                    signs.setdefault(f"{axis}:{c['kind']}", set()).add(np.sign(c["value"]))
                    driven = True
            if ctl and not driven:
                held = True
                held_ta |= t_a > 0
    if any(len(s) > 1 for s in signs.values()):
        return "cyclic", "a controlled rate changes sign between stages"
    if held and not held_ta:
        return "creep", "a stage holds every stress without a driving rate"
    if held_ta:
        return "time", "a stage holds every stress under an ambient temperature T_a"
    if any_ta:
        return "time", "an ambient temperature T_a acts"
    return "triaxial", "monotonic rate-driven stages"


# ---------------------------------------------------------------------------- drawing


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: the package's figure style (every plot, the paper figures and the comparison plots):
#: no offset text on any axis ("x1e-5" would turn a percent axis into a puzzle), light
#: grids, legible sizes
STYLE = {
    "axes.formatter.useoffset": False,
    "axes.formatter.limits": (-4, 5),
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.titlesize": "medium",
    "axes.labelsize": "medium",
    "legend.fontsize": "small",
    "legend.framealpha": 0.85,
    "xtick.labelsize": "small",
    "ytick.labelsize": "small",
    "lines.linewidth": 1.4,
    "savefig.facecolor": "white",
}


def paper_style():
    """A context in which figures get :data:`STYLE` (``with paper_style(): ...``)."""
    import matplotlib

    return matplotlib.rc_context(STYLE)


def _stage_filter(kind: str):
    if kind != "creep":
        return None

    def held(stage):
        ctl = _controls(stage[1])
        return bool(ctl) and not any(
            c.get("kind") in ("strain_rate", "stress_rate") and c.get("value") for c in ctl.values()
        )

    return held


# ---------------------------------------------------------------------------- furniture


def parameter_set_of(info: dict):
    """The resolved parameter set a result ran with (its SI values as the file stores
    them), as a :class:`~gsh_lab.material.parameters.ParameterSet`; None if the file has
    no parameters."""
    from gsh_lab.material.parameters import ParameterSet

    values = {k: v for k, (v, _) in (info.get("parameters") or {}).items()}
    if not values or "rho_cp_over_rho_g" not in values or "B0" not in values:
        return None
    return ParameterSet(info.get("set_name", ""), info.get("set_source", ""), values, {})


def critical_state_line(params, alpha1_stress_term: bool = False, n: int = 600):
    """``(P_c, q_c, e_c)`` arrays of the triaxial-compression critical states of ``params``
    over its density window (``rho_lp``, ``rho_cp``) [3b-3a, 3b-4a]: the critical-state
    line in q-p and e-ln p. Densities where the closed form fails are left out."""
    from gsh_lab.material.critical import admissible_density_range, critical_state

    lo, hi = admissible_density_range(params)
    out = []
    # denser towards both ends of the window, where P_c changes fastest
    u = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n))
    for x in lo + (hi - lo) * u:
        try:
            cs = critical_state(params, float(x), alpha1_stress_term)
        except (ArithmeticError, ValueError):
            continue
        if np.isfinite(cs.P_c) and np.isfinite(cs.q_c) and cs.P_c > 0:
            out.append((cs.P_c, cs.q_c, params.void_ratio(float(x))))
    arr = np.array(out).reshape(-1, 3)
    return arr[:, 0], arr[:, 1], arr[:, 2]


def critical_void_ratio(params, *, sigma_r: float | None = None, p: float | None = None,
                        alpha1_stress_term: bool = False) -> float | None:
    """The void ratio ``e_c`` of the triaxial-compression critical state at a held radial
    stress ``sigma_r`` (drained triaxial) or a held mean stress ``p`` [3b-3a, 3b-4a];
    None where no critical state in the density window has that stress."""
    from gsh_lab.material import critical

    try:
        if sigma_r is not None:
            x = critical.critical_density_at_radial_stress(params, sigma_r, alpha1_stress_term)
            return None if x is None else float(params.void_ratio(x))
        e_c = critical.critical_void_ratio(params, p)  # (P_c is alpha1-term free)
        return None if e_c is None else float(e_c)
    except (ArithmeticError, ValueError):
        return None


def _held_stress(stage) -> tuple[str, float] | None:
    """``('sigma_r', value)`` or ``('p', value)`` [Pa] if ``stage`` holds the radial or the
    mean stress at one value while the axial strain is driven; else None."""
    ctl = _controls(stage[1])
    radial, axial = ctl.get("x", {}), ctl.get("z", {})
    if axial.get("kind") not in ("strain_rate", "spring") or not axial.get("value"):
        return None
    data = stage[2]
    if radial.get("kind") == "stress" and "sigma_r" in data and len(data["sigma_r"]):
        return "sigma_r", float(np.median(data["sigma_r"]))
    if radial.get("kind") == "p" and "p" in data and len(data["p"]):
        return "p", float(np.median(data["p"]))
    return None


def _stage_label(name: str) -> str:
    """``'00_shear'`` -> ``'shear'``."""
    head, _, tail = name.partition("_")
    return tail if head.isdigit() and tail else name


class _Canvas:
    """Draws panels of (x, y) variables for every sample; collects breakdown notes.

    Each stage is drawn as its own line (one colour and one legend entry per sample), so
    nothing joins the end of a stage to the start of the next where the x variable starts
    afresh (``stage_time``); where a sample has several stages, the first point of every
    stage after the first is marked (open circle: a stage boundary). ``info`` (the
    result's provenance) gives the parameter set for the critical-state furniture
    (:meth:`critical_line`, :meth:`critical_void_ratio`).
    """

    def __init__(self, runs: dict, styles: dict | None = None, info: dict | None = None):
        self.runs = runs
        self.styles = styles or {}
        self.info = info or {}
        self.colors: dict[str, str] = {}
        self.notes: list[str] = []
        self._noted: set = set()
        self._params = False  # not looked up yet

    @property
    def params(self):
        if self._params is False:
            self._params = parameter_set_of(self.info)
        return self._params

    @property
    def alpha1_term(self) -> bool:
        return bool((self.info.get("model_options") or {}).get("alpha1_stress_term", False))

    def color(self, ax, sample):
        if sample not in self.colors:
            self.colors[sample] = f"C{len(self.colors) % 10}"
        return self.colors[sample]

    def note(self, text: str) -> None:
        if text not in self._noted:
            self._noted.add(text)
            self.notes.append(text)

    def draw(self, ax, xname, yname, *, per_stage=None, relative=(), logx=False, logy=False,
             legend=False, label_suffix="", boundaries=True):
        """One panel. ``per_stage`` (a predicate) draws only those stages, each from its
        own start and with its own label; ``relative`` names variables shown as change
        since the stage start; ``boundaries`` marks where a sample's stages meet."""
        fx, _ = _scale(xname)
        fy, _ = _scale(yname)
        seen = {"x": [], "y": []}
        marked_boundary = False
        for sample, stages in self.runs.items():
            ran = ran_stages(stages)
            if per_stage is not None:
                ran = [s for s in ran if per_stage(s)]
            if not ran:
                continue
            color = self.color(ax, sample)
            style = self.styles.get(sample, "-")
            for i, st in enumerate(ran):
                x = values(st, xname, stages) * fx
                y = values(st, yname, stages) * fy
                if xname in relative:
                    x = x - x[0]
                if yname in relative:
                    y = y - y[0]
                keep = np.isfinite(x) & np.isfinite(y)
                if logx:
                    keep &= x > 0
                if logy:
                    keep &= y > 0
                if per_stage is not None:
                    label = f"{sample} / {_stage_label(st[0])}"
                    ls = ["-", "--", ":", "-."][i % 4]
                else:
                    label = sample + label_suffix if i == 0 else None
                    ls = style
                xs, ys = x[keep], y[keep]
                if yname in _ANGLES and len(ys) > 1:  # (-90, 90]: no line across the wrap
                    cut = np.flatnonzero(np.abs(np.diff(ys)) > 90.0) + 1
                    xs, ys = np.insert(xs, cut, np.nan), np.insert(ys, cut, np.nan)
                if len(xs) and np.ptp(xs) == 0.0 and np.ptp(ys) == 0.0:
                    ls = "o"  # a stage that stays at one point (a held state): a marker
                ax.plot(xs, ys, ls, color=color, label=label)
                if keep.any():
                    seen["x"] += [float(x[keep].min()), float(x[keep].max())]
                    seen["y"] += [float(y[keep].min()), float(y[keep].max())]
                if (boundaries and per_stage is None and i > 0 and keep.any()
                        and keep[0]):
                    ax.plot(x[0], y[0], "o", mfc="white", mec=color, ms=4.5, mew=1.1,
                            zorder=3, label=None if marked_boundary else "stage boundary")
                    marked_boundary = True
                status = st[1].get("status", "")
                if status in _OK or not keep.any():
                    continue
                k = np.flatnonzero(keep)[-1]
                event = st[1].get("event", "")
                ax.plot(x[k], y[k], "x", color=color, ms=10, mew=2,
                        label=f"{sample} / {_stage_label(st[0])}: {status}"
                              + (f" ({event})" if event else ""))
                self.note(f"x {sample} / {st[0]}: {status} -- {st[1].get('message', '')}")
        ax.set_xlabel(_relative_label(xname) if xname in relative else axis_label(xname))
        ax.set_ylabel(_relative_label(yname) if yname in relative else axis_label(yname))
        _log_axes(ax, logx, logy, xname, yname, seen)
        _no_offset(ax, logx, logy)
        if seen["y"] and not logy:
            lo, hi = min(seen["y"]), max(seen["y"])
            if 0 < hi - lo <= 1e-6 * max(abs(lo), abs(hi)):  # a held value: show it flat
                mid = 0.5 * (lo + hi)
                ax.set_ylim(mid - 0.01 * abs(mid), mid + 0.01 * abs(mid))
            elif 0 < hi - lo <= 1e-7 and _scale(yname)[1] == "%":
                # a held strain (the volume of a creep at constant density): its rounding
                # noise, below the solver's default absolute tolerance (1e-9), shown flat
                mid = 0.5 * (lo + hi)
                ax.set_ylim(mid - 1e-3, mid + 1e-3)
        ax.grid(True, alpha=0.3)
        if legend and ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="small")

    # --- critical-state furniture ------------------------------------------------------
    def critical_line(self, ax, xname: str, yname: str) -> None:
        """The critical-state line of the run's parameter set in a ``p``-``q`` or
        ``p``-``void_ratio`` panel (closed forms [3b-3a, 3b-4a]; both the compression and,
        where q < 0 is shown, the extension branch), drawn over the data's range without
        widening the axes."""
        params = self.params
        if params is None or xname != "p" or yname not in ("q", "void_ratio"):
            return
        try:
            P, q, e = critical_state_line(params, self.alpha1_term)
        except (ArithmeticError, ValueError):
            return
        if not len(P):
            return
        extension = any(np.nanmin(st[2]["q"]) < -1e-3 * np.nanmax(np.abs(st[2]["q"]))
                        for stages in self.runs.values() for st in ran_stages(stages)
                        if "q" in st[2] and np.isfinite(st[2]["q"]).any())
        ax.autoscale_view()
        xlim, ylim = ax.get_xlim(), ax.get_ylim()
        label = f"critical state, set {params.name} [3b-3a, 3b-4a]"
        inside = (P / 1e3 >= xlim[0]) & (P / 1e3 <= xlim[1])
        if inside.any():  # show the line over the test's range of p
            near = (q / 1e3 if yname == "q" else e)[inside]
            lo, hi = min(ylim[0], float(near.min())), max(ylim[1], float(near.max()))
            if yname == "q" and extension:
                lo = min(lo, -float(near.max()))
            pad = 0.04 * (hi - lo) if (lo, hi) != tuple(ylim) else 0.0
            ylim = (lo - pad, hi + pad)
        if yname == "q":
            ax.plot(P / 1e3, q / 1e3, "-", color="0.2", lw=1.0, alpha=0.7, zorder=1,
                    label=label)
            if extension:
                ax.plot(P / 1e3, -q / 1e3, "-", color="0.2", lw=1.0, alpha=0.7, zorder=1)
        else:
            ax.plot(P / 1e3, e, "-", color="0.2", lw=1.0, alpha=0.7, zorder=1, label=label)
        ax.set_xlim(xlim)
        ax.set_ylim(ylim)
        ax.legend(fontsize="small")

    def critical_void_ratio(self, ax) -> None:
        """``e_c`` lines on a void-ratio panel: for each sample whose last stage drives the
        axial strain at a held radial (or mean) stress, the critical void ratio at that
        stress [3b-3a, 3b-4a]; one line for samples that share it."""
        params = self.params
        if params is None:
            return
        found: dict[tuple, list[str]] = {}
        for sample, stages in self.runs.items():
            ran = ran_stages(stages)
            held = _held_stress(ran[-1]) if ran else None
            if held is None:
                continue
            key = (held[0], float(f"{held[1]:.6g}"))
            found.setdefault(key, []).append(sample)
        if not found:
            return
        ax.autoscale_view()
        ylim = ax.get_ylim()
        for (kind, value), samples in found.items():
            kw = {kind: value}
            e_c = critical_void_ratio(params, alpha1_stress_term=self.alpha1_term, **kw)
            what = f"{'sigma_r' if kind == 'sigma_r' else 'p'} = {value / 1e3:.4g} kPa"
            if e_c is None:
                self.note(f"no critical state of set {params.name} at {what} lies in the "
                          "density window (rho_lp, rho_cp): no e_c line")
                continue
            color = self.colors.get(samples[0], "0.2") if len(found) > 1 else "0.2"
            ax.axhline(e_c, color=color, ls=(0, (4, 3)), lw=1.0, alpha=0.8, zorder=1,
                       label=f"e_c = {e_c:.3f} at {what}")
            ylim = (min(ylim[0], e_c), max(ylim[1], e_c))
        pad = 0.03 * (ylim[1] - ylim[0])
        ax.set_ylim(ylim[0] - pad, ylim[1] + pad)
        ax.legend(fontsize="small")


def _no_offset(ax, logx: bool, logy: bool) -> None:
    """No offset or multiplier text ("x1e-5", "+9.9e1", a "1e-5" atop the axis) on linear
    axes: every tick label says its own value (``%g``: 0.5, 1.5e-05, 2e+06)."""
    from matplotlib.ticker import FuncFormatter

    for on_log, axis in ((logx, ax.xaxis), (logy, ax.yaxis)):
        if not on_log:
            axis.set_major_formatter(FuncFormatter(_tick_text))


def tidy_axes(fig) -> None:
    """The package's tick style on every axes of ``fig`` drawn by other code (the paper
    figures, the wave plot): linear axes with a plain scalar formatter lose their offset
    and multiplier text, log axes get :func:`_log_axes`'s readable ticks for their view
    limits. Axes already styled (a FuncFormatter) are left as they are."""
    from matplotlib.ticker import FuncFormatter, LogFormatter, ScalarFormatter

    for ax in fig.axes:
        for which, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            scale = axis.get_scale()
            fmt = axis.get_major_formatter()
            if isinstance(fmt, FuncFormatter):
                continue
            if scale == "linear" and isinstance(fmt, ScalarFormatter):
                axis.set_major_formatter(FuncFormatter(_tick_text))
            elif scale == "log" and isinstance(fmt, LogFormatter):
                lo, hi = sorted(ax.get_xlim() if which == "x" else ax.get_ylim())
                if lo > 0 and hi > lo:
                    _log_axes(ax, which == "x", which == "y", seen={which: [lo, hi]})
                    (ax.set_xlim if which == "x" else ax.set_ylim)(lo, hi)


def _tick_text(value, _pos=None) -> str:
    text = f"{value:.6g}"
    return "0" if text in ("-0", "0") else text


def _log_axes(ax, logx, logy, xname="", yname="", seen=None):
    """Log scales with readable ticks: within a decade, round numbers evenly stepped
    (500, 600, 700 kPa); over one to two decades, 1, 2 and 5 times the powers of ten,
    labelled as plain numbers; over more, the decades (``10^n``). Minor ticks are never
    labelled (their labels overlapped)."""
    from matplotlib.ticker import (
        FuncFormatter,
        LogFormatterSciNotation,
        LogLocator,
        MaxNLocator,
        NullFormatter,
    )

    seen = seen or {}
    for on, axis, set_scale, key in ((logx, ax.xaxis, ax.set_xscale, "x"),
                                     (logy, ax.yaxis, ax.set_yscale, "y")):
        if not on:
            continue
        set_scale("log")
        vals = [v for v in seen.get(key, []) if v > 0]
        decades = np.log10(max(vals) / min(vals)) if len(vals) >= 2 else 10.0
        if decades < 1.0:  # within a decade: evenly stepped round numbers (500, 600, ...)
            axis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 2, 2.5, 5, 10]))
            axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
        elif decades < 2.0:
            axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
        else:
            axis.set_major_locator(LogLocator(base=10, numticks=12))
            axis.set_major_formatter(LogFormatterSciNotation())
        axis.set_minor_locator(LogLocator(base=10, subs=np.arange(2, 10) * 1.0, numticks=12))
        axis.set_minor_formatter(NullFormatter())


def _friction_axis(ax):
    """Right axis of a phi_mob panel: the stress ratio q/p (sin phi = 3 eta/(6 + eta))."""

    def phi_to_eta(phi):
        s = np.sin(np.radians(phi))
        with np.errstate(divide="ignore", invalid="ignore"):
            return 6.0 * s / (3.0 - s)

    def eta_to_phi(eta):
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.degrees(np.arcsin(np.clip(3.0 * eta / (6.0 + eta), -1, 1)))

    sec = ax.secondary_yaxis("right", functions=(phi_to_eta, eta_to_phi))
    sec.set_ylabel("stress ratio q/p")


def _panels(kind: str, runs: dict):
    """``[(x, y, options)]`` of one kind; options go to :meth:`_Canvas.draw` (and
    ``friction``, ``critical``, ``e_c`` to the furniture)."""
    has_tg = any(np.any(np.asarray(st[2].get("T_g", [np.nan])) > 0)
                 for stages in runs.values() for st in ran_stages(stages))
    if kind == "triaxial":
        return (2, 3), [("eps_a", "q", {"legend": True}), ("eps_a", "eps_v", {}),
                        ("eps_a", "void_ratio", {"e_c": True}),
                        ("eps_a", "phi_mob", {"friction": True}),
                        ("p", "q", {"critical": True}),
                        ("p", "void_ratio", {"logx": True, "critical": True})]
    if kind == "stress-path":
        return (1, 3), [("p", "q", {"legend": True, "critical": True}),
                        ("sigma_a", "sigma_r", {}),
                        ("p", "void_ratio", {"logx": True, "critical": True})]
    if kind == "cyclic":
        return (2, 2), [("eps_a", "q", {"legend": True}), ("sigma_a", "sigma_r", {}),
                        ("eps_a", "eps_r", {}), ("eps_q", "void_ratio_change", {})]
    if kind == "creep":
        held = _stage_filter("creep")
        panels = [("eps_a", "q", {"legend": True}),
                  ("stage_time", "eps_a", {"per_stage": held, "relative": ("eps_a",),
                                           "logx": True, "legend": True}),
                  ("stage_time", "eps_v", {"per_stage": held, "relative": ("eps_v",),
                                           "logx": True})]
        if has_tg:
            panels += [("stage_time", "T_g", {"per_stage": held, "logx": True, "logy": True}),
                       ("stage_time", "T_g_times_t", {"per_stage": held, "logx": True})]
        return ((2, 3) if has_tg else (1, 3)), panels
    if kind == "time":
        panels = [("time", "q", {"legend": True}), ("time", "p", {}), ("time", "eps_a", {}),
                  ("time", "eps_v", {}), ("time", "void_ratio", {})]
        if has_tg:
            panels.append(("time", "T_g", {}))
        return (2, 3), panels
    if kind == "shear":
        if not any("gamma_xy" in st[2] for stages in runs.values() for st in ran_stages(stages)):
            raise ValueError("plot kind 'shear' needs a simple-shear result (gamma_xy)")
        return (2, 3), [("gamma_xy", "sigma_xy", {"legend": True}),
                        ("gamma_xy", "tau_over_sigma_n", {}), ("gamma_xy", "eps_v", {}),
                        ("gamma_xy", "void_ratio", {}), ("gamma_xy", "sigma_yy", {}),
                        ("gamma_xy", "principal_stress_angle", {})]
    raise ValueError(f"unknown plot kind {kind!r}; valid: auto, {', '.join(KINDS)}")


#: angle outputs in (-90, 90] deg: their curves are broken where they wrap
_ANGLES = ("principal_stress_angle",)


def _footnote(fig, notes: list[str], extra: list[str] = ()) -> None:
    lines = []
    width = max(60, int(15.5 * fig.get_figwidth()))  # characters of 7.5 pt monospace
    for n in list(extra) + notes:
        lines += textwrap.wrap(n, width, subsequent_indent="  ") or [""]
    if not lines:
        return
    frac = min(0.35, (0.2 + 0.13 * len(lines)) / fig.get_figheight())  # 7.5 pt lines
    fig.get_layout_engine().set(rect=(0, frac, 1, 1 - frac))
    fig.text(0.01, frac - 0.01, "\n".join(lines), va="top", ha="left", fontsize=7.5,
             family="monospace")


def _value_text(value) -> str:
    """A sweep value for a title: ``'512345.678 Pa'`` -> ``512.3 kPa``, ``0.81234`` -> 0.8123."""
    from gsh_lab.units import format_quantity

    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (int, float)):
        return f"{value:.4g}"
    if isinstance(value, str):
        head, _, unit = value.strip().partition(" ")
        try:
            number = float(head)
        except ValueError:
            return value
        dim = {"Pa": "pressure", "s": "time", "/s": "rate", "1/s": "rate"}.get(unit.strip())
        if dim is None:
            return f"{number:.4g} {unit}".strip()
        shown = format_quantity(float(f"{number:.4g}"), dim)
        return shown
    return json.dumps(value)


def run_label(info: dict) -> str:
    """``sweep run 0042: void_ratio 0.8123, stress.isotropic 512.3 kPa`` for a sweep run
    (its varied inputs), ``''`` otherwise."""
    if not info.get("run_id"):
        return ""
    vals = info.get("sweep_values") or {}
    parts = []
    for key, value in vals.items():
        pieces = str(key).split(".")
        name = ".".join(pieces[-2:]) if len(pieces) > 2 else str(key)
        parts.append(f"{name} {_value_text(value)}")
    return f"sweep run {info['run_id']}" + (": " + ", ".join(parts) if parts else "")


def set_label(info: dict) -> str:
    """``set I`` or ``set I, B0 = 1.5 GPa`` (the parameters set on top of it)."""
    over = info.get("overrides") or {}
    text = f"set {info.get('set_name', '?')}"
    if over:
        text += ", " + ", ".join(f"{k} = {_value_text(v)}" for k, v in over.items())
    return text


def _title(info: dict, kind: str, title: str | None) -> str:
    if title:
        return title
    run = run_label(info)
    head = f"{info.get('protocol_name', '?')} ({set_label(info)}; {info.get('level', '?')} level)"
    return head + (f"\n{run}" if run else "") + f" -- {kind}"


def plot_result(result_path: str | Path, png_path: str | Path, kind: str = "auto",
                x: str | None = None, y: str | None = None, title: str | None = None,
                logx: bool = False, logy: bool = False, dpi: int = 110) -> Path:
    """Draw ``kind`` (or ``y`` against ``x``) of a result file to ``png_path``.

    Parameters
    ----------
    result_path : path of a gsh-lab result file.
    png_path : image to write (PNG, PDF or SVG by suffix).
    kind : one of :data:`KINDS` or ``"auto"`` (:func:`auto_kind`); ignored if ``y`` is given.
    x, y : any names of :func:`variables_in` (``x`` defaults to ``time``).
    title : figure title (default: protocol, parameter set and its overrides, level, kind;
        a sweep run's varied inputs).
    logx, logy : log axes (for the ``x``/``y`` plot).

    Returns
    -------
    The path written.
    """
    runs, info = read_runs(result_path)
    return draw(runs, info, png_path, kind=kind, x=x, y=y, title=title, logx=logx, logy=logy,
                dpi=dpi)


def draw(runs: dict, info: dict, png_path, kind="auto", x=None, y=None, title=None,
         logx=False, logy=False, dpi=110, styles=None, notes=()) -> Path:
    """:func:`plot_result` for data already read (``runs`` from :func:`read_result`,
    ``info`` from :func:`read_runs`); ``styles`` maps a sample to a line style,
    ``notes`` are put first in the footnote."""
    if kind == "waves" and y is None:
        return draw_waves(runs, info, png_path, title=title, dpi=dpi)
    plt = _pyplot()
    with paper_style():
        canvas = _Canvas(runs, styles, info)
        extra = list(notes)
        if y is not None:
            x = x or "time"
            fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
            canvas.draw(ax, x, y, logx=logx, logy=logy, legend=True)
            if x == "p" and y in ("q", "void_ratio"):
                canvas.critical_line(ax, x, y)
            label = f"{y} against {x}"
        else:
            if kind == "auto":
                kind, _reason = auto_kind(runs)
            (nr, nc), panels = _panels(kind, runs)
            fig, axes = plt.subplots(nr, nc, figsize=(5.0 * nc, 4.0 * nr + 0.6),
                                     layout="constrained", squeeze=False)
            flat = list(axes.flat)
            for ax, (xn, yn, opts) in zip(flat, panels):
                opts = dict(opts)
                friction = opts.pop("friction", False)
                critical = opts.pop("critical", False)
                e_c = opts.pop("e_c", False)
                if yn == "T_g_times_t":
                    _draw_tg_t(canvas, ax, **opts)
                else:
                    canvas.draw(ax, xn, yn, **opts)
                if friction:
                    _friction_axis(ax)
                if critical:
                    canvas.critical_line(ax, xn, yn)
                if e_c:
                    canvas.critical_void_ratio(ax)
            for ax in flat[len(panels):]:
                ax.set_visible(False)
            if kind == "creep" and not any(_stage_filter("creep")(s) for st in runs.values()
                                           for s in ran_stages(st)):
                extra.append("no stage holds every stress: the creep panels are empty")
            label = kind
        fig.suptitle(_title(info, label, title))
        _footnote(fig, canvas.notes, extra)
        tidy_axes(fig)
        return save_figure(fig, png_path, dpi=dpi, close=True)


def _draw_tg_t(canvas: _Canvas, ax, per_stage=None, logx=True, **_):
    """``T_g t`` against ``t`` in the held stages: levels off near ``1/r_T`` while
    ``T_g = T0/(1 + r_T T0 t)`` [3b-10]."""
    seen: list[float] = []
    for sample, stages in canvas.runs.items():
        color = canvas.color(ax, sample)
        for i, st in enumerate(s for s in ran_stages(stages) if per_stage is None or per_stage(s)):
            t = values(st, "stage_time")
            tg_t = values(st, "T_g") * t
            keep = t > 0
            ax.plot(t[keep], tg_t[keep], ["-", "--", ":", "-."][i % 4], color=color,
                    label=f"{sample} / {_stage_label(st[0])}")
            seen += [float(t[keep].min()), float(t[keep].max())] if keep.any() else []
    ax.set(xlabel=axis_label("stage_time"),
           ylabel="T_g t [f0]  (Eq. 3b-10: -> 1/r_T)")
    _log_axes(ax, logx, False, seen={"x": seen})
    _no_offset(ax, logx, False)
    ax.grid(True, alpha=0.3)


def plot_triaxial(result_path: str | Path, png_path: str | Path, title: str | None = None) -> Path:
    """The ``triaxial`` kind of :func:`plot_result` (``gsh-lab run --plot``)."""
    return plot_result(result_path, png_path, kind="triaxial", title=title)


# ---------------------------------------------------------------------------- waves


#: the wave speeds drawn by :func:`draw_waves`: (dataset, line style, legend text)
_WAVE_LINES = (("c_p_a", "-", "c_p_a (P along axial)"), ("c_p_r", (0, (5, 1, 1, 1)),
               "c_p_r (P along radial)"), ("c_s_ar", "--", "c_s_ar (S axial, radial pol.)"),
               ("c_s_rr", (0, (1, 1)), "c_s_rr (S radial, radial pol.)"))


#: omega_0 below this fraction of a sample's largest is not drawn: on the hypoplastic level
#: T_g = f |v_s| of an isotropic compression is the rounding of the solved rates (~1e-20)
_WAVE_RATE_FLOOR = 1e-9


def _wave_stages(stages):
    return [s for s in ran_stages(stages) if "c_s_ar" in s[2]]


def _isotropic(stage) -> bool:
    q, p = np.asarray(stage[2]["q"]), np.asarray(stage[2]["p"])
    return bool(np.all(np.abs(q) <= 1e-6 * np.abs(p).max()))


def draw_waves(runs: dict, info: dict, png_path, title: str | None = None, dpi: int = 110,
               notes=()) -> Path:
    """The wave outputs of a result (``gsh-lab plot --kind waves``; written where a stage
    requested ``outputs: [waves]``, see :mod:`gsh_lab.material.waves`).

    (a) speeds against ``p`` (log-log) in the isotropic stages (every wave stage if none
    is isotropic), quasi-elastic and softened, with the Hardin-Richart line of
    round-grained sand, ``G_max = 6900 (2.17 - e)^2/(1 + e) (p/kPa)^0.5`` kPa, drawn as
    the speed ``sqrt(G_max/rho)`` at each point's void ratio and mass density;
    (b) the quasi-elastic P and S speeds and (c) the softened ones ``(1 - alpha) c``
    with ``alpha`` against the axial strain; (d) the anisotropy ``c_p_a/c_p_r`` and
    ``c_s_ar/c_s_rr`` against ``q``; (e) the crossover frequency ``omega_0 = lambda T_g``
    and (f) the decay lengths against the axial strain (log; ``omega_0 = 0``, an
    infinite length, is not drawn). One colour per sample, one line style per wave.
    """
    from matplotlib.lines import Line2D

    from gsh_lab.material.waves import hardin_richart_speed

    plt = _pyplot()
    have = {s: _wave_stages(st) for s, st in runs.items()}
    if not any(have.values()):
        raise ValueError("no wave outputs in this result: run with --waves or "
                         "'outputs: [waves]'")
    fig, axes = plt.subplots(2, 3, figsize=(15.5, 9.2), layout="constrained")
    (a, b, c), (d, e, f) = axes
    canvas = _Canvas(runs)
    extra = list(notes)
    iso_any = any(_isotropic(s) for st in have.values() for s in st)
    # the strain axis: eps_a, or gamma_xy where the axial strain stays put (simple shear)
    sheared = all(np.ptp(values(s, "eps_a")) == 0.0 and "gamma_xy" in s[2]
                  for st in have.values() for s in st)
    strain = "gamma_xy" if sheared else "eps_a"
    strain_label = ("shear strain gamma_xy [%]" if sheared else "axial strain eps_a [%]")
    wave_lines = _WAVE_LINES + ((("c_s_yx", "-.", "c_s_yx (S along y, x pol.)"),)
                                if sheared else ())
    fits = []
    for sample, stages in have.items():
        if not stages:
            continue
        color = canvas.color(a, sample)

        def joined(name, which=stages):
            return np.concatenate([values(s, name) for s in which]) if which else np.array([])

        iso = [s for s in stages if _isotropic(s)] if iso_any else stages
        p = joined("p", iso) / 1e3
        ev, rho = joined("void_ratio", iso), joined("mass_density", iso)
        a.plot(p, joined("c_p_a", iso), "-", color=color, lw=1.4)
        a.plot(p, joined("c_s_ar", iso), "--", color=color, lw=1.4)
        a.plot(p, joined("c_s_ar_softened", iso), ":", color=color, lw=1.6)
        with np.errstate(invalid="ignore"):
            hr = hardin_richart_speed(ev, p * 1e3, rho * (1.0 + ev))
        a.plot(p, hr, "-.", color=color, lw=1.0, alpha=0.8)
        ok = (p > 0) & np.isfinite(joined("c_s_ar", iso))
        if ok.sum() > 2:
            n = np.polyfit(np.log(p[ok]), np.log(joined("c_s_ar", iso)[ok]), 1)[0]
            fits.append(f"{sample}: d ln c_s_ar/d ln p = {n:.4f} along the path (at fixed "
                        "density the energy 2b-2 gives 1/6; Hardin-Richart 1/4)")
        eps = joined(strain) * 100.0
        for name, ls, _ in wave_lines:
            b.plot(eps, joined(name), linestyle=ls, color=color, lw=1.3)
        c.plot(eps, joined("c_p_a_softened"), "-", color=color, lw=1.3)
        c.plot(eps, joined("c_s_ar_softened"), "--", color=color, lw=1.3)
        c2 = c.twinx() if not hasattr(c, "_alpha_axis") else c._alpha_axis
        c._alpha_axis = c2
        c2.plot(eps, joined("alpha"), ":", color=color, lw=1.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            d.plot(joined("q") / 1e3, joined("c_p_a") / joined("c_p_r"), "-", color=color,
                   lw=1.3)
            d.plot(joined("q") / 1e3, joined("c_s_ar") / joined("c_s_rr"), "--", color=color,
                   lw=1.3)
        w0 = joined("omega_0")
        floor = _WAVE_RATE_FLOOR * np.nanmax(w0, initial=0.0)
        keep = w0 > floor
        e.plot(eps[keep], w0[keep], "-", color=color, lw=1.3)
        for name, ls in (("decay_length_s_ar", "--"), ("decay_length_p_a", "-")):
            L = joined(name)
            keep = np.isfinite(L) & (L > 0) & (w0 > floor)
            f.plot(eps[keep], L[keep], ls, color=color, lw=1.3)
        for j, st in enumerate(stages):  # breakdown marks at the last point of a stage
            status = st[1].get("status", "")
            if status in _OK:
                continue
            last = len(np.concatenate([values(s, "time") for s in stages[: j + 1]])) - 1
            b.plot(eps[last], joined("c_p_a")[last], "x", color=color, ms=10, mew=2)
            canvas.notes.append(f"x {sample} / {st[0]}: {status} -- {st[1].get('message', '')}")
    a.set(xscale="log", yscale="log", xlabel="mean stress p [kPa]", ylabel="wave speed [m/s]",
          title="(a) speeds against p" + (" (isotropic stages)" if iso_any else ""))
    from matplotlib.ticker import LogFormatter

    for axis in (a.xaxis, a.yaxis):
        axis.set_major_formatter(LogFormatter(labelOnlyBase=False))
        axis.set_minor_formatter(LogFormatter(labelOnlyBase=False, minor_thresholds=(2, 0.4)))
    b.set(xlabel=strain_label, ylabel="quasi-elastic speed c_qs [m/s]",
          title=f"(b) quasi-elastic speeds against {strain}")
    c.set(xlabel=strain_label, ylabel="softened speed (1 - alpha) c_qs [m/s]",
          title="(c) softened speeds (alpha dotted, right)")
    if hasattr(c, "_alpha_axis"):
        c._alpha_axis.set_ylabel("alpha (dotted)")
    d.set(xlabel="deviator stress q [kPa]", ylabel="speed ratio",
          title="(d) anisotropy: c_p_a/c_p_r (solid), c_s_ar/c_s_rr (dashed)")
    e.set(yscale="log", xlabel=strain_label,
          ylabel="omega_0 = lambda T_g [1/s]", title="(e) crossover frequency omega_0")
    f.set(yscale="log", xlabel=strain_label, ylabel="decay length [m]",
          title="(f) decay lengths: S 2c/(lambda T_g) dashed, P solid")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    for ax in (b, c, d, e, f):  # the package's style: no offset text on linear axes
        _no_offset(ax, ax.get_xscale() == "log", ax.get_yscale() == "log")
    samples = [Line2D([], [], color=canvas.colors[s], lw=2, label=s) for s in canvas.colors]
    styles_a = [Line2D([], [], color="k", ls="-", label="c_p_a"),
                Line2D([], [], color="k", ls="--", label="c_s_ar"),
                Line2D([], [], color="k", ls=":", label="c_s_ar softened (1 - alpha) c"),
                Line2D([], [], color="k", ls="-.", lw=1.0,
                       label="Hardin-Richart, round-grained sand:\n"
                             "G_max = 6900 (2.17-e)^2/(1+e) p^0.5 kPa")]
    lo, hi = a.get_ylim()
    a.set_ylim(lo, hi * 4.0)  # room for the legend above the P speeds
    a.legend(handles=samples + styles_a, fontsize="x-small", loc="upper left", ncols=2)
    b.legend(handles=samples + [Line2D([], [], color="k", linestyle=ls, label=t)
                                for _, ls, t in wave_lines], fontsize="small")
    c.legend(handles=[Line2D([], [], color="k", ls="-", label="c_p_a softened"),
                      Line2D([], [], color="k", ls="--", label="c_s_ar softened")],
             fontsize="small")
    extra += fits
    extra.append(f"(e), (f): omega_0 below {_WAVE_RATE_FLOOR:g} of a sample's largest (the "
                 "rounding of |v_s| where there is no shear rate, e.g. an isotropic compression "
                 "on the hypoplastic level: omega_0 = 0, every perturbation propagates) is not "
                 "drawn.")
    extra.append("Wave outputs of docs/waves.md: c_qs from the eigenvalues of "
                 "K_imnj q_m q_n/(rho q^2), K = d2w/du du of Eq. 2b-2 [ew1]; softened c = "
                 "(1 - alpha) c_qs, omega_0 = lambda T_g, decay length 2c/omega_0 [ew4].")
    fig.suptitle(title or _title(info, "waves", None))
    _footnote(fig, canvas.notes, extra)
    tidy_axes(fig)
    return save_figure(fig, png_path, dpi=dpi, close=True)
