"""A trained agent as a policy: the SB3 model, its frozen observation normalisation and residual base.

`load_policy(path, config)` takes a run folder written by agents.train (model.zip,
vecnormalize.pkl, run.yaml) or the model.zip inside one, checks that the model's spaces match the
environment's, and returns an object with the SB3 `predict` signature that evaluates exactly
what was trained: normalise the observation with the saved statistics (frozen), stack the last
`frame_stack` normalised observations if the run did (as VecFrameStack: oldest first, zeros before
an episode's first), ask the model (deterministic; a recurrent one carries its LSTM state), add the
correction to the base policy's action if the run was residual. The `state` that `predict` returns
is a dict of the parts it carries (the base's filter, the stacked history, the LSTM state). Its
`trained_on` is the env id that run.yaml records (`env`, id and version), so that an evaluation
on another id can warn (rotbeam_env.policy_registry.check_trained_on).

The policies shipped in agents/trained_policies/ are registered by name (entry points of the
group rotbeam_env.policies, pyproject.toml): `slew_flexible_ppo` and `slew_payload_recurrentppo` below.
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
        frame_stack: int = 1,
        recurrent: bool = False,
    ):
        self.model, self.obs_rms, self.clip_obs, self.epsilon = model, obs_rms, clip_obs, epsilon
        self.trained_on = trained_on
        self.frame_stack, self.recurrent = int(frame_stack), bool(recurrent)
        self.residual = residual
        self.base = make_policy(residual.get("base", "zv"), config) if residual else None
        self.scale = float(residual.get("scale", 0.2)) if residual else 0.0

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        return np.clip(
            (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon), -self.clip_obs, self.clip_obs
        ).astype(np.float32)

    def stacked(self, norm_obs: np.ndarray, history, episode_start) -> np.ndarray:
        """(N, frame_stack obs_size): the last frame_stack normalised observations of each row, oldest first,
        as VecFrameStack (the history of a row whose episode starts is zeros)."""
        n, d = norm_obs.shape
        if history is None or history.shape != (n, d * self.frame_stack):
            history = np.zeros((n, d * self.frame_stack), np.float32)
        else:
            history = history.copy()
            if episode_start is not None:
                history[np.asarray(episode_start, bool).reshape(n)] = 0.0
        history = np.roll(history, -d, axis=-1)
        history[:, -d:] = norm_obs
        return history

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, np.float32)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        n = batch.shape[0]
        state = dict(state) if isinstance(state, dict) else {}
        start = np.ones(n, bool) if episode_start is None and not state else episode_start
        x = self.normalize(batch)
        if self.frame_stack > 1:
            x = state["stack"] = self.stacked(x, state.get("stack"), start)
        if self.recurrent:
            starts = np.zeros(n, bool) if start is None else np.asarray(start, bool).reshape(n)
            a, state["lstm"] = self.model.predict(
                x, state=state.get("lstm"), episode_start=starts, deterministic=deterministic
            )
        else:
            a, _ = self.model.predict(x, deterministic=deterministic)
        a = np.asarray(a, np.float32).reshape(n, -1)
        if self.base is not None:  # the base's own state (the LQR's filter)
            b, state["base"] = self.base.predict(batch, state.get("base"), episode_start=start)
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
    if algo == "recurrentppo":
        from sb3_contrib import RecurrentPPO as Algo
    if Algo is None:
        raise PolicyLoadError(f"{run_file}: unknown algo {algo!r}")
    try:
        model = Algo.load(str(model_file), device="cpu")
    except Exception as exc:  # a zip that SB3 cannot read: say which file
        raise PolicyLoadError(f"policy {str(model_file)!r} cannot be loaded as a {algo.upper()} model: {exc}") from None
    from rotbeam_env.envs.core import Core

    stack = int((run or {}).get("frame_stack") or 1)
    obs_size = Core(config, 1).obs_size * stack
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
    return TrainedPolicy(
        model,
        obs_rms,
        clip_obs,
        eps,
        (run or {}).get("residual"),
        config,
        (run or {}).get("env"),
        frame_stack=stack,
        recurrent=algo == "recurrentppo",
    )


def shipped(name: str) -> Path:
    """The folder of the shipped run `name` (agents/trained_policies/NAME, package data of agents)."""
    return Path(str(resources.files("agents"))) / "trained_policies" / name


def slew_flexible_ppo(config: EnvConfig) -> TrainedPolicy:
    """Residual PPO on the LQR baseline, trained on rotbeam_env/SlewFlexible-v0 (shipped)."""
    return load_policy(shipped("slew_flexible_ppo"), config)


def slew_payload_recurrentppo(config: EnvConfig) -> TrainedPolicy:
    """Residual RecurrentPPO (an LSTM) on the LQR baseline, trained on rotbeam_env/SlewPayload-v1 (shipped)."""
    return load_policy(shipped("slew_payload_recurrentppo"), config)
