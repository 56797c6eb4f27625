"""The registered environment ids, their config presets (configs/envs/) and time limits."""

from __future__ import annotations

#: Gymnasium id -> preset name (configs/envs/NAME.yaml). A changed plant, task or reward is a new
#: version of its id (the version history of rotbeam_env.envs.env.RotbeamEnv); the old versions
#: stay registered, so that what was measured or trained on them can be run again.
ENVS = {
    "rotbeam_env/Eq38-v0": "eq38_v0",
    "rotbeam_env/Eq38-v1": "eq38",
    "rotbeam_env/Slew-v0": "slew_v0",
    "rotbeam_env/Slew-v1": "slew",
    "rotbeam_env/SlewFlexible-v0": "slew_flexible_v0",
    "rotbeam_env/SlewFlexible-v1": "slew_flexible_v1",
    "rotbeam_env/SlewFlexible-v2": "slew_flexible",
    "rotbeam_env/SlewPayload-v0": "slew_payload_v0",
    "rotbeam_env/SlewPayload-v1": "slew_payload",
}


def max_episode_steps(preset: str) -> int:
    """Control intervals of an episode: the longest manoeuvre plus the settling window."""
    from rotbeam_env.envs.config import load_env_config

    return load_env_config(preset).max_episode_steps
