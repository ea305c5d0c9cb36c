# Your own controller over the plausible hardware (issue 20, item 4): the disturbance observer
# of examples/disturbance_observer.py (a `kind: python` class that imports nothing from marc:
# the nominal model's inverse plus a PID, everything else observed as one disturbance through
# a 200 rad/s low-pass) beside the paper's PID and adaptive MARC I, over table3.yaml's prior.
# `set` replaces paper_hardware.yaml's five controllers by these three (a `kind: python`
# entry's path is relative to the base scenario, scenarios/) and drops its Table 3 expect
# block; this file's `expect` states the claims with the share of the hardware they must hold in.
#   marc study studies/own_controller.yaml      (docs/reports/robust.md has the report)
# A program in another language runs the same way as `kind: external` (docs/guide/controllers.md).
name: own_controller
description: A controller of your own (examples/disturbance_observer.py) against PID and adaptive MARC I over the Table 3 prior.
base: ../scenarios/paper_hardware.yaml
set:
  expect: []
  controllers:
    - {name: PID, kind: pid}
    - {name: I-adaptive, kind: marc, algorithm: 1, adaptive: true}
    - {name: DOB, kind: python, entry: "../examples/disturbance_observer.py:DisturbanceObserver",
       params: {pole: 31.41592653589793, bandwidth: 200.0}}
controllers: [PID, I-adaptive, DOB]
metrics: [rmsd, settled_rmsd, max_abs_error]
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
samples: 64
sampler: sobol
seed: 20
expect:
  - {metric: DOB.rmsd / PID.rmsd, max: 0.5, probability: 0.9, why: "the observer halves PID's error on 90 % of the plausible hardware"}
  - {metric: DOB.rmsd / I-adaptive.rmsd, max: 1.0, probability: 0.9, why: "the observer beats adaptive MARC I on 90 % of it"}
