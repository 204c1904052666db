"""Simulated against measured curves: matched states, one misfit rule, the model's limits.

Simulated curves come from a result file (:func:`curves_from_result`, via
:func:`gsh_lab.result.hdf5.read_result`) or directly from a run
(:func:`curves_from_run`). A simulated curve is one stage of one sample (by
default the last stage that ran), with strains taken **relative to the start
of that stage**, as a lab zeroes its strains at the start of shearing; its
initial state is the stage's first point (``sigma_r``, ``void_ratio``).

Matching samples to tests (:func:`match_samples`)
-------------------------------------------------
A sample is compared with a test only when their **initial states agree**:
``|sigma_r0,sim - sigma_r0,test| <= sigma_r0_rel * sigma_r0,test`` (default 3 %)
and ``|e0,sim - e0,test| <= void_ratio0_abs`` (default 0.01), see
:class:`StateTolerance`. Explicit pairs (``--match SAMPLE=TEST``) whose states
differ are refused (:class:`~gsh_lab.errors.InputError` naming both states)
unless forced; a forced pair is marked ``states_differ``. Every other sample is
paired **by state**: with the test whose state is nearest (in units of the
tolerances) among those that agree, a test of the sample's own name preferred
on a tie. Samples with no test within the tolerances are reported, not
compared.

The misfit rule (:class:`Objective`, shared by ``compare`` and ``fit``)
---------------------------------------------------------------------
Every per-test number is computed over the test's **whole measured strain
range**: ``grid_points`` equally spaced logarithmic axial strains from the
first to the last measured ``eps_a``, both curves interpolated linearly. Where
the simulation stopped early (yield surface, ``rho_lp``) or its protocol ended
before the measurement did:

1. the missing range is scored against the measured curve with the sample's
   **last state held** (its last ``q`` and ``eps_v``; at the constant radial
   stress of a drained test that is its last stress ratio), and
2. each missing grid point costs, in quadrature on top, a **penalty** of
   ``penalty`` (default 1) residual units, i.e. ``penalty * q_scale`` (100 kPa)
   in ``q`` and ``penalty * eps_v_scale`` (1 %) in ``eps_v``. It is charged on the
   missing *fraction* of the range, not on whole grid points, so the misfit
   moves continuously with the stop strain.

With residuals ``r_q = (q_sim - q_meas)/q_scale`` and ``r_v = (eps_v_sim -
eps_v_meas)/eps_v_scale`` on the grid and ``f`` the missing fraction::

    cost   = 1/2 [sum r_q^2 + w^2 sum r_v^2 + penalty^2 n f (1 + w^2 [eps_v measured])]
    rmse_q = q_scale sqrt(mean r_q^2 + penalty^2 f)          (likewise eps_v)

``w`` is ``eps_v_weight``. Why this rule: a run stopped at ``eps_s`` costs
exactly what the same run continued at its stopped state would cost, plus the
penalty, so **stopping is never cheaper than running on** at that state, and
strictly dearer whenever anything is missing; a continuation that approaches
the measurement is cheaper still. Only a continuation that misses the
measurement, over the missing range, by more than the held misfit plus the
penalty (root mean square) would score worse than stopping. ``coverage`` is
``1 - f``; the stop strain and the stage's reason are reported with it. The
RMSEs over the reached part only (the former measure) are kept as
``rmse_q_reached``/``rmse_eps_v_reached``.

Model limits (:func:`model_limits`)
----------------------------------
The yield surface [2b-3] caps ``q/p`` at ``sqrt(3A/B)``
(:func:`gsh_lab.material.critical.yield_cap_stress_ratio`); a measured peak
ratio above it is out of reach of every parameter but ``B/A``. A sample that
reaches the yield surface before the measured peak cannot follow the rest of
the curve (the paper: an instability, most likely shear bands). Both are
stated per test, so a reader can tell which part of a misfit is the model's
structure and which the parameters'.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.experiments.data import LabTest

DEFAULT_GRID_POINTS = 201


# ---------------------------------------------------------------------------------------------
# simulated curves
# ---------------------------------------------------------------------------------------------

@dataclass
class SimulatedCurve:
    """One sample's simulated curves (SI, compression-positive, log strains from the stage
    start) and its state at the stage start."""

    sample: str
    stage: str
    eps_a: np.ndarray
    q: np.ndarray
    eps_v: np.ndarray
    p: np.ndarray
    status: str
    message: str = ""
    event: str = ""  # the stage's stop event ('yield_surface', 'density_below_rho_lp', ...)
    sigma_r0: float = math.nan  # radial stress at the stage start [Pa]
    void_ratio0: float = math.nan  # void ratio at the stage start
    relative_density0: float = math.nan  # D_r at the stage start (when the set defines one)

    @property
    def stress_ratio(self) -> np.ndarray:
        return self.q / self.p


def _first(data, key) -> float:
    v = data.get(key)
    return float(np.asarray(v, float)[0]) if v is not None and len(v) else math.nan


def _curve(sample, stage, data, status, message, event="") -> SimulatedCurve:
    ea, ev = np.asarray(data["eps_a"], float), np.asarray(data["eps_v"], float)
    return SimulatedCurve(sample, stage, ea - ea[0], np.asarray(data["q"], float), ev - ev[0],
                          np.asarray(data["p"], float), status, message, event,
                          _first(data, "sigma_r"), _first(data, "void_ratio"))


def curves_from_result(result: dict, stage: str | None = None,
                       source: str = "result") -> dict[str, SimulatedCurve]:
    """``{sample: SimulatedCurve}`` from :func:`~gsh_lab.result.hdf5.read_result` output.

    ``stage`` is a stage name (``shear``) or group name (``00_shear``); None takes
    the last stage of each sample that has output.
    """
    out = {}
    for sample, stages in result.items():
        ran = [(n, a, d) for n, a, d in stages if "eps_a" in d and len(d["eps_a"]) > 0]
        if stage is not None:
            ran = [s for s in ran if s[0] == stage or s[0].split("_", 1)[-1] == stage]
            if not ran:
                names = ", ".join(n for n, _, _ in stages)
                raise InputError(f"sample '{sample}' has no stage '{stage}' with output "
                                 f"(stages: {names})", source, "--stage")
        if not ran:
            continue
        name, attrs, data = ran[-1]
        out[sample] = _curve(sample, name.split("_", 1)[-1], data, str(attrs.get("status", "")),
                             str(attrs.get("message", "")), str(attrs.get("event", "") or ""))
    return out


def curves_from_run(run_result, stage_index: int = -1) -> dict[str, SimulatedCurve]:
    """``{sample: SimulatedCurve}`` from a :class:`gsh_lab.lab.RunResult` (no file)."""
    out = {}
    for s in run_result.samples:
        ran = [st for st in s.stages if st.data and len(st.data.get("eps_a", ())) > 0]
        if not ran:
            continue
        st = ran[stage_index] if stage_index != -1 else ran[-1]
        out[s.plan.spec.name] = _curve(s.plan.spec.name, st.spec.name, st.data, st.status,
                                       st.message, str(getattr(st, "event", "") or ""))
    return out


def set_relative_density(curves: dict[str, SimulatedCurve], e_min: float | None,
                         e_max: float | None) -> None:
    """Give each curve its initial ``D_r = (e_max - e0)/(e_max - e_min)`` (the simulated
    set's index void ratios; for matching by relative density)."""
    if e_min is None or e_max is None or not e_max > e_min:
        return
    for c in curves.values():
        c.relative_density0 = (e_max - c.void_ratio0) / (e_max - e_min)


# ---------------------------------------------------------------------------------------------
# matched states
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class StateTolerance:
    """How close a simulated sample's initial state must be to a test's to be compared.

    ``sigma_r0_rel``: relative to the test's ``sigma_r0``; ``void_ratio0_abs``: absolute
    in ``e0``. With ``by="relative_density"`` the density is compared as ``D_r0`` with
    the tolerance ``relative_density0_abs`` (default: ``void_ratio0_abs/(e_max - e_min)``
    of the data, set by the caller).
    """

    sigma_r0_rel: float = 0.03
    void_ratio0_abs: float = 0.01
    by: str = "void_ratio"  # or "relative_density"
    relative_density0_abs: float = 0.0265

    def describe(self) -> str:
        dens = (f"D_r0 +-{100 * self.relative_density0_abs:.3g} %" if
                self.by == "relative_density" else f"e0 +-{self.void_ratio0_abs:g}")
        return f"sigma_r0 +-{100 * self.sigma_r0_rel:g} %, {dens}"


def _fmt_state(sigma_r0: float, e0: float, dr0: float | None = None) -> str:
    s = f"sigma_r0 {sigma_r0 / 1e3:.4g} kPa, e0 {e0:.4g}"
    if dr0 is not None and math.isfinite(dr0):
        s += f", D_r0 {100 * dr0:.3g} %"
    return s


def describe_test_state(test: LabTest, relative_density0: float | None = None) -> str:
    return _fmt_state(test.sigma_r0, test.void_ratio0, relative_density0)


def describe_sample_state(sim: SimulatedCurve, with_dr: bool = False) -> str:
    return _fmt_state(sim.sigma_r0, sim.void_ratio0,
                      sim.relative_density0 if with_dr else None)


def state_mismatch(test: LabTest, sim: SimulatedCurve, tol: StateTolerance,
                   test_dr0: float | None = None) -> float:
    """The larger of the two state differences in units of their tolerance: ``<= 1`` means
    the states agree. NaN if the simulated state is not known."""
    ds = abs(sim.sigma_r0 - test.sigma_r0) / (tol.sigma_r0_rel * abs(test.sigma_r0))
    if tol.by == "relative_density":
        if test_dr0 is None:
            return math.nan
        dd = abs(sim.relative_density0 - test_dr0) / tol.relative_density0_abs
    else:
        dd = abs(sim.void_ratio0 - test.void_ratio0) / tol.void_ratio0_abs
    m = max(ds, dd)
    return float(m) if math.isfinite(m) else math.nan


@dataclass
class Pair:
    """A simulated sample compared with a test."""

    sample: str
    test_id: str
    how: str  # "explicit" (--match) or "state"
    mismatch: float  # state_mismatch: <= 1 within the tolerances
    states_differ: bool = False
    sample_state: str = ""
    test_state: str = ""


def match_samples(curves: dict[str, SimulatedCurve], tests: list[LabTest],
                  explicit: dict[str, str] | None = None, tol: StateTolerance | None = None,
                  force: bool = False, source: str = "command line",
                  test_dr0: dict[str, float] | None = None):
    """``(pairs, unmatched)``: the compared pairs and ``{sample: why not}`` (module
    docstring). Raises InputError for an explicit pair whose states differ (unless
    ``force``) and when nothing can be compared."""
    tol = tol or StateTolerance()
    explicit = explicit or {}
    test_dr0 = test_dr0 or {}
    by_id = {t.test_id: t for t in tests}
    with_dr = tol.by == "relative_density"

    def tstate(t):
        return describe_test_state(t, test_dr0.get(t.test_id) if with_dr else None)

    pairs: list[Pair] = []
    for s, tid in explicit.items():
        if s not in curves:
            raise InputError(f"no sample '{s}' in the result (samples: {', '.join(curves)})",
                             source, f"--match {s}={tid}")
        if tid not in by_id:
            raise InputError(f"no test '{tid}' in the data (tests: {', '.join(by_id)})",
                             source, f"--match {s}={tid}")
        t, sim = by_id[tid], curves[s]
        m = state_mismatch(t, sim, tol, test_dr0.get(tid))
        differ = not m <= 1.0
        if differ and not force:
            raise InputError(
                f"the initial states differ: sample '{s}' {describe_sample_state(sim, with_dr)};"
                f" test {tid} {tstate(t)} (tolerances {tol.describe()}; widen them with "
                "--sigma-r0-tol/--e0-tol, or --force to compare anyway)", source,
                f"--match {s}={tid}")
        pairs.append(Pair(s, tid, "explicit", m, differ, describe_sample_state(sim, with_dr),
                          tstate(t)))
    unmatched: dict[str, str] = {}
    for s, sim in curves.items():
        if s in explicit:
            continue
        scored = [(state_mismatch(t, sim, tol, test_dr0.get(t.test_id)), t.test_id != s, i, t)
                  for i, t in enumerate(tests)]
        scored = [x for x in scored if math.isfinite(x[0])]
        if not scored:
            unmatched[s] = "its initial state is not known"
            continue
        m, _, _, t = min(scored, key=lambda x: (x[0], x[1], x[2]))
        if m <= 1.0:
            pairs.append(Pair(s, t.test_id, "state", m, False,
                              describe_sample_state(sim, with_dr), tstate(t)))
        else:
            unmatched[s] = (f"{describe_sample_state(sim, with_dr)}; nearest test {t.test_id} "
                            f"({tstate(t)}) is {m:.3g} times the tolerance away")
    if not pairs:
        detail = "; ".join(f"sample '{s}': {why}" for s, why in list(unmatched.items())[:3])
        more = f" (and {len(unmatched) - 3} more)" if len(unmatched) > 3 else ""
        raise InputError(  # the fix first: the states' details may not fit in the line
            f"no sample's initial state agrees with a test's within {tol.describe()} (make a "
            "matching protocol with --make-protocol, widen --sigma-r0-tol/--e0-tol, or pair "
            f"with --match SAMPLE=TEST --force): {detail}{more}", source)
    return pairs, unmatched


# ---------------------------------------------------------------------------------------------
# the misfit rule
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Objective:
    """The misfit rule of ``compare`` and ``fit`` (module docstring).

    ``q_scale`` [Pa] and ``eps_v_scale`` [-] are the residual units; ``penalty`` is the
    extra misfit, in those units, of each grid point the simulation did not reach.
    """

    grid_points: int = DEFAULT_GRID_POINTS
    q_scale: float = 100e3
    eps_v_scale: float = 1e-2
    eps_v_weight: float = 1.0
    penalty: float = 1.0

    def describe(self) -> str:
        return (f"{self.grid_points} log axial strains over each test's measured range; "
                f"beyond a stop the last state is held and each missing point costs "
                f"{self.penalty:g} x ({self.q_scale / 1e3:g} kPa, "
                f"{100 * self.eps_v_scale:g} %) on top")


@dataclass
class Residuals:
    """The residuals of one test under an :class:`Objective` (``r_v`` without the weight)."""

    grid: np.ndarray
    r_q: np.ndarray
    r_v: np.ndarray  # 0 where the measurement has no eps_v
    has_v: np.ndarray
    missing_fraction: float
    reached: float  # largest eps_a of the simulation (NaN: no output)
    objective: Objective

    @property
    def n_v(self) -> int:
        return int(self.has_v.sum())

    @property
    def miss_q(self) -> float:
        """The penalty residual of the missing range in ``q`` (one number)."""
        return self.objective.penalty * math.sqrt(self.r_q.size * self.missing_fraction)

    @property
    def miss_v(self) -> float:
        return self.objective.penalty * math.sqrt(self.n_v * self.missing_fraction)

    def vector(self) -> np.ndarray:
        """The least-squares residual vector (fixed length: grid, grid, two penalties)."""
        w = self.objective.eps_v_weight
        return np.concatenate([self.r_q, w * self.r_v, [self.miss_q, w * self.miss_v]])

    @property
    def cost(self) -> float:
        v = self.vector()
        return 0.5 * float(v @ v)

    @property
    def rmse_q(self) -> float:
        """[Pa], over the whole measured range, by the rule."""
        n = self.r_q.size
        return self.objective.q_scale * math.sqrt((float(self.r_q @ self.r_q)
                                                   + self.miss_q ** 2) / n)

    @property
    def rmse_eps_v(self) -> float:
        if not self.n_v:
            return math.nan
        return self.objective.eps_v_scale * math.sqrt((float(self.r_v @ self.r_v)
                                                       + self.miss_v ** 2) / self.n_v)

    def _reached_mask(self):
        return self.grid <= self.reached * (1 + 1e-12) if math.isfinite(self.reached) else \
            np.zeros(self.grid.size, bool)

    @property
    def rmse_q_reached(self) -> float:
        m = self._reached_mask()
        return (self.objective.q_scale * math.sqrt(float(np.mean(self.r_q[m] ** 2)))
                if m.any() else math.nan)

    @property
    def rmse_eps_v_reached(self) -> float:
        m = self._reached_mask() & self.has_v
        return (self.objective.eps_v_scale * math.sqrt(float(np.mean(self.r_v[m] ** 2)))
                if m.any() else math.nan)


def interpolate(grid, eps_a, y) -> np.ndarray:
    """Linear interpolation of ``y(eps_a)`` onto ``grid``; measured gaps (NaN) are skipped;
    outside the curve's range the end value is held."""
    y = np.asarray(y, float)
    ok = np.isfinite(y)
    if not ok.any():
        return np.full(len(grid), np.nan)
    return np.interp(grid, np.asarray(eps_a)[ok], y[ok])


def full_range_residuals(test: LabTest, sim: SimulatedCurve | None,
                         objective: Objective) -> Residuals:
    """Residuals of ``sim`` against ``test`` over the test's measured range (module
    docstring). ``sim=None`` (no output, or a scene that was refused) is a curve that never
    started: zero ``q`` and ``eps_v`` held over the whole range, everything missing."""
    lo, hi = float(test.eps_a[0]), float(test.eps_a[-1])
    grid = np.linspace(lo, hi, objective.grid_points)
    q_meas = interpolate(grid, test.eps_a, test.q)
    measured_v = np.isfinite(test.eps_v)
    v_meas = np.full(grid.size, np.nan)
    if measured_v.any():  # eps_v is compared where it was measured (gaps inside interpolated)
        ea_v = test.eps_a[measured_v]
        inside = (grid >= ea_v[0] - 1e-12) & (grid <= ea_v[-1] + 1e-12)
        v_meas[inside] = interpolate(grid[inside], test.eps_a, test.eps_v)
    if sim is None or not len(sim.eps_a):
        q_sim, v_sim, reached = np.zeros(grid.size), np.zeros(grid.size), math.nan
        missing = 1.0
    else:
        q_sim = interpolate(grid, sim.eps_a, sim.q)
        v_sim = interpolate(grid, sim.eps_a, sim.eps_v)
        reached = float(sim.eps_a[-1])
        missing = float(np.clip((hi - reached) / (hi - lo), 0.0, 1.0)) if hi > lo else 0.0
        if missing < 1e-9:  # the end of a completed stage, to the integrator's rounding
            missing = 0.0
    r_q = (q_sim - q_meas) / objective.q_scale
    r_v = (v_sim - v_meas) / objective.eps_v_scale
    ok_v = np.isfinite(r_v)
    return Residuals(grid, r_q, np.where(ok_v, r_v, 0.0), ok_v, missing, reached, objective)


# ---------------------------------------------------------------------------------------------
# the model's limits
# ---------------------------------------------------------------------------------------------

@dataclass
class ModelLimits:
    """What of a test lies outside the model's structure (module docstring)."""

    peak_ratio_measured: float
    eps_a_at_peak_ratio_measured: float
    yield_cap_ratio: float  # sqrt(3A/B); NaN if the set's B/A is not known
    peak_above_cap: bool
    yield_before_peak: bool
    notes: list[str] = field(default_factory=list)


def _deg(M: float) -> float:
    from gsh_lab.material.critical import friction_angle_from_ratio

    return friction_angle_from_ratio(M) if M > 0 else math.nan


def model_limits(test: LabTest, sim: SimulatedCurve | None,
                 B_over_A: float | None) -> ModelLimits:
    """The model-bound parts of a misfit: the measured peak ``q/p`` against the yield cap
    ``sqrt(3A/B)`` [2b-3], and a simulation that reaches the yield surface before the
    measured peak."""
    from gsh_lab.material.critical import yield_cap_stress_ratio

    ratio = test.stress_ratio
    i = int(np.nanargmax(ratio))
    M_pk, e_pk = float(ratio[i]), float(test.eps_a[i])
    cap = yield_cap_stress_ratio(B_over_A) if B_over_A else math.nan
    notes = []
    above = bool(math.isfinite(cap) and M_pk > cap)
    if above:
        notes.append(f"measured peak q/p {M_pk:.3f} ({_deg(M_pk):.1f} deg) is above the yield "
                     f"cap sqrt(3A/B) = {cap:.3f} ({_deg(cap):.1f} deg, B/A = {B_over_A:.4g}) "
                     "[2b-3]: out of reach of every parameter but B/A")
    before = False
    if sim is not None and len(sim.eps_a) and sim.event == "yield_surface":
        stop = float(sim.eps_a[-1])
        before = stop < e_pk
        if before:
            notes.append(f"the sample reaches the yield surface [2b-3] at eps_a "
                         f"{100 * stop:.2f} %, before the measured peak q/p at "
                         f"{100 * e_pk:.2f} %: the rest of the curve is beyond the model "
                         "(an instability, most likely shear bands)")
        else:
            notes.append(f"the sample reaches the yield surface [2b-3] at eps_a "
                         f"{100 * stop:.2f} %, after the measured peak q/p")
    return ModelLimits(M_pk, e_pk, cap, above, before, notes)


# ---------------------------------------------------------------------------------------------
# per-test metrics
# ---------------------------------------------------------------------------------------------

@dataclass
class CurveMetrics:
    """Misfit of one simulated curve against one test (SI; strains as fractions)."""

    test_id: str
    sample: str
    grid_start: float
    grid_end: float
    grid_points: int
    coverage: float
    stop_eps_a: float  # where the simulation ended, if before the measured range did (NaN)
    stop_reason: str
    rmse_q: float  # whole measured range, by the rule (module docstring)
    rmse_eps_v: float
    rmse_q_reached: float  # over the reached part only
    rmse_eps_v_reached: float
    cost: float  # the objective's 1/2 sum r^2 of this test
    peak_q_measured: float
    eps_a_at_peak_measured: float
    peak_q_simulated: float
    eps_a_at_peak_simulated: float
    final_eps_v_measured: float  # at the end of the measured range
    final_eps_v_simulated: float  # at the end of the simulation
    simulation_status: str
    simulation_message: str = ""
    states_differ: bool = False
    sample_state: str = ""
    test_state: str = ""
    peak_ratio_measured: float = math.nan
    yield_cap_ratio: float = math.nan
    peak_above_cap: bool = False
    yield_before_peak: bool = False
    limits: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def _stop_reason(sim: SimulatedCurve | None, res: Residuals) -> str:
    if res.missing_fraction == 0.0:
        return ""
    if sim is None or not len(sim.eps_a):
        return "no simulation (the scene was refused or gave no output)"
    if sim.status == "completed":
        return (f"the protocol's stage ended at eps_a {100 * res.reached:.3g} %, before the "
                "measurement did")
    if sim.status == "stopped" and sim.message:
        return sim.message
    return f"{sim.status}: {sim.message}" if sim.message else sim.status


def compare_curves(test: LabTest, sim: SimulatedCurve | None,
                   objective: Objective | None = None, B_over_A: float | None = None,
                   pair: Pair | None = None) -> CurveMetrics:
    """Metrics of ``sim`` against ``test`` under ``objective`` (module docstring);
    ``B_over_A`` of the simulated set gives the model-limit notes, ``pair`` the states."""
    objective = objective or Objective()
    res = full_range_residuals(test, sim, objective)
    lim = model_limits(test, sim, B_over_A)
    im = int(np.nanargmax(test.q))
    if sim is not None and len(sim.eps_a):
        is_ = int(np.nanargmax(sim.q))
        pk_sim, at_sim = float(sim.q[is_]), float(sim.eps_a[is_])
        fin_sim = float(sim.eps_v[-1])
        status, message, name = sim.status, sim.message, sim.sample
    else:
        pk_sim = at_sim = fin_sim = math.nan
        status, message, name = "no output", "", pair.sample if pair else ""
    fin_meas = interpolate([test.eps_a[-1]], test.eps_a, test.eps_v)[0]
    return CurveMetrics(
        test.test_id, name, float(res.grid[0]), float(res.grid[-1]), int(res.grid.size),
        1.0 - res.missing_fraction,
        res.reached if res.missing_fraction > 0 else math.nan, _stop_reason(sim, res),
        res.rmse_q, res.rmse_eps_v, res.rmse_q_reached, res.rmse_eps_v_reached, res.cost,
        float(test.q[im]), float(test.eps_a[im]), pk_sim, at_sim, float(fin_meas), fin_sim,
        status, message,
        states_differ=bool(pair.states_differ) if pair else False,
        sample_state=pair.sample_state if pair else "",
        test_state=pair.test_state if pair else "",
        peak_ratio_measured=lim.peak_ratio_measured, yield_cap_ratio=lim.yield_cap_ratio,
        peak_above_cap=lim.peak_above_cap, yield_before_peak=lim.yield_before_peak,
        limits=list(lim.notes))


def overall(metrics: list[CurveMetrics]) -> dict:
    """Pooled RMSEs (root mean square over every grid point of every test, by the rule),
    the worst per test, coverage and the model-bound counts."""
    def pooled(attr):
        pairs = [(getattr(m, attr), m.grid_points) for m in metrics
                 if np.isfinite(getattr(m, attr)) and m.grid_points]
        if not pairs:
            return float("nan")
        return float(np.sqrt(sum(r * r * n for r, n in pairs) / sum(n for _, n in pairs)))

    finite = [m for m in metrics if np.isfinite(m.rmse_q)]
    return {
        "tests": len(metrics),
        "rmse_q": pooled("rmse_q"),
        "rmse_eps_v": pooled("rmse_eps_v"),
        "rmse_q_reached": pooled("rmse_q_reached"),
        "rmse_eps_v_reached": pooled("rmse_eps_v_reached"),
        "max_rmse_q": max((m.rmse_q for m in finite), default=float("nan")),
        "max_rmse_eps_v": max((m.rmse_eps_v for m in finite if np.isfinite(m.rmse_eps_v)),
                              default=float("nan")),
        "mean_coverage": float(np.mean([m.coverage for m in metrics])) if metrics else
        float("nan"),
        "min_coverage": min((m.coverage for m in metrics), default=float("nan")),
        "stopped_early": sum(1 for m in metrics if m.coverage < 1.0),
        "peak_above_cap": sum(1 for m in metrics if m.peak_above_cap),
        "yield_before_peak": sum(1 for m in metrics if m.yield_before_peak),
        "cost": float(sum(m.cost for m in metrics)),
        "states_differ": sum(1 for m in metrics if m.states_differ),
    }


def _num(x, scale, fmt):
    return format(x * scale, fmt) if np.isfinite(x) else "-".rjust(int(fmt.split(".")[0]))


def format_table(metrics: list[CurveMetrics], summary: dict,
                 objective: Objective | None = None) -> str:
    """A plain-text table of the metrics (kPa, %), then the stops, model limits and state
    differences, one line each."""
    head = (f"{'test':>8s} {'sample':>10s} {'cover':>6s} {'stop@':>6s} {'RMSE q':>8s} "
            f"{'RMSE ev':>8s} {'q reach':>8s} {'ev reach':>8s} {'q_pk meas':>10s} "
            f"{'@eps_a':>7s} {'q_pk sim':>9s} {'@eps_a':>7s} {'q/p_pk':>7s}  status")
    lines = [head, f"{'':>8s} {'':>10s} {'':>6s} {'[%]':>6s} {'[kPa]':>8s} {'[%]':>8s} "
                   f"{'[kPa]':>8s} {'[%]':>8s} {'[kPa]':>10s} {'[%]':>7s} {'[kPa]':>9s} "
                   f"{'[%]':>7s} {'meas':>7s}"]
    notes = []
    for m in metrics:
        flag = "  STATES DIFFER" if m.states_differ else ""
        lines.append(
            f"{m.test_id:>8s} {m.sample:>10s} {m.coverage:6.2f} {_num(m.stop_eps_a, 100, '6.2f')} "
            f"{_num(m.rmse_q, 1e-3, '8.2f')} {_num(m.rmse_eps_v, 100, '8.3f')} "
            f"{_num(m.rmse_q_reached, 1e-3, '8.2f')} {_num(m.rmse_eps_v_reached, 100, '8.3f')} "
            f"{m.peak_q_measured / 1e3:10.1f} {100 * m.eps_a_at_peak_measured:7.2f} "
            f"{_num(m.peak_q_simulated, 1e-3, '9.1f')} "
            f"{_num(m.eps_a_at_peak_simulated, 100, '7.2f')} {m.peak_ratio_measured:7.3f}  "
            f"{m.simulation_status}{flag}")
        if m.states_differ:
            notes.append(f"  {m.test_id}: states differ: sample '{m.sample}' {m.sample_state}; "
                         f"test {m.test_id} {m.test_state}")
        if m.stop_reason:
            notes.append(f"  {m.test_id}: stopped at eps_a {100 * m.stop_eps_a:.2f} % "
                         f"(coverage {m.coverage:.2f}): {m.stop_reason}")
        for note in m.limits:
            notes.append(f"  {m.test_id}: model limit: {note}")
    lines.append(
        f"overall ({summary['tests']} tests, over each whole measured range): RMSE q = "
        f"{summary['rmse_q'] / 1e3:.2f} kPa, RMSE eps_v = {100 * summary['rmse_eps_v']:.3f} %, "
        f"coverage mean {summary['mean_coverage']:.2f} / min {summary['min_coverage']:.2f}, "
        f"{summary['stopped_early']} stopped early, {summary['peak_above_cap']} with a "
        f"measured peak above the yield cap, {summary['yield_before_peak']} at the yield "
        "surface before the measured peak")
    if objective is not None:
        lines.append(f"rule: {objective.describe()}; 'reach': over the reached part only")
    return "\n".join(lines + notes)


def plot_comparison(pairs, png_path, title: str | None = None, states_differ: bool = False,
                    params=None, alpha1_stress_term: bool = False):
    """Overlay measured (points) and simulated (lines) curves: q-eps_a, eps_v-eps_a,
    q/p-eps_a and the stress path q-p. ``pairs`` is ``[(LabTest, SimulatedCurve)]``;
    ``states_differ`` puts "states differ" at the head of the title; ``params`` (the
    simulation's parameter set): its critical-state line [3b-3a, 3b-4a] in the q-p panel.

    Drawn in the style of every plot of the package (:func:`gsh_lab.result.plot.paper_style`:
    the same axis labels and units, no offset text); a simulation that stopped early is
    marked with a cross at its last point, and a footnote says where."""
    from gsh_lab.result import plot as rplot

    plt = rplot._pyplot()
    with rplot.paper_style():
        fig = comparison_figure(pairs, title, states_differ, params, alpha1_stress_term)
        fig.savefig(png_path, dpi=110)
        plt.close(fig)
    return png_path


def comparison_figure(pairs, title: str | None = None, states_differ: bool = False,
                      params=None, alpha1_stress_term: bool = False):
    """The figure of :func:`plot_comparison` (not saved)."""
    from gsh_lab.result import plot as rplot

    plt = rplot._pyplot()
    notes = []
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5), layout="constrained")
    (ax_q, ax_v), (ax_r, ax_p) = axes
    for test, sim in pairs:
        label = (test.test_id if test.test_id == sim.sample
                 else f"{sim.sample} vs {test.test_id}")
        line, = ax_q.plot(100 * sim.eps_a, sim.q / 1e3, label=f"{label} model")
        c = line.get_color()
        kw = {"color": c, "s": 7, "alpha": 0.6, "linewidths": 0}
        ax_q.scatter(100 * test.eps_a, test.q / 1e3, label=f"{test.test_id} measured", **kw)
        ax_v.plot(100 * sim.eps_a, 100 * sim.eps_v, color=c)
        ax_v.scatter(100 * test.eps_a, 100 * test.eps_v, **kw)
        ax_r.plot(100 * sim.eps_a, sim.stress_ratio, color=c)
        ax_r.scatter(100 * test.eps_a, test.stress_ratio, **kw)
        ax_p.plot(sim.p / 1e3, sim.q / 1e3, color=c)
        ax_p.scatter(test.p / 1e3, test.q / 1e3, **kw)
        if sim.status not in ("completed", "") and len(sim.eps_a):
            for ax, yv in ((ax_q, sim.q[-1] / 1e3), (ax_v, 100 * sim.eps_v[-1]),
                           (ax_r, sim.stress_ratio[-1])):
                ax.plot(100 * sim.eps_a[-1], yv, "x", color=c, ms=9, mew=2)
            ax_p.plot(sim.p[-1] / 1e3, sim.q[-1] / 1e3, "x", color=c, ms=9, mew=2)
            notes.append(f"x {label}: the simulation {sim.status} at eps_a = "
                         f"{100 * sim.eps_a[-1]:.3g} %")
    for ax, (xn, yn) in ((ax_q, ("eps_a", "q")), (ax_v, ("eps_a", "eps_v")),
                         (ax_r, ("eps_a", "stress_ratio")), (ax_p, ("p", "q"))):
        ax.set(xlabel=rplot.axis_label(xn), ylabel=rplot.axis_label(yn))
        rplot._no_offset(ax, False, False)
    if params is not None:
        _critical_line_qp(ax_p, params, alpha1_stress_term)
    ax_q.legend(fontsize="x-small", ncol=2)
    text = title or "model (lines) against measurement (points)"
    if states_differ:
        text = "STATES DIFFER (initial states outside the tolerances) -- " + text
    fig.suptitle(text, color="firebrick" if states_differ else "black")
    rplot._footnote(fig, notes, ["strains: logarithmic, from the start of the compared "
                                 "stage; measured engineering strains converted"])
    return fig


def _critical_line_qp(ax, params, alpha1_stress_term: bool) -> None:
    """The critical-state line of ``params`` in the q-p panel, over the shown range of p
    (the axes not widened in p)."""
    from gsh_lab.result.plot import critical_state_line

    try:
        P, q, _ = critical_state_line(params, alpha1_stress_term)
    except (ArithmeticError, ValueError):
        return
    if not len(P):
        return
    ax.autoscale_view()
    xlim, ylim = ax.get_xlim(), ax.get_ylim()
    inside = (P / 1e3 >= xlim[0]) & (P / 1e3 <= xlim[1])
    if inside.any():
        ylim = (ylim[0], max(ylim[1], 1.04 * float(q[inside].max()) / 1e3))
    ax.plot(P / 1e3, q / 1e3, "-", color="0.2", lw=1.0, alpha=0.7, zorder=1,
            label=f"critical state, set {params.name} [3b-3a, 3b-4a]")
    ax.set_xlim(xlim)
    ax.set_ylim(ylim)
    ax.legend(fontsize="x-small")
