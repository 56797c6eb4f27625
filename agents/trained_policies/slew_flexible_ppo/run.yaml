algo: ppo
env: rotbeam_env/SlewFlexible-v0
seed: 0
timesteps: 1200000
n_envs: 32
hyperparams:
  n_envs: 32
  n_timesteps: 1200000.0
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  env_wrapper:
  - agents.residual.ResidualAction:
      base: lqr
      scale: 0.1
  env_kwargs:
    config:
      reward:
        vibration: 1.0
        position: 300.0
        rate: 300.0
        effort: 0.001
        divergence: 100.0
        final: 3000.0
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0001
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))
env_config:
  plant:
    beam:
      length: 3.5
      hub_radius: 0.35
      clamp_angle: 0.1
      elements: 8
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
      strain: full
    integrator:
      dt: 0.02
      rtol: 1.0e-06
      max_iter: 8
  task:
    kind: slew
    A: 5.0
    psi0: 0.3
    T0: 1.5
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
    task.T0:
      law: uniform
      delta: 0.1
    task.psi0:
      law: uniform
      delta: 0.1
  control:
    dt: 0.02
    max_accel: 2.5
    record_dt: 0.01
  settle: 2.0
  observation: measured
  reward:
    vibration: 1.0
    position: 300.0
    rate: 300.0
    effort: 0.001
    divergence: 100.0
    final: 3000.0
  disturbance:
    noise:
      angle_error: 0.0001
      rate: 0.0002
      tip_v: 0.02
      tip_v_dot: 0.02
      root_strain: 0.02
    impulse_probability: 0.5
    impulse: 0.005
  limits:
    valid_deflection: 0.01
    max_deflection: 0.1
    observation_bound: 100.0
residual:
  base: lqr
  scale: 0.1
normalize:
  norm_obs: true
  norm_reward: true
eval_seed: 1000000
versions:
  python: 3.11.7
  numpy: 2.4.6
  torch: 2.13.0+cpu
  stable_baselines3: 2.9.2
  gymnasium: 1.4.0
  git_commit: 57d99ebc9e90ab84f368b3dde1eaadc55c6b5a96
