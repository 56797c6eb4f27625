# Fig. 8: Eq. 39, delta 0.05 in V1, V2, V3, V5, V6, 95 % band (and its detail)
# Means from the paper (docs/studies.md); springs 'auto' = 10^2 max K_ii of the mean model.
name: fig8
description: "Fig. 8: Eq. 39, delta 0.05 in V1, V2, V3, V5, V6, 95 % band (and its detail)"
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
  V1: {mean: auto, delta: 0.05}
  V2: {mean: auto, delta: 0.05}
  V3: {mean: 0.1, delta: 0.05}
  V5: {mean: 2.0, delta: 0.05}
  V6: {mean: 2.0, delta: 0.05}
detail: [1.7, 2.5]        # [s]: Fig. 8(b), the window around the end of the manoeuvre T0 = 2 s
