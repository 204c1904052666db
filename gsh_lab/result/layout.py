"""The HDF5 result layout, as text (light module: ``gsh-lab --help`` prints it)."""

FORMAT = "gsh-lab result"
FORMAT_VERSION = 1

LAYOUT = """\
HDF5 layout (format 'gsh-lab result', version 1). All stresses and strains are
compression-positive; strains are logarithmic (true) strains measured from the
sample's initial state; SI units (Pa, s).

/                         attrs: format, format_version, gsh_lab_version, created,
                                 protocol_name, protocol_file, protocol_text,
                                 command, status ('ok' or 'breakdown'), warnings,
                                 wall_time [s]
/parameters               attrs: one per parameter (SI value), units, provenance,
                                 set_name, set_source, set_meta, set_text (JSON or
                                 text), rho_lp_over_rho_cp
/model                    attrs: level (the richest level any stage runs on),
                                 levels (JSON: each stage's planned level, in stage
                                 order; the one it ran is the stage's attribute level),
                                 levels_at_start (JSON: which are decided at the
                                 stage start),
                                 level_reason (why, and which stage runs on which
                                 level), element ('principal': fixed principal axes,
                                 or 'tensor': full symmetric tensors, simple shear),
                                 description and options (JSON) of that level
/solver                   attrs: method, method_reason, rtol, atol (accuracy asked
                                 of the outputs), tolerance_safety, integrator_rtol,
                                 integrator_atol, max_steps, constraint_stabilization,
                                 jacobian, fast_path, stiffness_check (explicit
                                 methods), pace_check (docs/protocol.md)
/comparison               (only with --compare-levels) attrs: lean_level, rich_level,
                                 wall_ratio, nfev_ratio, note, differences (JSON:
                                 sample, stage, variable, max_abs, max_rel), stages
                                 (JSON: stage, lean and rich level of each stage)
/runs/<sample>            attrs: status, preparation, density_spec, density_ratio0,
                                 void_ratio0, stress0 [Pa], T_g0 (NaN on levels
                                 without a T_g state)
/runs/<sample>/stages/<NN>_<stage>
    datasets (N output points):
      (N,3,3)  strain, elastic_strain, strain_rate [1/s], stress [Pa] (diagonal
               with element 'principal'; off-diagonal terms with 'tensor')
      (N)      time [s]; p, q, sigma_a, sigma_r, sigma_s, sigma_xx..sigma_zz [Pa];
               eps_a, eps_r, eps_v, eps_q, eps_a_engineering, eps_xx..eps_zz;
               void_ratio, density_ratio (rho/rho_cp), T_g, alpha, Delta, u_s,
               stress_ratio (q/p), q_over_sigma_r, convexity_margin, eps_device
               (the loading device's strain; the sample's eps_a without a spring);
               level 'dense_flow' adds P_T, viscous_shear_stress, viscous_pressure [Pa];
               element 'tensor' adds eps_xy, gamma_xy (= 2 eps_xy), sigma_xy [Pa],
               tau_over_sigma_n (sigma_xy/sigma_yy), principal_stress_angle [deg];
               a stage with outputs [waves] (--waves) adds c_p_a, c_p_r, c_s_ar,
               c_s_rr, c_s_yx and their *_softened [m/s], omega_0 [1/s], decay_length_p_a,
               _p_r, _s_ar, _s_rr, _s_yx [m], mass_density [kg/m^3] (docs/waves.md)
    attrs: status ('completed', 'stopped', 'failed', 'incomplete', 'skipped'),
           message, event, controls (JSON: kind and value per component x, y, z,
           or per measure -- axial, radial, p, q, sigma_s, volume -- for a stage
           given by measures), duration, until (JSON),
           nfev, njev, nlu, n_steps, wall_time [s], constraint_residual
           (largest relative deviation of a held stress), t_start, t_end,
           stress_controlled (JSON), rate_solves_closed and newton_fallbacks
           (held-stress rate solves in closed form, and by Newton's method as the
           fallback), rate_solves_axisymmetric (of the closed ones, those of the
           axisymmetric right-hand side; the solves of a grid attempt given up count
           too, so these can exceed nfev), newton_iterations, newton_failures, T_a,
           shear (JSON: the simple-shear control, or null), outputs (JSON: the
           stage's output groups, e.g. ["waves"]), method_used (the method
           that ran the stage, and why if it was a fallback), jacobian (its kind),
           jacobian_exact and jacobian_fallbacks (Jacobians by the implicit function
           theorem, and by complex step; not on the fast path), grid_nfev (only
           after a grid method's fallback), stiffness_lambda [1/s] and stiffness_note
           (only on a stage an explicit method found stiff: the |lambda| it measured,
           and where it went on), jammed_at [s] and
           eps_s_at_jamming (only on stages that start unjammed; NaN if the
           sample did not jam in the stage), level and level_reason (the stage's
           model level and why; a level decided at the stage start says so),
           level_transfer (how the state crossed to it from
           the stage before: '' without a change), alpha_change,
           elastic_strain_change and stress_jump (relative; the stress is kept)
"""
