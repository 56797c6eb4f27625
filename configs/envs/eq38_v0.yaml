# rotbeam_env/Eq38-v0 (succeeded by Eq38-v1, eq38.yaml: the co-rotational beam): the Eq. 38 manoeuvre on the paper's beam (A random; ends at 4 s; target 4 A).
# Means and dispersions of Fig. 4 (delta 0.05 on k_v, k_theta, alpha, A). Units SI.
name: Eq38-v0
plant: {file: ../paper.yaml, set: [model.strain=full]}  # the moderate-rotation energy of v0
task: {kind: eq38, A: 5.0}                 # acceleration amplitude [rad/s^2]
randomize:
  hub.k_v: {law: gamma, delta: 0.05}
  hub.k_theta: {law: gamma, delta: 0.05}
  beam.clamp_angle: {law: uniform, delta: 0.05}
  task.A: {law: uniform, delta: 0.05}
control:
  dt: 0.01            # [s]; 2 s and 4 s are on the grid, so Eq. 38 is held exactly
  max_accel: 10.0     # [rad/s^2]: A reaches 5.43
settle: 1.0           # [s]
observation: measured
reward: {vibration: 1.0, position: 1.0, rate: 1.0, effort: 0.01, divergence: 100.0, final: 0.0, termination: none}
disturbance: {noise: {}, impulse_probability: 0.0, impulse: 0.0}
limits: {valid_deflection: 0.01, max_deflection: 0.1, observation_bound: 100.0}
