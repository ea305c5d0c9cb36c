# The adaptive start-up (issue 20, item 5), measured on the first 256 plants of table3.yaml
# (its prior and seed; Sobol' points are a prefix, so sample i is the same plant in both), not
# on one plant. The base is paper_hardware.yaml; `set` turns three of its controllers into
# variants of I-adaptive (its expect block, which names them, is dropped):
#   I-adaptive:      marc's default initial covariance: each of J, D, U's Table 2 values as one
#                    standard deviation for an equation error of about 0.03 N m,
#                    p0_J = 0.004, p0_D = 0.1, p0_U = 10;
#   I-adaptive-100I: P0 = 100 I, marc's default before this study (the paper leaves P0 open);
#   I-adaptive-P0x10: ten times that, the same shape for an equation error of 0.01 N m,
#                    p0_J = (20e-4 / 0.01)^2 = 0.04, p0_D = (10e-3 / 0.01)^2 = 1, p0_U = 100;
#   I-adaptive-rate: P0 = 100 I, and the model the feedforward uses follows the estimate at
#                    most 1x each initial value per second (estimator.max_rate, the RLS untouched).
#   marc study studies/table3_startup.yaml        (docs/reports/robust.md has the report)
name: table3_startup
description: Start-up remedies of adaptive MARC over the Table 3 prior.
base: ../scenarios/paper_hardware.yaml
set:
  expect: []
  controllers.II-adaptive.algorithm: 1
  controllers.II-adaptive.estimator.p0_J: 100.0
  controllers.II-adaptive.estimator.p0_D: 100.0
  controllers.II-adaptive.estimator.p0_U: 100.0
  controllers.II-adaptive.name: I-adaptive-100I
  controllers.I.adaptive: true
  controllers.I.estimator.p0_J: 0.04
  controllers.I.estimator.p0_D: 1.0
  controllers.I.estimator.p0_U: 100.0
  controllers.I.name: I-adaptive-P0x10
  controllers.II.algorithm: 1
  controllers.II.adaptive: true
  controllers.II.estimator.p0_J: 100.0
  controllers.II.estimator.p0_D: 100.0
  controllers.II.estimator.p0_U: 100.0
  controllers.II.estimator.max_rate: 1.0
  controllers.II.name: I-adaptive-rate
controllers: [PID, I-adaptive, I-adaptive-100I, I-adaptive-P0x10, I-adaptive-rate]
metrics: [rmsd, settled_rmsd]
vary:
  plant.J: {uniform: [60e-4, 90e-4]}
  plant.D: {log_uniform: [10e-3, 25e-3]}
  plant.U: {uniform: [0.15, 0.22]}
  plant.coulomb: {uniform: [0.06, 0.09]}
  plant.breakaway: {uniform: [0.09, 0.12]}
  plant.stribeck_velocity: {log_uniform: [0.005, 0.08]}
  trajectory.move_time: {uniform: [0.49, 0.54]}
  plant.actuator.cogging.amplitude: {uniform: [0.0, 0.02]}
  plant.actuator.cogging.periods_per_rev: {choice: [23, 24, 25, 26, 36, 72]}
  plant.motor1_share: {uniform: [0.4, 0.6]}
  plant.side1.torque_gain: {truncated_normal: [1.0, 0.02, 0.95, 1.05]}
  plant.coupling.stiffness: {log_uniform: [400, 1600]}
samples: 256
sampler: sobol
seed: 20
inert_check: false
expect:
  - {metric: I-adaptive.rmsd / PID.rmsd, max: 0.6, why: "no start-up failure (the tail above 0.6), default P0"}
  - {metric: I-adaptive-100I.rmsd / PID.rmsd, max: 0.6, why: "no start-up failure with P0 = 100 I"}
  - {metric: I-adaptive-P0x10.rmsd / PID.rmsd, max: 0.6, why: "no start-up failure with P0 for 0.01 N m"}
  - {metric: I-adaptive-rate.rmsd / PID.rmsd, max: 0.6, why: "no start-up failure with the rate limit"}
