"""rotbeam_env: rotating nonlinear thin-walled composite beam (Piovan & Sampaio), batched; Gymnasium environments."""

from gymnasium.envs.registration import register

from rotbeam_env.envs.registration import ENVS, max_episode_steps

for _id, _preset in ENVS.items():
    register(
        id=_id,
        entry_point="rotbeam_env.envs.env:RotbeamEnv",
        vector_entry_point="rotbeam_env.envs.vector_env:RotbeamVectorEnv",
        max_episode_steps=max_episode_steps(_preset),
        kwargs={"preset": _preset},
    )
