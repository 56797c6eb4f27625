# rotbeam_env/SlewFlexible-v1: rest-to-rest slewing of a slender composite arm whose first bending
# frequency is 2.1 Hz, so that vibration suppression is a real problem (docs/environments.md).
# Succeeded by SlewFlexible-v2 (slew_flexible.yaml: the co-rotational beam).
# v1 is v0 (slew_flexible_v0.yaml) on the converged plant: 6 elements, averaged membrane, rtol 1e-4.
# 3.5 m long [0/0] AS4/3501 box, 10 x 30 mm mid-line, 1 mm wall, in-plane bending along the 10 mm side.
# The Eq. 39 law at T0 = 1.5 s leaves a residual tip vibration as large as its manoeuvre peak;
# psi0 = 0.3 rad keeps the peaks near 1 % of the length (the validated range, docs/model.md).
name: SlewFlexible-v1
plant:
  file: ../paper.yaml
  set:
    - beam.length=3.5
    - beam.hub_radius=0.35
    - model.strain=full        # the moderate-rotation energy (v2: the co-rotational one)
    - beam.elements=6
    - model.membrane=average   # element-mean membrane strain: converged to 0.2 % at 6 elements (8 pointwise ones: peaks 7 % low, membrane locking; benchmarks/mesh.py)
    - section.width=0.01
    - section.height=0.03
    - section.wall=0.001
    - section.layup=[0, 0]
    - integrator.dt=0.02
    - integrator.rtol=1.0e-4   # the end-of-step solve's error well under 1 % of the 20 ms step's truncation error (docs/environments.md)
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
reward: {vibration: 1.0, position: 1.0, rate: 1.0, effort: 0.01, divergence: 100.0, final: 0.0}
disturbance:
  noise: {angle_error: 0.0001, rate: 0.0002, tip_v: 0.02, tip_v_dot: 0.02, root_strain: 0.02}  # hub encoder (30 urad, 0.1 mrad/s) vs strain gauges
  impulse_probability: 0.5
  impulse: 0.005      # [N s]: up to 4 mm of tip vibration (0.1 % of L; the manoeuvre peaks near 30 mm)
limits: {valid_deflection: 0.01, max_deflection: 0.1, observation_bound: 100.0}
