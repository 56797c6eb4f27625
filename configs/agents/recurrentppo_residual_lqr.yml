# Residual RecurrentPPO on SlewPayload-v0 (`rotbeam train --algo recurrentppo --env rotbeam_env/SlewPayload-v0
# --config configs/agents/recurrentppo_residual_lqr.yml`): the agent's action, clipped to +-0.2 of the range, is
# added to the payload-blind lqr baseline's (agents/residual.py), and an LSTM carries what the episode has shown
# of the payload (the frequency of the strain-gauge signal). Reward: the env's own with the final-state weight of
# ppo_residual_lqr.yml (1e6: without it a learned correction with a steady part holds the hub off the target).
rotbeam_env/SlewPayload-v0:
  n_envs: 16
  n_timesteps: !!float 5e5
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: lqr
        scale: 0.2
  env_kwargs:
    config:
      reward: {vibration: 1.0, position: 18906.0, rate: 234.0, effort: 0.01, divergence: 100.0, final: 1000000.0, termination: bound}
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, lstm_hidden_size=64, enable_critic_lstm=True, net_arch=dict(pi=[64], vf=[64]))"

# The same on SlewPayload-v1 (rebased modes at large deflection), the shipped policy's env.
rotbeam_env/SlewPayload-v1:
  n_envs: 16
  n_timesteps: !!float 5e5
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_wrapper:
    - agents.residual.ResidualAction:
        base: lqr
        scale: 0.2
  env_kwargs:
    config:
      reward: {vibration: 1.0, position: 18906.0, rate: 234.0, effort: 0.01, divergence: 100.0, final: 1000000.0, termination: bound}
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, lstm_hidden_size=64, enable_critic_lstm=True, net_arch=dict(pi=[64], vf=[64]))"
