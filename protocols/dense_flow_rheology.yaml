# Dense-flow rheology at constant density: quasi-static to inertial rates [3b-17]
#
# Paper: Jiang & Liu, "Applying GSH to a Wide Range of Experiments in Granular
#   Media", Sec. "Rapid Dense Flow" ("The Dense Flow Results of GSH"), Eq. 3b-17,
#   with the kinetic pressure of Eq. 2b-5 and the viscous stress of Eq. 2c-2a.
# Scene: one sample of set I at rho/rho_cp = 0.9134 (the density where the
#   illustrative b0_rho_cp and eta10_over_b0_rho_cp are fixed), consolidated to
#   500 kPa, then pure shear at constant density (xx shortening, yy extending
#   at the same rate, zz fixed) in four stages of rising rate, 10 /s to
#   2e4 /s (inertial numbers I = d v_s sqrt(rho_g/P) from 1e-4 to 0.2 for
#   d = 0.14 mm, rho_g = 2650 kg/m^3), each run on to its stationary state.
# Expected signature: at the end of every stage P = P_c + e_p v_s^2 and
#   sigma_s = sigma_c + e_s v_s^2, with the same P_c, sigma_c (the critical
#   state of the density) and e_p = g_p f^2, e_s = eta1 f (v_s = sqrt(2) times
#   the xx rate); the friction sigma_s/P rises from sigma_c/P_c towards
#   e_s/e_p as the kinetic pressure P_T grows (P_T/P from 1e-7 to about 0.26).
#   The model rule picks the dense-flow level (P_T reaches 1e-3 of p0).
name: dense_flow_rheology
description: Constant-density shear of set I from 10 /s to 2e4 /s, P = P_c + e_p v_s^2 [3b-17]
material: {parameter_set: I}
model: {level: auto}
solver: {rtol: 1e-6}
samples:
  dense:
    density: {density_ratio: 0.9134}
    stress: {isotropic: 500 kPa}
stages:
  - name: quasi_static
    control: {xx: {strain_rate: 10 /s}, yy: {strain_rate: -10 /s}, zz: {strain_rate: 0 /s}}
    until: [{variable: eps_xx, rises_to: 120 %}]
    output: {points: 41}
  - name: rate_1e3
    control: {xx: {strain_rate: 1e3 /s}, yy: {strain_rate: -1e3 /s}, zz: {strain_rate: 0 /s}}
    until: [{variable: eps_xx, rises_to: 240 %}]
    output: {points: 41}
  - name: rate_5e3
    control: {xx: {strain_rate: 5e3 /s}, yy: {strain_rate: -5e3 /s}, zz: {strain_rate: 0 /s}}
    until: [{variable: eps_xx, rises_to: 360 %}]
    output: {points: 41}
  - name: rate_2e4
    control: {xx: {strain_rate: 2e4 /s}, yy: {strain_rate: -2e4 /s}, zz: {strain_rate: 0 /s}}
    until: [{variable: eps_xx, rises_to: 480 %}]
    output: {points: 41}
