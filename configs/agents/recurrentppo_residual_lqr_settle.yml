# Residual RecurrentPPO on SlewPayload-v1 with the settling window weighted (`rotbeam train --algo recurrentppo
# --env rotbeam_env/SlewPayload-v1 --config configs/agents/recurrentppo_residual_lqr_settle.yml`): the residual
# on the payload-blind lqr baseline of recurrentppo_residual_lqr.yml (clipped to +-0.2 of the range, an LSTM
# for what the strain gauge has shown of the payload), trained on a reward in which the vibration after T0
# dominates. settle_vibration 1000 (agents/train.py, training reward only) makes the residual vibration about
# ten times the rest of an lqr episode's cost (0.11 per unit weight against 11.9 in all, measured on
# SlewPayload-v0's held-out episodes); final 1e6 keeps the hub on the target (ppo_residual_lqr.yml).
rotbeam_env/SlewPayload-v1:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  settle_vibration: 1000.0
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
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, lstm_hidden_size=64, enable_critic_lstm=True, net_arch=dict(pi=[64], vf=[64]))"
