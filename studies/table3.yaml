# Table 3 as a distribution (issue 20): the paper's five controllers over the hardware the
# paper's numbers leave plausible, around the least-squares fit of the five Table 3 numbers
# that paper_hardware.yaml was until a5e45de (docs/reports/hardware.md); paper_hardware.yaml
# is now accepted sample 263 of this study, without its cogging.
#   marc study studies/table3.yaml    (every core; 38 min on 2 idle cores, 40 min on 2
#   shared ones; docs/reports/robust.md has the report)
# The prior (each range argued in docs/reports/robust.md, "The prior"):
#   J, U, Coulomb, breakaway, move time, cogging: the values that fit had, about
#     +-20 % (J, U, Coulomb), the fitted breakaway ratio and the move time's +-5 %;
#   D: Table 2's 10e-3 to 2.5x (paper_hardware.yaml's 15e-3 is a guess, not a fit);
#   the cogging's period count: 24 (detents at both dwell angles, 0 and 90 deg), its
#     neighbours 23, 25, 26 (detents off them) and 36, 72 (other slot/pole counts);
#     amplitude 0 is none;
#   the side split, torque gains and stiffness: a two-motor bench's manufacturing spread.
# accept: Table 3's three independent numbers (PID, I/PID, I-adaptive/PID; II and
# II-adaptive repeat them), within the tolerances of paper_hardware.yaml's expect block.
# Each sample has its own noise seed (the encoder is noise-free here: quantization only).
name: table3
description: Table 3 over the plausible hardware - PID, I, II, I-adaptive, II-adaptive, prior and accepted posterior.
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
samples: 2048
sampler: sobol
seed: 20
accept:
  - {metric: PID.rmsd, min: 0.01921, max: 0.02599, why: "Table 3: PID 0.0226 rad within 15 %"}
  - {metric: I.rmsd / PID.rmsd, min: 0.667, max: 0.767, why: "Table 3: 0.717 within 0.05"}
  - {metric: I-adaptive.rmsd / PID.rmsd, min: 0.423, max: 0.523, why: "Table 3: 0.473 within 0.05"}
expect:
  - {metric: I.rmsd / PID.rmsd, max: 1.0, probability: 0.9, why: "MARC beats PID (the paper's ordering)"}
  - {metric: I-adaptive.rmsd / I.rmsd, max: 1.0, probability: 0.9, why: "adaptive MARC beats MARC (the paper's ordering)"}
  - {metric: II-adaptive.rmsd / II.rmsd, max: 1.0, probability: 0.9, why: "adaptive MARC II beats MARC II"}
  - {metric: I-adaptive.rmsd / PID.rmsd, max: 0.474, why: "the 52.6 % improvement of 5.2.2 or more"}
  - {metric: II-adaptive.rmsd / PID.rmsd, max: 0.470, why: "the 53.0 % improvement of 5.2.2 or more"}
  - {metric: II.rmsd / PID.rmsd, min: 0.658, max: 0.758, why: "Table 3: II/PID 0.708 within 0.05 (not conditioned on)"}
  - {metric: II-adaptive.rmsd / PID.rmsd, min: 0.419, max: 0.519, why: "Table 3: II-adaptive/PID 0.469 within 0.05 (not conditioned on)"}
