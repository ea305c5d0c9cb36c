# The paper's hardware (section 5, Table 3) in absolute numbers: ONE PLAUSIBLE MEMBER of the
# hardware Table 3 leaves possible, not a prediction and not a fit. The paper does not give
# its bench's true J, D and U, its friction, cogging, side split, torque gains or stiffness,
# nor the timing of its S-curve. studies/table3.yaml draws 2048 such plants from a prior and
# keeps the 271 that reproduce Table 3's three independent numbers; this file is accepted
# sample 263 of them (the rule that chose it: docs/reports/hardware.md), rounded, with its
# 0.6 mN m of cogging removed (Table 3 does not identify the cogging: without it the bench
# fits as well). Its spread, the posterior's bands, is in docs/reports/robust.md:
#     marc study studies/table3.yaml
# The values not drawn (delay, current loop, encoder, side 2's torque gain, damping of the
# coupling) are fixed at values plausible for this hardware; each is in models/README.md
# with its reason. docs/reports/hardware.md has the member, what Table 3 determines and the
# error budget (one effect at a time).
# MCAP: 7 channels (a ticks channel per controller, an estimator channel per adaptive one) x 40 messages (0.1 s each, 250 ticks).
name: paper_hardware
description: Table 3 on one plausible member of the paper's hardware - PID, I, II, I-adaptive, II-adaptive.
duration: 4.0
seed: 0
timing: {Tu: 4e-4, Ty: 4e-4, Tr: 8e-4, T_rls: 4e-3}
plant:
  kind: bench
  J: 82.7e-4                 # drawn (posterior sample 263, as every value marked so)
  D: 12.2e-3                 # drawn
  U: 0.191                   # drawn
  coulomb: 0.0763            # drawn
  breakaway: 0.110           # drawn (1.44 x coulomb)
  stribeck_velocity: 0.033   # drawn
  motor1_share: 0.478        # drawn: the encoder side carries 47.8 % of J, D, U and friction
  side1: {torque_gain: 0.992}   # drawn
  side2: {torque_gain: 0.98}
  coupling: {stiffness: 1330, damping: 0.05}   # stiffness drawn
  encoder: {counts_per_rev: 131072, noise: 0.0}
  actuator:
    delay_samples: 1
    current_loop_hz: 1000
    cogging: {amplitude: 0.0, periods_per_rev: 24}   # none: Table 3 does not identify the cogging; the period count serves the studies that vary its amplitude
nominal: {J: 20e-4, D: 10e-3, U: 10e-2}
trajectory: {profile: quintic, start_deg: 0, amplitude_deg: 90, move_time: 0.529, dwell: 0.484}   # move_time drawn; the dwell is the prior's
controllers:
  - {name: PID, kind: pid}
  - {name: I, kind: marc, algorithm: 1}
  - {name: II, kind: marc, algorithm: 2}
  - {name: I-adaptive, kind: marc, algorithm: 1, adaptive: true}
  - {name: II-adaptive, kind: marc, algorithm: 2, adaptive: true}
expect:
  - {metric: PID.rmsd, min: 0.01921, max: 0.02599, why: "Table 3: PID 0.0226 rad, within 15 %"}
  - {metric: I.rmsd / PID.rmsd, min: 0.667, max: 0.767, why: "Table 3: 0.717 within 0.05"}
  - {metric: II.rmsd / PID.rmsd, min: 0.658, max: 0.758, why: "Table 3: 0.708 within 0.05"}
  - {metric: I-adaptive.rmsd / PID.rmsd, min: 0.423, max: 0.523, why: "Table 3: 0.473 within 0.05"}
  - {metric: II-adaptive.rmsd / PID.rmsd, min: 0.419, max: 0.519, why: "Table 3: 0.469 within 0.05"}
  - {metric: PID.peak_ratio, min: 1.1, why: "the largest errors follow the direction changes (paper 5.2.2): 1.15 here, 0.98 on the same plant without friction"}
  - {metric: I-adaptive.reversal_peak, min: 0.01, why: "friction's peak after each direction change stays with adaptive MARC (17.1 mrad; 0.5 mrad without friction)"}
  - {metric: I-adaptive.estimate_error.D, min: 0.5, why: "Coulomb friction read as damping (paper Fig. 11: friction cannot be estimated by phi)"}
  - {metric: PID.twist_rms, min: 1e-6, why: "unequal sides and gains: the coupling twists"}
