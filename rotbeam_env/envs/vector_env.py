"""Natively vectorised environment: N beams stepped in one batched integrator call (a VectorEnv)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from rotbeam_env.envs.config import EnvConfig
from rotbeam_env.envs.core import Core
from rotbeam_env.envs.env import check_action, resolve_config


class RotbeamVectorEnv(VectorEnv):
    """`num_envs` episodes of RotbeamEnv in one batch (same spaces, rewards, info keys).

    Autoreset: `autoreset_mode` NEXT_STEP (Gymnasium's default: the step after an episode ends
    resets that sub-environment and returns its first observation, reward 0) or SAME_STEP (the
    reset happens in the ending step; its final observation and info are in
    `info["final_obs"]`, `info["final_info"]`). Truncation at `max_episode_steps` (from the
    registration, or the config's episode length). Info: a dict of arrays (num_envs,).
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        config: EnvConfig | str | Path | dict | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        preset: str = "slew_flexible",
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r} is not admissible: must be an integer >= 1")
        try:  # the enum, its value ("NextStep") or the snake-case name ("next_step")
            names = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}
            mode = names.get(str(autoreset_mode).lower(), None) if isinstance(autoreset_mode, str) else None
            mode = mode or AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(
                f"autoreset_mode = {autoreset_mode!r} is not admissible: must be one of "
                f"{[m.value for m in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)]}"
            ) from None
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode = {mode.value!r} is not supported: use next_step or same_step")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r} is not admissible: must be None or 'rgb_array'")
        self.config = resolve_config(config, preset)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.metadata = dict(self.metadata, autoreset_mode=mode)
        self.autoreset_mode = mode
        self.max_episode_steps = int(max_episode_steps or self.config.max_episode_steps)
        self.core = Core(self.config, self.num_envs, noise_blocks=True)  # (its generators are its own)
        b = self.config.limits.observation_bound
        self.single_observation_space = spaces.Box(-b, b, (self.core.obs_size,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.steps = np.zeros(self.num_envs, int)
        self._needs_reset = np.zeros(self.num_envs, bool)
        self._rngs = None
        self._renderer = None

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        """Reset every sub-environment (or those of options["reset_mask"]); options["params"] sets exact values.

        Sub-environment i has its own generator, seeded seed + i (or seed[i]) as SyncVectorEnv
        seeds its copies: the draws equal those of single environments seeded the same way."""
        options = dict(options or {})
        unknown = set(options) - {"params", "reset_mask"}
        if unknown:
            raise ValueError(f"reset options: unknown key(s) {sorted(unknown)}; valid: 'params', 'reset_mask'")
        mask = np.asarray(options.get("reset_mask", np.ones(self.num_envs, bool)), bool)
        if mask.shape != (self.num_envs,):
            raise ValueError(f"options['reset_mask'] has shape {mask.shape}: expected ({self.num_envs},)")
        if seed is not None or self._rngs is None:
            if seed is None or isinstance(seed, (int, np.integer)):
                seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
            else:
                seeds = list(seed)
                if len(seeds) != self.num_envs:
                    raise ValueError(f"seed has {len(seeds)} entries: expected num_envs = {self.num_envs}")
            reseed = mask if self._rngs is not None else np.ones(self.num_envs, bool)
            rngs = list(self._rngs or [None] * self.num_envs)
            for i in np.flatnonzero(reseed):  # a partial reset re-seeds only the sub-environments it resets
                rngs[i] = seeding.np_random(seeds[i])[0]
            self._rngs = rngs
        idx = np.flatnonzero(mask)
        self.core.reset(idx, self._rngs, options.get("params"))
        self.steps[idx] = 0
        self._needs_reset[idx] = False
        return self.core.observe(self._rngs), self._info()

    def step(self, actions):
        if not self.core.started.all():
            raise gym.error.ResetNeeded("step() called before reset(): call envs.reset() first")
        a = check_action(actions, self.num_envs, self.single_action_space)
        pending = self._needs_reset.copy()  # NEXT_STEP: these reset now instead of stepping
        reward, terminated = self.core.step(a)
        self.steps += 1
        truncated = (self.steps >= self.max_episode_steps) & ~terminated
        info = self._info()
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            go = np.flatnonzero(~pending)
            if go.size == self.num_envs:
                obs = self.core.observe(self._rngs, go)
            else:
                obs = np.zeros((self.num_envs,) + self.single_observation_space.shape, np.float32)
                obs[go] = self.core.observe(self._rngs, go)
            if pending.any():
                i = np.flatnonzero(pending)
                self.core.reset(i, self._rngs)
                self.steps[i] = 0
                obs[i] = self.core.observe(self._rngs, i)
                reward[i] = 0.0
                terminated[i] = truncated[i] = False
                fresh = self._info()
                for k in info:
                    info[k][i] = fresh[k][i]
            self._needs_reset = terminated | truncated
        else:
            obs = self.core.observe(self._rngs)
            done = terminated | truncated
            if done.any():
                i = np.flatnonzero(done)
                final_obs = np.empty(self.num_envs, dtype=object)
                for j in i:
                    final_obs[j] = obs[j].copy()
                info["final_info"] = {k: v.copy() for k, v in info.items()}
                info["final_obs"] = final_obs
                info["_final_obs"] = done.copy()
                info["_final_info"] = done.copy()
                self.core.reset(i, self._rngs)
                self.steps[i] = 0
                obs[i] = self.core.observe(self._rngs, i)
                fresh = self._info()
                for k in fresh:
                    info[k][i] = fresh[k][i]
        return obs, reward.astype(np.float64), terminated, truncated, info

    def _info(self) -> dict:
        return self.core.info()

    def metrics(self) -> dict[str, np.ndarray]:
        return self.core.metrics()

    def render(self):
        if self.render_mode != "rgb_array":
            gym.logger.warn("render() needs render_mode='rgb_array'")
            return None
        from rotbeam_env.envs.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.config, self.core.plant.model)
        c = self.core
        frames = []
        for j in range(self.num_envs):
            state = {
                "t": float(c.t[j]),
                "psi": float(c.plant.psi[j]),
                "target": float(c.target[j]),
                "q": c.plant.q()[j].copy(),
                "T0": float(c.T0[j]),
                "alpha": float(c.params["beam.clamp_angle"][j]),
            }
            frames.append(self._renderer.frame([state]))
        return tuple(frames)

    def close(self, **kwargs):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close(**kwargs)
