"""The base of the rule and classical policies: a reference hub profile from the observed task.

Decoding the observation (the env config's observation.signals, by name; by default
rotbeam_env.envs.core.MEASURED). Sensor noise is only ever added to the measured signals, never to
time_left, the target or T0, so a rule policy recovers the task and the time exactly (up to
float32 rounding): ``T0 = obs[T0] T_s``, ``psi* = obs[target] psi_s``, ``t = T0 - obs[time_left] T_s``
(snapped to the control grid),
with the scales of the environment's Core, which depend on the config only:
eq38: psi_s = 4 mean(A), T_s = 4 s; slew: psi_s = mean(psi0), T_s = mean(T0).

Zero-order hold. The action is the hub acceleration divided by control.max_accel, held over
one control interval dt. Holding the *interval-mean* acceleration of the reference,

    a_k = (psi_ref'(t_k + dt) - psi_ref'(t_k)) / dt,

makes the hub rate exact at every interval boundary, psi'(t_k) = psi_ref'(t_k) (by induction
from rest), whatever the shape of psi_ref'' inside the interval (a switch of a bang-bang in
mid-interval, a smooth Eq. 39 acceleration). Sampling psi_ref'' at t_k instead would let the
rate drift. The hub angle then advances by dt (psi'(t_k) + psi'(t_k+1)) / 2, the trapezoidal
rule of the reference rate: exact where psi_ref' is linear over the interval (Eq. 38 on its
grid), otherwise within O(dt^2) of psi_ref. The action is clipped to [-1, 1]: if a reference
needs more than max_accel the rate is no longer exact.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from rotbeam_env.envs.config import EnvConfig
from rotbeam_env.envs.core import FULL_MODES
from rotbeam_env.laws import Law


def signal_columns(cfg: EnvConfig) -> dict[str, int]:
    """Column of each observed signal in the observation vector (the config's observation.signals order)."""
    return {name: i for i, name in enumerate(cfg.signals)}


def task_scales(cfg: EnvConfig) -> tuple[float, float]:
    """(psi_s [rad], T_s [s]) of the observation, as rotbeam_env.envs.core.Core._scales computes them."""
    if cfg.task.kind == "eq38":
        return 4.0 * cfg.mean("task.A"), 4.0
    return cfg.mean("task.psi0"), cfg.mean("task.T0")


def observation_size(cfg: EnvConfig) -> int:
    """Length of the environment's observation vector (measured, or measured + modal state in 'full')."""
    if cfg.observation != "full":
        return len(cfg.signals)
    from rotbeam_env.simulate import model_from_config

    return len(cfg.signals) + 2 * min(FULL_MODES, model_from_config(cfg.plant).n)


class RulePolicy:
    """Follows a reference profile built from the observed task; subclasses give `reference`."""

    name = "rule"
    task_kind = "slew"
    #: every subclass with a name of its own, in definition order (for the error messages)
    _registry: ClassVar[dict[str, type[RulePolicy]]] = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "name" in cls.__dict__:
            RulePolicy._registry[cls.name] = cls

    def __init__(self, config: EnvConfig):
        if not isinstance(config, EnvConfig):
            raise TypeError(f"config must be an EnvConfig, got {type(config).__name__}")
        if config.task.kind != self.task_kind:
            raise ValueError(
                f"policy {self.name!r} is for the {self.task_kind!r} task, but this environment's task is "
                f"{config.task.kind!r} ({_by_task()})"
            )
        self.config = config
        self.psi_s, self.T_s = task_scales(config)
        self.dt = config.control.dt
        self.max_accel = config.control.max_accel
        self.obs_size = observation_size(config)
        self.columns = signal_columns(config)
        missing = {"time_left", "target", "T0"} - set(self.columns)
        if missing:
            raise ValueError(
                f"policy {self.name!r} reads the task from the observation, but observation.signals "
                f"{list(config.signals)} lacks {sorted(missing)}"
            )

    # -- the profile -----------------------------------------------------------------------------
    def reference(self, target: np.ndarray, T0: np.ndarray) -> Law:
        """The reference law (batched) for targets psi* [rad] and manoeuvre times T0 [s], each (N,)."""
        raise NotImplementedError

    def decode(self, observation) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """(t, psi*, T0) [s, rad, s], each (N,), from an observation (obs_size,) or (N, obs_size); and
        whether the input was a single observation."""
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.obs_size:
            raise ValueError(
                f"observation has shape {obs.shape}: expected ({self.obs_size},) or (N, {self.obs_size}) "
                f"(the {self.config.observation} observation of signals {list(self.config.signals)})"
            )
        obs = obs.reshape(-1, self.obs_size)
        if obs.shape[0] == 0:
            raise ValueError("observation batch is empty: expected (N, obs_size) with N >= 1")
        c = self.columns
        task = obs[:, [c["time_left"], c["target"], c["T0"]]]
        if not np.all(np.isfinite(task)):
            raise ValueError(f"observation has non-finite task entries (time_left, target, T0): {task.tolist()}")
        T0 = obs[:, c["T0"]] * self.T_s
        target = obs[:, c["target"]] * self.psi_s
        if np.any(target <= 0) or np.any(T0 <= 0):
            raise ValueError(
                f"observation decodes to target {target.tolist()} rad, T0 {T0.tolist()} s: both must be > 0 "
                "(is it an observation of this environment?)"
            )
        if self.task_kind == "eq38":
            T0 = np.full_like(T0, 4.0)  # Eq. 38 always ends at 4 s
        t = T0 - obs[:, c["time_left"]] * self.T_s
        k = np.round(t / self.dt)
        t = np.where(np.abs(t - k * self.dt) < 1e-3 * self.dt, k * self.dt, t)  # the env steps on the grid k dt
        return t, target, T0, single

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Interval-mean reference acceleration / max_accel (module docstring), clipped to [-1, 1]."""
        t, target, T0, single = self.decode(observation)
        law = self.reference(target, T0)
        _, rate0, _ = law.evaluate(t)
        _, rate1, _ = law.evaluate(t + self.dt)
        a = (rate1 - rate0) / self.dt / self.max_accel
        actions = np.clip(a, -1.0, 1.0).astype(np.float32)[:, None]
        return (actions[0] if single else actions), state

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


def _by_task() -> str:
    """'eq38 task: eq38; slew task: eq39, ...': the defined policies of each task kind."""
    kinds: dict[str, list[str]] = {}
    for name, cls in RulePolicy._registry.items():
        kinds.setdefault(cls.task_kind, []).append(name)
    return "; ".join(f"{kind} task: {', '.join(names)}" for kind, names in kinds.items())
