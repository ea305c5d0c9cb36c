# Morris screening of the Table 3 prior (issue 20: screen first, then Sobol' on the few keys
# that matter): table3.yaml's twelve keys and ranges, 8 one-at-a-time trajectories on a grid of
# 4 levels, 8 x 13 = 104 points, mu_star and sigma of every ratio.
#   marc study studies/table3_screen.yaml         (docs/reports/robust.md has the report)
name: table3_screen
description: Morris screening of the Table 3 prior - which of its twelve keys move the ratios.
base: ../scenarios/paper_hardware.yaml
metrics: [rmsd, settled_rmsd, reversal_peak]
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
samples: 8
levels: 4
sampler: morris
seed: 20

