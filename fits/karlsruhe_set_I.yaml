# Calibration of set I to Karlsruhe fine sand (gsh-lab fit fits/karlsruhe_set_I.yaml -o OUT.yaml)
#
# Data: the shipped copy of the Sand Triaxial Test Database file for Karlsruhe
#   fine sand (Wichtmann & Triantafyllidis 2016; compilation H. Wang, NGI,
#   CC-BY-4.0; see data/README.md). Drained triaxial compression, isotropically
#   consolidated, 0 to 20 % axial strain.
# Tests: medium-dense and loose samples at 200 and 300 kPa. With set I the
#   dense samples (e_0 < 0.76) reach the yield surface within 1-3 % strain and
#   the 100 kPa tests have no elastically stable critical state (the note's
#   Sec. 9), so they are left out of this default fit.
# Fitted: the stiffness scale B0 and the transport ratio lambda/lambda1 (it sets
#   u_c/Delta_c at the critical state [3b-3a], i.e. the critical stress ratio,
#   and the dilatancy); everything else stays at set I.
# Residuals: q in units of 100 kPa and eps_v in units of 1 % on 41 points per
#   test over the measured strain range (docs/compare-and-fit.md).
name: I_karlsruhe_fit
data: karlsruhe_fine_sand_drained
tests: [TMD4, TMD9, TMD14, TMD3, TMD13]
parameter_set: I
parameters:
  B0: {lower: 0.2 GPa, upper: 50 GPa}
  lambda_over_lambda1: {lower: 0.5, upper: 20}
residuals: {grid_points: 41, q_scale: 100 kPa, eps_v_scale: 1 %, eps_v_weight: 1}
solver: {rtol: 1e-5, level: hypoplastic, method: LSODA}
least_squares: {max_nfev: 40, diff_step: 1e-3}
density_from: void_ratio
