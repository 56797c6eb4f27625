# Residual PPO with a history window on SlewPayload-v0 (`rotbeam train --algo ppo --env rotbeam_env/SlewPayload-v0
# --config configs/agents/ppo_residual_lqr.yml`): the agent's action, clipped to +-0.2 of the range, is added to
# the payload-blind lqr baseline's (agents/residual.py), and the network sees the last 16 normalised
# observations (0.32 s, a third to two thirds of the first period over the payload range): enough strain-gauge
# history to tell the frequency, hence the payload. The env's own reward (configs/envs/slew_payload.yaml) with
# one override: the final-state weight. With the env's weights a final angle error of 1 mrad (the success
# bound) costs 18906 (0.001 / 1.25)^2 ~ 0.01 per interval, nothing against the vibration, and a first run
# (final 0) learned a correction with a steady part: the LQR (no integral action) then holds the hub 6.5 mrad
# off the target (median over 400 held-out episodes) and no episode succeeded. final 1e6 charges that
# offset 1e6 (0.0065 / 1.25)^2 = 27 at the episode's end, against about 7 for an episode's vibration.
rotbeam_env/SlewPayload-v0:
  n_envs: 16
  n_timesteps: !!float 7e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  frame_stack: 16
  env_kwargs:
    config:
      reward: {vibration: 1.0, position: 18906.0, rate: 234.0, effort: 0.01, divergence: 100.0, final: 1000000.0, termination: bound}
  env_wrapper:
    - agents.residual.ResidualAction:
        base: lqr
        scale: 0.2
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"

# The same on SlewPayload-v1 (rebased modes at large deflection).
rotbeam_env/SlewPayload-v1:
  n_envs: 16
  n_timesteps: !!float 7e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  frame_stack: 16
  env_kwargs:
    config:
      reward: {vibration: 1.0, position: 18906.0, rate: 234.0, effort: 0.01, divergence: 100.0, final: 1000000.0, termination: bound}
  env_wrapper:
    - agents.residual.ResidualAction:
        base: lqr
        scale: 0.2
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
