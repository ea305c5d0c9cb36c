# Faults injected into the bench (issue 7), each a variant of one scenario: what the loop
# does when the encoder is coarse and noisy, the motors saturate, the load changes half way,
# the encoder drops out, or a dwell starves the RLS of excitation.
# Measured (rmsd [rad]; estimate errors of J):
#   none         PID 1.90e-3, I-adaptive 3.6e-5 (J -0.7 %), I-adaptive-fast 4.9e-5
#   encoder      12-bit + 5e-5 rad noise: I-adaptive 6.6e-4, J -81 %: quantization swamps
#                the filtered y'' (errors in variables), yet MARC stays 3x better than PID
#   saturation   0.104 N m total: 11 % of ticks at the limit, no windup, I-adaptive 1.4e-3
#   load_change  J, U +30 % at 2 s: I-adaptive-fast (scalar, lambda 0.98) back within 5 % in
#                1.6 s; the default per-parameter settings track slowly (J -17 % at 6 s)
#   dropout      20 ms of frozen encoder at 1.5 s: a 60 mrad error for every controller
#   dwell        1 s rest at each end: 24 % of RLS periods update instead of 51 %, no drift
# The adaptive controllers here keep the stricter PE threshold kappa_min = 1e-3 (marc's
# default before it followed the paper's kappa > 0): with kappa > 0 the 12-bit noisy encoder
# lets the noise into the RLS and I-adaptive ends 2.2x worse than PID (measured), against 0.35x.
# MCAP (per variant): 5 channels (a ticks channel per controller, an estimator channel per adaptive one) x 60 messages (0.1 s each, 250 ticks).
name: faults
description: Encoder noise and quantization, torque saturation, load change, encoder dropout, dwell.
duration: 6.0
seed: 3
plant:
  kind: bench
  J: 20e-4
  D: 10e-3
  U: 10e-2
  coulomb: 0.0
  encoder: {counts_per_rev: 131072, noise: 0.0}
nominal: {J: 20e-4, D: 10e-3, U: 10e-2}
controllers:
  - {name: PID, kind: pid}
  - {name: I-adaptive, kind: marc, algorithm: 1, adaptive: true, estimator: {kappa_min: 1e-3}}
  - {name: I-adaptive-fast, kind: marc, algorithm: 1, adaptive: true, estimator: {forgetting: scalar, lambda_scalar: 0.98, kappa_min: 1e-3}}
variants:
  - {name: none, set: {}}
  - {name: encoder, set: {plant.encoder.counts_per_rev: 4096, plant.encoder.noise: 5e-5}}
  - {name: saturation, set: {plant.torque_limit: 0.052}}
  - {name: load_change, set: {plant.load_change: {time: 2.0, J_factor: 1.3, U_factor: 1.3}}}
  - {name: dropout, set: {plant.encoder.dropout_start: 1.5, plant.encoder.dropout_samples: 50}}
  - {name: dwell, set: {trajectory.dwell: 1.0}}
expect:
  - {metric: I-adaptive.rmsd / PID.rmsd, variant: none, max: 0.1}
  - {metric: I-adaptive.estimate_error.J, variant: none, abs: true, max: 0.02}
  - {metric: I-adaptive.rmsd / PID.rmsd, variant: encoder, max: 0.6, why: "still far better than PID"}
  - {metric: I-adaptive.estimate_error.J, variant: encoder, max: -0.5, why: "12-bit quantization biases J strongly down"}
  - {metric: PID.saturation_share, variant: saturation, min: 0.05, why: "the motors saturate"}
  - {metric: I-adaptive.max_abs_error, variant: saturation, max: 0.02, why: "anti-windup: no runaway"}
  - {metric: I-adaptive-fast.recovery_time, variant: load_change, max: 2.0, why: "J and U back within 5 % of the new truth within 2 s (issue 10): scalar forgetting, lambda 0.98"}
  - {metric: I-adaptive-fast.estimate_error.J, variant: load_change, abs: true, max: 0.05}
  - {metric: I-adaptive.estimate_error.J, variant: load_change, max: -0.05, why: "per-parameter forgetting with the default inflation is slow to track a jump"}
  - {metric: PID.max_abs_error, variant: dropout, min: 0.03, why: "a frozen encoder costs tens of mrad"}
  - {metric: I-adaptive.rmsd, variant: dropout, max: 0.01, why: "the run goes on and recovers"}
  - {metric: I-adaptive.rls_update_share, variant: dwell, max: 0.3, why: "the dwell starves the RLS: fewer updates"}
  - {metric: I-adaptive.estimate_error.J, variant: dwell, abs: true, max: 0.03, why: "no drift while starved"}
