# Approach to the critical state at constant density, closed form [3b-6]
#
# Paper: Jiang & Liu, Sec. "Approach to the Critical State at Constant
#   Density", Eq. 3b-6.
# Scene: two samples of set I at the same density (rho/rho_cp = 0.90), one
#   consolidated to 200 kPa (Delta_0 below Delta_c, f2 < 0) and one to 2 MPa
#   (Delta_0 above Delta_c, f2 > 0), sheared at constant volume (isochoric
#   triaxial compression), so every coefficient stays constant.
# Expected signature: u_s = u_c (1 - exp(-lambda f eps_s)) and
#   Delta = Delta_c (1 + f1 exp(-lambda f eps_s) + f2 exp(-lambda1 f eps_s)),
#   eps_s = v_s t, along the whole path; both end at the same critical state
#   (the same P_c, sigma_c), one from below, one from above.
name: approach_constant_density
description: Isochoric shear of set I from two Delta_0, closed form [3b-6]
material: {parameter_set: I}
solver: {rtol: 1e-8}
samples:
  low:
    density: {density_ratio: 0.90}
    stress: {isotropic: 200 kPa}
  high:
    density: {density_ratio: 0.90}
    stress: {isotropic: 2 MPa}
stages:
  - name: isochoric
    control:
      axial: {strain_rate: 1e-4 /s}
      radial: {volume: hold}
    until:
      - {variable: eps_a, rises_to: 50 %}
    output: {points: 251}
