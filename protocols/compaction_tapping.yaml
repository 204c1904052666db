# Compaction at constant pressure under tapping, and the memory effect
#
# Paper: Jiang & Liu, Sec. "Compaction" ("Reversible and Irreversible
#   Compaction", "History Dependence versus Hidden Variables").
# Scene: a loose sample of set I (rho/rho_cp = 0.86) at rest under an
#   isotropic 100 kPa held by the cell; an ambient temperature T_a (tapping)
#   is switched on for 1000 s, then lowered to a tenth for 1000 s, then off.
# Expected signature: under T_a the elastic strain relaxes (rate lambda1 T_a)
#   and holding the pressure compacts the sample: the density rises
#   monotonically, at a rate proportional to T_a (over these 1000 s it is
#   nearly constant; it would slow as rho approaches rho_cp, where lambda1
#   vanishes). Lowering T_a tenfold slows the compaction about tenfold -- it
#   does not reverse; switching it off stops it and the sample keeps the
#   density it reached. (The paper's memory effect -- a transient reversal
#   after T_a changes -- needs more than this uniform element shows: here the
#   whole history is carried by the state.)
#   alpha is kept saturated (T_alpha = 0): with the illustrative T_alpha, the
#   rise of alpha from 0 when tapping starts under a held stress cannot be
#   followed by any strain rate (the stage stops at once, saying so) -- the
#   sample would collapse rather than compact.
name: compaction_tapping
description: Loose sample under held isotropic stress and tapping T_a (relaxational)
material:
  parameter_set: I
  overrides: {T_alpha: 0}
solver: {rtol: 1e-8}
samples:
  loose:
    density: {density_ratio: 0.86}
    stress: {isotropic: 100 kPa}
    preparation: consolidated
stages:
  - name: tap
    T_a: 1e-4
    control: {axial: {stress: hold}, radial: {stress: hold}}
    duration: 1000 s
    output: {points: 201, log_from: 1e-4 s}
  - name: tap_softly
    T_a: 1e-5
    control: {axial: {stress: hold}, radial: {stress: hold}}
    duration: 1000 s
    output: {points: 201, log_from: 1e-4 s}
  - name: rest
    control: {axial: {stress: hold}, radial: {stress: hold}}
    duration: 1000 s
    output: {points: 101, log_from: 1e-4 s}
