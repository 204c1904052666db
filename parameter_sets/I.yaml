# GSH material parameter set I
# Source: Y. Jiang and M. Liu, "Applying GSH to a Wide Range of Experiments in
#   Granular Media", section "Approach to the Critical State at Constant
#   Pressure" (the list of sets I, II, III below Fig. 3).
# Units: every dimensional value carries its unit; values are converted to SI
#   on loading. "origin: paper" = printed in the paper; "origin: project
#   choice" = the paper leaves it open, the reason says why this value.
name: I
title: Set I (compared to Wichtmann's drained monotonic triaxial test)
citation: >-
  Y. Jiang and M. Liu, Applying GSH to a Wide Range of Experiments in Granular
  Media, Sec. 3.1.3 (Approach to the Critical State at Constant Pressure), set I.
compared_to: >-
  Drained monotonic triaxial compression of Karlsruhe fine sand by Wichtmann
  (the paper's Fig. 3a, left).
parameters:
  B0: {value: 2 GPa, origin: paper}
  B_over_A: {value: 5/3, origin: paper}
  rho_bar_over_rho_cp: {value: 0.615, origin: paper}
  B_exponent: {value: 0.15, origin: paper, note: "exponent of B(rho), Eq. 2b-4, common to all sets"}
  alpha_bar0: {value: 1.04, origin: paper}
  alpha1_bar0: {value: 400, origin: paper}
  lambda0_sqrt_eta10_over_gamma10: {value: 272, origin: paper}
  lambda_over_lambda1: {value: 3.8, origin: paper}
  a_alpha: {value: 0.15, origin: paper, note: "the paper's a1 of Eq. DD"}
  a_alpha1: {value: 1, origin: paper, note: "the paper's a2"}
  a_lambda: {value: 0.6, origin: paper, note: "the paper's a3"}
  a_eta: {value: 0, origin: paper, note: "the paper's a4 (a4 = a5 in all sets)"}
  a_gamma: {value: 0, origin: paper, note: "the paper's a5"}
  rho_cp_over_rho_g:
    value: 0.596303
    origin: project choice
    reason: >-
      Anchored at e_min = 0.677 of Karlsruhe fine sand (the material of the
      Wichtmann test set I was compared to): rho_cp/rho_g = 1/(1 + e_min).
      Then rho_lp gives e = 1.028, close to the sand's e_max = 1.054, so the
      GSH density window matches the sand's index void ratios.
  void_ratio_min:
    value: 0.677
    origin: project choice
    reason: Karlsruhe fine sand index value (Wichtmann & Triantafyllidis 2016), for relative density.
  void_ratio_max:
    value: 1.054
    origin: project choice
    reason: Karlsruhe fine sand index value (Wichtmann & Triantafyllidis 2016), for relative density.
