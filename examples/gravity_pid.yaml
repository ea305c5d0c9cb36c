# PID with gravity compensation (examples/gravity_pid.py), a controller of your own written
# against marc's public interface only, beside the built-in PID, on the set-up of
# scenarios/pid_bench.yaml: the MuJoCo bench with Coulomb friction 0.01 N m, a compliant
# coupling, a 17-bit encoder; true plant = nominal.
#   marc check examples/gravity_pid.yaml
# MCAP: 3 channels (/<name>/ticks for both, /GravityPid/signals) x 40 messages (0.1 s each, 250 ticks).
name: gravity_pid
description: PID with the nominal unbalance torque fed forward, against PID, on the pid_bench set-up.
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
  - {name: GravityPid, kind: python, entry: "gravity_pid.py:GravityPid", params: {pole: 31.41592653589793}}
expect:
  - metric: GravityPid.rmsd / PID.rmsd
    max: 1.0
    why: >-
      the feedforward U sin(theta_d) removes the discs' load, which the PID otherwise has to
      build up from error; true U = nominal U here, so nothing is added that is not there
