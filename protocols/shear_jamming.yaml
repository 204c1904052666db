# Shear jamming at constant density, from zero stress [2b-3, 3b-6]
#
# Paper: Jiang & Liu, Sec. "Shear Jamming" (with "Approach to the Critical
#   State at Constant Density", Eq. 3b-6, and the stability condition 2b-3).
# Scene: one sample of set I at rho/rho_cp = 0.92 prepared 'unjammed': no
#   elastic strain (Delta_0 = u_s = 0: no elastic pressure, no shear stress),
#   alpha saturated. It is sheared isochorically (every component strain-rate
#   driven: zz at 1e-4 /s, xx and yy at -5e-5 /s, so v_s = 1.2247e-4 /s) in two
#   stages: 'unjammed' to 10 % axial strain, 'to_critical' on to 300 %.
# Expected signature: u_s = u_c (1 - exp(-lambda f eps_s)) and
#   Delta = Delta_c (1 + f1 exp(-lambda f eps_s) + f2 exp(-lambda1 f eps_s))
#   with Delta_0 = 0 along the whole path (eps_s = v_s t). At first u_s grows
#   linearly and Delta only quadratically, so the sample lies outside the yield
#   surface, u_s/Delta > sqrt(2B/A) (unstable: the stability events are
#   suspended); it jams where u_s = sqrt(2B/A) Delta, at eps_s = 0.0316 (axial
#   strain 2.58 %, stage statistic 'eps_s_at_jamming'), and is then sheared
#   into the critical state of rho/rho_cp = 0.92 [3b-3a, 3b-4a]
#   (p = P_c = 733 kPa), the stability events armed again.
name: shear_jamming
description: Shear jamming of an unjammed sample (Delta_0 = u_s = 0) at constant density
material: {parameter_set: I}
model: {level: hypoplastic}
solver: {rtol: 1e-8}
samples:
  sample:
    density: {density_ratio: 0.92}
    preparation: unjammed
stages:
  - name: unjammed
    control:
      xx: {strain_rate: -5e-5 /s}
      yy: {strain_rate: -5e-5 /s}
      zz: {strain_rate: 1e-4 /s}
    until:
      - {variable: eps_a, rises_to: 10 %}
    output: {points: 201}
  - name: to_critical
    control:
      xx: {strain_rate: -5e-5 /s}
      yy: {strain_rate: -5e-5 /s}
      zz: {strain_rate: 1e-4 /s}
    until:
      - {variable: eps_a, rises_to: 300 %}
    output: {points: 301}
