# Friction-peak and RLS-bias study on the MuJoCo bench (issue 4): Coulomb friction swept over
# 0, 0.005, 0.01, 0.02 and 0.03 N m, true plant = nominal = Table 2, 17-bit encoder.
# What the paper saw on hardware (section 5.2.2, Figs. 10-11): error peaks after each
# change of direction, and RLS estimates that friction biases because phi = [y'', y', sin y]
# cannot represent it. Measured here (mean reversal peak [mrad]; D bias [%]):
#
#   Coulomb [N m]           0      0.005   0.01    0.02    0.03
#   PID peak              2.53     2.76    3.61    6.27    8.93
#   I peak                0.008    1.34    2.65    5.22    7.73
#   I-adaptive peak       0.03     1.29    2.53    4.91    7.20
#   I-adaptive D bias     -0.4    +21.8   +42.9   +86.1  +129.4
#   I-adaptive-scalar D   -0.1    +21.3   +42.8   +85.4  +128.9
#
# J is biased downwards as well (-1 % to -6 %), U stays within 0.1 %.
# MCAP (per variant): 6 channels (a ticks channel per controller, an estimator channel per adaptive one) x 40 messages (0.1 s each, 250 ticks).
name: friction_study
description: Coulomb friction swept on the bench - reversal peaks grow, the RLS reads friction as damping.
duration: 4.0
seed: 0
plant:
  kind: bench
  J: 20e-4
  D: 10e-3
  U: 10e-2
  coulomb: 0.0
  encoder: {counts_per_rev: 131072, noise: 0.0}
nominal: {J: 20e-4, D: 10e-3, U: 10e-2}
analysis: {reversal_window: 0.25}
controllers:
  - {name: PID, kind: pid}
  - {name: I, kind: marc, algorithm: 1}
  - {name: I-adaptive, kind: marc, algorithm: 1, adaptive: true}
  - {name: I-adaptive-scalar, kind: marc, algorithm: 1, adaptive: true, estimator: {forgetting: scalar}}
variants:
  - {name: coulomb_0, set: {plant.coulomb: 0.0}}
  - {name: coulomb_0.005, set: {plant.coulomb: 0.005}}
  - {name: coulomb_0.01, set: {plant.coulomb: 0.01}}
  - {name: coulomb_0.02, set: {plant.coulomb: 0.02}}
  - {name: coulomb_0.03, set: {plant.coulomb: 0.03}}
expect:
  - {metric: PID.reversal_peak, trend: increasing, why: "reversal peaks grow with friction"}
  - {metric: I.reversal_peak, trend: increasing}
  - {metric: I-adaptive.reversal_peak, trend: increasing}
  - {metric: PID.peak_ratio, variant: coulomb_0, min: 0.7, max: 1.3, why: "no friction, no reversal peak: inside and outside the windows alike"}
  - {metric: PID.peak_ratio, variant: coulomb_0.03, min: 1.3, why: "with friction the largest errors follow the reversals"}
  - {metric: I.reversal_share, variant: coulomb_0.01, min: 0.5, why: "with the nonlinearity compensated, friction after reversals is most of the error"}
  - {metric: I-adaptive.estimate_error.D, trend: increasing, why: "the RLS reads the Coulomb torque as damping"}
  - {metric: I-adaptive-scalar.estimate_error.D, trend: increasing}
  - {metric: I-adaptive.estimate_error.D, variant: coulomb_0, abs: true, max: 0.02, why: "no friction, no bias"}
  - {metric: I-adaptive.estimate_error.U, abs: true, max: 0.04, why: "U stays within 4 % (issue 4 reference)"}
