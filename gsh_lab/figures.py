"""The paper's element figures, regenerated from the shipped protocols.

:data:`FIGURES` is the registry, one :class:`FigureSpec` per figure: its name
(the PNG is ``<name>.png``), the shipped protocol(s) it runs, the function that
draws it and a caption naming the paper's figure (Jiang & Liu, "Applying GSH
to a Wide Range of Experiments in Granular Media"; figures are named by their
number in the text and their LaTeX label) and the parameter set.
``gsh-lab figures`` (:func:`make_figures`) runs the protocols through the
library -- :func:`~gsh_lab.protocol.parse.load_protocol`,
:func:`~gsh_lab.scene.build.build_scene`, :func:`~gsh_lab.lab.run_scene` --
writes each result to HDF5 (a temporary folder, or next to the PNG with
``keep_results``), reads it back as ``gsh-lab plot`` does and draws.

An entry whose protocol is not shipped (``gsh-lab protocols list``) is
skipped with a message naming the missing protocol: shipping the protocol
enables the figure, nothing else needs to change. A protocol run by several
figures is run once per call.

A stage that breaks down is drawn up to its breakdown and marked (a cross,
its reason in the footnote), as in ``gsh-lab plot``; :func:`make_figures`
reports it so the command can exit with code 1.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gsh_lab.fileio import save_figure
from gsh_lab.result import plot as rplot


@dataclass(frozen=True)
class FigureSpec:
    """One figure of the registry.

    ``draw(results, png_path, spec)`` gets ``[(protocol_name, runs, info)]``
    (``runs`` as :func:`gsh_lab.result.hdf5.read_result` returns them, ``info``
    as :func:`gsh_lab.result.export.provenance`) in the order of ``protocols``.
    """

    name: str
    paper_figure: str
    protocols: tuple[str, ...]
    draw: Callable
    caption: str


@dataclass
class FigureOutcome:
    name: str
    status: str  # "written" | "skipped"
    path: Path | None = None
    message: str = ""
    breakdowns: list[str] = field(default_factory=list)
    results: list[Path] = field(default_factory=list)


# ---------------------------------------------------------------------------- helpers


def _set_names(results) -> str:
    names = sorted({info.get("set_name", "?") for _, _, info in results})
    return "parameter set" + ("s " if len(names) > 1 else " ") + ", ".join(names)


def _shown(spec: FigureSpec) -> str:
    """The figure's name for its title: ``Paper Fig. 2`` (the LaTeX label, ``(label
    fig2)``, stays in the registry and ``gsh-lab figures --list``: not in the figure)."""
    import re

    return re.sub(r"\s*\(label [^)]*\)", "", spec.paper_figure)


def _suptitle(fig, spec: FigureSpec, results) -> None:
    protos = ", ".join(p for p, _, _ in results)
    fig.suptitle(f"{_shown(spec)} -- {_set_names(results)} (protocol {protos})")


def _finish(fig, canvas_notes, spec: FigureSpec, png_path: Path, extra=()) -> None:
    rplot._footnote(fig, canvas_notes, [spec.caption, *extra])
    rplot.tidy_axes(fig)  # the package's ticks: no offset text, readable log axes
    save_figure(fig, png_path, dpi=110, close=True)


def _dense_loose_styles(runs: dict) -> dict:
    """Solid for the denser (lower initial e) sample, dashed for the others, as in the paper."""
    e0 = {s: rplot.ran_stages(st)[0][2]["void_ratio"][0] for s, st in runs.items()
          if rplot.ran_stages(st)}
    if not e0:
        return {}
    densest = min(e0, key=e0.get)
    return {s: ("-" if s == densest else "--") for s in e0}


def _new_figure(nrows, ncols, width=4.6, height=3.7):
    plt = rplot._pyplot()
    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows + 1.0),
                             layout="constrained", squeeze=False)
    return fig, axes


# ---------------------------------------------------------------------------- figures


def draw_load_unload(results, png_path, spec) -> None:
    """Fig. 2: signed u_s against eps_s (no back-tracing, slopes of Eq. 3b-3), and the
    sign of v_s, eps_s and u_s against time."""
    (_, runs, _), = results
    fig, axes = _new_figure(2, 2)
    canvas = rplot._Canvas(runs)
    (a, b), (c, d) = axes
    canvas.draw(a, "eps_s", "u_s_signed", legend=True)
    a.set(xlabel="shear strain eps_s [%]", ylabel="elastic shear strain u_s [%]",
          title="(a) u_s against eps_s")
    for sample, stages in runs.items():
        color = canvas.color(b, sample)
        ran = rplot.ran_stages(stages)
        t = np.concatenate([rplot.values(s, "time") for s in ran])
        rate = np.concatenate([s[2]["strain_rate"][:, 2, 2]
                               - 0.5 * (s[2]["strain_rate"][:, 0, 0] + s[2]["strain_rate"][:, 1, 1])
                               for s in ran])
        b.step(t, np.sign(rate), where="post", color=color, label=sample)
    b.set(xlabel="time t [s]", ylabel="sign of v_s", title="(b) sign of v_s(t)", ylim=(-1.5, 1.5))
    b.grid(True, alpha=0.3)
    canvas.draw(c, "time", "eps_s")
    c.set(ylabel="shear strain eps_s [%]", title="(c) eps_s(t)")
    canvas.draw(d, "time", "u_s_signed")
    d.set(ylabel="elastic shear strain u_s [%]", title="(d) u_s(t)")
    _suptitle(fig, spec, results)
    _finish(fig, canvas.notes, spec, png_path, [
        "u_s, eps_s: Frobenius norms of the elastic-strain and strain deviators, signed by "
        "the axial-minus-radial component (compression-positive)."])


def draw_approach_critical(results, png_path, spec) -> None:
    """Fig. 3: q/sigma_r and e against eps_a for sets I, II, III; dense solid, loose dashed."""
    fig, axes = _new_figure(2, len(results))
    notes = []
    for col, (_, runs, info) in enumerate(results):
        canvas = rplot._Canvas(runs, _dense_loose_styles(runs), info)
        top, bottom = axes[0, col], axes[1, col]
        canvas.draw(top, "eps_a", "q_over_sigma_r", legend=True)
        canvas.draw(bottom, "eps_a", "void_ratio")
        canvas.critical_void_ratio(bottom)  # e_c of the set at the test's sigma_r
        sigma_r = [rplot.ran_stages(st)[0][2]["sigma_r"][0] for st in runs.values()
                   if rplot.ran_stages(st)]
        top.set_title(f"set {info.get('set_name', '?')}, sigma_r = {sigma_r[0] / 1e3:.0f} kPa"
                      if sigma_r else f"set {info.get('set_name', '?')}")
        notes += canvas.notes
    _suptitle(fig, spec, results)
    _finish(fig, notes, spec, png_path)


def draw_vibration(results, png_path, spec) -> None:
    """Fig. 3b: the critical shear stress suppressed by T_a, Eq. 3b-8, and T_g^2 = T_c^2 +
    T_a^2 [3b-7]; the measured stationary values against the closed form."""
    (_, runs, _), = results
    fig, axes = _new_figure(1, 3, width=5.0, height=4.2)
    a, b, c = axes[0]
    notes: list[str] = []
    for sample, stages in runs.items():
        ran = rplot.ran_stages(stages)
        if not ran:
            continue
        first = ran[0]
        q_c = first[2]["q"][-1]
        v_s0 = rplot.values(first, "v_s")[-1]
        t_c0 = first[2]["T_g"][-1]  # T_a = 0 in the first stage: T_g = T_c = f v_s
        ratios, measured, predicted = [], [], []
        for i, st in enumerate(ran):
            eps = 100 * st[2]["eps_a"]
            t_a = float(st[1].get("T_a", 0.0))
            t_c = t_c0 * rplot.values(st, "v_s")[-1] / v_s0
            q_pred = q_c / (1.0 + (t_a / t_c) ** 2)
            line, = a.plot(eps, st[2]["q"] / 1e3, color=f"C{i}",
                           label=f"{st[0]}: T_a/T_c = {t_a / t_c:.2f}")
            a.hlines(q_pred / 1e3, eps[0], eps[-1], colors=line.get_color(), linestyles=":")
            c.plot(eps, st[2]["T_g"], color=line.get_color())
            c.hlines(np.sqrt(t_c ** 2 + t_a ** 2), eps[0], eps[-1], colors=line.get_color(),
                     linestyles=":")
            if st[1].get("status") != "completed":
                a.plot(eps[-1], st[2]["q"][-1] / 1e3, "x", color="k", ms=10)
                notes.append(f"x {sample} / {st[0]}: {st[1].get('status')} -- "
                             f"{st[1].get('message', '')}")
            ratios.append(t_a / t_c)
            measured.append(st[2]["q"][-1] / q_c)
            predicted.append(q_pred / q_c)
        x = np.linspace(0, max(2.5, 1.1 * max(ratios)), 200)
        b.plot(x, 1 / (1 + x ** 2), "k-", label="Eq. 3b-8: 1/(1 + T_a^2/T_c^2)")
        b.plot(ratios, measured, "o", mfc="none", ms=9, label=f"{sample}: end of each stage")
        dev = max(abs(m - p) for m, p in zip(measured, predicted))
        notes.append(f"{sample}: largest |q/q_c - Eq. 3b-8| at the stage ends = {dev:.2e} "
                     f"(q_c = {q_c / 1e3:.1f} kPa, T_c = f v_s scaled from the first stage)")
    a.set(xlabel="axial strain eps_a [%]", ylabel="deviator stress q [kPa]",
          title="(a) q; dotted: Eq. 3b-8")
    a.legend(fontsize="x-small", loc="upper center")
    b.set(xlabel="T_a / T_c", ylabel="sigma_c' / sigma_c = q / q_c",
          title="(b) suppression of the critical stress")
    b.legend(fontsize="small")
    c.set(xlabel="axial strain eps_a [%]", ylabel="granular temperature T_g [f0/s]",
          title="(c) T_g; dotted: sqrt(T_c^2 + T_a^2), Eq. 3b-7")
    for ax in (a, b, c):
        ax.grid(True, alpha=0.3)
    _suptitle(fig, spec, results)
    _finish(fig, notes, spec, png_path)


def draw_triaxial(results, png_path, spec) -> None:
    """The triaxial figure: q, e, eps_v and phi_mob against eps_a; dense solid, loose dashed."""
    (_, runs, info), = results
    fig, axes = _new_figure(2, 2)
    canvas = rplot._Canvas(runs, _dense_loose_styles(runs), info)
    (a, b), (c, d) = axes
    canvas.draw(a, "eps_a", "q", legend=True)
    a.set_title("(a) deviator stress q")
    canvas.draw(b, "eps_a", "void_ratio")
    canvas.critical_void_ratio(b)  # e_c of the set at sigma_r
    b.set_title("(b) void ratio e")
    canvas.draw(c, "eps_a", "eps_v")
    c.set_title("(c) volumetric strain eps_v")
    canvas.draw(d, "eps_a", "phi_mob")
    rplot._friction_axis(d)
    d.set_title("(d) friction angle, sin phi_m = q/(2 sigma_r + q)")
    _suptitle(fig, spec, results)
    _finish(fig, canvas.notes, spec, png_path)


def _kind_figure(kind: str):
    def draw(results, png_path, spec) -> None:
        (_, runs, info), = results
        title = f"{_shown(spec)} -- {_set_names(results)} (protocol {results[0][0]})"
        rplot.draw(runs, info, png_path, kind=kind, title=title,
                   styles=_dense_loose_styles(runs), notes=[spec.caption])

    draw.__doc__ = f"The ``{kind}`` kind of :func:`gsh_lab.result.plot.plot_result`."
    return draw


def draw_creep(results, png_path, spec) -> None:
    """Creep at held u_s and constant density [3b-10]: (a) T_g t against t with the plateau
    1/r_T, (b) the shear strain against log t, (c) T_g against t; every sample against the
    closed forms of :mod:`gsh_lab.material.creep` (dotted)."""
    from gsh_lab.material.creep import creep_rates, shear_strain, temperature
    from gsh_lab.material.critical import critical_state

    (_, runs, info), = results
    params = rplot.parameter_set_of(info)
    fig, axes = _new_figure(1, 3, width=5.0, height=4.3)
    a, b, c = axes[0]
    notes: list[str] = []
    for k, (sample, stages) in enumerate(runs.items()):
        ran = rplot.ran_stages(stages)
        if not ran:
            continue
        st = ran[0]
        d = st[2]
        t = d["time"] - d["time"][0]
        keep = t > 0
        T0, x = d["T_g"][0], d["density_ratio"][0]
        rates = creep_rates(params, x, d["u_s"][0])
        eps = np.sqrt(1.5) * (d["eps_q"] - d["eps_q"][0])  # Frobenius, at constant volume
        T_ref, eps_ref = temperature(t, T0, rates), shear_strain(t, T0, rates)
        ratio = d["sigma_s"][0] / critical_state(params, x).sigma_c
        color = f"C{k}"
        label = f"{sample}: sigma_s/sigma_c = {ratio:.2f}"
        a.plot(t[keep], (d["T_g"] * t)[keep], color=color, lw=2, label=label)
        a.plot(t[keep], (T_ref * t)[keep], ":", color="k", lw=1)
        a.axhline(rates.plateau, color=color, ls="--", lw=0.8)
        t1, t2 = rates.window(T0)
        a.plot([t1, t2], [rates.plateau] * 2, "|", color=color, ms=14, mew=2)
        per_efold = rates.strain_per_efold()  # u_s/(f u_c r_T) = 1/r_v
        b.plot(t[keep], eps[keep] / per_efold, color=color, lw=2,
               label=f"{sample}: 1/r_v = {per_efold:.2g}, total {eps[-1]:.2g}")
        b.plot(t[keep], eps_ref[keep] / per_efold, ":", color="k", lw=1)
        c.loglog(t[keep], d["T_g"][keep], color=color, lw=2, label=label)
        c.loglog(t[keep], T_ref[keep], ":", color="k", lw=1)
        flat = t[keep][np.abs(d["T_g"][keep] * t[keep] * rates.r_T - 1) < 0.1]
        decades = np.log10(flat[-1] / flat[0]) if len(flat) > 1 else 0.0
        dev = np.max(np.abs(d["T_g"] / T_ref - 1)[T_ref > 1e-6 * T0])
        notes.append(f"{sample}: 1/r_T = {rates.plateau:.3g} s (t1 = {t1:.2g} s, t2 = {t2:.2g} s);"
                     f" T_g t within 10 % of it over {decades:.1f} decades; shear strain "
                     f"{eps[-1]:.2e} (axial {np.sqrt(2 / 3) * eps[-1]:.2e}); largest "
                     f"|T_g/[3b-10] - 1| = {dev:.1e} (where T_g > 1e-6 T0)")
        if st[1].get("status") != "completed":
            notes.append(f"x {sample} / {st[0]}: {st[1].get('status')} -- "
                         f"{st[1].get('message', '')}")
    a.set(xscale="log", yscale="log", xlabel="time t [s]", ylabel="T_g t [f0]",
          title="(a) T_g t: the plateau 1/r_T (dashed)\nbetween t1 = 1/(r_T T0) and t2 = 1/r0 (|)")
    lt = np.geomspace(1e-3, 1e4, 8)
    b.plot(lt, np.log(lt / lt[0]) + 2.0, "-", color="0.6", lw=4, alpha=0.4, zorder=0,
           label="slope 1 per e-fold of t")
    b.set(xscale="log", xlabel="time t [s]", ylabel="r_v eps_s (shear strain in units of 1/r_v)",
          title="(b) creep strain eps_s = ln(1 + r_T T0 t)/r_v:\nlinear in ln t, then it stops")
    b.legend(fontsize="x-small", loc="upper left")
    c.set(xlabel="time t [s]", ylabel="granular temperature T_g [f0/s]",
          title="(c) T_g = T0/(1 + r_T T0 t), then exponential")
    for ax in (a, b, c):
        ax.grid(True, alpha=0.3, which="both")
    a.legend(fontsize="x-small", loc="lower center")
    _suptitle(fig, spec, results)
    _finish(fig, notes, spec, png_path, [
        "Dotted: the closed forms (gsh_lab/material/creep.py, derived in docs/creep.md), "
        "T_g = T0/[exp(r0 t) + r_T T0 (exp(r0 t) - 1)/r0], eps_s = (u_s/(f u_c r_T)) "
        "ln[1 + r_T T0 (1 - exp(-r0 t))/r0], r_T = R_T (1 - u_s^2/u_c^2), r0 = R_T "
        "gamma0/gamma1; eps_s = sqrt(3/2) eps_q (Frobenius), axial = sqrt(2/3) eps_s."])


def _stage_group(stage_name: str) -> str:
    """``'08_large_load'`` -> ``'large'``: the first word of a stage's name."""
    return stage_name.split("_", 1)[-1].split("_", 1)[0]


#: the columns of the butterfly figure: (result index, stage group, the paper's panel)
BUTTERFLY_COLUMNS = ((0, "small", "(a) isobaric, small amplitude: sawtooth"),
                     (1, "small", "(b) quasi-isobaric, small amplitude: coil"),
                     (0, "large", "(c) isobaric, large amplitude"),
                     (1, "large", "(d) quasi-isobaric, large amplitude"))


def draw_butterfly(results, png_path, spec) -> None:
    """Fig. 'butterfly1': the paper's four columns -- isobaric (p held: the first result) and
    quasi-isobaric (sigma_r held: the second), small and large amplitude (the stage groups
    ``small_*``, ``large_*``); rows sigma_r-sigma_a, eps_r-eps_a and e - e0 against eps_q."""
    fig, axes = _new_figure(3, len(BUTTERFLY_COLUMNS), width=4.2, height=3.3)
    rows = [("sigma_a", "sigma_r"), ("eps_a", "eps_r"), ("eps_q", "void_ratio_change")]
    notes: list[str] = []
    for col, (index, group, title) in enumerate(BUTTERFLY_COLUMNS):
        if index >= len(results):
            continue
        proto, runs, _ = results[index]
        canvas = rplot._Canvas(runs)
        for row, (xn, yn) in enumerate(rows):
            ax = axes[row, col]
            for sample, stages in runs.items():
                # e - e0 is measured from the sample's initial state, not from the group's start
                ran = [st for st in rplot.ran_stages(stages) if _stage_group(st[0]) == group]
                if not ran:
                    continue
                fx, fy = rplot._scale(xn)[0], rplot._scale(yn)[0]
                for k, st in enumerate(ran):  # one colour per cycle: the loops stay readable
                    ax.plot(fx * rplot.values(st, xn, stages), fy * rplot.values(st, yn, stages),
                            color=f"C{(k + 1) // 2 % 10}", lw=1.1)
                    if st[1].get("status") != "completed":
                        ax.plot(fx * rplot.values(st, xn, stages)[-1],
                                fy * rplot.values(st, yn, stages)[-1], "x", color="k", ms=10)
                        note = (f"x {proto}: {sample} / {st[0]}: {st[1].get('status')} -- "
                                f"{st[1].get('message', '')}")
                        if note not in notes:
                            notes.append(note)
            ax.set(xlabel=rplot.axis_label(xn), ylabel=rplot.axis_label(yn))
            ax.grid(True, alpha=0.3)
            if row == 0:  # a held sigma_r is a line: show it on the span of sigma_a
                ax.ticklabel_format(useOffset=False)
                (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
                if y1 - y0 < 0.25 * (x1 - x0):
                    mid = 0.5 * (y0 + y1)
                    ax.set_ylim(mid - 0.25 * (x1 - x0), mid + 0.25 * (x1 - x0))
        axes[0, col].set_title(f"{title}\n({proto}, stages '{group}_*')", fontsize="medium")
        notes += canvas.notes
    _suptitle(fig, spec, results)
    _finish(fig, notes, spec, png_path, [
        "eps_q = 2/3 (eps_a - eps_r) (the paper's eps_q = int (v_zz - v_xx) dt is 3/2 of it); "
        "e0 = the initial void ratio; stresses in kPa, strains in %, compression-positive; "
        "one colour per cycle."])


#: the constant-pressure panel of the rheology figure: set II at this mean stress shows the
#: shear-stress minimum (set I's critical states at 125 kPa lie below rho_lp)
RHEOLOGY_CONSTANT_P = ("II", 125e3)


def stationary_shear_at_pressure(params, P: float, v_s) -> tuple[np.ndarray, np.ndarray]:
    """Stationary simple shear at mean stress ``P`` [Pa] and shear rates ``v_s`` [1/s] from the
    closed form :func:`gsh_lab.models.dense_flow.stationary_shear` [3b-17]: the density
    ``rho/rho_cp`` where the stationary ``P`` equals the held one (a stationary state at
    constant ``P`` has ``v_ll = 0``, so it is the constant-density state at that density),
    and ``sigma_s`` [Pa] there. NaN where no density in ``(rho_lp, rho_cp)`` holds ``P``."""
    from scipy.optimize import brentq

    from gsh_lab.models.dense_flow import stationary_shear

    xs, sig = [], []
    lo, hi = params.rho_lp_ratio + 1e-9, 1.0 - 1e-9
    for v in np.atleast_1d(v_s):
        def excess(x, v=float(v)):
            return stationary_shear(params, x, v)["P"] - P
        try:
            x = brentq(excess, lo, hi, xtol=1e-15)
        except (ValueError, ArithmeticError):  # no sign change: P outside the window
            xs.append(np.nan)
            sig.append(np.nan)
            continue
        xs.append(x)
        sig.append(stationary_shear(params, x, float(v))["sigma_s"])
    return np.array(xs), np.array(sig)


def shear_stress_minimum_at_pressure(params, P: float, bracket=(1e-4, 1e3)) -> tuple[float, float]:
    """``(v_s, sigma_s)`` of the minimum of the stationary shear stress against the rate at
    constant ``P`` (bounded search in ``log v_s`` inside ``bracket``)."""
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(lambda lv: stationary_shear_at_pressure(params, P, 10.0**lv)[1][0],
                          bounds=tuple(np.log10(bracket)), method="bounded",
                          options={"xatol": 1e-4})
    return 10.0**res.x, float(res.fun)


def _held_p_points(runs):
    """``[(v_s, sigma_s, p, stage)]`` at the end of every completed stage of a held-p run."""
    pts = []
    for stages in runs.values():
        for st in rplot.ran_stages(stages):
            if st[1].get("status") == "completed":
                pts.append((rplot.values(st, "v_s")[-1], st[2]["sigma_s"][-1], st[2]["p"][-1],
                            st[0]))
    return sorted(pts)


def draw_rheology(results, png_path, spec) -> None:
    """Dense-flow rheology. (a) The stationary stress ratio against the shear rate from the
    first protocol's run (set I at constant density), its minimum marked if there is one: one
    point per completed stage (a rate sweep in steps); a single-stage run uses every output
    point. (b) The stationary shear stress against the rate at constant pressure: the
    second protocol's held-p stages (set II at 125 kPa, :data:`RHEOLOGY_CONSTANT_P`; one
    point per stage end) on the closed form (:func:`stationary_shear_at_pressure`), which
    alone covers the rates above ~30 /s where held-p stages cannot start
    (:mod:`gsh_lab.models.dense_flow`); the inset shows ``sigma_s/min - 1``. (c) The first
    protocol's shear stress against time. With one result only, (b) is the closed form."""
    from gsh_lab.material.parameters import load_parameter_set

    runs = results[0][1]
    held = results[1] if len(results) > 1 else None
    fig, axes = _new_figure(1, 3, width=4.9, height=4.2)
    a, c, b = axes[0]
    canvas = rplot._Canvas(runs)
    notes = []
    for sample, stages in runs.items():
        ran = rplot.ran_stages(stages)
        if not ran:
            continue
        color = canvas.color(a, sample)
        if len(ran) > 1:
            pts = [(rplot.values(s, "v_s")[-1], s[2]["sigma_s"][-1] / s[2]["p"][-1])
                   for s in ran if s[1].get("status") == "completed"]
        else:
            pts = list(zip(rplot.values(ran[0], "v_s"), ran[0][2]["sigma_s"] / ran[0][2]["p"]))
        pts = sorted((v, r) for v, r in pts if v > 0 and np.isfinite(r))
        if pts:
            v, r = map(np.array, zip(*pts))
            a.plot(v, r, "o-", color=color, label=sample)
            k = int(np.argmin(r))
            if 0 < k < len(r) - 1:
                a.plot(v[k], r[k], "v", color="k", ms=10, label=f"{sample}: minimum")
                notes.append(f"{sample}: minimum sigma_s/p = {r[k]:.4g} at v_s = {v[k]:.3g} /s")
            else:
                notes.append(f"(a) {sample}: no interior minimum of sigma_s/p over the rates "
                             "run (constant density: P_c, sigma_c fixed, both grow ~ v_s^2)")
    a.set(xscale="log", xlabel="shear rate v_s [1/s]", ylabel="stationary sigma_s / p",
          title="(a) constant density, set I:\nstress ratio against rate")
    a.grid(True, alpha=0.3)
    a.legend(fontsize="small")

    set_name, P = RHEOLOGY_CONSTANT_P
    params = rplot.parameter_set_of(held[2]) if held else load_parameter_set(set_name)
    set_name = params.name
    rates = 10.0 ** np.arange(-10.0, 4.0001, 0.05)
    _, sig = stationary_shear_at_pressure(params, P, rates)
    ok = np.isfinite(sig)
    points = _held_p_points(held[1]) if held else []
    if ok.any():
        v_min, s_min = shear_stress_minimum_at_pressure(params, P, bracket=(1e-12, 1e3))
        c.plot(rates, sig / 1e3, "-", color="C3", label=f"closed form, p = {P / 1e3:g} kPa")
        c.plot(v_min, s_min / 1e3, "v", color="k", ms=10, label="minimum (closed form)")
        inset = c.inset_axes([0.36, 0.42, 0.42, 0.36])  # the shallow minimum, on a log scale
        above = sig / s_min - 1.0
        keep = ok & (above > 0)
        inset.loglog(rates[keep], above[keep], "-", color="C3")
        inset.plot(v_min, max(np.nanmin(above[keep]), 1e-9), "v", color="k", ms=6)
        inset.set_ylabel("sigma_s / min - 1", fontsize="x-small")
        inset.tick_params(labelsize="xx-small")
        inset.grid(True, alpha=0.3)
        for v, s_run, p_run, name in points:
            c.plot(v, s_run / 1e3, "o", mfc="none", mec="k", ms=8)
            if s_run / s_min - 1.0 > 0:
                inset.plot(v, s_run / s_min - 1.0, "o", mfc="none", mec="k", ms=5)
            _, s_cf = stationary_shear_at_pressure(params, P, [v])
            notes.append(f"(b) held-p stage {name}: v_s = {v:.3g} /s, p = {p_run / 1e3:.6g} kPa, "
                         f"sigma_s = {s_run / 1e3:.7g} kPa (closed form {s_cf[0] / 1e3:.7g}; "
                         f"{s_run / s_min - 1:.2e} above the minimum)")
        top = min(np.nanmax(sig), 1.12 * s_min) / 1e3
        c.set(ylim=(0.985 * s_min / 1e3, top), xlim=(rates[ok][0], rates[ok][-1]))
        notes.append(f"(b) set {set_name} at p = {P / 1e3:g} kPa, stationary closed form "
                     f"(density solved for p): minimum sigma_s = {s_min / 1e3:.5g} kPa at v_s = "
                     f"{v_min:.3g} /s; {sig[ok][0] / 1e3:.4g} kPa at {rates[ok][0]:.2g} /s, "
                     f"{sig[ok][-1] / 1e3:.4g} kPa at {rates[ok][-1]:.2g} /s")
    else:
        for v, s_run, _p_run, _name in points:
            c.plot(v, s_run / 1e3, "o", mfc="none", mec="k", ms=8)
        notes.append(f"(b) set {set_name}: no stationary state at p = {P / 1e3:g} kPa in the "
                     "density window (rho_lp, rho_cp): no closed form")
    if points:
        c.plot([], [], "o", mfc="none", mec="k", label=f"runs at held p ({held[0]})")
    c.set(xscale="log", xlabel="shear rate v_s [1/s]", ylabel="stationary sigma_s [kPa]",
          title=f"(b) constant pressure, set {set_name}:\nshear stress against rate")
    c.grid(True, alpha=0.3)
    c.legend(fontsize="x-small", loc="upper left")

    canvas.draw(b, "time", "sigma_s")
    b.set_title("(c) constant density, set I:\nshear stress sigma_s against time")
    _suptitle(fig, spec, results)
    _finish(fig, canvas.notes + notes, spec, png_path)


def draw_bender_elements(results, png_path, spec) -> None:
    """Waves at a state (bender elements): the panels of ``gsh-lab plot --kind waves``
    (:func:`gsh_lab.result.plot.draw_waves`) with the figure's caption."""
    (proto, runs, info), = results
    rplot.draw_waves(runs, info, png_path, notes=[spec.caption],
                     title=f"{_shown(spec)} -- {_set_names(results)} (protocol {proto})")


FIGURES: dict[str, FigureSpec] = {f.name: f for f in (
    FigureSpec(
        "fig2_load_unload", "Paper Fig. 2 (label fig2)", ("load_unload_cycles",),
        draw_load_unload,
        "Paper Fig. 2: the hysteretic change of the shear stress ~ u_s with the strain, Eq. "
        "3b-3: no back-tracing on reversal, unloading steeper than loading ever was. Isochoric "
        "triaxial load/unload cycles of set I at rho/rho_cp = 0.90, 500 kPa."),
    FigureSpec(
        "fig3_approach_critical", "Paper Fig. 3 (label fig3)",
        ("approach_critical_set_I", "approach_critical_set_II", "approach_critical_set_III"),
        draw_approach_critical,
        "Paper Fig. 3: three approaches to the critical state, sets I, II, III: q/sigma_r "
        "and void ratio e against eps_a at given sigma_r and rate 1e-4 /s, dense (solid) and "
        "loose (dashed), sheared to eps_a = 100 % (log strain), where dense and loose meet "
        "at their common critical state (within 0.3 % in q/sigma_r, 3e-4 in e). Differs "
        "from the paper: it gives no stress levels or densities (here set I at 500 kPa -- at "
        "100 kPa its critical state lies below rho_lp --, II and III at 100 kPa), and a "
        "triaxial cell localises long before 100 %."),
    FigureSpec(
        "fig3b_vibration", "Paper Fig. 3b (label fig3b)", ("vibration_critical_state",),
        draw_vibration,
        "Paper Fig. 3b: suppression of the critical shear stress by vibration T_a, Eq. 3b-8, "
        "sigma_c'/sigma_c = 1/(1 + T_a^2/T_c^2), T_c = f v_s: isochoric shear of set I at "
        "rho/rho_cp = 0.92 (relaxational level), T_a switched on, raised, the rate doubled, "
        "T_a off."),
    FigureSpec(
        "triaxial", "Paper Fig. 'triaxial' (label triaxial)", ("triaxial_set_III",),
        draw_triaxial,
        "Paper Fig. 'triaxial': drained triaxial compression at constant sigma_r: (a) q, (b) "
        "void ratio e, (c) eps_v (contraction +), (d) friction angle sin phi_m = q/(2 sigma_r "
        "+ q); dense solid, loose dashed. Set III, the caption's exponents: alpha, alpha1, "
        "lambda ~ r^1.6, eta1, gamma1 ~ r^-1 (a4 = a5 = +1, r = 1 - rho/rho_cp), at sigma_r = "
        "300 kPa, e0 = 0.76 and 0.90, to eps_a = 40 %. Differs from the paper: it gives no "
        "stress level or densities, and plots against eps_xx."),
    FigureSpec(
        "creep", "Paper Sec. 'Diverging Strain and Long-Lived Temperature' (no figure)",
        ("creep",), draw_creep,
        "Creep at held u_s and constant density (paper Sec. 'Diverging Strain and Long-Lived "
        "Temperature', Eqs. 3b-10, 3b-12, 3b-15): set I at rho/rho_cp = 0.92, three samples "
        "on the locus Delta = (u_s/u_c)^2 Delta_c at sigma_s/sigma_c = 0.5, 0.9, 0.99, T0 = "
        "f v_s of a 1e-3 /s ramp, q held at constant volume. T_g t levels off at 1/r_T "
        "(slower relaxation nearer sigma_c) until gamma1 T_g ~ gamma0 ends it, the strain "
        "grows like ln t meanwhile. Differs from the paper: it has no figure of creep; the "
        "corrected forms v0 = T0 u_s/(f u_c), r0 = R_T gamma0/gamma1 are used (docs/creep.md); "
        "R_T, gamma0/gamma1 are the sets' illustrative values, chosen to make creep visible."),
    FigureSpec(
        "cyclic_butterfly", "Paper Fig. 'butterfly1' (label butterfly1)",
        ("isobaric_cyclic", "quasi_isobaric_cyclic"), draw_butterfly,
        "Paper Fig. 'butterfly1': cyclic loading of set I at rho/rho_cp = 0.97, 500 kPa, "
        "columns (a)-(d) as the paper's: isobaric (p held) and quasi-isobaric (sigma_r held: "
        "p = sigma_r + q/3), small (q 0 -> 100 kPa) and large (-300 <-> 420 kPa) amplitude; "
        "rows radial against axial stress, radial against axial strain, e - e0 against eps_q. "
        "(a) sawtooth, (b) coil, (c) a pair of crescents per cycle (dilation before each "
        "extreme), (d) one loop per cycle (the swing of p dominates). Differs from the paper: "
        "no cycle forms the double loop (figure eight) its caption gives (c, d): in none of "
        "the amplitudes, stress levels and densities searched (docs/figures/README.md) does "
        "a branch cross its partner; the net contraction per cycle exceeds the asymmetry of "
        "the crescents. Stresses are not rescaled by B0 kappa^-3/2."),
    FigureSpec(
        "dense_flow_rheology", "Paper Sec. 'The mu-Rheology versus GSH' (label udf)",
        ("dense_flow_rheology", "dense_flow_constant_pressure"), draw_rheology,
        "Dense-flow rheology (paper Sec. 'The mu-Rheology versus GSH', 'The Dense Flow "
        "Results of GSH', Eq. 3b-17): (a) the stationary stress ratio sigma_s/p against the "
        "shear rate at constant density (set I, the protocol's rate steps: no minimum); (b) "
        "the stationary shear stress against the rate at constant pressure, set II at 125 "
        "kPa: runs at held p (circles: 1e-9 to 30 /s) on the closed form (line): it first "
        "falls as alpha, alpha1 and h saturate, is flat over the hypoplastic range, then "
        "rises with P_T and eta1 T_g v_s -- the minimum of the shear stress as a function of "
        "the rate. Differs from the paper: it gives no figure or numbers; held-p stages "
        "cannot start above ~30 /s, so the steep rise is the closed form only."),
    FigureSpec(
        "bender_elements", "Paper Sec. 'Velocity and Damping of Elastic Waves' (label "
        "elastic waves)", ("bender_elements",), draw_bender_elements,
        "Paper Sec. 'Velocity and Damping of Elastic Waves' (Eqs. ew1-ew4; the paper has no "
        "figure of it): wave speeds along a triaxial test, set I, dense and loose, "
        "isotropic compression 50 -> 800 kPa (c_s ~ p^(1/6) at fixed density; the "
        "Hardin-Richart line of round-grained sand for reference, ~ p^(1/4)), then drained "
        "shear at 800 kPa (P-wave anisotropy growing with q, equal S speeds along the axes), "
        "at 1e-4 /s and from eps_a = 10 % at 1e-3 /s (T_g = f v_s and omega_0 = lambda T_g "
        "tenfold, the decay lengths a tenth)."),
)}


# ---------------------------------------------------------------------------- running


def missing_protocols(spec: FigureSpec) -> list[str]:
    """The protocols of ``spec`` that are not shipped (then the figure is skipped). An entry
    may also name a protocol file (for figures outside the registry)."""
    from gsh_lab.resources import shipped_files

    shipped = shipped_files("protocols")
    return [p for p in spec.protocols if p not in shipped and not Path(p).is_file()]


def skip_message(spec: FigureSpec) -> str:
    missing = missing_protocols(spec)
    return (f"figure '{spec.name}' skipped: needs the shipped protocol(s) "
            f"{', '.join(missing)}, not shipped yet (ship protocols/<name>.yaml to enable it)")


def _run_protocol(name: str, rtol: float | None, h5_path: Path) -> list[str]:
    from gsh_lab.lab import run_scene
    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.result.hdf5 import write_result
    from gsh_lab.scene.build import build_scene

    scene = build_scene(load_protocol(name), rtol=rtol)
    result = run_scene(scene)
    write_result(h5_path, result, command=["gsh-lab", "figures", name]
                 + ([f"--rtol={rtol:g}"] if rtol is not None else []))
    return [f"{scene.protocol.name}: {s.plan.spec.name} / {st.spec.name}: {st.status} -- "
            f"{st.message}" for s in result.samples for st in s.stages if not st.ok]


def result_path(outdir: Path, protocol: str) -> Path:
    """Where ``keep_results`` writes the HDF5 result of ``protocol``."""
    return Path(outdir) / f"{Path(protocol).stem}.h5"


def make_figure(spec: FigureSpec, outdir: str | Path, rtol: float | None = None,
                keep_results: bool = False, cache: dict | None = None) -> FigureOutcome:
    """Run the protocols of ``spec`` and draw ``<outdir>/<name>.png``.

    ``cache`` (``{protocol: (h5_path, breakdowns)}``) lets figures of one call share runs;
    its HDF5 files must outlive the call (see :func:`make_figures`).
    """
    outdir = Path(outdir)
    if missing_protocols(spec):
        return FigureOutcome(spec.name, "skipped", message=skip_message(spec))
    cache = {} if cache is None else cache
    with tempfile.TemporaryDirectory(prefix="gsh-lab-figures-") as tmp:
        results, breakdowns, kept = [], [], []
        for proto in spec.protocols:
            if proto not in cache:
                h5 = result_path(outdir if keep_results else Path(tmp), proto)
                cache[proto] = (h5, _run_protocol(proto, rtol, h5))
                if keep_results:
                    kept.append(h5)
            h5, bad = cache[proto]
            breakdowns += bad
            runs, info = rplot.read_runs(h5)
            results.append((proto, runs, info))
        png = outdir / f"{spec.name}.png"
        spec.draw(results, png, spec)
    return FigureOutcome(spec.name, "written", png, breakdowns=breakdowns, results=kept)


def make_figures(outdir: str | Path, only: str | None = None, rtol: float | None = None,
                 keep_results: bool = False, progress=None, done=None) -> list[FigureOutcome]:
    """Every figure of :data:`FIGURES` (or just ``only``) into ``outdir``.

    ``progress(spec)`` is called before a figure, ``done(outcome)`` after it."""
    specs = [FIGURES[only]] if only else list(FIGURES.values())
    Path(outdir).mkdir(exist_ok=True)
    outcomes = []
    with tempfile.TemporaryDirectory(prefix="gsh-lab-figures-") as tmp:
        cache: dict = {}
        for spec in specs:
            if progress:
                progress(spec)
            if not keep_results and not missing_protocols(spec):
                # share runs between figures: results in this call's temporary folder
                for proto in spec.protocols:
                    if proto not in cache:
                        h5 = result_path(Path(tmp), proto)
                        cache[proto] = (h5, _run_protocol(proto, rtol, h5))
            with rplot.paper_style():  # the package's figure style (gsh_lab.result.plot)
                outcomes.append(make_figure(spec, outdir, rtol, keep_results, cache))
            if done:
                done(outcomes[-1])
    return outcomes


def planned_outputs(outdir: str | Path, only: str | None = None,
                    keep_results: bool = False) -> list[Path]:
    """The files :func:`make_figures` would write (for the overwrite check)."""
    outdir = Path(outdir)
    specs = [FIGURES[only]] if only else list(FIGURES.values())
    out = []
    for spec in specs:
        if missing_protocols(spec):
            continue
        out.append(outdir / f"{spec.name}.png")
        if keep_results:
            out += [result_path(outdir, p) for p in spec.protocols
                    if result_path(outdir, p) not in out]
    return out
