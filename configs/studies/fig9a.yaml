# Fig. 9(a): Eq. 39, only V3 random, delta 0.05, 95 % band
# Means from the paper (docs/studies.md); springs 'auto' = 10^2 max K_ii of the mean model.
name: fig9a
description: "Fig. 9(a): Eq. 39, only V3 random, delta 0.05, 95 % band"
config: ../paper.yaml      # the beam, relative to this file
law: eq39
law_params:
  psi0: 2.0
  T0: 2.0
t_end: 4.0              # [s]
dt_out: 0.001             # [s]
samples: 400              # N_MS, as the paper
seed: 2026
level: 0.95               # confidence level of the pointwise band
method: mc                # mc | lhs | sobol
variables:                # V1 k_v, V2 k_theta, V3 alpha, V4 A, V5 T0, V6 psi0
  V3: {mean: 0.1, delta: 0.05}
