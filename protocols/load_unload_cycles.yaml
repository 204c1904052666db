# Load and unload at constant density: no back-tracing, slopes [3b-2, 3b-3]
#
# Paper: Jiang & Liu, Sec. "Load and Unload", Eqs. 3b-2, 3b-3, Fig. 2.
# Scene: set I at rho/rho_cp = 0.90 (500 kPa), isochoric triaxial shear to
#   eps_a = 2 %, then three cycles between eps_a = -1 % and +2 %.
# Expected signature: the deviatoric elastic strain (and the shear stress)
#   does not retrace on reversal; along the loading direction n,
#   d u/d eps_s = (1 - alpha) - lambda f u when loading and
#   -(1 - alpha) - lambda f u when unloading, so unloading starts steeper than
#   loading ever was; the loops settle onto a closed cycle.
name: load_unload_cycles
description: Isochoric load/unload cycles of set I, Fig. 2 and Eqs. 3b-2, 3b-3
material: {parameter_set: I}
solver: {rtol: 1e-8}
samples:
  s:
    density: {density_ratio: 0.90}
    stress: {isotropic: 500 kPa}
stages:
  - name: load
    control: {axial: {strain_rate: 1e-4 /s}, radial: {volume: hold}}
    until: [{variable: eps_a, rises_to: 2 %}]
    output: {points: 101}
  - repeat: 3
    stages:
      - name: unload
        control: {axial: {strain_rate: -1e-4 /s}, radial: {volume: hold}}
        until: [{variable: eps_a, falls_to: -1 %}]
        output: {points: 151}
      - name: reload
        control: {axial: {strain_rate: 1e-4 /s}, radial: {volume: hold}}
        until: [{variable: eps_a, rises_to: 2 %}]
        output: {points: 151}
