# rotbeam_env/SlewFlexible-v2: rest-to-rest slewing of a slender composite arm whose first bending
# frequency is 2.1 Hz, so that vibration suppression is a real problem (docs/environments.md).
# v2 is v1 (slew_flexible_v1.yaml) on the co-rotational (geometrically exact) beam: valid by element strain
# and chord-relative rotation instead of tip deflection. It needs no membrane averaging: its axial strain is
# the chord stretch, so the 6-element mesh has no membrane locking (an Eq. 39 slew, psi0 0.3 rad, T0 1.5 s:
# within 1.1e-3 of the peak of 24 elements, 2.1e-4 at 12; the pointwise moderate energy at 6 elements: 35 %).
# 3.5 m long [0/0] AS4/3501 box, 10 x 30 mm mid-line, 1 mm wall, in-plane bending along the 10 mm side.
# The Eq. 39 law at T0 = 1.5 s leaves a residual tip vibration as large as its manoeuvre peak (near 1 % of L).
name: SlewFlexible-v2
plant:
  file: ../paper.yaml
  set:
    - beam.length=3.5
    - beam.hub_radius=0.35
    - beam.elements=6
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
limits: {max_deflection: 0.1, observation_bound: 100.0, valid_strain: 0.01, valid_rotation: 0.3}
