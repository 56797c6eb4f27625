# rotbeam_env/Slew-v1: rest-to-rest positioning of the paper's beam by psi0 in T0 (the Eq. 39 task).
# Means and dispersions of Fig. 8 (delta 0.05 on k_v, k_theta, alpha, T0, psi0). Units SI.
# v1: the co-rotational (geometrically exact) beam, valid by element strain and chord-relative rotation
# instead of tip deflection; a diverged episode is charged its bound (reward.termination). v0: slew_v0.yaml.
name: Slew-v1
plant: {file: ../paper.yaml}        # model.strain: corotational
task: {kind: slew, psi0: 2.0, T0: 2.0}     # target [rad], manoeuvre time [s]
randomize:                                 # KEY: {law: gamma (positive) | uniform (bounded), delta: std/|mean|}
  hub.k_v: {law: gamma, delta: 0.05}
  hub.k_theta: {law: gamma, delta: 0.05}
  beam.clamp_angle: {law: uniform, delta: 0.05}
  task.T0: {law: uniform, delta: 0.05}
  task.psi0: {law: uniform, delta: 0.05}
control:
  dt: 0.01            # control interval, zero-order hold [s]
  max_accel: 8.0      # hub acceleration at action 1 [rad/s^2] (Eq. 39 peaks at 9/16 pi^2 psi0/T0^2 = 3.4 here)
settle: 1.0           # settling window after T0 [s]
observation: measured
reward: {vibration: 1.0, position: 1.0, rate: 1.0, effort: 0.01, divergence: 100.0, final: 0.0}
disturbance:
  noise: {}           # e.g. {tip_v: 0.01}: std relative to each signal's scale
  impulse_probability: 0.0
  impulse: 0.0        # [N s]
limits: {max_deflection: 0.1, observation_bound: 100.0, valid_strain: 0.01, valid_rotation: 0.3}
