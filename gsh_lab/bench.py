"""Speed against accuracy: work-precision data and the stiffness (stability) map.

``gsh-lab bench -o DIR`` (or ``python benchmarks/bench_work_precision.py``)
writes, for every registered method:

* **work-precision** -- on scenes with a closed form (approach at constant
  density [3b-6]; creep at held stress [3b-10] and its gamma0 variant; the
  vibration-suppressed critical state [3b-8]) and on the shipped drained
  triaxial against a tight-tolerance reference (DOP853 at rtol 1e-12):
  wall time, nfev, njev and the error in tolerance units
  (``|y - y_ref| / (atol + rtol |y_ref|)``, max over the path) and as a
  relative error, for ``rtol`` from 1e-3 to 1e-10;
* **stability map** -- a held-stress creep scene and a rate-controlled
  drained triaxial on the relaxational level, sweeping the stiffness (the
  ``T_g`` relaxation rate ``R_T T_g``, set through ``R_T0``) from 1e2 to
  1e7 /s: steps, nfev, njev, wall time and whether each method finished
  within the step cap.

* **Jacobian quality** -- what forward-difference and perturbed Jacobians cost
  Radau, BDF and LSODA on two stiff relaxational scenes;
* **model levels** -- every level on every shipped scene: cost and difference
  to the level the rule chooses.

Results go to ``work_precision.csv``/``.json``/``.png``,
``stability_map.csv``/``.json``/``.png``, ``jacobian_study.csv``/``.json``
and ``model_levels.csv``/``.json``/``.png``. Machines are shared and noisy: read
the ratios of one run, not absolute times.
"""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from gsh_lab.fileio import atomic_write, save_figure
from gsh_lab.lab import run_scene
from gsh_lab.material.critical import approach_at_constant_density, critical_state
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.scene.build import build_scene
from gsh_lab.solver.methods import METHODS

RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
STEP_CAP = 20_000
#: the step cap of ``--quick`` (the explicit methods on the stiff scenes stop at it, or where
#: the stiffness test finds they would need more)
QUICK_STEP_CAP = 2_000


@dataclass
class Point:
    scene: str
    method: str
    rtol: float
    finished: bool
    wall: float  # s, median over repeats
    nfev: int
    njev: int
    steps: int
    error_tol_units: float  # max |y - y_ref| / (atol + rtol |y_ref|)
    error_rel: float  # max |y - y_ref| / max |y_ref|
    message: str = ""
    # drained triaxial only: relative error per variable (max over both samples)
    error_rel_q: float = math.nan
    error_rel_eps_v: float = math.nan
    error_rel_void_ratio: float = math.nan


def _approach_text(rtol, method):
    return f"""
name: bench_approach
material: {{parameter_set: I}}
solver: {{rtol: {rtol}, method: {method}, max_steps: {STEP_CAP}}}
samples:
  s: {{density: {{density_ratio: 0.9}}, stress: {{isotropic: 500 kPa}}}}
stages:
  - control: {{axial: {{strain_rate: 1e-4 /s}}, radial: {{volume: hold}}}}
    until: [{{variable: eps_a, rises_to: 30 %}}]
    output: {{points: 201}}
"""


def _creep_text(rtol, method, R_T0=1e7, kappa=0.7, T0=1e-4, g01=0.0, duration=None):
    from gsh_lab.material.critical import coefficients
    from gsh_lab.material.elastic import elastic_pressure, elastic_shear_stress
    from gsh_lab.material.parameters import load_parameter_set

    params = load_parameter_set("I")
    x0 = 0.92
    cs = critical_state(params, x0)
    c = coefficients(params, x0)
    D, u = kappa**2 * cs.Delta_c, kappa * cs.u_c
    P = (1 - c.alpha) * elastic_pressure(D, u, c.B, c.A)
    q = math.sqrt(1.5) * (1 - c.alpha) * elastic_shear_stress(D, u, c.A)
    R_T = R_T0 * (1 - x0) ** (-(params["a_gamma"] + params["a_b"])) / x0
    r_T = R_T * (1 - kappa**2)
    if duration is None:
        duration = 1000.0 / (r_T * T0)  # T_g falls a thousandfold
    text = f"""
name: bench_creep
material:
  parameter_set: I
  overrides: {{T_alpha: 0, gamma0_over_gamma1: {g01}, R_T0: {R_T0} /s}}
solver: {{rtol: {rtol}, method: {method}, max_steps: {STEP_CAP}}}
samples:
  s:
    density: {{density_ratio: {x0}}}
    T_g0: {T0}
    stress: {{axial: {P + 2 * q / 3} Pa, radial: {P - q / 3} Pa}}
stages:
  - control: {{axial: {{stress: hold}}, radial: {{stress: hold}}}}
    duration: {duration} s
    output: {{points: 201, log_from: {duration * 1e-6} s}}
"""
    return text, r_T, T0


def _run(text):
    scene = build_scene(parse_protocol_text(text, "bench.yaml"))
    return scene, run_scene(scene)


def _stats(result):
    sts = [st for s in result.samples for st in s.stages]
    ok = all(st.ok for st in sts)
    msg = "; ".join(st.message for st in sts if not st.ok)
    return ok, sum(st.stats.get("nfev", 0) for st in sts), sum(
        st.stats.get("njev", 0) for st in sts), sum(st.stats.get("n_steps", 0) for st in sts), msg


def _measure(scene_name, text_fn, error_fn, method, rtol, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        scene, result = _run(text_fn(rtol, method))
        times.append(time.perf_counter() - t0)
    ok, nfev, njev, steps, msg = _stats(result)
    errs = error_fn(scene, result) if ok else (math.nan, math.nan)
    per_var = errs[2] if len(errs) > 2 else {}
    return Point(scene_name, method, rtol, ok, statistics.median(times), nfev, njev, steps,
                 errs[0], errs[1], msg, **{f"error_rel_{k}": v for k, v in per_var.items()})


def _scaled(y, ref, rtol, atol):
    return float(np.max(np.abs(y - ref) / (atol + rtol * np.abs(ref))))


def _rel(y, ref):
    return float(np.max(np.abs(y - ref)) / np.max(np.abs(ref)))


def _approach_error(scene, result):
    from gsh_lab.material.parameters import load_parameter_set

    d = result.samples[0].stages[0].data
    eps_s = math.sqrt(1.5) * 1e-4 * d["time"]
    u_ref, D_ref = approach_at_constant_density(load_parameter_set("I"), 0.9, d["Delta"][0], eps_s)
    rt, at = scene.rtol, scene.atol
    return (max(_scaled(d["u_s"], u_ref, rt, at), _scaled(d["Delta"], D_ref, rt, at)),
            max(_rel(d["u_s"], u_ref), _rel(d["Delta"], D_ref)))


def _creep_error(scene, result):
    d = result.samples[0].stages[0].data
    _, r_T, T0 = _creep_text(1e-6, "auto")
    T_ref = T0 / (1 + r_T * T0 * d["time"])
    return _scaled(d["T_g"], T_ref, scene.rtol, scene.atol), _rel(d["T_g"], T_ref)


_TRIAXIAL_REF = {}


def _triaxial_text(rtol, method):
    text = load_protocol("drained_triaxial").text
    return text.replace("  method: auto\n  rtol: 1e-6\n",
                        f"  method: {method}\n  rtol: {rtol}\n  max_steps: {STEP_CAP}\n")


def _triaxial_error(scene, result):
    if not _TRIAXIAL_REF:
        _, ref = _run(_triaxial_text(1e-12, "DOP853"))
        for s in ref.samples:
            _TRIAXIAL_REF[s.plan.spec.name] = s.stages[0].data
    err_tol, err_rel = 0.0, 0.0
    per_var = {"q": 0.0, "eps_v": 0.0, "void_ratio": 0.0}
    for s in result.samples:
        d, r = s.stages[0].data, _TRIAXIAL_REF[s.plan.spec.name]
        for key in per_var:
            ref = np.interp(d["eps_a"], r["eps_a"], r[key])
            per_var[key] = max(per_var[key], _rel(d[key], ref))
            err_rel = max(err_rel, per_var[key])
            if key == "void_ratio":
                err_tol = max(err_tol, _scaled(d[key], ref, scene.rtol, scene.atol))
    return err_tol, err_rel, per_var


CREEP_G01 = 1e-6  # gamma0/gamma1 of the creep variant: the late decay is exponential


def _creep_gamma0_error(scene, result):
    """[3b-10] with gamma0: T_g = r0 / ((r_T + r0/T0) exp(r0 t) - r_T), r0 = R_T gamma0/gamma1."""
    d = result.samples[0].stages[0].data
    _, r_T, T0 = _creep_text(1e-6, "auto")
    R_T = r_T / (1 - 0.7**2)
    r0 = R_T * CREEP_G01
    T_ref = r0 / ((r_T + r0 / T0) * np.exp(r0 * d["time"]) - r_T)
    return _scaled(d["T_g"], T_ref, scene.rtol, scene.atol), _rel(d["T_g"], T_ref)


def _vibration_text(rtol, method):
    """Isochoric shear with T_a = T_c (T_alpha = gamma0 = 0): the critical state of [3b-8]."""
    from gsh_lab.material.parameters import load_parameter_set

    T_c = load_parameter_set("I")["f0"] * math.sqrt(1.5) * 1e-4
    return f"""
name: bench_vibration
material:
  parameter_set: I
  overrides: {{T_alpha: 0, gamma0_over_gamma1: 0}}
solver: {{rtol: {rtol}, method: {method}, max_steps: {STEP_CAP}}}
samples:
  s: {{density: {{density_ratio: 0.92}}, stress: {{isotropic: 500 kPa}}, T_g0: {T_c}}}
stages:
  - T_a: {T_c}
    control: {{zz: {{strain_rate: 1e-4 /s}}, xx: {{strain_rate: -5e-5 /s}},
              yy: {{strain_rate: -5e-5 /s}}}}
    until: [{{variable: eps_a, rises_to: 200 %}}]
    output: {{points: 3}}
"""


def _vibration_error(scene, result):
    """End state against u_c'^2/u_c^2 = Delta_c'/Delta_c = sigma_c'/sigma_c = 1/2 [3b-8]."""
    from gsh_lab.material.parameters import load_parameter_set

    d = result.samples[0].stages[0].data
    cs = critical_state(load_parameter_set("I"), 0.92)
    got = np.array([d["u_s"][-1] ** 2 / cs.u_c**2, d["Delta"][-1] / cs.Delta_c,
                    d["sigma_s"][-1] / cs.sigma_c])
    ref = np.full(3, 0.5)
    return _scaled(got, ref, scene.rtol, scene.atol), _rel(got, ref)


WORK_SCENES = {
    "approach_3b6": (_approach_text, _approach_error),
    "creep_3b10": (lambda rtol, m: _creep_text(rtol, m)[0], _creep_error),
    "creep_gamma0_3b10": (lambda rtol, m: _creep_text(rtol, m, g01=CREEP_G01)[0],
                          _creep_gamma0_error),
    "vibration_3b8": (_vibration_text, _vibration_error),
    "drained_triaxial": (_triaxial_text, _triaxial_error),
}


def work_precision(rtols=RTOLS, methods=None, repeats=3, scenes=None, progress=print,
                   tick=None):
    """``tick(n)`` (optional) is called with the number of (scene, method, rtol) points
    done: 1 after each, and the rest of a method's tolerances when one fails."""
    points = []
    for name in scenes or WORK_SCENES:
        text_fn, err_fn = WORK_SCENES[name]
        for method in methods or METHODS:
            for k, rtol in enumerate(rtols):
                p = _measure(name, text_fn, err_fn, method, rtol, repeats)
                points.append(p)
                if tick:
                    tick(1 if p.finished else len(rtols) - k)
                if progress:
                    progress(f"  {name:18s} {method:7s} rtol {rtol:7.0e}: "
                             f"{'ok  ' if p.finished else 'FAIL'} {1e3 * p.wall:9.1f} ms "
                             f"nfev {p.nfev:7d} err {p.error_tol_units:9.3g} tol-units "
                             f"{p.error_rel:9.2e} rel")
                if not p.finished:
                    break  # tighter tolerances will not finish either
    return points


# -- stability map ------------------------------------------------------------------


def _stiff_triaxial_text(R_T0, method):
    """Isochoric (all components strain controlled): the T_g mode is free. (Under drained
    control the solved radial rate absorbs it -- a hotter sample softens, the radial rate
    adjusts, T_c follows -- and its eigenvalue stops growing with R_T.)"""
    return f"""
name: bench_stiff_triaxial
material:
  parameter_set: I
  overrides: {{R_T0: {R_T0} /s}}
model: {{level: relaxational}}
solver: {{rtol: 1e-6, method: {method}, max_steps: {STEP_CAP}}}
samples:
  s: {{density: {{density_ratio: 0.95}}, stress: {{isotropic: 500 kPa}}, T_g0: 1.2e-4}}
stages:
  - control: {{axial: {{strain_rate: 1e-4 /s}}, radial: {{volume: hold}}}}
    until: [{{variable: eps_a, rises_to: 5 %}}]
    output: {{points: 51}}
"""


def stability_map(stiffness=None, methods=None, progress=print, tick=None):
    """Sweep the T_g relaxation rate ``R_T T_g`` over 1e2..1e7 /s, per method.

    * creep: held stress, 100 s, with the illustrative gamma0/gamma1 = 1e-6, so that the
      late exponential decay (rate ``R_T gamma0/gamma1``) makes the problem stiff;
    * rate-controlled triaxial: isochoric shear at 1e-4 /s to 5 %.
    """
    stiffness = stiffness or [1e2, 1e3, 1e4, 1e5, 1e6, 1e7]
    T_ref = 1.2e-4  # T_g of both scenes at their start
    rows = []
    for method in methods or METHODS:  # warm-up: imports and first-call costs of each method
        _run(_creep_text(1e-6, method, R_T0=1e2 / T_ref, T0=T_ref, duration=1.0)[0])
    for scene_name in ("creep", "rate_controlled_triaxial"):
        for rate in stiffness:
            R_T0 = rate / T_ref  # R_T T_g = R_T0 T_g times density factors of order 1
            for method in methods or METHODS:
                if scene_name == "creep":
                    text = _creep_text(1e-6, method, R_T0=R_T0, T0=T_ref, g01=1e-6,
                                       duration=100.0)[0]
                else:
                    text = _stiff_triaxial_text(R_T0, method)
                t0 = time.perf_counter()
                solve = lam = math.nan
                try:
                    _, result = _run(text)
                    ok, nfev, njev, steps, msg = _stats(result)
                    solve = _total(result, "wall_time")
                    lams = [st.stats["stiffness_lambda"] for s in result.samples
                            for st in s.stages if "stiffness_lambda" in st.stats]
                    lam = max(lams) if lams else math.nan
                except Exception as exc:  # a method blowing up is a data point here
                    ok, nfev, njev, steps, msg = False, 0, 0, 0, f"{type(exc).__name__}: {exc}"
                wall = time.perf_counter() - t0
                stopped = ("" if ok else "stiff" if "found the problem stiff" in msg
                           else "too slow" if "made too little headway" in msg
                           else "step cap" if "step cap" in msg else "other")
                rows.append({"scene": scene_name, "stiffness": rate, "method": method,
                             "finished": ok, "stopped": stopped, "wall": wall, "solve": solve,
                             "nfev": nfev, "njev": njev, "steps": steps,
                             "lambda_measured": lam, "message": msg[:200]})
                if tick:
                    tick()
                if progress:
                    progress(f"  {scene_name:24s} R_T T_g {rate:7.0e} /s {method:7s} "
                             f"{'ok  ' if ok else 'FAIL'} {wall:7.2f} s steps {steps:6d} "
                             f"nfev {nfev:7d}")
    return rows


# -- output -------------------------------------------------------------------------


# -- Jacobian quality ---------------------------------------------------------------

JACOBIAN_MODES = {
    "exact": None,  # the exact Jacobian (generated partials, implicit function theorem)
    "fd h=1e-8": 1e-8,  # forward differences at the usual step: error ~ sqrt(eps)
    "fd h=1e-3": 1e-3,  # too large a step: truncation error
    "fd h=1e-14": 1e-14,  # too small a step: rounding noise of order eps/h ~ 1 %
    "fd h=1e-16": 1e-16,  # far too small: the differences are mostly rounding noise
    "exact x (1 + 30 % noise)": -0.3,  # each entry perturbed by a seeded 30 % random factor
}


def _fd_jacobian(system, t, y, h):
    f0 = system.rhs(t, y)
    J = np.empty((len(y), len(y)))
    for j in range(len(y)):
        step = h * max(abs(y[j]), 1e-6)
        yj = np.array(y, dtype=float)
        yj[j] += step
        J[:, j] = (system.rhs(t, yj) - f0) / step
    system.rhs(t, y)  # restore the rate cache to the unperturbed state
    return J


def jacobian_study(methods=("Radau", "BDF", "LSODA"), modes=None, scenes=None,
                   progress=print, tick=None):
    """What an inexact Jacobian costs the implicit methods, on two stiff relaxational scenes
    (creep at held stress, ``R_T T_g`` ~ 1e6 /s, with gamma0; the isochoric triaxial at
    1e5 /s): the exact Jacobian against forward differences at several steps and a
    randomly perturbed one. Records steps, nfev, njev, nlu, wall time, the right-hand
    sides the differences cost on top, and the deviation of the outputs (T_g for creep,
    q for the triaxial) from the exact-Jacobian run, in units of rtol times the output's
    largest value."""
    from gsh_lab.models.element import ElementSystem

    T_ref = 1.2e-4
    all_scenes = {
        "creep 1e6 /s": (lambda m: _creep_text(1e-6, m, R_T0=1e6 / T_ref, T0=T_ref, g01=1e-6,
                                               duration=100.0)[0], "T_g"),
        "isochoric triaxial 1e5 /s": (lambda m: _stiff_triaxial_text(1e5 / T_ref, m), "q"),
    }
    exact_jacobian = ElementSystem.jacobian
    rows = []
    _run(all_scenes["creep 1e6 /s"][0]("Radau"))  # warm-up (imports, caches)
    for scene_name in scenes or all_scenes:
        text_fn, var = all_scenes[scene_name]
        for method in methods:
            ref = None
            for mode, h in (modes or JACOBIAN_MODES).items():
                calls = [0]
                rng = np.random.default_rng(1)

                def jac(self, t, y, h=h, calls=calls, rng=rng):
                    calls[0] += 1
                    if h is None:
                        return exact_jacobian(self, t, y)
                    if h < 0:
                        J = exact_jacobian(self, t, y)
                        return J * (1.0 + -h * rng.standard_normal(J.shape))
                    return _fd_jacobian(self, t, y, h)

                ElementSystem.jacobian = jac
                try:
                    t0 = time.perf_counter()
                    scene, result = _run(text_fn(method))
                    wall = time.perf_counter() - t0
                finally:
                    ElementSystem.jacobian = exact_jacobian
                ok, nfev, njev, steps, msg = _stats(result)
                st = result.samples[0].stages[0]
                y = st.data[var]
                if h is None:
                    ref = y if ok else None
                # in units of rtol times the largest value (T_g decays by many decades)
                dev = (float(np.max(np.abs(y - ref)) / (scene.rtol * np.max(np.abs(ref))))
                       if ok and ref is not None and len(y) == len(ref) else math.nan)
                n_state = len(result.scene.level.state_names)
                rows.append({"scene": scene_name, "method": method, "jacobian": mode,
                             "finished": ok, "wall": wall, "steps": steps, "nfev": nfev,
                             "njev": njev, "nlu": int(st.stats.get("nlu", 0)),
                             "fd_rhs_calls": calls[0] * (n_state + 2) if h and h > 0 else 0,
                             "deviation_tol_units": dev, "message": msg})
                if tick:
                    tick()
                if progress:
                    r = rows[-1]
                    progress(f"  {scene_name:26s} {method:6s} {mode:25s} "
                             f"{'ok  ' if ok else 'FAIL'} {1e3 * wall:8.1f} ms steps {steps:6d} "
                             f"nfev {nfev:7d} njev {njev:5d} nlu {r['nlu']:5d} "
                             f"dev {dev:8.2g} tol-units")
    return rows


# -- model levels per shipped scene ------------------------------------------------

LEVEL_CHART_VARIABLES = ("q", "eps_v", "void_ratio", "T_g")


def level_chart(protocols=None, rtol=None, progress=print, tick=None) -> list[dict]:
    """For each shipped scene: every model level that can describe it, its cost (wall time
    and nfev of the stage integrations, as a ratio to the level the rule chooses) and the
    largest relative difference of q, eps_v, void ratio and T_g to the chosen level's
    result. A level that cannot describe the scene is recorded with the reason."""
    from gsh_lab.compare import compare_levels
    from gsh_lab.errors import InputError
    from gsh_lab.models import LEVELS
    from gsh_lab.resources import shipped_files

    rows = []
    for name in protocols or shipped_files("protocols"):
        protocol = load_protocol(name)
        chosen = build_scene(protocol, rtol=rtol)
        chosen_result = run_scene(chosen)
        base = {"scene": name, "chosen": chosen.level.name}
        rows.append({**base, "level": chosen.level.name, "status": _status(chosen_result),
                     "wall_ratio": 1.0, "nfev_ratio": 1.0,
                     "wall": _total(chosen_result, "wall_time"),
                     "nfev": _total(chosen_result, "nfev"),
                     **{f"diff_{v}": 0.0 for v in LEVEL_CHART_VARIABLES}, "note": ""})
        for level in LEVELS:
            if level == chosen.level.name:
                continue
            try:
                if list(LEVELS).index(level) > list(LEVELS).index(chosen.level.name):
                    cmp = compare_levels(chosen, chosen_result, rich=level, rtol=rtol)
                    if cmp.rich_result is None:  # the richer level refused the scene
                        raise InputError(cmp.note)
                    other, wall_r, nfev_r = cmp.rich_result, cmp.wall_ratio, cmp.nfev_ratio
                else:  # a leaner level, forced: compare it against the chosen one
                    lean = build_scene(protocol, level=level, rtol=rtol)
                    cmp = compare_levels(lean, rich=chosen.level.name, rtol=rtol)
                    other, wall_r, nfev_r = (cmp.lean_result, 1.0 / cmp.wall_ratio,
                                             1.0 / cmp.nfev_ratio)
            except InputError as exc:
                rows.append({**base, "level": level, "status": "cannot describe",
                             "wall_ratio": math.nan, "nfev_ratio": math.nan, "wall": math.nan,
                             "nfev": math.nan,
                             **{f"diff_{v}": math.nan for v in LEVEL_CHART_VARIABLES},
                             "note": exc.message})
                continue
            diffs = {}
            for v in LEVEL_CHART_VARIABLES:
                vals = [r for (_, _, var), (_, r) in cmp.differences.items()
                        if var == v and r == r]
                diffs[f"diff_{v}"] = max(vals) if vals else math.nan
            rows.append({**base, "level": level, "status": _status(other),
                         "wall_ratio": wall_r, "nfev_ratio": nfev_r,
                         "wall": _total(other, "wall_time"), "nfev": _total(other, "nfev"),
                         **diffs, "note": cmp.note})
        if tick:
            tick()
        if progress:
            for r in rows:
                if r["scene"] == name:
                    progress(f"  {name:28s} {r['level']:13s} {r['status']:16s} "
                             f"x{r['wall_ratio']:8.2f} wall x{r['nfev_ratio']:7.2f} nfev  "
                             f"dq {r['diff_q']:9.2e} deps_v {r['diff_eps_v']:9.2e}")
    return rows


def _status(result) -> str:
    return "completed" if result.ok else "stopped/failed"


def _total(result, key: str) -> float:
    return float(sum(st.stats.get(key, 0.0) for s in result.samples for st in s.stages))


def plot_level_chart(rows: list[dict], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    levels = list(dict.fromkeys(r["level"] for r in rows))
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 7.5), sharex=True)
    width = 0.8 / max(len(levels), 1)
    for k, level in enumerate(levels):
        xs, cost, diff, chosen, done = [], [], [], [], []
        for i, sc in enumerate(scenes):
            r = next((r for r in rows if r["scene"] == sc and r["level"] == level), None)
            if r is None or not r["wall_ratio"] == r["wall_ratio"]:
                continue
            xs.append(i + (k - (len(levels) - 1) / 2) * width)
            cost.append(r["wall_ratio"])
            d = [r[f"diff_{v}"] for v in ("q", "eps_v", "void_ratio")
                 if r[f"diff_{v}"] == r[f"diff_{v}"]]
            chosen.append(r["chosen"] == level)
            done.append(r["status"] == "completed")
            # the chosen level differs from itself by 0; a run that stopped has no difference
            diff.append(max(d) if d and done[-1] and not chosen[-1] else np.nan)
        bars = ax1.bar(xs, cost, width, label=level)
        color = bars.patches[0].get_facecolor() if bars.patches else None
        for bar, ok in zip(bars.patches, done):
            if not ok:
                bar.set_hatch("///")
                bar.set_alpha(0.5)
        ax2.bar(xs, np.maximum(diff, 1e-16), width, color=color)
        for x, c, ok in zip(xs, chosen, done):
            if c or not ok:
                ax1.annotate("chosen" if c else "stopped", (x, 1.0 if c else 0.1), ha="center",
                             va="bottom", fontsize=6, rotation=90)
    ax1.set_yscale("log")
    ax1.set_ylabel("wall time / chosen level's")
    ax1.axhline(1.0, color="k", lw=0.5)
    ax1.legend(fontsize=8)
    ax1.set_title("Model levels per shipped scene: cost and what the level changes\n"
                  "(hatched: the run stopped; no bar: the level cannot describe the scene)")
    ax2.set_yscale("log")
    ax2.set_ylim(1e-16, 10.0)  # fixed: also when no level differs (nothing to log-scale)
    ax2.set_ylabel("max relative difference\nof q, eps_v, e to chosen")
    ax2.set_xticks(range(len(scenes)))
    ax2.set_xticklabels(scenes, rotation=35, ha="right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, png, close=True, dpi=110)


def _write_csv_json(rows: list[dict], stem: Path) -> None:
    """The rows as CSV and JSON beside each other, each written atomically."""
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    atomic_write(stem.with_suffix(".csv"), text.getvalue(), newline="")
    atomic_write(stem.with_suffix(".json"), json.dumps(rows, indent=1))


def plot_work_precision(points: list[Point], png: Path) -> None:
    import matplotlib

    from gsh_lab.result.plot import _log_axes

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = list(dict.fromkeys(p.scene for p in points))
    fig, axes = plt.subplots(2, len(scenes), figsize=(5 * len(scenes), 8), squeeze=False,
                             constrained_layout=True)
    for col, scene in enumerate(scenes):
        for method in dict.fromkeys(p.method for p in points):
            ps = [p for p in points if p.scene == scene and p.method == method and p.finished]
            if not ps:
                continue
            t = [1e3 * p.wall for p in ps]
            axes[0, col].loglog(t, [max(p.error_rel, 1e-17) for p in ps], "o-", label=method)
            axes[1, col].loglog([p.rtol for p in ps], [max(p.error_tol_units, 1e-3) for p in ps],
                                "o-", label=method)
        axes[0, col].set(title=scene, xlabel="wall time per run [ms]",
                         ylabel="max relative error")
        axes[1, col].set(xlabel="requested rtol", ylabel="error [tolerance units]")
        axes[1, col].axhline(5, color="k", lw=0.8, ls="--", label="5 tolerance units")
        done = [p for p in points if p.scene == scene and p.finished]
        walls = [1e3 * p.wall for p in done]
        for ax, xs in ((axes[0, col], walls), (axes[1, col], [p.rtol for p in done])):
            # readable log ticks (the wall-time axis spans about a decade: its minor tick
            # labels overlapped)
            _log_axes(ax, True, False, seen={"x": xs} if xs else None)
            ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend()
    axes[1, 0].legend(handles=axes[1, 0].get_lines()[-1:], fontsize="small")
    save_figure(fig, png, close=True, dpi=100)


def plot_stability_map(rows: list[dict], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(1, len(scenes), figsize=(6 * len(scenes), 4.5), squeeze=False,
                             constrained_layout=True)
    for ax, scene in zip(axes[0], scenes):
        for method in dict.fromkeys(r["method"] for r in rows):
            rs = [r for r in rows if r["scene"] == scene and r["method"] == method]
            x = [r["stiffness"] for r in rs]
            y = [max(r["nfev"], 1) for r in rs]
            line, = ax.loglog(x, y, "o-", label=method)
            for why, marker in (("stiff", "x"), ("too slow", "v"), ("step cap", "+"),
                                ("other", "*")):
                bad = [(r["stiffness"], max(r["nfev"], 1)) for r in rs
                       if not r["finished"] and r.get("stopped", "step cap") == why]
                if bad:
                    ax.loglog(*zip(*bad), marker, color=line.get_color(), ms=12, mew=2)
        ax.set(title=scene,
               xlabel="T_g relaxation rate R_T T_g [1/s]", ylabel="nfev")
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend()
    fig.suptitle("x: stopped, found stiff (Hairer's test); v: stopped, too little headway "
                 f"(pace check); +: step cap ({STEP_CAP} steps); *: another failure")
    save_figure(fig, png, close=True, dpi=100)


def run_bench(out_dir: Path, quick: bool = False, progress=print,
              level_scenes: list[str] | None = None) -> dict:
    """Run the benchmarks and write CSV, JSON and PNG files to ``out_dir``.

    ``quick``: three tolerances (1e-3, 1e-6, 1e-9) and one repeat in the work-precision
    data, three stiffnesses (1e2, 1e4, 1e6 /s) in the stability map, Radau on creep only
    in the Jacobian study, two scenes (drained_triaxial, creep) in the model-level chart,
    and a step cap of :data:`QUICK_STEP_CAP` (the explicit methods on the stiff scenes
    give up sooner): a fraction of the full run. Every line of
    ``progress`` starts with how many
    of the points are done, of how many, and an estimate of the time left
    (:class:`gsh_lab.progress.Countdown`).

    ``level_scenes``: the shipped protocols of the model-level chart (default: all, or
    the two of ``quick``); ``benchmarks/bench_speed.py`` passes an older tree's protocol
    names (this tree's versions of them are run: nearer the older bench's work, not the
    same).
    """
    global STEP_CAP
    cap = STEP_CAP
    if quick:
        STEP_CAP = min(STEP_CAP, QUICK_STEP_CAP)
    try:
        return _run_bench(out_dir, quick, progress, level_scenes)
    finally:
        STEP_CAP = cap


def _run_bench(out_dir: Path, quick: bool, progress, level_scenes=None) -> dict:
    from gsh_lab.progress import Countdown
    from gsh_lab.resources import shipped_files

    out_dir.mkdir(parents=True, exist_ok=True)
    rtols = (1e-3, 1e-6, 1e-9) if quick else RTOLS
    stiffness = [1e2, 1e4, 1e6] if quick else [1e2, 1e3, 1e4, 1e5, 1e6, 1e7]
    jac_opts = {"methods": ("Radau",), "scenes": ["creep 1e6 /s"]} if quick else {}
    if level_scenes is None:
        level_scenes = (["drained_triaxial", "creep"] if quick
                        else list(shipped_files("protocols")))
    total = (len(WORK_SCENES) * len(METHODS) * len(rtols) + 2 * len(stiffness) * len(METHODS)
             + (1 if quick else 2) * (1 if quick else 3) * len(JACOBIAN_MODES)  # jacobian_study
             + len(level_scenes))
    count = Countdown(total)

    def say(text: str) -> None:
        if progress:
            progress(f"{count.tag()} {text.strip()}" if text.startswith("  ") else text)

    say("work-precision:")
    points = work_precision(rtols=rtols, repeats=1 if quick else 3, progress=say,
                            tick=count.tick)
    rows = [asdict(p) for p in points]
    _write_csv_json(rows, out_dir / "work_precision")
    plot_work_precision(points, out_dir / "work_precision.png")
    say("stability map:")
    stiff = stability_map(stiffness, progress=say, tick=count.tick)
    _write_csv_json(stiff, out_dir / "stability_map")
    plot_stability_map(stiff, out_dir / "stability_map.png")
    say("Jacobian quality (stiff relaxational scenes):")
    jac = jacobian_study(progress=say, tick=count.tick, **jac_opts)
    _write_csv_json(jac, out_dir / "jacobian_study")
    say("model levels per shipped scene:")
    levels = level_chart(level_scenes, progress=say, tick=count.tick)
    _write_csv_json(levels, out_dir / "model_levels")
    plot_level_chart(levels, out_dir / "model_levels.png")
    return {"work_precision": rows, "stability_map": stiff, "jacobian_study": jac,
            "model_levels": levels}
