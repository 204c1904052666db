# GSH material parameter set II
# Source: Y. Jiang and M. Liu, "Applying GSH to a Wide Range of Experiments in
#   Granular Media", section "Approach to the Critical State at Constant
#   Pressure" (the list of sets I, II, III below Fig. 3).
# Units: every dimensional value carries its unit; values are converted to SI
#   on loading. "origin: paper" = printed in the paper; "origin: project
#   choice" = the paper leaves it open, the reason says why this value.
name: II
title: Set II (compared to the DEM simulation of Thornton and Antony)
citation: >-
  Y. Jiang and M. Liu, Applying GSH to a Wide Range of Experiments in Granular
  Media, Sec. 3.1.3 (Approach to the Critical State at Constant Pressure), set II.
compared_to: >-
  Discrete-element simulation of drained triaxial compression of a polydisperse
  sphere assembly by Thornton and Antony (the paper's Fig. 3a, right).
parameters:
  B0: {value: 0.22 GPa, origin: paper}
  B_over_A: {value: 8, origin: paper}
  rho_bar_over_rho_cp: {value: 0.650, origin: paper}
  B_exponent: {value: 0.15, origin: paper, note: "exponent of B(rho), Eq. 2b-4, common to all sets"}
  alpha_bar0: {value: 0.85, origin: paper}
  alpha1_bar0: {value: 30, origin: paper}
  lambda0_sqrt_eta10_over_gamma10: {value: 250, origin: paper}
  lambda_over_lambda1: {value: 3.8, origin: paper}
  a_alpha: {value: 0.15, origin: paper, note: "the paper's a1 of Eq. DD"}
  a_alpha1: {value: 0.15, origin: paper, note: "the paper's a2"}
  a_lambda: {value: 0.53, origin: paper, note: "the paper's a3"}
  a_eta: {value: 0, origin: paper, note: "the paper's a4 (a4 = a5 in all sets)"}
  a_gamma: {value: 0, origin: paper, note: "the paper's a5"}
  rho_cp_over_rho_g:
    value: 0.64
    origin: project choice
    reason: >-
      Set II describes a DEM assembly of spheres; 0.64 is the random close
      packing fraction of spheres. The paper gives no grain density.
