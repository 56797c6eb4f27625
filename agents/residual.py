"""Residual policies: a learned correction on top of a rule policy's feedforward.

The learned agent does not rediscover the slew from nothing: its action a in [-1, 1] is added,
scaled, to the action of a base rule policy (ZV input shaping by default),

    action = clip(base(obs) + scale a, -1, 1),

so that a zero correction already reaches the target with the base's residual vibration, and
learning spends its budget on what the base does not do. With the LQR base (agents/lqr.py) the
feedback also rejects the correction's own effect on the hub angle, so exploration does not
spoil the positioning. A stateful base (the LQR's Kalman filter) keeps its state between calls,
reset at every episode start.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from .policies import make_policy


def composite_action(base_action: np.ndarray, correction: np.ndarray, scale: float) -> np.ndarray:
    """clip(base + scale correction, -1, 1), float32, shapes (N, 1) or (1,)."""
    return np.clip(np.asarray(base_action, float) + scale * np.clip(correction, -1.0, 1.0), -1.0, 1.0).astype(
        np.float32
    )


class ResidualAction(gym.ActionWrapper):
    """Single-env wrapper (rl-zoo3's env_wrapper): the agent's action is a correction of `base`."""

    def __init__(self, env: gym.Env, base: str = "zv", scale: float = 0.2):
        super().__init__(env)
        if not 0 < float(scale) <= 2:
            raise ValueError(f"residual scale = {scale!r} is not admissible: must be in (0, 2]")
        self.base = make_policy(base, env.unwrapped.config)
        self.scale = float(scale)
        self._obs = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs, self._state, self._start = obs, None, True
        return obs, info

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(self.action(action))
        self._obs = obs
        return obs, r, term, trunc, info

    def action(self, action):
        # a stateful base (the LQR's Kalman filter) carries its state between calls
        base, self._state = self.base.predict(self._obs, self._state, episode_start=np.array([self._start]))
        self._start = False
        return composite_action(base, action, self.scale)


def residual_vec_env(venv, base: str, scale: float, config):
    """SB3 VecEnvWrapper doing the same on a vectorised env (the native adapter), observations unchanged."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class _Residual(VecEnvWrapper):
        def __init__(self):
            super().__init__(venv)
            self.base = make_policy(base, config)
            self.scale = float(scale)
            self._obs, self._state = None, None
            self._start = np.ones(venv.num_envs, bool)

        def reset(self):
            self._obs, self._state = self.venv.reset(), None
            self._start = np.ones(self.num_envs, bool)
            return self._obs

        def step_async(self, actions):
            b, self._state = self.base.predict(self._obs, self._state, episode_start=self._start)
            self._start = np.zeros(self.num_envs, bool)
            self.venv.step_async(composite_action(b, actions, self.scale))

        def step_wait(self):
            obs, r, done, infos = self.venv.step_wait()
            self._obs = obs  # after an episode end: the new episode's first observation
            self._start = np.asarray(done, bool).copy()
            return obs, r, done, infos

    return _Residual()
