# rotbeam_env/SlewPayload-v0 (superseded by SlewPayload-v1, configs/envs/slew_payload.yaml, which rebases
# the modes at large deflection; kept for the policies trained on it): large, fast rest-to-rest slews of the slender arm of SlewFlexible-v1
# carrying an unknown tip payload, on the geometrically exact co-rotational beam (docs/environments.md).
# 3.5 m [0/0] AS4/3501 box, 10 x 30 mm mid-line, 1 mm wall (0.389 kg), 6 elements; the co-rotational
# energy needs no membrane averaging (its chord stretch is exact).
# The payload is drawn per episode, m_p ~ U[0, 0.4] kg (0 to about the beam's own mass), and is not
# observed: the first bending frequency falls from 2.12 Hz (no payload) to 0.93 Hz (0.4 kg), a factor
# 2.28 (fem.modal on the non-rotating arm, hub springs at their means; the clamped Euler-Bernoulli
# beam with the same tip body gives 2.284: tests/envs/test_slew_payload.py).
# The manoeuvre time follows the drawn target: T0 = T0_ratio x 2 sqrt(psi0 / max_accel), T0_ratio in
# [1.2, 1.8], so the acceleration limit binds (a smooth profile needs pi/2 / T0_ratio^2 of it).
name: SlewPayload-v0
plant:
  file: ../paper.yaml
  set:
    - beam.length=3.5
    - beam.hub_radius=0.35
    - beam.elements=6
    - model.strain=corotational
    - section.width=0.01
    - section.height=0.03
    - section.wall=0.001
    - section.layup=[0, 0]
    - integrator.dt=0.02       # the control interval: bang-bang slews within 1.3 % of the peak of scipy Radau
                               # (0.3 % at mid range); shorter steps fail to solve at large deflection
    - integrator.rtol=1.0e-4
    - payload.mass=0.2         # the mean payload [kg]; its inertia follows payload_gyration
payload_gyration: 0.035        # [m]: J_p = m_p k^2, a solid disc of 50 mm radius (k = r / sqrt(2))
task: {kind: slew, psi0: 1.25, T0_ratio: 1.5}
randomize:
  hub.k_v: {law: gamma, delta: 0.05}
  hub.k_theta: {law: gamma, delta: 0.05}
  beam.clamp_angle: {law: uniform, delta: 0.05}
  section.material.E1: {law: gamma, delta: 0.05}
  task.psi0: {law: uniform, delta: 0.3464101615137755}      # U[0.5, 2.0] rad: 0.75 / (1.25 sqrt(3))
  task.T0_ratio: {law: uniform, delta: 0.11547005383792516}  # U[1.2, 1.8]: 0.3 / (1.5 sqrt(3))
  payload.mass: {law: uniform, delta: 0.5773502691896258}   # 1/sqrt(3): U[0, 0.4] kg
control:
  dt: 0.02            # control interval [s]
  max_accel: 2.0      # [rad/s^2]: bang-bang slews of 0.5-2 rad take 1.0-2.0 s
  record_dt: 0.01     # tip sampled every 10 ms for the metrics
settle: 4.5           # [s]: four first-mode periods of the heaviest payload (0.93 Hz: 1.08 s)
observation:          # a real arm's sensors: hub encoder, root strain gauge; the tip is not observed
  mode: measured
  signals: [angle_error, rate, time_left, root_strain, target, T0, last_action]
# Every term weighs a tip displacement against v_s = 1 % of L (order-one scaling, rotbeam_env.envs.rewards):
# position ((R0 + L) psi_s / v_s)^2 = (3.85 x 1.25 / 0.035)^2, the hub's angle error seen at the tip; rate
# ((R0 + L) rate_s / (v_s omega_1))^2 = (3.85 x 1.054 / (0.035 x 7.58))^2, the tip speed it causes against
# the vibration's speed scale (rate_s = 2 psi_s / T_s, omega_1 at the mean payload).
reward: {vibration: 1.0, position: 18906.0, rate: 234.0, effort: 0.01, divergence: 100.0, final: 0.0, termination: bound}
disturbance:
  noise: {angle_error: 0.000024, rate: 0.000095, root_strain: 0.02}  # encoder 30 urad, 0.1 mrad/s; strain gauge 2 %
  impulse_probability: 0.0
  impulse: 0.0
limits:
  valid_deflection: 0.01     # (the moderate-rotation energies' limit; this env's validity is valid_strain, valid_rotation)
  max_deflection: 0.06       # |tip_v| > 6 % of L (21 cm) ends an episode; the integrator's solve stops
                             # converging at 6.3-7.4 % on this arm (full-acceleration slews, measured)
  observation_bound: 100.0
  valid_strain: 0.01         # co-rotational validity: 1 % axial strain, 0.3 rad end rotation relative to the chord
  valid_rotation: 0.3
  settle_tip: 0.001          # settled: |tip_v| <= 3.5 mm and |psi* - psi| <= 1 mrad (3.85 mm at the tip)
  settle_angle: 0.001
  strain_allowable: 0.00025  # a chosen level under the root strain at the deflection end (2.7e-4 quasi-
                             # statically): it counts the near misses; 0.4 kg at full acceleration: 3.0e-4
