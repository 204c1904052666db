# GSH material parameter set III
# Source: Y. Jiang and M. Liu, "Applying GSH to a Wide Range of Experiments in
#   Granular Media", section "Approach to the Critical State at Constant
#   Pressure" (the list of sets I, II, III below Fig. 3).
# Units: every dimensional value carries its unit; values are converted to SI
#   on loading. "origin: paper" = printed in the paper; "origin: project
#   choice" = the paper leaves it open, the reason says why this value.
# Validity: alpha_bar = 16.25 r^1.6 < 1 needs rho/rho_cp > 0.825; the density
#   window starts at rho_lp/rho_cp = 0.850, so alpha < 1 holds inside it.
name: III
title: Set III (compared to the barodesy model)
citation: >-
  Y. Jiang and M. Liu, Applying GSH to a Wide Range of Experiments in Granular
  Media, Sec. 3.1.3 (Approach to the Critical State at Constant Pressure), set III.
compared_to: >-
  The barodesy constitutive model of Kolymbas (comparison published in the
  paper's reference GSH&Barodesy).
parameters:
  B0: {value: 0.05 GPa, origin: paper}
  B_over_A: {value: 5/3, origin: paper}
  rho_bar_over_rho_cp: {value: 0.667, origin: paper}
  B_exponent: {value: 0.15, origin: paper, note: "exponent of B(rho), Eq. 2b-4, common to all sets"}
  alpha_bar0: {value: 16.25, origin: paper}
  alpha1_bar0: {value: 719, origin: paper}
  lambda0_sqrt_eta10_over_gamma10: {value: 2375, origin: paper}
  lambda_over_lambda1: {value: 3, origin: paper}
  a_alpha: {value: 1.6, origin: paper, note: "the paper's a1 of Eq. DD"}
  a_alpha1: {value: 1.6, origin: paper, note: "the paper's a2"}
  a_lambda: {value: 1.6, origin: paper, note: "the paper's a3"}
  a_eta:
    value: -1
    origin: paper
    note: >-
      the paper's a4, printed as -1 in the list of sets; the caption of the
      paper's triaxial figure (same 1.6 exponents) writes eta1, gamma1 ~ r^-1,
      which in Eq. DD's convention is a4 = a5 = +1. Only a_gamma - a_eta (= 0
      either way) enters the hypoplastic level; the sign matters only where
      eta1 and gamma1 enter separately.
  a_gamma: {value: -1, origin: paper, note: "the paper's a5 (see a_eta)"}
  rho_cp_over_rho_g:
    value: 0.596303
    origin: project choice
    reason: >-
      The paper gives no grain density for set III. We use the anchor of set I
      (e_min = 0.677 of Karlsruhe fine sand, rho_cp/rho_g = 1/(1 + e_min)) so
      sets I and III share one void-ratio axis, as in the paper's Fig. 3.
