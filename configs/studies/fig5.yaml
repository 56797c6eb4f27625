# Fig. 5: Eq. 38, delta 0.1 in V1..V4, 98 % band
# Means from the paper (docs/studies.md); springs 'auto' = 10^2 max K_ii of the mean model.
name: fig5
description: "Fig. 5: Eq. 38, delta 0.1 in V1..V4, 98 % band"
config: ../paper.yaml      # the beam, relative to this file
law: eq38
law_params:
  A: 5.0
t_end: 6.0              # [s]
dt_out: 0.001             # [s]
samples: 400              # N_MS, as the paper
seed: 2026
level: 0.98               # confidence level of the pointwise band
method: mc                # mc | lhs | sobol
variables:                # V1 k_v, V2 k_theta, V3 alpha, V4 A, V5 T0, V6 psi0
  V1: {mean: auto, delta: 0.1}
  V2: {mean: auto, delta: 0.1}
  V3: {mean: 0.1, delta: 0.1}
  V4: {mean: 5.0, delta: 0.1}
