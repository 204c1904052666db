"""Benchmark: the tensor element's exact Jacobian against its complex-step Jacobian.

Prints (1) the median cost of one Jacobian of the closed system, exact (implicit
function theorem on the sympy-generated partials, ``TensorElementSystem.jacobian``)
and complex step (``jacobian_complex_step``), at states along the shipped simple
shear (``sigma_yy`` held) on both levels, and their ratio; (2) the shipped
``protocols/simple_shear.yaml`` run with each Jacobian, per method and sample: the
median solve time (stage integration) and nfev/njev/steps, and the ratio of the solve
times; (3) the same for a stiff scene, relaxational simple shear at constant height.

    python benchmarks/bench_jacobian_tensor.py [--repeat 5] [--runs 3]
        [--methods LSODA BDF Radau]

Machines are shared and noisy: quote the ratios of one run, not absolute times.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

from gsh_lab.lab import run_sample
from gsh_lab.material.parameters import load_parameter_set
from gsh_lab.models.element import STRAIN_RATE, STRESS, Drive
from gsh_lab.models.hypoplastic import HypoplasticLevel
from gsh_lab.models.relaxational import RelaxationalLevel
from gsh_lab.models.tensor import TensorElementSystem, TensorKernel, embed_principal_state
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.scene.build import build_scene
from gsh_lab.solver.stage import integrate_stage


def shear_system(tk, y, T_a=0.0):
    s = tk.stress(tk.prepare(list(y)))
    drives = [Drive(STRAIN_RATE, 0.0)] * 6
    drives[5] = Drive(STRAIN_RATE, 5e-4)
    drives[1] = Drive(STRESS, 0.0, s[1])
    return TensorElementSystem(tk, drives, 0.0, 0.0, T_a)


def time_one(fn, repeat):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def jacobian_cost(repeat):
    rows = []
    params = load_parameter_set("I")
    for cls, t_end in ((HypoplasticLevel, 100.0), (RelaxationalLevel, 0.005)):
        lv = cls(params, {"alpha1_stress_term": False})
        tk = TensorKernel(lv.kernel(0.9))
        T0 = [2 * math.sqrt(2.0) * 5e-4] if lv.name == "relaxational" else []
        y0 = embed_principal_state(lv.initial_state(0.9, (3e5, 5e5, 3e5), "consolidated",
                                                    *T0))
        integ = integrate_stage(shear_system(tk, y0), y0, 0.0, t_end, "LSODA", 1e-8, 1e-11, [])
        _, states = integ.sample(4)
        exact, cs = [], []
        for y in states.T[1:]:
            system = shear_system(tk, y)
            system.rhs(0.0, y)
            system.jacobian(0.0, y)  # warm-up (builds the generated closures)
            exact.append(time_one(lambda s=system, y=y: s.jacobian(0.0, y), repeat))
            cs.append(time_one(lambda s=system, y=y: s.jacobian_complex_step(0.0, y), repeat))
            assert system.jacobian_fallbacks == 0
        rows.append((lv.name, statistics.median(exact), statistics.median(cs)))
    return rows


#: a stiff scene on the tensor element: relaxational simple shear at constant height
#: (T_g relaxes to T_c at the rate R_T), the sample of tests/test_simple_shear.py
RELAXATIONAL = """
name: relaxational_simple_shear
material: {parameter_set: I}
model: {level: relaxational}
samples:
  s: {density: {density_ratio: 0.9}, stress: {xx: 300 kPa, yy: 500 kPa, zz: 300 kPa},
      T_g0: 1.4e-3}
stages:
  - name: shear
    control: {simple_shear: {rate: 2e-3 /s, height: hold}}
    until: [{variable: gamma_xy, rises_to: 400 %}]
    output: {points: 5}
"""


def runs(protocol, methods, repeat):
    """Per method, sample and Jacobian: median solve time, nfev, njev, steps."""
    rows = []
    exact = TensorElementSystem.jacobian
    for method in methods:
        scene = build_scene(protocol, method=method)
        for mode in ("exact", "complex-step"):
            TensorElementSystem.jacobian = (
                exact if mode == "exact" else TensorElementSystem.jacobian_complex_step)
            try:
                for plan in scene.samples:
                    run_sample(scene, plan)  # warm-up
                    walls = []
                    for _ in range(repeat):
                        st = run_sample(scene, plan).stages[0]
                        assert st.status == "completed", st.message
                        walls.append(st.stats["wall_time"])
                    rows.append((method, plan.spec.name, mode, statistics.median(walls),
                                 st.stats["nfev"], st.stats["njev"], st.stats["n_steps"]))
            finally:
                TensorElementSystem.jacobian = exact
    return rows


def report(title, rows):
    print(title)
    by = {(m, s, mode): (w, f, j, n) for m, s, mode, w, f, j, n in rows}
    for (m, s, mode), (w, f, j, n) in by.items():
        print(f"  {m:6s} {s:6s} {mode:13s} solve {w:7.3f} s  nfev {f:6d}  njev {j:5d}  "
              f"steps {n:6d}")
    for m, s, mode, w, *_ in rows:
        if mode == "exact":
            wc = by[(m, s, "complex-step")][0]
            print(f"  {m:6s} {s:6s} solve time complex-step/exact {wc / w:6.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timings of one Jacobian")
    ap.add_argument("--runs", type=int, default=3, help="solves per method and sample")
    ap.add_argument("--methods", nargs="+", default=["LSODA", "BDF", "Radau"])
    args = ap.parse_args(argv)
    print("one Jacobian of the closed system (sigma_yy held), median over 3 states:")
    for name, t_exact, t_cs in jacobian_cost(args.repeat):
        print(f"  {name:13s} exact {1e3 * t_exact:8.3f} ms  complex-step {1e3 * t_cs:8.3f} ms"
              f"  ratio complex-step/exact {t_cs / t_exact:6.2f}")
    report("shipped simple_shear (hypoplastic, sigma_yy held), solve of the shear stage:",
           runs(load_protocol("simple_shear"), args.methods, args.runs))
    report("relaxational simple shear at constant height (stiff):",
           runs(parse_protocol_text(RELAXATIONAL, "relaxational_simple_shear.yaml"),
                args.methods, args.runs))


if __name__ == "__main__":
    main()
