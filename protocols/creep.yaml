# Stress-controlled creep: long-lived T_g, logarithmic strain, slower near sigma_c
#
# Paper: Jiang & Liu, Sec. "Diverging Strain and Long-Lived Temperature",
#   Eqs. 3b-7a to 3b-12.
# Scene: set I at rho/rho_cp = 0.92 and 500 kPa, drained loading at 1e-4 /s
#   to q = 150 kPa, then all stresses held for 100 s (creep); reloading to
#   q = 350 kPa, nearer the critical stress, and held
#   again. alpha is kept saturated (T_alpha = 0) as in the paper's
#   calculation; gamma0/gamma1 = 1e-6 (the illustrative value) cuts the
#   algebraic decay off at late times.
# Expected signature: during each hold T_g decays algebraically,
#   T_g = T0/(1 + r_T T0 t) [3b-10] (so T_g t levels off, near 1/r_T), while the
#   strain grows like ln(t); once gamma1 T_g ~ gamma0 the decay turns
#   exponential and the strain stops. r_T = R_T (1 - u_s^2/u_c^2) is smaller
#   the nearer the held stress is to sigma_c [3b-12]: T_g relaxes more slowly
#   in the second hold.
name: creep
description: Creep under held stress at two stress levels, Eqs. 3b-10, 3b-12 (relaxational)
material:
  parameter_set: I
  overrides: {T_alpha: 0}
solver: {rtol: 1e-8}
samples:
  s:
    density: {density_ratio: 0.92}
    stress: {isotropic: 500 kPa}
    T_g0: 1.2247e-4
stages:
  - name: load
    control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
    until: [{variable: q, rises_to: 150 kPa}]
  - name: hold
    control: {axial: {stress: hold}, radial: {stress: hold}}
    duration: 2 s
    output: {points: 201, log_from: 1e-6 s}
  - name: reload
    control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
    until: [{variable: q, rises_to: 350 kPa}]
  - name: hold_near_critical
    control: {axial: {stress: hold}, radial: {stress: hold}}
    duration: 2 s
    output: {points: 201, log_from: 1e-6 s}
