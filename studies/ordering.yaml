# Where MARC's conclusions hold (issue 20, item 4): the paper's ordering PID > I ~ II >
# adaptive over a box around Table 2's nominal model (J 20e-4, D 10e-3, U 10e-2), the true
# plant anywhere in it while the controllers keep the nominal design model:
#   J 0.5-5x and D 0.5-5x nominal (log-uniform: a factor is as likely as its inverse),
#   U 0.5-3x (the unbalance grows with what is mounted on the table), Coulomb 0-0.1 N m
#   (up to 1 % of a motor's 5.09 N m rated torque per side pair; paper_hardware.yaml's
#   0.0763 lies inside). The rest is paper_hardware.yaml's bench (unequal sides, delay,
#   current loop), breakaway equal to Coulomb (so every Coulomb level is valid).
#   marc study studies/ordering.yaml               (docs/reports/robust.md has the report)
name: ordering
description: The paper's ordering PID > I ~ II > adaptive over Table 2's uncertainty box.
base: ../scenarios/paper_hardware.yaml
set: {plant.breakaway: null}
metrics: [rmsd, settled_rmsd]
vary:
  plant.J: {log_uniform: [10e-4, 100e-4]}
  plant.D: {log_uniform: [5e-3, 50e-3]}
  plant.U: {uniform: [0.05, 0.30]}
  plant.coulomb: {uniform: [0.0, 0.1]}
samples: 64
sampler: sobol
seed: 4
expect:
  - {metric: I.rmsd / PID.rmsd, max: 1.0, probability: 0.9, why: "MARC I beats PID"}
  - {metric: II.rmsd / PID.rmsd, max: 1.0, probability: 0.9, why: "MARC II beats PID"}
  - {metric: I.rmsd / II.rmsd, min: 0.95, max: 1.05, probability: 0.9, why: "I ~ II (within 5 %)"}
  - {metric: I-adaptive.rmsd / I.rmsd, max: 1.0, probability: 0.9, why: "adaptive I beats I"}
  - {metric: II-adaptive.rmsd / II.rmsd, max: 1.0, probability: 0.9, why: "adaptive II beats II"}
  - {metric: I-adaptive.rmsd / PID.rmsd, max: 0.474, why: "the 52.6 % improvement of 5.2.2 or more"}
