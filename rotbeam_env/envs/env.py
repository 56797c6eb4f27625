"""The Gymnasium environment: rest-to-rest positioning of the hub of a flexible rotating beam."""
from __future__ import annotations

import math

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rotbeam_env.envs.core import METRICS, Core
from rotbeam_env.envs.config import EnvConfig, load_env_config


def resolve_config(config: EnvConfig | str | Path | dict | None, default: str) -> EnvConfig:
    """An EnvConfig from an EnvConfig, a YAML path or a configs/envs name, or a dict of overrides of `default`."""
    if isinstance(config, EnvConfig):
        return config
    if config is None:
        return load_env_config(default)
    if isinstance(config, dict):
        return load_env_config(default, config)
    return load_env_config(config)


def check_action(action, batch: int | None, space: spaces.Box) -> np.ndarray:
    """Validate an action (shape (1,) or, batched, (B, 1)); finite values outside [-1, 1] are clipped."""
    if batch is None and type(action) is np.ndarray and action.shape == (1,):  # the common case, cheaply
        x = float(action[0])
        if math.isfinite(x):
            return np.array([min(max(x, -1.0), 1.0)])
    a = np.asarray(action, dtype=float)
    want = space.shape if batch is None else (batch,) + space.shape
    if a.shape != want and not (batch is None and a.shape == ()) and not (batch is not None and a.shape == (batch,)):
        raise ValueError(f"action has shape {a.shape}: expected {want} (the normalised hub acceleration)")
    if not np.isfinite(a).all():
        raise ValueError(f"action = {a.tolist()} is not admissible: must be finite numbers in [-1, 1]")
    return np.minimum(np.maximum(a.reshape(-1), -1.0), 1.0)  # (np.clip's dispatch costs as much again)


class RotbeamEnv(gym.Env):
    """
    ## Description

    A thin-walled composite box beam is clamped, through two hub springs and at an angle alpha,
    to a hub that the controller drives kinematically (Piovan & Sampaio; `physics.md` is the
    model: the shear-deformable, geometrically non-linear finite-element beam of Eq. 28). The task
    is rest-to-rest positioning: turn the hub from psi = 0 to the target psi* by the manoeuvre
    time T0 and leave the beam at rest there, vibrating as little as possible.
    Task kinds: `slew` (psi* = psi0 in T0, the Eq. 39 parameters) and `eq38` (the Eq. 38
    manoeuvre: psi* = 4 A, T0 = 4 s). Each episode draws the plant's uncertain parameters (hub
    springs k_v, k_theta with gamma laws, clamping angle alpha uniform, optionally section
    constants such as the ply modulus E1) and the task's from the maximum-entropy laws.

    ## Action Space

    `Box(-1, 1, (1,), float32)`: the hub angular acceleration divided by `control.max_accel`
    [rad/s^2], held over one control interval `control.dt` (zero-order hold; the integrator
    sub-steps inside). Finite values outside [-1, 1] are clipped; non-finite ones raise.

    ## Observation Space

    `Box(-bound, bound, (9,), float32)` (`limits.observation_bound`, values clipped), measured
    signals scaled to order one by the nominal plant and task:

    | # | observation | scale |
    |---|---|---|
    | 0 | angle error psi* - psi | psi_s: mean target |
    | 1 | hub rate psi' | 2 psi_s / T_s (peak of the triangular rate profile) |
    | 2 | time left T0 - t | T_s: mean manoeuvre time |
    | 3 | tip lateral displacement v(L) (beam frame) | 1 % of L |
    | 4 | tip lateral velocity | 1 % of L times omega_1 (nominal first frequency) |
    | 5 | root bending strain c theta'(0) | its value for a 1 % L static tip deflection |
    | 6 | target psi* | psi_s |
    | 7 | manoeuvre time T0 | T_s |
    | 8 | last action | - |

    `observation: full` appends the tip contributions of the first four modes (displacement and
    velocity, 8 more entries): the modal state, for research. `disturbance.noise` adds Gaussian
    noise (std relative to the scale) to the angle, rate, tip and strain signals.

    ## Rewards

    Per control interval, with every signal scaled as above (`rotbeam_env.envs.rewards`):
    `r = -(dt / T_s) [w_vib v^2 + w_pos e^2 [t > T0] + w_rate psi'^2 [t > T0] + w_eff a^2] - w_div [diverged]
    - w_final (e^2 + psi'^2) [last interval]`. Weights in `reward` of the env config.

    ## Starting State

    Hub at rest at psi = 0, beam undeformed at rest; parameters drawn with `self.np_random`
    (or set exactly by `reset(options={"params": {...}})`, keys as in `info`).

    ## Episode End

    Terminated when the integration fails or diverges, or the tip deflection exceeds
    `limits.max_deflection` L: `info["diverged"] = True` (never an exception mid-rollout).
    Truncated by the registered time limit, the longest manoeuvre plus `settle` seconds.
    `info["valid"]` turns False once |v(L)| exceeds `limits.valid_deflection` L (the model's
    accurate range, physics.md §5).

    ## Information

    `info` echoes the parameters used (`task.*`, `hub.k_v`, `hub.k_theta`, `beam.clamp_angle`,
    random section keys), physical signals (`t`, `psi`, `psi_dot`, `tip_v` [m], `tip_v_dot`,
    `root_strain`), flags and the running reward-independent metrics of product.md
    (`final_angle_error`, `final_rate_error`, `residual_rms`, `residual_peak`,
    `peak_tip_deflection`, `peak_root_strain`).

    ## Arguments

    `gym.make("rotbeam_env/SlewFlexible-v0", config=None, render_mode=None)`: `config` is an
    EnvConfig, a YAML path or name under configs/envs/, or a dict of overrides of the registered
    config `preset` (configs/envs/PRESET.yaml; e.g. `{"disturbance": {"impulse_probability": 0}}`).

    ## Version History

    * v0: initial version. SlewFlexible-v0's plant (2026-12-13, before any release): 6 elements with
      the element-mean membrane strain, converged to 0.2 % (it had 8 elements with the pointwise strain,
      whose membrane locking made the non-linear response 7 % too stiff; benchmarks/mesh.py). Its
      end-of-step solve to rtol 1e-4 instead of 1e-6 (2026-12-13, before any release): the solve's
      error, 5.5e-5 of the peak, is 0.3 % of the 20 ms step's own (README "Environments").
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 25}

    def __init__(self, config: EnvConfig | str | Path | dict | None = None, render_mode: str | None = None,
                 preset: str = "slew_flexible"):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r} is not admissible: must be None or one of {self.metadata['render_modes']}")
        self.config = resolve_config(config, preset)
        self.render_mode = render_mode
        self.core = Core(self.config, 1)
        b = self.config.limits.observation_bound
        self.observation_space = spaces.Box(-b, b, (self.core.obs_size,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.metadata = dict(self.metadata, render_fps=max(1, int(round(1.0 / self.config.control.dt))))
        self._renderer = None
        self._trace: list = []

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"params"}
        if unknown:
            raise ValueError(f"reset options: unknown key(s) {sorted(unknown)}; valid: 'params'")
        self.core.reset([0], [self.np_random], options.get("params"))
        self._trace = [self._frame_state()]
        if self.render_mode == "human":
            self.render()
        return self.core.observe([self.np_random])[0], self._info()

    def step(self, action):
        if not self.core.started[0]:
            raise gym.error.ResetNeeded("step() called before reset(): call env.reset() first")
        a = check_action(action, None, self.action_space)
        reward, terminated = self.core.step(a)
        obs = self.core.observe([self.np_random])[0]
        self._trace.append(self._frame_state())
        if self.render_mode == "human":
            self.render()
        return obs, float(reward[0]), bool(terminated[0]), False, self._info()

    def _info(self) -> dict:
        # (1,) arrays, float or bool: item() gives the Python float or bool of each (one call each,
        # against a concatenation, its list and a pass over the bools: about 25 us less a step)
        return {k: v.item() for k, v in self.core.info(copy=False).items()}

    def metrics(self) -> dict[str, float]:
        """The episode's reward-independent metrics so far (product.md)."""
        return {k: float(v[0]) for k, v in self.core.metrics().items() if k in METRICS}

    # -- rendering ---------------------------------------------------------------------------------
    def _frame_state(self) -> dict:
        c = self.core
        return {"t": float(c.t[0]), "psi": float(c.plant.psi[0]), "target": float(c.target[0]),
                "eta": c.plant.stepper.eta[0].copy(), "T0": float(c.T0[0]),
                "alpha": float(c.params["beam.clamp_angle"][0])}

    def _frames(self) -> list[dict]:
        """The episode's states with the beam's free dofs q = Phi eta (formed when drawn, not every
        step; the modes are the episode's, fixed since its reset)."""
        Phi = self.core.plant.stepper.system.Phi[0]
        return [dict(s, q=Phi @ s["eta"]) for s in self._trace]

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: pass render_mode='rgb_array' or 'human' to make()")
            return None
        from rotbeam_env.envs.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.config, self.core.plant.model)
        frame = self._renderer.frame(self._frames())
        if self.render_mode == "human":
            self._renderer.show(frame)
            return None
        return frame

    def save_animation(self, path: str | Path, fps: int | None = None) -> Path:
        """Write the current episode (since reset) as an animation (.gif, or .mp4 through ffmpeg: on
        PATH or from the `video` extra, imageio-ffmpeg)."""
        from rotbeam_env.envs.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.config, self.core.plant.model)
        return self._renderer.save(self._frames(), path, fps=fps or self.metadata["render_fps"])

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()
