# Paper section 5 / Table 3 analogue on the MuJoCo bench: Coulomb friction 0.006 N m, an
# 800 N m/rad coupling (a 112.5 Hz mode with this J), a 17-bit encoder, and a true plant off
# the nominal model the controllers are designed on (Table 2): J 3.2x, D 1.5x, U 1.2x. The
# true plant was chosen by hand (a calibration) so that the RMSD ratios to PID come close to
# the paper's hardware Table 3:
#
#                  paper Table 3      this scenario (measured, bench)
#   I / PID        0.717              0.703
#   II / PID       0.708              0.703
#   I-adaptive     0.473              0.487
#   II-adaptive    0.469              0.487
#
# The absolute RMSDs are 7x smaller than the paper's (PID 3.2e-3 rad here, 0.0226 rad there):
# with 1 s moves the 10 pi PID leaves only a few mrad. scenarios/paper_hardware.yaml matches
# the absolute numbers as well: a member of the plants that reproduce them (docs/reports/hardware.md).
# Friction biases the RLS damping estimate upwards (D +17 % measured), as on the hardware
# (paper Fig. 11: friction cannot be modelled by phi = [y'', y', sin y]).
# MCAP: 7 channels (a ticks channel per controller, an estimator channel per adaptive one) x 40 messages (0.1 s each, 250 ticks).
name: table3_bench
description: Paper Table 3 analogue - PID, I, II, I-adaptive, II-adaptive on the MuJoCo bench with friction and an off-nominal plant.
duration: 4.0
seed: 0
timing: {Tu: 4e-4, Ty: 4e-4, Tr: 8e-4, T_rls: 4e-3}
plant:
  kind: bench
  J: 64e-4
  D: 15e-3
  U: 12e-2
  coulomb: 0.006
  coupling: {stiffness: 800, damping: 0.05}
  encoder: {counts_per_rev: 131072, noise: 0.0}
  substeps: 4
nominal: {J: 20e-4, D: 10e-3, U: 10e-2}
trajectory: {profile: quintic, start_deg: 0, amplitude_deg: 90, move_time: 1.0, dwell: 0.0}
controllers:
  - {name: PID, kind: pid}
  - {name: I, kind: marc, algorithm: 1}
  - {name: II, kind: marc, algorithm: 2}
  - {name: I-adaptive, kind: marc, algorithm: 1, adaptive: true}
  - {name: II-adaptive, kind: marc, algorithm: 2, adaptive: true}
expect:
  - {metric: I.rmsd / PID.rmsd, max: 0.9, why: "non-adaptive MARC better than PID (paper: 0.717)"}
  - {metric: II.rmsd / PID.rmsd, max: 0.9, why: "non-adaptive MARC better than PID (paper: 0.708)"}
  - {metric: I-adaptive.rmsd / I.rmsd, max: 0.9, why: "adaptive better than non-adaptive (paper: 0.0107 vs 0.0162)"}
  - {metric: II-adaptive.rmsd / II.rmsd, max: 0.9, why: "adaptive better than non-adaptive (paper: 0.0106 vs 0.0160)"}
  - {metric: I-adaptive.rmsd / PID.rmsd, max: 0.6, why: "adaptive at least 40 % below PID (paper: 52.6 % below)"}
  - {metric: II-adaptive.rmsd / PID.rmsd, max: 0.6, why: "adaptive at least 40 % below PID (paper: 53.0 % below)"}
  - {metric: I-adaptive.estimate_error.J, min: -0.05, max: 0.05, why: "J is identified despite friction"}
  - {metric: I-adaptive.estimate_error.D, min: 0.05, why: "friction biases D upwards: the RLS reads the Coulomb torque as damping"}
