algo: recurrentppo
env: rotbeam_env/SlewPayload-v1
seed: 0
timesteps: 150000
n_envs: 16
hyperparams:
  n_envs: 16
  n_timesteps: 500000.0
  policy: MlpLstmPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  env_wrapper:
  - agents.residual.ResidualAction:
      base: lqr
      scale: 0.2
  env_kwargs:
    config:
      reward:
        vibration: 1.0
        position: 18906.0
        rate: 234.0
        effort: 0.01
        divergence: 100.0
        final: 1000000.0
        termination: bound
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 0.0001
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: dict(log_std_init=-2.0, lstm_hidden_size=64, enable_critic_lstm=True,
    net_arch=dict(pi=[64], vf=[64]))
env_config:
  plant:
    beam:
      length: 3.5
      hub_radius: 0.35
      clamp_angle: 0.1
      elements: 6
    section:
      type: box
      width: 0.01
      height: 0.03
      wall: 0.001
      layup:
      - 0.0
      - 0.0
      material: AS4/3501
      shear_coefficient: energy
    hub:
      k_v: auto
      k_theta: auto
    damping:
      zeta:
      - 0.01
      - 0.01
    model:
      nonlinear: true
      strain: corotational
      membrane: point
    integrator:
      dt: 0.02
      rtol: 0.0001
      max_iter: 8
      rebase_angle: 0.02
    payload:
      mass: 0.2
      inertia: 0.00024500000000000005
  task:
    kind: slew
    A: 5.0
    psi0: 1.25
    T0: 2.0
    T0_ratio: 1.5
  randomize:
    hub.k_v:
      law: gamma
      delta: 0.05
    hub.k_theta:
      law: gamma
      delta: 0.05
    beam.clamp_angle:
      law: uniform
      delta: 0.05
    section.material.E1:
      law: gamma
      delta: 0.05
    task.psi0:
      law: uniform
      delta: 0.3464101615137755
    task.T0_ratio:
      law: uniform
      delta: 0.11547005383792516
    payload.mass:
      law: uniform
      delta: 0.5773502691896258
  control:
    dt: 0.02
    max_accel: 2.0
    record_dt: 0.01
  settle: 4.5
  observation:
    mode: measured
    signals:
    - angle_error
    - rate
    - time_left
    - root_strain
    - target
    - T0
    - last_action
  reward:
    vibration: 1.0
    position: 18906.0
    rate: 234.0
    effort: 0.01
    divergence: 100.0
    final: 1000000.0
    termination: bound
  disturbance:
    noise:
      angle_error: 2.4e-05
      rate: 9.5e-05
      root_strain: 0.02
    impulse_probability: 0.0
    impulse: 0.0
  limits:
    valid_deflection: 0.01
    max_deflection: 0.06
    observation_bound: 100.0
    valid_strain: 0.01
    valid_rotation: 0.3
    settle_tip: 0.001
    settle_angle: 0.001
    strain_allowable: 0.00025
  payload_gyration: 0.035
residual:
  base: lqr
  scale: 0.2
frame_stack: 1
normalize:
  norm_obs: true
  norm_reward: true
eval_seed: 1000000
versions:
  python: 3.11.7
  numpy: 2.4.6
  torch: 2.13.0+cpu
  stable_baselines3: 2.9.2
  sb3_contrib: 2.9.2
  gymnasium: 1.4.0
  git_commit: e4e58aca25409cdc9f4e2ae42606c3fd434c03c5
