# Quasi-isobaric cyclic loading, small amplitude: a coil
#
# Paper: Jiang & Liu, Sec. "Constitutive Relations" (hypoplastic regime),
#   Fig. "butterfly1" (b): nearly (quasi-) isobaric stress loads, small cyclic
#   amplitude; "coil-like" strain loci.
# Scene: set I at rho/rho_cp = 0.97 (dense), consolidated to 500 kPa; the
#   radial stress is held and the axial stress cycled at 20 kPa/s four times,
#   q = 0 -> 100 kPa -> 0, so p varies by q/3 (500 to 533 kPa): nearly
#   isobaric, where isobaric_cyclic holds p exactly. Level hypoplastic
#   explicitly, for the reason given in isobaric_cyclic.yaml.
# Expected signature (coil): the sample contracts on every loading branch and
#   swells on every unloading branch (eps_v falls while q and p fall), so e
#   goes down and up again in every cycle -- a loop per cycle -- where the
#   isobaric sawtooth only goes down; the loops drift: eps_v and eps_q
#   accumulate per cycle, by shrinking amounts.
name: quasi_isobaric_cyclic
description: "Cyclic q at held radial stress, small amplitude: the coil of Fig. butterfly1 (b)"
material: {parameter_set: I}
model: {level: hypoplastic}
solver: {rtol: 1e-6}
samples:
  s:
    density: {density_ratio: 0.97}
    stress: {isotropic: 500 kPa}
stages:
  - repeat: 4
    stages:
      - name: small_load
        control: {axial: {stress_rate: 20 kPa/s}, radial: {stress: hold}}
        until: [{variable: q, rises_to: 100 kPa}]
        output: {points: 61}
      - name: small_unload
        control: {axial: {stress_rate: -20 kPa/s}, radial: {stress: hold}}
        until: [{variable: q, falls_to: 0 kPa}]
        output: {points: 61}
