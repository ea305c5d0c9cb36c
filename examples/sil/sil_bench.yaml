# Software in the loop (docs/sil.md): the paper's PID and Algorithm I as C programs, each
# talking marc-sil/1 over its stdin and stdout, beside marc's own PID and I on the bench of
# scenarios/table3_bench.yaml; and a Python client of a few lines. Build the C programs
# first, then run:
#   make -C examples/sil && marc run examples/sil/sil_bench.yaml --plot
# C-PID and C-I match PID and I to rounding (tests/test_sil.py: below 1e-9 rad RMS
# difference of the angle on this bench and on the ideal plant, --plant ideal).
name: sil_bench
description: The C PID and Algorithm I through the pipe, beside marc's own, on the bench.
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
  - {name: I, kind: marc, algorithm: 1}
  - {name: C-PID, kind: external, command: [./build/pid_ctrl, --pole, "31.41592653589793"], timeout: 1.0}
  - {name: C-I, kind: external, command: [./build/alg1_ctrl, --pole, "31.41592653589793"], timeout: 1.0}
  - {name: Python-PD, kind: external, command: [python3, client.py], timeout: 5.0}
expect:
  - metric: C-PID.rmsd / PID.rmsd
    min: 0.999999
    max: 1.000001
    why: the same PID, discretized the same way, in C through the pipe
  - metric: C-I.rmsd / I.rmsd
    min: 0.999999
    max: 1.000001
    why: the same Algorithm I (lifted PTC, MNC eq. 13, PID), in C through the pipe
