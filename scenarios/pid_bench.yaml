# PID alone on the MuJoCo bench: two rotors with unbalanced semicircular discs joined by a
# compliant coupling (201 Hz), Coulomb friction 0.01 N m in the bearings, a 17-bit encoder.
# True plant = nominal = Table 2, so what differs from pid_ideal.yaml is friction, compliance
# and quantization: friction adds error peaks just after each velocity reversal.
# MCAP: 1 channel (/PID/ticks: reference, measurement, command and substeps) x 40 messages (0.1 s each, 250 ticks).
name: pid_bench
description: PID by pole placement on the MuJoCo bench with Coulomb friction, paper section 5 set-up.
duration: 4.0
seed: 0
timing: {Tu: 4e-4, Ty: 4e-4, Tr: 8e-4, T_rls: 4e-3}
plant:
  kind: bench
  J: 20e-4
  D: 10e-3
  U: 10e-2
  coulomb: 0.01
  coupling: {stiffness: 800, damping: 0.05}
  encoder: {counts_per_rev: 131072, noise: 0.0}
  substeps: 4
nominal: {J: 20e-4, D: 10e-3, U: 10e-2}
trajectory: {profile: quintic, start_deg: 0, amplitude_deg: 90, move_time: 1.0, dwell: 0.0}
controllers:
  - {name: PID, kind: pid, pole: 31.41592653589793, derivative_tau: 1e-3}
expect:
  - metric: PID.rmsd
    min: 1.9e-3
    max: 4e-3
    why: >-
      at least the frictionless value (1.9e-3 rad, scenarios/pid_ideal.yaml); a Coulomb
      torque of 0.01 N m against Kp = 3 J w^2 = 5.9 N m/rad adds errors of order
      Fc / Kp = 1.7e-3 rad after reversals
  - metric: PID.max_abs_error
    max: 6e-3
    why: frictionless peak 3.6e-3 rad plus Fc / Kp = 1.7e-3 rad
