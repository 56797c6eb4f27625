"""The Gymnasium environment: rest-to-rest positioning of the hub of a flexible rotating beam."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rotbeam_env.envs.config import EnvConfig, load_env_config
from rotbeam_env.envs.core import METRICS, Core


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
    to a hub that the controller drives kinematically (Piovan & Sampaio; docs/model.md is the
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
    `observation: {mode: measured, signals: [NAME, ...]}` observes only the named signals, in that
    order: the entries above by name (`angle_error`, `rate`, `time_left`, `tip_v`, `tip_v_dot`,
    `root_strain`, `target`, `T0`, `last_action`) and `tip_accel`, a tip accelerometer (the lateral
    acceleration in the beam frame, the backward difference of the tip velocity over `control.record_dt`,
    scaled by 1 % of L times omega_1^2). The string forms `measured` and `full` are all nine entries.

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
    accurate range, docs/model.md); on the co-rotational model (`model.strain: corotational`, exact for
    any rigid motion) once an element's axial strain exceeds `limits.valid_strain` or its end rotation
    relative to its chord `limits.valid_rotation`, at the control intervals' ends.

    ## Information

    `info` echoes the parameters used (`task.*`, `hub.k_v`, `hub.k_theta`, `beam.clamp_angle`,
    random section and payload keys, and the derived `task.T0`, `payload.inertia`), physical signals
    (`t`, `psi`, `psi_dot`, `tip_v` [m], `tip_v_dot`, `root_strain`, `tip_accel` when observed),
    flags and the running reward-independent metrics (docs/environments.md: `final_angle_error`,
    `final_rate_error`, `residual_rms`, `residual_peak`, `peak_tip_deflection`, `peak_root_strain`,
    `settling_time` [s]: since when |v(L)| <= `limits.settle_tip` L and |psi* - psi| <=
    `limits.settle_angle` have held, inf while they do not or once diverged; `constraint_violations`:
    the control intervals with |root strain| > `limits.strain_allowable` at a recorded instant).

    ## Arguments

    `gym.make("rotbeam_env/SlewFlexible-v2", config=None, render_mode=None)`: `config` is an
    EnvConfig, a YAML path or name under configs/envs/, or a dict of overrides of the registered
    config `preset` (configs/envs/PRESET.yaml; e.g. `{"disturbance": {"impulse_probability": 0}}`).

    ## Version History

    Every version stays registered (rotbeam_env.envs.registration.ENVS), so that results and
    policies made on one are run again on it; a trained policy records the id it was trained on, and
    rotbeam_env.evaluate warns when it is evaluated on another.

    * v0: initial version (Eq38-v0, Slew-v0, SlewFlexible-v0). SlewFlexible-v0's arm has 8 elements
      with the paper's pointwise membrane strain, whose membrane locking makes the non-linear response
      about 7 % too stiff (the Eq. 39 peak 7 % low against 32 elements; benchmarks/mesh.py), and
      solves each step to rtol 1e-6 (configs/envs/slew_flexible_v0.yaml). The shipped policy
      slew-flexible-ppo was trained on it.
    * SlewFlexible-v1: the same arm, task, randomisation, reward and disturbances on the converged
      plant: 6 elements with the element-mean membrane strain, within 0.2 % of 32 elements, and the
      end-of-step solve to rtol 1e-4, whose error (5.5e-5 of the peak) is 0.3 % of the 20 ms step's
      own truncation error (docs/environments.md; configs/envs/slew_flexible_v1.yaml).
    * Eq38-v1, Slew-v1, SlewFlexible-v2: the same tasks on the co-rotational (geometrically exact) beam,
      `info["valid"]` from element strain and chord-relative rotation instead of tip deflection, and a
      diverged episode charged its bound (`reward.termination: bound`; SlewFlexible-v1 had it already).
      SlewFlexible-v2 drops the averaged membrane: the co-rotational energy has no membrane locking, and
      6 elements are within 1.1e-3 of the peak of 24 (configs/envs/eq38.yaml, slew.yaml, slew_flexible.yaml).
      The v0 and v1 presets pin `model.strain: full`, so they run as before.
    * SlewPayload-v0: initial version (configs/envs/slew_payload_v0.yaml).
    * SlewPayload-v1: the same task, the modes rebased on the deformed beam's tangent past 0.02 rad
      (`integrator.rebase_angle`): the hardest slew (6.9 % of L) is integrated to 5.7e-3 of its peak
      (Radau) instead of 8.9e-3, and the step no longer fails near 6-7 % of L (below; configs/envs/slew_payload.yaml).

    ## SlewPayload-v1

    **Description.** Large, fast slews of the SlewFlexible arm (3.5 m, 0.389 kg) carrying a tip payload
    that is drawn at every reset and not observed, on the geometrically exact co-rotational beam
    (`model.strain: corotational`). Targets psi0 ~ U[0.5, 2] rad in
    T0 = T0_ratio 2 sqrt(psi0 / a_max), T0_ratio ~ U[1.2, 1.8] (`task.T0_ratio`): 1.2 to 1.8 times
    the bang-bang minimum time, so the acceleration limit binds. Payload m_p ~ U[0, 0.4] kg, a body of
    fixed size: J_p = m_p k^2, k = `payload_gyration` = 35 mm. Over that range the first frequency
    falls from 2.12 Hz to 0.93 Hz (a factor 2.28), so a controller tuned to one payload is detuned
    at the others. Springs, clamping angle and ply modulus are random as on SlewFlexible.

    **Action Space.** `Box(-1, 1, (1,), float32)`, the hub acceleration over `control.max_accel` = 2 rad/s^2,
    held 20 ms.

    **Observation.** `Box(-100, 100, (7,), float32)`, a real arm's sensors (`observation.signals`):

    | # | observation | scale | noise (std) |
    |---|---|---|---|
    | 0 | angle error psi* - psi (hub encoder) | psi_s = 1.25 rad | 30 urad |
    | 1 | hub rate psi' (encoder) | 2 psi_s / T_s = 1.05 rad/s | 0.1 mrad/s |
    | 2 | time left T0 - t | T_s = 2.37 s | - |
    | 3 | root bending strain c theta'(0) (strain gauge) | 4.3e-5 (1 % L static tip deflection) | 2 % |
    | 4 | target psi* | psi_s | - |
    | 5 | manoeuvre time T0 | T_s | - |
    | 6 | last action | - | - |

    The tip displacement and velocity are not observed; `tip_accel` (a tip accelerometer) can be
    added to `observation.signals`.

    **Rewards.** The terms above with every one a tip displacement against 1 % of L: vibration 1,
    position ((R0 + L) psi_s / v_s)^2 = 18906 (the angle error seen at the tip), rate
    ((R0 + L) rate_s / (v_s omega_1))^2 = 234 (the tip speed it causes against the vibration's
    speed scale), effort 0.01, divergence 100, `termination: bound` (ending by divergence never pays).

    **Starting State.** At rest at psi = 0; parameters drawn with `self.np_random` or set by
    `reset(options={"params": {"payload.mass": m, "task.psi0": p, "task.T0_ratio": r, ...}})`.

    **Episode End.** Terminated past |v(L)| > 6 % of L (21 cm) or a failed solve; truncated after
    T0_max + 4.5 s (405 steps), four first-mode periods of the heaviest payload after the longest
    manoeuvre. `info["valid"]`: axial strain <= 1 %, chord-relative rotation <= 0.3 rad.
    `settling_time`: |v(L)| <= 3.5 mm and |psi* - psi| <= 1 mrad; `constraint_violations`: root
    strain above 2.5e-4.

    **Arguments.** `gym.make("rotbeam_env/SlewPayload-v1", config=None, render_mode=None)`, `config`
    as above (e.g. `{"observation": {"signals": [..., "tip_accel"]}}`).

    **Version History.** v0: initial version, in the undeformed modes. v1: rebased modes.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 25}

    def __init__(
        self,
        config: EnvConfig | str | Path | dict | None = None,
        render_mode: str | None = None,
        preset: str = "slew_flexible",
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode = {render_mode!r} is not admissible: must be None or one of {self.metadata['render_modes']}"
            )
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
        """The episode's reward-independent metrics so far (docs/environments.md)."""
        return {k: float(v[0]) for k, v in self.core.metrics().items() if k in METRICS}

    # -- rendering ---------------------------------------------------------------------------------
    def _frame_state(self) -> dict:
        c = self.core
        return {
            "t": float(c.t[0]),
            "psi": float(c.plant.psi[0]),
            "target": float(c.target[0]),
            "eta": c.plant.stepper.eta[0].copy(),
            "T0": float(c.T0[0]),
            "alpha": float(c.params["beam.clamp_angle"][0]),
        }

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
