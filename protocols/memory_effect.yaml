# Compaction at held pressure under strong agitation T_a, and the memory effect
#
# Paper: Jiang & Liu, Sec. "Compaction", subsections "Reversible and
#   Irreversible Compaction" (Eq. gc5) and "History Dependence versus Hidden
#   Variables" (label hdvhv).
# Physics: at held pressure P = (1 - alpha) B(rho) Delta^1.5 + g_p(rho) T_g^2
#   [gc5, 2b-5]: Delta relaxes (rate lambda1 T_g) and the density rises to keep
#   P; because g_p grows with rho much faster than B, the seismic pressure P_T
#   takes over until Delta -> 0 and P = P_T. A change of T_a midway mainly
#   changes Delta (T_g settles within 1e-10 s, the density barely moves):
#   rho is the manifest and Delta the hidden variable.
# Scene: set I at 100 kPa held on all three components. T_a of 5000 to 13000
#   (units of f0 /s: the T_g of shearing at 5e3 to 1.3e4 /s) gives P_T = 9 to
#   61 kPa at rho/rho_cp = 0.93 -- with the illustrative b0_rho_cp the seismic
#   pressure matters only at the agitation of rapid dense flow, and the level
#   rule picks dense flow (g_p T_a^2 >= 1e-3 p0).
#   Two samples reach rho/rho_cp = 0.93 by different histories: 'strong'
#   (from 0.90) under the strong T_a = 13000 all the way; 'soft' (from 0.86)
#   under T_a = 13000 for 5 % of volumetric strain (the eps_v condition ends
#   its first stage at 0.904; 'strong' reaches 0.93 first, since
#   ln(0.93/0.90) < 5 % < ln(0.93/0.86)), then under the soft T_a = 5000 up to
#   0.93 ('strong' ends that stage at once: it stops at 0.93001 in the first).
#   Both then get the same T_a = 9000 until Delta has relaxed to 1e-4.
#   The viscous pressure and shear stress are off (zeta1_over_eta1 = 0,
#   eta10_over_b0_rho_cp = 0): [gc5] has none and there is no shear here. With
#   the shipped viscosities the compaction itself (up to ~3e3 /s at the start
#   of the first stage) would add a viscous pressure of up to ~4 % of P_T, but
#   during a T_g step (rates of 1e8-1e9 /s for ~1e-10 s) thousands of times
#   P_T, and the held-stress rate form (gsh_lab/models/dense_flow.py) cannot
#   follow it: the stage stops at its start (the held stress, including the
#   viscous stress at the start rates, misses its target) or at the step (the
#   control stiffness falls).
# Expected signature: at held P and settled T_g = T_a, [gc5] fixes Delta as a
#   function of rho: (rho, Delta) on one curve per T_a.
#   (a) the jump: at the common T_a the sample coming from the soft T_a (T_a
#   raised) dilates slightly and its Delta drops; the one coming from the
#   strong T_a (T_a lowered) compacts extra and its Delta rises. Held P plus
#   the elastic path dDelta = (1 - alpha) d ln rho during the ~1e-10 s T_g
#   step predict both jumps; to first order (density fixed) it is the paper's
#   "mainly a change in Delta". Then compaction resumes.
#   (b) memory: the two samples reach the same density with different Delta
#   (the hidden variable: different T_a before, so a different point of
#   [gc5]); under the same T_a their futures differ although rho was equal.
#   The Delta difference at the switch becomes, through the jump, a density
#   lead of ~0.2 %, which then persists as a pure delay: the 'soft' sample
#   passes through the (rho, Delta) the 'strong' one had after its jump and
#   follows it from there (after the step the state is one-dimensional).
#   (c) once Delta has relaxed (P_T ~ 0.99 P at the stage end, Delta = 1e-4),
#   the density is the one held P gives, g_p(rho) T_a^2 + (1 - alpha) B
#   Delta^1.5 = P, for both samples (they end on the same condition, so equal
#   end densities are by construction). Lowering T_a from there compacts the
#   sample to the new g_p T_a^2 = P (not run here); raising it would need
#   Delta < 0 (the element stops as Delta -> 0), so the paper's reversible
#   change in both directions is not shown.
name: memory_effect
description: Compaction under strong T_a at held pressure; memory through Delta (dense flow)
material:
  parameter_set: I
  overrides: {zeta1_over_eta1: 0, eta10_over_b0_rho_cp: 0 s}
solver: {rtol: 1e-6}
samples:
  soft:
    density: {density_ratio: 0.86}
    stress: {isotropic: 100 kPa}
    T_g0: 13000
  strong:
    density: {density_ratio: 0.90}
    stress: {isotropic: 100 kPa}
    T_g0: 13000
stages:
  - name: tap_strongly
    T_a: 13000
    control: {axial: {stress: hold}, radial: {stress: hold}}
    until:
      - {variable: density_ratio, rises_to: 0.93001}
      - {variable: eps_v, rises_to: 5 %}
    output: {points: 51}
  - name: tap_softly
    T_a: 5000
    control: {axial: {stress: hold}, radial: {stress: hold}}
    until:
      - {variable: density_ratio, rises_to: 0.93}
    output: {points: 101, log_from: 1e-12 s}
  - name: same_T_a
    T_a: 9000
    control: {axial: {stress: hold}, radial: {stress: hold}}
    until:
      - {variable: Delta, falls_to: 1e-4}
    output: {points: 201, log_from: 1e-12 s}
