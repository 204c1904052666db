# Simple shear at constant normal stress of a dense and a loose sample (parameter set I)
#
# Paper: Jiang & Liu, Sec. "Approach to the Critical State at Constant
#   Pressure" (critical state [3b-3a, 3b-4a]) and Sec. "Angle of Stability and
#   Angle of Repose"; the equations [2c-7, 2c-8] for the full tensors, without
#   the objective-derivative terms (dropped as under [2c-6a]).
# Scene: K0-like consolidation (sigma_yy = 500 kPa vertical, sigma_xx =
#   sigma_zz = 300 kPa), then simple shear in the xy plane at dgamma_xy/dt =
#   1e-3 /s with the normal stress sigma_yy held and eps_xx = eps_zz = 0, to
#   gamma_xy = 300 %. Runs on the full-tensor element (gsh_lab/models/tensor.py):
#   the principal axes rotate.
# Expected signature: the major principal stress axis rotates from the vertical
#   (principal_stress_angle 0) to 45 degrees; the dense sample peaks in
#   tau/sigma_n = sigma_xy/sigma_yy, then softens and dilates; the loose one
#   hardens monotonically and contracts; both approach the same critical state:
#   tau/sigma_n = tan(phi_re) = sigma_c/(sqrt(2) P_c) = 0.356 (19.6 degrees) and
#   the critical void ratio at P_c = sigma_n = 500 kPa, e = 0.869.
name: simple_shear
description: Simple shear at sigma_n = 500 kPa, dense and loose samples, set I (tensor element)
material:
  parameter_set: I
samples:
  dense:
    density: {void_ratio: 0.765}
    stress: {xx: 300 kPa, yy: 500 kPa, zz: 300 kPa}
  loose:
    density: {void_ratio: 0.95}
    stress: {xx: 300 kPa, yy: 500 kPa, zz: 300 kPa}
stages:
  - name: shear
    control:
      simple_shear: {rate: 1e-3 /s, normal_stress: hold}
    until:
      - {variable: gamma_xy, rises_to: 300 %}
    output: {points: 301}
