"""Output variables: the names a user can plot, stop a stage on, or find in HDF5.

All are **compression-positive** (soil-mechanics convention). Strains are
logarithmic (true) strains, the time integral of the rate of deformation in
fixed principal axes, measured from the sample's initial state. Components
are the principal axes ``xx, yy, zz``; the triaxial scalars take ``zz`` as
the axial and the mean of ``xx, yy`` as the radial direction. On the full-tensor
element (simple shear, :mod:`gsh_lab.models.tensor`) the components are those of the
tensors in the fixed lab axes, and ``eps_xy``, ``gamma_xy``, ``sigma_xy``,
``tau_over_sigma_n`` and ``principal_stress_angle`` are added.

:data:`WAVE_VARIABLES` are the wave outputs (speeds, damping; :mod:`gsh_lab.material.waves`),
written where a stage requests them (``outputs: [waves]``, ``gsh-lab run --waves``). They are
part of :data:`VARIABLES` (units in files, plots and exports) but, computed at output points
only, cannot end a stage.
"""

from __future__ import annotations

#: name -> (dimension for parsing protocol values, unit in output, description)
VARIABLES: dict[str, tuple[str, str, str]] = {
    "time": ("time", "s", "time since the start of the first stage"),
    "eps_xx": ("strain", "1", "principal log strain xx"),
    "eps_yy": ("strain", "1", "principal log strain yy"),
    "eps_zz": ("strain", "1", "principal log strain zz"),
    "eps_a": ("strain", "1", "axial log strain (= eps_zz)"),
    "eps_r": ("strain", "1", "radial log strain (mean of eps_xx, eps_yy)"),
    "eps_v": ("strain", "1", "volumetric log strain eps_xx + eps_yy + eps_zz = ln(rho/rho_0)"),
    "eps_q": ("strain", "1", "triaxial shear strain 2/3 (eps_a - eps_r)"),
    "eps_a_engineering": ("strain", "1", "axial engineering strain 1 - exp(-eps_a)"),
    "sigma_xx": ("pressure", "Pa", "principal stress xx"),
    "sigma_yy": ("pressure", "Pa", "principal stress yy"),
    "sigma_zz": ("pressure", "Pa", "principal stress zz"),
    "sigma_a": ("pressure", "Pa", "axial stress (= sigma_zz)"),
    "sigma_r": ("pressure", "Pa", "radial stress (mean of sigma_xx, sigma_yy)"),
    "p": ("pressure", "Pa", "mean stress (sigma_xx + sigma_yy + sigma_zz)/3"),
    "q": ("pressure", "Pa", "deviator stress sigma_a - sigma_r"),
    "sigma_s": ("pressure", "Pa", "shear stress sqrt(sigma*_ij sigma*_ij) (Frobenius)"),
    "stress_ratio": ("dimensionless", "1", "q/p"),
    "q_over_sigma_r": (
        "dimensionless", "1", "(sigma_a - sigma_r)/sigma_r, as in the paper's Fig. 3"
    ),
    "void_ratio": ("dimensionless", "1", "e = rho_g/rho - 1"),
    "eps_xy": ("strain", "1", "shear strain eps_xy, the time integral of -v_xy (tensor element)"),
    "gamma_xy": ("strain", "1", "engineering shear strain 2 eps_xy (simple shear: "
                 "displacement over height)"),
    "sigma_xy": ("pressure", "Pa", "shear stress sigma_xy (tensor element)"),
    "tau_over_sigma_n": ("dimensionless", "1", "simple-shear stress ratio sigma_xy/sigma_yy"),
    "principal_stress_angle": (
        "dimensionless", "deg", "angle of the major principal stress axis in the xy plane "
        "from the y (normal) axis towards x: 0.5 atan2(2 sigma_xy, sigma_yy - sigma_xx)"
    ),
    "eps_device": ("strain", "1", "axial strain of the loading device's end (device "
                   "displacement over the sample length, from the initial state): eps_a plus "
                   "the spring's compression gained in a spring stage; = eps_a without a spring"),
    "density_ratio": ("dimensionless", "1", "rho/rho_cp"),
    "Delta": ("dimensionless", "1", "elastic compression -u_ll"),
    "u_s": ("dimensionless", "1", "deviatoric elastic strain norm sqrt(u*_ij u*_ij)"),
    "T_g": ("dimensionless", "f0/s", "granular temperature, in units of f0 times 1/s"),
    "alpha": ("dimensionless", "1", "softening coefficient alpha"),
    "convexity_margin": ("dimensionless", "1", "1 - (u_s/Delta)/sqrt(2B/A); yield at 0"),
    "P_T": ("pressure", "Pa", "kinetic pressure g_p(rho) T_g^2 [2b-5] (dense-flow level)"),
    "viscous_shear_stress": (
        "pressure", "Pa", "viscous shear stress eta1 T_g v_s [2c-2a] (dense-flow level)"
    ),
    "viscous_pressure": (
        "pressure", "Pa", "viscous pressure -zeta1 T_g v_ll [2c-2] (dense-flow level)"
    ),
}

#: name -> (dimension, unit, description) of the wave outputs
WAVE_VARIABLES: dict[str, tuple[str, str, str]] = {
    "mass_density": ("density", "kg/m^3", "mass density rho = rho_g/(1 + e) of the wave "
                     "speeds (grain_density of the parameter set)"),
    "c_p_a": ("speed", "m/s", "quasi-elastic P-wave speed along the axial (zz) direction, "
              "sqrt(K_zzzz/rho) [ew1]"),
    "c_p_r": ("speed", "m/s", "quasi-elastic P-wave speed along the radial (xx) direction, "
              "sqrt(K_xxxx/rho) [ew1]"),
    "c_s_ar": ("speed", "m/s", "quasi-elastic S-wave speed along the axial direction, polarised "
               "radially (= along radial, polarised axially), sqrt(K_xzxz/rho) [ew1]"),
    "c_s_rr": ("speed", "m/s", "quasi-elastic S-wave speed along the radial (xx) direction, "
               "polarised radially (yy), sqrt(K_xyxy/rho) [ew1]"),
    "c_s_yx": ("speed", "m/s", "quasi-elastic S-wave speed along yy, polarised along xx (a "
               "simple-shear device's bender elements: along the normal, polarised along the "
               "shear; = c_s_rr wherever x, y, z are principal axes) [ew1]"),
    "c_p_a_softened": ("speed", "m/s", "P-wave speed along axial, softened: (1 - alpha) c_p_a "
                       "[ew4]"),
    "c_p_r_softened": ("speed", "m/s", "P-wave speed along radial, softened: (1 - alpha) c_p_r "
                       "[ew4]"),
    "c_s_ar_softened": ("speed", "m/s", "S-wave speed along axial polarised radially, "
                        "softened: (1 - alpha) c_s_ar [ew4]"),
    "c_s_rr_softened": ("speed", "m/s", "S-wave speed along radial polarised radially, "
                        "softened: (1 - alpha) c_s_rr [ew4]"),
    "c_s_yx_softened": ("speed", "m/s", "S-wave speed along yy polarised along xx, softened: "
                        "(1 - alpha) c_s_yx [ew4]"),
    "omega_0": ("rate", "1/s", "crossover (angular) frequency lambda T_g of the S waves: "
                "diffusion below, propagation above [ew4]"),
    "decay_length_p_a": ("length", "m", "decay length 2 c/Gamma_p of the softened axial P "
                         "wave (Gamma_p: lambda T_g and lambda1 T_g weighted by the stiffness; "
                         "inf at T_g = 0) [ew4]"),
    "decay_length_p_r": ("length", "m", "decay length 2 c/Gamma_p of the softened radial P "
                         "wave (inf at T_g = 0) [ew4]"),
    "decay_length_s_ar": ("length", "m", "decay length 2 c/(lambda T_g) of the softened S "
                          "wave along axial polarised radially (inf at T_g = 0) [ew4]"),
    "decay_length_s_rr": ("length", "m", "decay length 2 c/(lambda T_g) of the softened S "
                          "wave along radial polarised radially (inf at T_g = 0) [ew4]"),
    "decay_length_s_yx": ("length", "m", "decay length 2 c/(lambda T_g) of the softened S "
                          "wave along yy polarised along xx (inf at T_g = 0) [ew4]"),
}
VARIABLES.update(WAVE_VARIABLES)


def dimension(name: str) -> str:
    return VARIABLES[name][0]
