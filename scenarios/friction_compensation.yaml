# Beyond the paper (its conclusion names it as future work): online estimation and
# compensation of Coulomb friction. The RLS gets a fourth parameter Fc with regressor
# tanh(v / v_s) (v_s = 0.05 rad/s, v from the encoder), and the MNC feeds
# Fc tanh(theta_d' / v_s) forward. On the bench with 0.02 N m of friction, against
# 3-parameter adaptive Algorithm I on the same run, measured:
#
#                    D bias     Fc estimate      mean reversal peak
#   I-adaptive       +86 %      -                4.91 mrad
#   I-adaptive-fc    -0.5 %     +0.7 %           0.54 mrad
#   II-adaptive-fc   -0.2 %     within 1 %       0.52 mrad
#
# The 4x4 PE matrix is less excited than the 3x3 one (median kappa 2e-4 instead of 2e-3),
# so the default PE threshold is 1e-5 with friction; at 1e-3 Fc stayed 35 % low and drifted.
# MCAP: 7 channels (a ticks channel per controller, an estimator channel per adaptive one) x 40 messages (0.1 s each, 250 ticks).
name: friction_compensation
description: Fourth RLS parameter Fc and friction feedforward - D bias removed, reversal peaks cut.
duration: 4.0
seed: 0
plant:
  kind: bench
  J: 20e-4
  D: 10e-3
  U: 10e-2
  coulomb: 0.02
  encoder: {counts_per_rev: 131072, noise: 0.0}
nominal: {J: 20e-4, D: 10e-3, U: 10e-2}
controllers:
  - {name: PID, kind: pid}
  - {name: I-adaptive, kind: marc, algorithm: 1, adaptive: true}
  - {name: I-adaptive-fc, kind: marc, algorithm: 1, adaptive: true, friction: true}
  - {name: II-adaptive-fc, kind: marc, algorithm: 2, adaptive: true, friction: true}
expect:
  - {metric: I-adaptive-fc.estimate_error.D / I-adaptive.estimate_error.D, abs: true, max: 0.3333, why: "issue 4: the D bias drops at least 3x"}
  - {metric: I-adaptive-fc.reversal_peak / I-adaptive.reversal_peak, max: 0.5, why: "issue 4: the reversal-peak metric at least halves"}
  - {metric: II-adaptive-fc.reversal_peak / I-adaptive.reversal_peak, max: 0.5}
  - {metric: I-adaptive-fc.estimate_error.Fc, abs: true, max: 0.1, why: "Fc identified within 10 %"}
  - {metric: I-adaptive-fc.rmsd / I-adaptive.rmsd, max: 0.6}
