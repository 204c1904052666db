"""Output variables: the names a user can plot, stop a stage on, or find in HDF5.

All are **compression-positive** (soil-mechanics convention). Strains are
logarithmic (true) strains, the time integral of the rate of deformation in
fixed principal axes, measured from the sample's initial state. Components
are the principal axes ``xx, yy, zz``; the triaxial scalars take ``zz`` as
the axial and the mean of ``xx, yy`` as the radial direction. On the full-tensor
element (simple shear, :mod:`gsh_lab.models.tensor`) the components are those of the
tensors in the fixed lab axes, and ``eps_xy``, ``gamma_xy``, ``sigma_xy``,
``tau_over_sigma_n`` and ``principal_stress_angle`` are added.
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


def dimension(name: str) -> str:
    return VARIABLES[name][0]
