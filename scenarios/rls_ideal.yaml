# RLS convergence where there is no friction: the ideal model with the true plant +40 %, +40 %,
# +30 % off the nominal J, D, U, the 17-bit encoder, both forgetting formulations.
# Measured final errors (J, D, U), with the paper's PE condition kappa > 0: per_parameter
# -0.18 %, +0.03 %, -0.07 %; scalar (eq. 6, lambda = 0.995) -0.30 %, -0.19 %, -0.03 %
# (with kappa > 1e-3: -0.4, -0.1, -0.1 % and -1.0, -0.4, -0.2 %).
# MCAP: 7 channels (a ticks channel per controller, an estimator channel per adaptive one) x 40 messages (0.1 s each, 250 ticks).
name: rls_ideal
description: Conditional RLS recovers J, D, U on the ideal model without friction, per-parameter and scalar forgetting.
duration: 4.0
seed: 0
plant:
  kind: ideal
  J: 28e-4
  D: 14e-3
  U: 13e-2
  coulomb: 0.0
  encoder: {counts_per_rev: 131072, noise: 0.0}
nominal: {J: 20e-4, D: 10e-3, U: 10e-2}
controllers:
  - {name: PID, kind: pid}
  - {name: I-adaptive, kind: marc, algorithm: 1, adaptive: true}
  - {name: II-adaptive, kind: marc, algorithm: 2, adaptive: true}
  - {name: I-adaptive-scalar, kind: marc, algorithm: 1, adaptive: true, estimator: {forgetting: scalar, lambda_scalar: 0.995}}
expect:
  - {metric: I-adaptive.estimate_error.J, min: -0.02, max: 0.02, why: "issue 3: within 2 % in the 4 s run"}
  - {metric: I-adaptive.estimate_error.D, min: -0.02, max: 0.02}
  - {metric: I-adaptive.estimate_error.U, min: -0.02, max: 0.02}
  - {metric: II-adaptive.estimate_error.J, min: -0.02, max: 0.02}
  - {metric: II-adaptive.estimate_error.D, min: -0.02, max: 0.02}
  - {metric: II-adaptive.estimate_error.U, min: -0.02, max: 0.02}
  - {metric: I-adaptive-scalar.estimate_error.J, min: -0.02, max: 0.02}
  - {metric: I-adaptive-scalar.estimate_error.D, min: -0.02, max: 0.02}
  - {metric: I-adaptive-scalar.estimate_error.U, min: -0.02, max: 0.02}
  - {metric: I-adaptive.rmsd / PID.rmsd, max: 0.5, why: "once identified, adaptive MARC removes most of the PID error"}
