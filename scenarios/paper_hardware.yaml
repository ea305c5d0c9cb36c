# The paper's hardware (section 5, Table 3) in absolute numbers: a CALIBRATION, not a
# prediction. Five values the paper does not give (true J and U, the Coulomb friction, the
# move time of the S-curve, the cogging) were fitted by scipy.optimize to the five Table 3 numbers:
#     python -m marc.calibration scenarios/paper_hardware.yaml
# Everything else not in Table 2 is fixed at a value plausible for this hardware; each is in
# models/README.md with its reason. docs/reports/hardware.md has the fit, the sensitivities and the
# error budget (one effect at a time).
# MCAP: 7 channels (a ticks channel per controller, an estimator channel per adaptive one) x 40 messages (0.1 s each, 250 ticks).
name: paper_hardware
description: Table 3 on a bench calibrated to the paper's hardware - PID, I, II, I-adaptive, II-adaptive.
duration: 4.0
seed: 0
timing: {Tu: 4e-4, Ty: 4e-4, Tr: 8e-4, T_rls: 4e-3}
plant:
  kind: bench
  J: 74.6e-4                 # fitted (calibration)
  D: 15e-3
  U: 0.185                   # fitted (calibration)
  coulomb: 0.0757            # fitted (calibration)
  breakaway: 0.0946          # 1.25 x coulomb
  stribeck_velocity: 0.02
  motor1_share: 0.45         # the encoder side carries 45 % of J, D, U and friction
  side1: {torque_gain: 1.02}
  side2: {torque_gain: 0.98}
  coupling: {stiffness: 800, damping: 0.05}
  encoder: {counts_per_rev: 131072, noise: 0.0}
  actuator: {delay_samples: 1, current_loop_hz: 1000, cogging: {amplitude: 0.0132, periods_per_rev: 24}}   # cogging amplitude fitted
nominal: {J: 20e-4, D: 10e-3, U: 10e-2}
trajectory: {profile: quintic, start_deg: 0, amplitude_deg: 90, move_time: 0.516, dwell: 0.484}   # move_time fitted; a move every second
controllers:
  - {name: PID, kind: pid}
  - {name: I, kind: marc, algorithm: 1}
  - {name: II, kind: marc, algorithm: 2}
  - {name: I-adaptive, kind: marc, algorithm: 1, adaptive: true}
  - {name: II-adaptive, kind: marc, algorithm: 2, adaptive: true}
expect:
  - {metric: PID.rmsd, min: 0.01921, max: 0.02599, why: "Table 3: PID 0.0226 rad, within 15 % (calibrated)"}
  - {metric: I.rmsd / PID.rmsd, min: 0.667, max: 0.767, why: "Table 3: 0.717 within 0.05 (calibrated)"}
  - {metric: II.rmsd / PID.rmsd, min: 0.658, max: 0.758, why: "Table 3: 0.708 within 0.05 (calibrated)"}
  - {metric: I-adaptive.rmsd / PID.rmsd, min: 0.423, max: 0.523, why: "Table 3: 0.473 within 0.05 (calibrated)"}
  - {metric: II-adaptive.rmsd / PID.rmsd, min: 0.419, max: 0.519, why: "Table 3: 0.469 within 0.05 (calibrated)"}
  - {metric: PID.peak_ratio, min: 1.1, why: "the largest errors follow the direction changes (paper 5.2.2): 1.18 here, 0.99 on the same plant without friction and cogging"}
  - {metric: I-adaptive.reversal_peak, min: 0.01, why: "friction's peak after each direction change stays with adaptive MARC (23.6 mrad; 0.4 mrad without friction and cogging)"}
  - {metric: I-adaptive.estimate_error.D, min: 0.5, why: "Coulomb friction read as damping (paper Fig. 11: friction cannot be estimated by phi)"}
  - {metric: PID.twist_rms, min: 1e-6, why: "unequal sides and gains: the coupling twists"}
