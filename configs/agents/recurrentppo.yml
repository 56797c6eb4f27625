# RecurrentPPO (sb3-contrib: an LSTM policy) hyperparameters in the rl-zoo3 layout (see ppo.yml):
# `rotbeam train --algo recurrentppo --env ID`, or rl-zoo3 with `--algo ppo_lstm --conf-file configs/agents/recurrentppo.yml`.
# SlewPayload-v0 from scratch: no classical base, the env's own reward (configs/envs/slew_payload.yaml).
# The tip payload is drawn per episode and not observed; the LSTM can infer it from the history of the
# hub encoder and the root strain gauge (its first frequency falls from 2.12 to 0.93 Hz over the range).
# Exploration and discount as the feed-forward PPO (ppo.yml: gSDE, gamma 0.999).
rotbeam_env/SlewPayload-v0:
  n_envs: 16
  n_timesteps: !!float 8e5
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.999
  gae_lambda: 0.98
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: "dict(log_std_init=-2.0, lstm_hidden_size=64, enable_critic_lstm=True, net_arch=dict(pi=[64], vf=[64]))"

# The same on SlewPayload-v1 (rebased modes at large deflection).
rotbeam_env/SlewPayload-v1:
  n_envs: 16
  n_timesteps: !!float 8e5
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.999
  gae_lambda: 0.98
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 16
  policy_kwargs: "dict(log_std_init=-2.0, lstm_hidden_size=64, enable_critic_lstm=True, net_arch=dict(pi=[64], vf=[64]))"
