# rotbeam_env/SlewFlexible-v0: the first plant of the slender composite arm, kept so that runs and
# policies made on it (agents/trained_policies/slew_flexible_ppo) are evaluated on what they were
# trained on. Its successor is rotbeam_env/SlewFlexible-v1 (slew_flexible_v1.yaml), the converged plant:
# here 8 elements with the paper's pointwise membrane strain, whose membrane locking leaves the
# non-linear peaks about 7 % low (benchmarks/mesh.py), and the end-of-step solve to rtol 1e-6
# (paper.yaml's default). Everything else is v1's (the version history of rotbeam_env.envs.env.RotbeamEnv).
# 3.5 m long [0/0] AS4/3501 box, 10 x 30 mm mid-line, 1 mm wall, in-plane bending along the 10 mm side;
# psi0 = 0.3 rad keeps the peaks near 1 % of the length (the validated range, docs/model.md).
name: SlewFlexible-v0
plant:
  file: ../paper.yaml
  set:
    - beam.length=3.5
    - beam.hub_radius=0.35
    - model.strain=full   # the moderate-rotation energy
    - beam.elements=8   # linear modes converged; non-linear peaks ~7 % low (membrane locking): benchmarks/mesh.py
    - section.width=0.01
    - section.height=0.03
    - section.wall=0.001
    - section.layup=[0, 0]
    - integrator.dt=0.02
task: {kind: slew, psi0: 0.3, T0: 1.5}
randomize:
  hub.k_v: {law: gamma, delta: 0.05}
  hub.k_theta: {law: gamma, delta: 0.05}
  beam.clamp_angle: {law: uniform, delta: 0.05}
  section.material.E1: {law: gamma, delta: 0.05}   # the ply modulus: uncertain plant frequencies
  task.T0: {law: uniform, delta: 0.1}
  task.psi0: {law: uniform, delta: 0.1}
control:
  dt: 0.02            # control interval [s] (25 per first-mode period)
  max_accel: 2.5      # [rad/s^2]: covers Eq. 39 (<= 1.3), cycloidal (<= 1.4) and ZVD (<= 1.8) over the task range
  record_dt: 0.01     # tip sampled every 10 ms for the metrics
settle: 2.0           # [s], four first-mode periods
observation: measured
reward: {vibration: 1.0, position: 1.0, rate: 1.0, effort: 0.01, divergence: 100.0, final: 0.0, termination: none}
disturbance:
  noise: {angle_error: 0.0001, rate: 0.0002, tip_v: 0.02, tip_v_dot: 0.02, root_strain: 0.02}  # hub encoder (30 urad, 0.1 mrad/s) vs strain gauges
  impulse_probability: 0.5
  impulse: 0.005      # [N s]: up to 4 mm of tip vibration (0.1 % of L; the manoeuvre peaks near 30 mm)
limits: {valid_deflection: 0.01, max_deflection: 0.1, observation_bound: 100.0}
