# Paper section 4 (simulation): the ideal model of eq. 2, true plant = nominal = Table 2, no
# friction, no noise; PID alone against the two non-adaptive MARC algorithms.
# Measured: PID 1.9e-3 rad, I 1.5e-9 rad, II 1.3e-9 rad RMSD. Both algorithms are exact to
# numerical noise: Algorithm II's linearization error is O(delta theta^3) ~ 1e-9 over one
# 0.8 ms frame, so the periodic error the paper saw for II (Fig. 7) does not appear here.
# MCAP: 3 channels (a ticks channel per controller) x 40 messages (0.1 s each, 250 ticks).
name: table3_ideal
description: Paper section 4 - PID, Algorithm I and Algorithm II on the ideal model, true = nominal.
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
  - {name: PID, kind: pid}
  - {name: I, kind: marc, algorithm: 1}
  - {name: II, kind: marc, algorithm: 2}
expect:
  - {metric: I.rmsd, max: 1e-6, why: "PTC is exact on the ZOH model and the k, k+2 MNC cancels U sin(theta) over a frame (issue 3: < 1e-6 rad)"}
  - {metric: II.rmsd, max: 1e-6, why: "linearized PTC plus eq. 16 MNC, exact to O(delta^3) per frame"}
  - {metric: PID.rmsd, min: 1e-3, why: "PID alone cannot track the S-curve perfectly (paper section 4.2.1); continuous-time oracle 1.9e-3 rad"}
