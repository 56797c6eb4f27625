"""A trained agent as a policy: the SB3 model, its frozen observation normalisation and residual base.

`load_policy(path, config)` takes a run folder written by agents.train (model.zip,
vecnormalize.pkl, run.yaml) or the model.zip inside one, checks that the model's spaces match the
environment's, and returns an object with the SB3 `predict` signature that evaluates exactly
what was trained: normalise the observation with the saved statistics (frozen), ask the model
(deterministic), add the correction to the base policy's action if the run was residual. Its
`trained_on` is the env id that run.yaml records (`env`, id and version), so that an evaluation
on another id can warn (rotbeam_env.policy_registry.check_trained_on).

The policies shipped in agents/trained_policies/ are registered by name (entry points of the
group rotbeam_env.policies, pyproject.toml): `slew_flexible_ppo` below.
"""

from __future__ import annotations

import pickle
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from rotbeam_env.envs.config import EnvConfig

from .policies import make_policy
from .residual import composite_action


class PolicyLoadError(ValueError):
    """A model file that is missing, unreadable or does not match the environment."""


class TrainedPolicy:
    """A trained SB3 model with its frozen observation statistics and residual base; `trained_on`:
    the env id of its training run (None when the run folder does not record it)."""

    def __init__(
        self,
        model,
        obs_rms,
        clip_obs: float,
        epsilon: float,
        residual: dict | None,
        config: EnvConfig,
        trained_on: str | None = None,
    ):
        self.model, self.obs_rms, self.clip_obs, self.epsilon = model, obs_rms, clip_obs, epsilon
        self.trained_on = trained_on
        self.residual = residual
        self.base = make_policy(residual.get("base", "zv"), config) if residual else None
        self.scale = float(residual.get("scale", 0.2)) if residual else 0.0

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        return np.clip(
            (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon), -self.clip_obs, self.clip_obs
        ).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, np.float32)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        a, _ = self.model.predict(self.normalize(batch), deterministic=deterministic)
        a = np.asarray(a, np.float32).reshape(batch.shape[0], -1)
        if self.base is not None:  # `state` is the base's (the LQR's filter); the network is stateless
            b, state = self.base.predict(batch, state, episode_start=episode_start)
            a = composite_action(b, a, self.scale)
        else:
            a = np.clip(a, -1.0, 1.0)
        return (a[0] if single else a), state


def load_policy(path: str | Path, config: EnvConfig) -> TrainedPolicy:
    """The trained policy of a run folder (or its model.zip) for the environment `config` (module docstring)."""
    from stable_baselines3 import PPO, SAC

    p = Path(path)
    folder = p if p.is_dir() else p.parent
    model_file = p if p.is_file() else folder / "model.zip"
    if not model_file.exists():
        raise PolicyLoadError(f"policy {str(path)!r}: no model file {str(model_file)!r}")
    run_file = folder / "run.yaml"
    run = yaml.safe_load(run_file.read_text()) if run_file.exists() else {}
    algo = (run or {}).get("algo", "ppo")
    Algo = {"ppo": PPO, "sac": SAC}.get(algo)
    if Algo is None:
        raise PolicyLoadError(f"{run_file}: unknown algo {algo!r}")
    try:
        model = Algo.load(str(model_file), device="cpu")
    except Exception as exc:  # a zip that SB3 cannot read: say which file
        raise PolicyLoadError(f"policy {str(model_file)!r} cannot be loaded as a {algo.upper()} model: {exc}") from None
    from rotbeam_env.envs.core import Core

    obs_size = Core(config, 1).obs_size
    if model.observation_space.shape != (obs_size,) or model.action_space.shape != (1,):
        raise PolicyLoadError(
            f"policy {str(model_file)!r} does not match the environment: model spaces "
            f"obs {model.observation_space.shape}, action {model.action_space.shape}; env obs ({obs_size},), action (1,)"
        )
    obs_rms, clip_obs, eps = None, 10.0, 1e-8
    stats = folder / "vecnormalize.pkl"
    if stats.exists():
        with open(stats, "rb") as f:
            vn = pickle.load(f)  # a VecNormalize without its venv (SB3 pickles it so)
        if getattr(vn, "norm_obs", False):
            obs_rms, clip_obs, eps = vn.obs_rms, float(vn.clip_obs), float(vn.epsilon)
    return TrainedPolicy(model, obs_rms, clip_obs, eps, (run or {}).get("residual"), config, (run or {}).get("env"))


def shipped(name: str) -> Path:
    """The folder of the shipped run `name` (agents/trained_policies/NAME, package data of agents)."""
    return Path(str(resources.files("agents"))) / "trained_policies" / name


def slew_flexible_ppo(config: EnvConfig) -> TrainedPolicy:
    """Residual PPO on the LQR baseline, trained on rotbeam_env/SlewFlexible-v0 (shipped)."""
    return load_policy(shipped("slew_flexible_ppo"), config)
