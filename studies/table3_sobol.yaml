# Which of the plant's unknowns move the Table 3 ratios (issue 20): first- and total-order
# Sobol' indices of I/PID and I-adaptive/PID over the five keys that the 256-sample draw of
# table3.yaml ranks highest (|Spearman rho| of each ratio, whole run and settled: J, Coulomb,
# move time, cogging amplitude and period count), the others at paper_hardware.yaml's values.
# The ranges are table3.yaml's. Saltelli's design: 64 x (5 + 2) = 448 points.
#   marc study studies/table3_sobol.yaml          (docs/reports/robust.md has the report)
name: table3_sobol
description: Sobol' indices of the Table 3 ratios over J, Coulomb, move time and the cogging.
base: ../scenarios/paper_hardware.yaml
controllers: [PID, I, I-adaptive]
metrics: [rmsd, settled_rmsd]
vary:
  plant.J: {uniform: [60e-4, 90e-4]}
  plant.coulomb: {uniform: [0.06, 0.09]}
  trajectory.move_time: {uniform: [0.49, 0.54]}
  plant.actuator.cogging.amplitude: {uniform: [0.0, 0.02]}
  plant.actuator.cogging.periods_per_rev: {choice: [23, 24, 25, 26, 36, 72]}
samples: 64
indices: true
seed: 21
