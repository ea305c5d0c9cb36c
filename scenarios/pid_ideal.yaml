# PID alone on the ideal model of eq. 2 (paper section 4.1): true plant = nominal = Table 2,
# no friction, no noise. The error comes only from the reference's acceleration and the
# unbalance torque U sin(theta), which PID feedback alone must reject.
# MCAP: 1 channel (/PID/ticks: reference, measurement, command and substeps) x 40 messages (0.1 s each, 250 ticks).
name: pid_ideal
description: PID by pole placement (triple pole at -10 pi rad/s) on the ideal model, paper section 4.1.
duration: 4.0
seed: 0
timing: {Tu: 4e-4, Ty: 4e-4, Tr: 8e-4, T_rls: 4e-3}
plant:
  kind: ideal
  J: 20e-4
  D: 10e-3
  U: 10e-2
  coulomb: 0.0
  encoder: {counts_per_rev: 0, noise: 0.0}
nominal: {J: 20e-4, D: 10e-3, U: 10e-2}
trajectory: {profile: quintic, start_deg: 0, amplitude_deg: 90, move_time: 1.0, dwell: 0.0}
controllers:
  - {name: PID, kind: pid, pole: 31.41592653589793, derivative_tau: 1e-3}
expect:
  - metric: PID.rmsd
    min: 1.5e-3
    max: 2.5e-3
    why: >-
      linear estimate: the PID's error to the quintic's acceleration, E = S(s) theta_d with
      S = (J s^3 + D s^2) / (J (s + w)^3), w = 10 pi, plus U sin(theta) rejection; computed
      in tests/test_pid.py from the closed form, 1.9e-3 rad within about 20 %
  - metric: PID.max_abs_error
    max: 5e-3
    why: the peak error of the linear estimate is 3.6e-3 rad; well below the paper's 0.0226 rad hardware RMSD
