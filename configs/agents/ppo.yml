# PPO hyperparameters in the rl-zoo3 layout (one mapping per env id): used by `rotbeam train --algo ppo`
# and by `python -m rl_zoo3.train --algo ppo --env ID --gym-packages rotbeam_env --conf-file configs/agents/ppo.yml`.
# The agent learns a correction added to the LQR baseline's action (agents/residual.py, agents/lqr.py);
# the env's reward weights are raised on positioning so that the target is met to 1e-3 rad (docs/agents.md).
# v2: the co-rotational plant (the same settings as v1)
rotbeam_env/SlewFlexible-v2:
  n_envs: 32
  n_timesteps: !!float 1.2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: lqr
        scale: 0.1
  env_kwargs:
    config:
      reward: {vibration: 1.0, position: 300.0, rate: 300.0, effort: 0.001, divergence: 100.0, final: 3000.0}
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
# v1: the current plant; termination bound (a diverged episode is charged what it could still cost)
rotbeam_env/SlewFlexible-v1:
  n_envs: 32
  n_timesteps: !!float 1.2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: lqr
        scale: 0.1
  env_kwargs:
    config:
      reward: {vibration: 1.0, position: 300.0, rate: 300.0, effort: 0.001, divergence: 100.0, final: 3000.0}
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
# v0: the shipped policy's plant and reward rule
rotbeam_env/SlewFlexible-v0:
  n_envs: 32
  n_timesteps: !!float 1.2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: lqr
        scale: 0.1
  env_kwargs:
    config:
      reward: {vibration: 1.0, position: 300.0, rate: 300.0, effort: 0.001, divergence: 100.0, final: 3000.0, termination: none}
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
rotbeam_env/Slew-v0:
  n_envs: 16
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: zv
        scale: 0.2
  n_steps: 256
  batch_size: 512
  gamma: 0.99
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(log_std_init=-1.5)"
rotbeam_env/Eq38-v0:
  n_envs: 16
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: eq38
        scale: 0.2
  n_steps: 256
  batch_size: 512
  gamma: 0.99
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(log_std_init=-1.5)"
# SlewPayload-v0 from scratch: no classical base, the env's own reward (configs/envs/slew_payload.yaml).
# The payload is not observed; this feed-forward agent sees only the current measurements.
# Exploration is state-dependent (gSDE), so the noise is correlated over sde_sample_freq intervals: with
# independent noise per interval the hub angle at T0 (the double integral of the actions) barely varies,
# and a first run with it (log_std_init -1, gamma 0.995) turned the hub the wrong way within 4e5 steps.
# gamma 0.999: the positioning cost comes after T0, up to 180 intervals after the first actions.
rotbeam_env/SlewPayload-v0:
  n_envs: 16
  n_timesteps: !!float 1.2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 512
  batch_size: 1024
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.98
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"

# The same on SlewPayload-v1 (rebased modes at large deflection).
rotbeam_env/SlewPayload-v1:
  n_envs: 16
  n_timesteps: !!float 1.2e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 512
  batch_size: 1024
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.98
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
