# SAC hyperparameters in the rl-zoo3 layout (see ppo.yml).
# v2: the co-rotational plant (the same settings as v1)
rotbeam_env/SlewFlexible-v2:
  n_envs: 8
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: zv
        scale: 0.2
  env_kwargs:
    config:
      reward: {vibration: 1.0, position: 1000.0, rate: 100.0, effort: 0.001, divergence: 100.0}
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.005
  train_freq: 8
  gradient_steps: 8
  policy_kwargs: "dict(log_std_init=-2, net_arch=[64, 64])"
# v1: the current plant; termination bound (a diverged episode is charged what it could still cost)
rotbeam_env/SlewFlexible-v1:
  n_envs: 8
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: zv
        scale: 0.2
  env_kwargs:
    config:
      reward: {vibration: 1.0, position: 1000.0, rate: 100.0, effort: 0.001, divergence: 100.0}
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.005
  train_freq: 8
  gradient_steps: 8
  policy_kwargs: "dict(log_std_init=-2, net_arch=[64, 64])"
# v0: the shipped policy's plant and reward rule
rotbeam_env/SlewFlexible-v0:
  n_envs: 8
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: zv
        scale: 0.2
  env_kwargs:
    config:
      reward: {vibration: 1.0, position: 1000.0, rate: 100.0, effort: 0.001, divergence: 100.0, termination: none}
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.005
  train_freq: 8
  gradient_steps: 8
  policy_kwargs: "dict(log_std_init=-2, net_arch=[64, 64])"
rotbeam_env/Slew-v0:
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: zv
        scale: 0.2
  learning_starts: 2000
  train_freq: 8
  gradient_steps: 8
rotbeam_env/Eq38-v0:
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: eq38
        scale: 0.2
  learning_starts: 2000
  train_freq: 8
  gradient_steps: 8
# SlewPayload-v0 from scratch: no classical base, the env's own reward (configs/envs/slew_payload.yaml),
# rewards normalised (a diverged episode's termination bound is orders above a good episode's cost);
# gamma 0.995: the positioning cost comes after T0, up to 180 intervals after the first actions.
rotbeam_env/SlewPayload-v0:
  n_envs: 16
  n_timesteps: !!float 4e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  learning_rate: !!float 3e-4
  buffer_size: 600000
  batch_size: 256
  learning_starts: 8000
  gamma: 0.995
  tau: 0.005
  train_freq: 4
  gradient_steps: 8
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=[128, 128])"

# The same on SlewPayload-v1 (rebased modes at large deflection).
rotbeam_env/SlewPayload-v1:
  n_envs: 16
  n_timesteps: !!float 4e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  learning_rate: !!float 3e-4
  buffer_size: 600000
  batch_size: 256
  learning_starts: 8000
  gamma: 0.995
  tau: 0.005
  train_freq: 4
  gradient_steps: 8
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=[128, 128])"
