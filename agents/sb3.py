"""Stable-Baselines3 adapter: the native RotbeamVectorEnv as an SB3 VecEnv (one batched step, no copies of envs).

    venv = make_sb3_env("rotbeam_env/SlewFlexible-v0", n_envs=64, seed=0)
    model = PPO("MlpPolicy", venv).learn(100_000)

SB3 conventions (as DummyVecEnv): `reset()` returns the observations only and uses the seeds of
`seed()` (then forgets them), `step_wait()` returns (obs, rewards, dones, infos) with
dones = terminated | truncated, the sub-environments auto-reset in the ending step, and
`infos[i]` is a dict holding that sub-environment's scalar info entries of the step (parameters,
flags, signals, running metrics, as Python floats and bools; for an ending episode those of its
last step, not of the new episode: the new episode's are in `reset_infos[i]`),
`"TimeLimit.truncated"` = truncated and not terminated, and at an episode end
`"terminal_observation"` (the last observation of the episode). Spaces are the single spaces.
Normalisation (VecNormalize) and episode statistics (VecMonitor) are the caller's wrappers.

Stable-Baselines3 is imported here only (never from rotbeam_env).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from rotbeam_env.envs.vector_env import RotbeamVectorEnv

#: Keys of the SAME_STEP info dict that are not per-environment scalars.
_AUTORESET_KEYS = ("final_obs", "_final_obs", "final_info", "_final_info")


def _scalar_infos(info: dict, n: int) -> list[dict[str, Any]]:
    """A dict of (n,) arrays -> n dicts of Python scalars (floats and bools)."""
    cols = {k: np.asarray(v).tolist() for k, v in info.items() if k not in _AUTORESET_KEYS and not k.startswith("_")}
    return [{k: c[i] for k, c in cols.items()} for i in range(n)]


class RotbeamSB3VecEnv(VecEnv):
    """An SB3 VecEnv over a RotbeamVectorEnv with autoreset_mode SAME_STEP.

    `env_id_or_vector_env`: a registered id (e.g. "rotbeam_env/SlewFlexible-v0"; built with
    gym.make_vec(id, num_envs, vectorization_mode="vector_entry_point",
    autoreset_mode=AutoresetMode.SAME_STEP, **kwargs), kwargs such as config=..., max_episode_steps=...,
    render_mode=...) or an existing RotbeamVectorEnv (possibly inside gymnasium vector
    wrappers) created with autoreset_mode="same_step"; `num_envs` must then be None or equal
    its num_envs. `seed`: as `seed(seed)`, used by the first `reset()` (env i gets seed + i,
    as single environments seeded so).

    `get_attr(name)` gives per sub-environment: `observation_space`, `action_space` (the single
    spaces), `np_random` (its generator), `steps` (its step count); any other attribute is the
    vector env's (shared: `render_mode`, `config`, `spec`, `metadata`, ...). `env_method(name)`
    calls the vector env's method once for the whole batch and splits results that are per
    environment ((num_envs,) arrays or sequences, dicts of them, e.g. "metrics"); other results
    are repeated. `set_attr` sets a shared attribute (all indices only).
    """

    def __init__(
        self,
        env_id_or_vector_env: str | gym.vector.VectorEnv,
        num_envs: int | None = None,
        seed: int | None = None,
        **kwargs: Any,
    ):
        if isinstance(env_id_or_vector_env, str):
            n = 1 if num_envs is None else num_envs
            venv = gym.make_vec(
                env_id_or_vector_env,
                num_envs=n,
                vectorization_mode="vector_entry_point",
                autoreset_mode=AutoresetMode.SAME_STEP,
                **kwargs,
            )
        elif isinstance(env_id_or_vector_env, gym.vector.VectorEnv):
            if kwargs:
                raise ValueError(
                    f"keyword arguments {sorted(kwargs)} are only for building from an id; got an existing vector env"
                )
            venv = env_id_or_vector_env
            if num_envs is not None and num_envs != venv.num_envs:
                raise ValueError(f"num_envs = {num_envs!r} does not match the vector env's num_envs = {venv.num_envs}")
        else:
            raise TypeError(
                f"expected a registered id or a RotbeamVectorEnv, got {type(env_id_or_vector_env).__name__}"
            )
        if not isinstance(venv.unwrapped, RotbeamVectorEnv):
            raise TypeError(f"expected a RotbeamVectorEnv, got {type(venv.unwrapped).__name__}")
        mode = venv.metadata.get("autoreset_mode", venv.unwrapped.autoreset_mode)
        if mode != AutoresetMode.SAME_STEP:
            raise ValueError(
                f"the vector env's autoreset_mode is {getattr(mode, 'value', mode)!r}: "
                "create it with autoreset_mode=AutoresetMode.SAME_STEP ('SameStep')"
            )
        self.venv = venv
        self.actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        if seed is not None:
            self.seed(seed)

    # -- reset / step ------------------------------------------------------------------------------
    def reset(self) -> VecEnvObs:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        groups: dict[Any, list[int]] = {}
        for i, opt in enumerate(self._options):  # sub-environments with equal options reset together
            groups.setdefault(repr(sorted((opt or {}).items())), []).append(i)
        obs = np.zeros((self.num_envs,) + self.observation_space.shape, self.observation_space.dtype)
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        first = True
        for idx in groups.values():
            opt = dict(self._options[idx[0]] or {})
            if "reset_mask" in opt:
                raise ValueError("options['reset_mask'] is set by the adapter: pass per-environment options instead")
            if len(groups) > 1:
                mask = np.zeros(self.num_envs, bool)
                mask[idx] = True
                opt["reset_mask"] = mask
            # the seeds (all generators) go with the first call; later groups keep them
            o, info = self.venv.reset(seed=seeds if first else None, options=opt or None)
            first = False
            obs[idx] = o[idx]
            per = _scalar_infos(info, self.num_envs)
            for i in idx:
                infos[i] = per[i]
        self.reset_infos = infos
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self.actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self.actions is None:
            raise RuntimeError("step_wait() without step_async(): call step_async(actions) first")
        actions, self.actions = self.actions, None
        obs, reward, terminated, truncated, info = self.venv.step(actions)
        terminated, truncated = np.asarray(terminated, bool), np.asarray(truncated, bool)
        dones = terminated | truncated
        infos = _scalar_infos(info, self.num_envs)
        if dones.any():
            final = _scalar_infos(info["final_info"], self.num_envs)
            for i in np.flatnonzero(dones):
                self.reset_infos[i] = infos[i]  # the new episode's
                infos[i] = final[i]  # the ending step's
                infos[i]["terminal_observation"] = np.asarray(info["final_obs"][i])
        for i in range(self.num_envs):
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return np.asarray(obs), np.asarray(reward, np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    # -- attributes and methods --------------------------------------------------------------------
    def _get(self, name: str) -> Any:
        try:
            return getattr(self.venv, name)
        except AttributeError:
            return getattr(self.venv.unwrapped, name)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = list(self._get_indices(indices))
        if attr_name == "observation_space":
            return [self.venv.single_observation_space for _ in idx]
        if attr_name == "action_space":
            return [self.venv.single_action_space for _ in idx]
        if attr_name == "np_random":
            rngs = self.venv.unwrapped._rngs
            return [None if rngs is None else rngs[i] for i in idx]
        if attr_name == "steps":
            return [int(self.venv.unwrapped.steps[i]) for i in idx]
        value = self._get(attr_name)
        return [value for _ in idx]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        idx = sorted(set(self._get_indices(indices)))
        if idx != list(range(self.num_envs)):
            raise ValueError(
                f"set_attr({attr_name!r}) on indices {idx}: the batch's attributes are shared, "
                "set them for all environments (indices=None)"
            )
        setattr(self.venv.unwrapped, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        idx = list(self._get_indices(indices))
        result = self._get(method_name)(*method_args, **method_kwargs)
        n = self.num_envs

        def per_env(v) -> bool:
            return (isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == n) or (
                isinstance(v, (list, tuple)) and len(v) == n
            )

        if isinstance(result, dict) and result and all(per_env(v) for v in result.values()):
            cols = {
                k: (v.tolist() if isinstance(v, np.ndarray) and v.ndim == 1 else list(v)) for k, v in result.items()
            }
            return [{k: c[i] for k, c in cols.items()} for i in idx]
        if per_env(result):
            return [result[i] for i in idx]
        return [result for _ in idx]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        # the sub-environments are rows of one batch, never gym.Wrapper instances
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            gym.logger.warn(f"the render mode is {self.render_mode!r}: get_images() needs 'rgb_array'")
            return [None] * self.num_envs
        frames = self.venv.render()
        return [None] * self.num_envs if frames is None else list(frames)

    def render(self, mode: str | None = None) -> np.ndarray | None:
        return super().render(mode=mode)


def make_sb3_env(env_id: str, n_envs: int, seed: int | None, config=None, **kwargs: Any) -> RotbeamSB3VecEnv:
    """The SB3 adapter over `n_envs` batched episodes of `env_id` (config: as gym.make's), seeded.

    No wrapper is added: normalisation (VecNormalize) and monitoring (VecMonitor) are the caller's."""
    if config is not None:
        kwargs["config"] = config
    return RotbeamSB3VecEnv(env_id, num_envs=n_envs, seed=seed, **kwargs)
