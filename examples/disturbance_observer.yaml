# A disturbance observer with inverse-model feedforward (examples/disturbance_observer.py), a
# controller of your own written against marc's public interface only, beside the built-in
# PID, on the set-up of scenarios/pid_bench.yaml: the MuJoCo bench with Coulomb friction
# 0.01 N m, a compliant coupling, a 17-bit encoder; true plant = nominal.
#   marc check examples/disturbance_observer.yaml
# MCAP: 3 channels (/<name>/ticks for both, /DOB/signals) x 40 messages (0.1 s each, 250 ticks).
name: disturbance_observer
description: Disturbance observer plus inverse-model feedforward and PID, against PID, on the pid_bench set-up.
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
  - {name: PID, kind: pid}
  - {name: DOB, kind: python, entry: "disturbance_observer.py:DisturbanceObserver",
     params: {pole: 31.41592653589793, bandwidth: 200.0}}
expect:
  - metric: DOB.rmsd / PID.rmsd
    max: 0.5
    why: >-
      the feedforward J theta_d'' + D theta_d' supplies the torque the PID otherwise makes from
      error (all of the 1.9e-3 rad of scenarios/pid_ideal.yaml), and the observer cancels
      U sin(theta) and friction below wq = 200 rad/s, six times the PID's 31 rad/s
  - metric: DOB.max_abs_error / PID.max_abs_error
    max: 1.0
    why: the friction steps at the reversals are what is left, and the observer works against them too
