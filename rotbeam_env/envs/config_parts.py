"""The parts of an env config (rotbeam_env.envs.config.EnvConfig): the task, the control interval, the
reward weights, the disturbances and the limits, each a frozen dataclass validated on construction.

Units SI; the keys and their meaning are in docs/environments.md.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from rotbeam_env.config import ConfigError

TASK_KINDS = ("eq38", "slew")
TERMINATION_RULES = ("bound", "none")
NOISE_SIGNALS = ("angle_error", "rate", "tip_v", "tip_v_dot", "root_strain", "tip_accel")


def _positive(key: str, value: Any, *, zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{key} = {value!r} is not admissible: must be a number") from None
    ok = math.isfinite(v) and (v >= 0.0 if zero else v > 0.0)
    if not ok:
        raise ConfigError(f"{key} = {value!r} is not admissible: must be a finite number {'>= 0' if zero else '> 0'}")
    return v


def _fields(obj, values: Mapping[str, Any], where: str) -> dict:
    names = [f.name for f in dataclasses.fields(obj)]
    for k in values:
        if k not in names:
            raise ConfigError(f"unknown key {where}.{k}; valid keys: {', '.join(names)}")
    return dict(values)


@dataclass(frozen=True, slots=True, kw_only=True)
class TaskConfig:
    """The manoeuvre: `eq38` (A [rad/s^2], ends at 4 s, target 4 A) or `slew` (psi0 [rad] in T0 [s]).

    `T0_ratio` (slew only; None: T0 as given): the manoeuvre time as a multiple of the bang-bang
    minimum time, T0 = T0_ratio 2 sqrt(psi0 / control.max_accel), computed per episode from its psi0."""

    kind: str = "slew"
    A: float = 5.0  # Eq. 38 acceleration amplitude [rad/s^2]
    psi0: float = 2.0  # target angle [rad]
    T0: float = 2.0  # manoeuvre time [s] (not used when T0_ratio is given)
    T0_ratio: float | None = None  # T0 / (2 sqrt(psi0 / max_accel)) [-], >= 1

    def __post_init__(self) -> None:
        if self.kind not in TASK_KINDS:
            raise ConfigError(f"task.kind = {self.kind!r} is not admissible: must be one of {', '.join(TASK_KINDS)}")
        for k in ("A", "psi0", "T0"):
            object.__setattr__(self, k, _positive(f"task.{k}", getattr(self, k)))
        if self.T0_ratio is not None:
            r = _positive("task.T0_ratio", self.T0_ratio)
            if r < 1.0 or self.kind != "slew":
                why = (
                    "must be >= 1 (no rest-to-rest slew is faster than bang-bang at control.max_accel)"
                    if r < 1.0
                    else "only the slew task has a manoeuvre time to derive (use null for eq38)"
                )
                raise ConfigError(f"task.T0_ratio = {self.T0_ratio!r} is not admissible: {why}")
            object.__setattr__(self, "T0_ratio", r)


@dataclass(frozen=True, slots=True, kw_only=True)
class ControlConfig:
    dt: float = 0.01  # control interval (zero-order hold) [s]
    max_accel: float = 10.0  # hub angular acceleration at action +1 [rad/s^2]
    record_dt: float = 0.0  # sub-sampling of the tip inside an interval for the metrics [s]; 0: dt

    def __post_init__(self) -> None:
        object.__setattr__(self, "dt", _positive("control.dt", self.dt))
        object.__setattr__(self, "max_accel", _positive("control.max_accel", self.max_accel))
        r = _positive("control.record_dt", self.record_dt, zero=True)
        r = self.dt if r == 0.0 else r
        m = self.dt / r
        if abs(m - round(m)) > 1e-9 or round(m) < 1:
            raise ConfigError(
                f"control.record_dt = {self.record_dt!r} is not admissible: must divide control.dt = {self.dt}"
            )
        object.__setattr__(self, "record_dt", r)

    @property
    def substeps(self) -> int:
        return int(round(self.dt / self.record_dt))


@dataclass(frozen=True, slots=True, kw_only=True)
class RewardConfig:
    """Weights of the reward terms (rotbeam_env.envs.rewards), each applied to a signal scaled to order one."""

    vibration: float = 1.0  # (tip_v / v_scale)^2, all the time
    position: float = 1.0  # (angle error / angle scale)^2, after T0
    rate: float = 1.0  # (hub rate / rate scale)^2, after T0
    effort: float = 0.01  # action^2
    divergence: float = 100.0  # once, when the episode is terminated by divergence
    final: float = 0.0  # (angle error^2 + rate^2), scaled, once at the episode's last interval
    # what a diverged episode is charged besides `divergence`: "bound", a bound on every cost the
    # episode could still have accrued (rewards.termination_bound), so that ending an episode by
    # divergence never pays; "none", nothing (the v0 environments' rule)
    termination: str = "bound"

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name != "termination":
                object.__setattr__(self, f.name, _positive(f"reward.{f.name}", getattr(self, f.name), zero=True))
        if self.termination not in TERMINATION_RULES:
            raise ConfigError(
                f"reward.termination = {self.termination!r} is not admissible: must be one of "
                f"{', '.join(TERMINATION_RULES)}"
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class DisturbanceConfig:
    """Sensor noise (std, in units of each signal's scale) and a random tip force impulse."""

    noise: Mapping[str, float] = field(default_factory=dict)  # signal -> std [-] relative to its scale
    impulse_probability: float = 0.0  # chance per episode of one tip impulse during the manoeuvre [-]
    impulse: float = 0.0  # largest |impulse| [N s] (uniform in [-impulse, impulse])

    def __post_init__(self) -> None:
        noise = {}
        for k, v in dict(self.noise or {}).items():
            if k not in NOISE_SIGNALS:
                raise ConfigError(f"unknown key disturbance.noise.{k}; signals: {', '.join(NOISE_SIGNALS)}")
            noise[k] = _positive(f"disturbance.noise.{k}", v, zero=True)
        object.__setattr__(self, "noise", noise)
        p = _positive("disturbance.impulse_probability", self.impulse_probability, zero=True)
        if p > 1:
            raise ConfigError(f"disturbance.impulse_probability = {p!r} is not admissible: must be in [0, 1]")
        object.__setattr__(self, "impulse_probability", p)
        object.__setattr__(self, "impulse", _positive("disturbance.impulse", self.impulse, zero=True))


@dataclass(frozen=True, slots=True, kw_only=True)
class LimitsConfig:
    valid_deflection: float = 0.01  # |tip_v| / L above which info["valid"] turns False [-] (docs/model.md)
    max_deflection: float = 0.1  # |tip_v| / L above which the episode ends as diverged [-]
    observation_bound: float = 100.0  # observations are clipped to [-bound, bound] [-]
    # model.strain = corotational: info["valid"] turns False past this axial strain [-] or this end
    # rotation of an element relative to its chord [rad] (fem.corotational.validity), not on deflection
    valid_strain: float = 0.01
    valid_rotation: float = 0.3
    # settling_time: |tip_v| <= settle_tip L [-] and |psi* - psi| <= settle_angle [rad] from then on
    settle_tip: float = 0.001
    settle_angle: float = 0.001
    # constraint_violations counts the control intervals with |root strain| > strain_allowable [-]
    # somewhere in them: 0.4 %, a common design allowable of carbon-epoxy laminates
    strain_allowable: float = 0.004

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _positive(f"limits.{f.name}", getattr(self, f.name)))
        if self.max_deflection <= self.valid_deflection:
            raise ConfigError(
                f"limits.max_deflection = {self.max_deflection} is not admissible: must exceed "
                f"limits.valid_deflection = {self.valid_deflection}"
            )
