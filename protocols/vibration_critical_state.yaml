# The critical state under vibration: suppression by T_a and rate dependence
#
# Paper: Jiang & Liu, Sec. "The Critical State with External Perturbations",
#   Eqs. 3b-7, 3b-8, Fig. 3b.
# Scene: set I at rho/rho_cp = 0.92, isochoric shear at 1e-4 /s (T_c = f0 v_s
#   = 1.2247e-4) into the critical state; then an ambient temperature T_a
#   (vibration, tapping) is switched on at T_a = T_c, raised to 2 T_c, the
#   shear rate is doubled at that T_a, and T_a is switched off again. Each
#   stage runs until q and T_g are stationary.
#   alpha saturated (T_alpha = 0) and h = 1 (gamma0 = 0), as Eq. 3b-8 assumes.
# Expected signature: T_g^2 = T_c^2 + T_a^2 and
#   u_c'^2/u_c^2 = Delta_c'/Delta_c = sigma_c'/sigma_c = 1/(1 + T_a^2/T_c^2):
#   the critical shear stress halves at T_a = T_c, falls to 1/5 at 2 T_c,
#   recovers part of it when the rate doubles (1/2 again), and returns to its
#   unperturbed value when T_a is off.
name: vibration_critical_state
description: Critical state of set I under ambient agitation T_a, Eq. 3b-8 (relaxational)
material:
  parameter_set: I
  overrides: {T_alpha: 0, gamma0_over_gamma1: 0}
solver: {rtol: 1e-8}
samples:
  s:
    density: {density_ratio: 0.92}
    stress: {isotropic: 500 kPa}
    T_g0: 1.2247e-4
stages:
  - name: shear
    control: {axial: {strain_rate: 1e-4 /s}, radial: {volume: hold}}
    until:
      - {stationary: [q, T_g], per: eps_a, below: 1e-6}
      - {variable: eps_a, rises_to: 400 %}
    output: {points: 101}
  - name: vibrate
    T_a: 1.2247e-4
    control: {axial: {strain_rate: 1e-4 /s}, radial: {volume: hold}}
    until:
      - {stationary: [q, T_g], per: eps_a, below: 1e-6}
      - {variable: eps_a, rises_to: 800 %}
    output: {points: 101}
  - name: vibrate_harder
    T_a: 2.4495e-4
    control: {axial: {strain_rate: 1e-4 /s}, radial: {volume: hold}}
    until:
      - {stationary: [q, T_g], per: eps_a, below: 1e-6}
      - {variable: eps_a, rises_to: 1200 %}
    output: {points: 101}
  - name: faster
    T_a: 2.4495e-4
    control: {axial: {strain_rate: 2e-4 /s}, radial: {volume: hold}}
    until:
      - {stationary: [q, T_g], per: eps_a, below: 1e-6}
      - {variable: eps_a, rises_to: 1600 %}
    output: {points: 101}
  - name: quiet
    control: {axial: {strain_rate: 1e-4 /s}, radial: {volume: hold}}
    until:
      - {stationary: [q, T_g], per: eps_a, below: 1e-6}
      - {variable: eps_a, rises_to: 2000 %}
    output: {points: 101}
