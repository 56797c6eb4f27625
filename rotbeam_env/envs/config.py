"""Typed configuration of the control environments (configs/envs/*.yaml): plant, task, randomisation, reward.

Units SI. The plant is a simulator Config (rotbeam_env.config); everything else is the control
task of product.md: the manoeuvre, the control interval and its largest hub acceleration, the
settling window, the random parameters (dotted keys, gamma or uniform laws), sensor noise and
tip impulses, reward weights, and the limits that end or flag an episode.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from rotbeam_env.config import Config, ConfigError, apply_overrides, load_config
from rotbeam_env.resources import config_path

#: Random parameters that need the model rebuilt per sample (the section); the hub springs and
#: the clamping angle are arguments of the modal system; the task keys set the manoeuvre.
HUB_KEYS = ("hub.k_v", "hub.k_theta", "beam.clamp_angle")
TASK_KEYS = ("task.A", "task.psi0", "task.T0")
SECTION_PREFIX = "section."
TASK_KINDS = ("eq38", "slew")
OBSERVATION_MODES = ("measured", "full")
TERMINATION_RULES = ("bound", "none")
NOISE_SIGNALS = ("angle_error", "rate", "tip_v", "tip_v_dot", "root_strain")
DELTA_MAX = 1.0 / math.sqrt(3.0)  # uniform support stays on one side of 0; Soize's gamma bound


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
    """The manoeuvre: `eq38` (A [rad/s^2], ends at 4 s, target 4 A) or `slew` (psi0 [rad] in T0 [s])."""

    kind: str = "slew"
    A: float = 5.0  # Eq. 38 acceleration amplitude [rad/s^2]
    psi0: float = 2.0  # target angle [rad]
    T0: float = 2.0  # manoeuvre time [s]

    def __post_init__(self) -> None:
        if self.kind not in TASK_KINDS:
            raise ConfigError(f"task.kind = {self.kind!r} is not admissible: must be one of {', '.join(TASK_KINDS)}")
        for k in ("A", "psi0", "T0"):
            object.__setattr__(self, k, _positive(f"task.{k}", getattr(self, k)))


@dataclass(frozen=True, slots=True, kw_only=True)
class Dispersion:
    """A random parameter: mean = its configured value; `delta` = std / |mean|.

    gamma (positive parameters, Eq. 33): shape 1/delta^2, scale delta^2 mean, 0 < delta <= 1/sqrt(3);
    uniform (bounded ones, Eq. 34): on mean (1 -+ sqrt(3) delta), 0 <= delta < 1/sqrt(3)."""

    key: str
    law: str
    delta: float

    def __post_init__(self) -> None:
        if self.law not in ("gamma", "uniform"):
            raise ConfigError(f"randomize.{self.key}.law = {self.law!r} is not admissible: must be gamma or uniform")
        d = _positive(f"randomize.{self.key}.delta", self.delta, zero=True)
        ok = 0.0 < d <= DELTA_MAX if self.law == "gamma" else d < DELTA_MAX
        if not ok:
            rule = "0 < delta <= 1/sqrt(3)" if self.law == "gamma" else "0 <= delta < 1/sqrt(3)"
            raise ConfigError(f"randomize.{self.key}.delta = {self.delta!r} is not admissible: the {self.law} law needs {rule}")
        object.__setattr__(self, "delta", d)

    def bounds(self, mean: float) -> tuple[float, float]:
        """Support of the uniform law (or (0, inf) for gamma)."""
        if self.law == "gamma":
            return 0.0, math.inf
        a, b = mean * (1 - math.sqrt(3) * self.delta), mean * (1 + math.sqrt(3) * self.delta)
        return min(a, b), max(a, b)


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
            raise ConfigError(f"control.record_dt = {self.record_dt!r} is not admissible: must divide control.dt = {self.dt}")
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
            raise ConfigError(f"reward.termination = {self.termination!r} is not admissible: must be one of "
                              f"{', '.join(TERMINATION_RULES)}")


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
    valid_deflection: float = 0.01  # |tip_v| / L above which info["valid"] turns False [-] (physics.md §5)
    max_deflection: float = 0.1  # |tip_v| / L above which the episode ends as diverged [-]
    observation_bound: float = 100.0  # observations are clipped to [-bound, bound] [-]

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _positive(f"limits.{f.name}", getattr(self, f.name)))
        if self.max_deflection <= self.valid_deflection:
            raise ConfigError(f"limits.max_deflection = {self.max_deflection} is not admissible: must exceed "
                              f"limits.valid_deflection = {self.valid_deflection}")


@dataclass(frozen=True, slots=True, kw_only=True)
class EnvConfig:
    """Everything an environment needs; `from_dict` reads the YAML layout of configs/envs/."""

    plant: Config = field(default_factory=Config)
    task: TaskConfig = field(default_factory=TaskConfig)
    randomize: tuple[Dispersion, ...] = ()
    control: ControlConfig = field(default_factory=ControlConfig)
    settle: float = 1.0  # settling window after the manoeuvre [s]
    observation: str = "measured"
    reward: RewardConfig = field(default_factory=RewardConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)

    def __post_init__(self) -> None:
        object.__setattr__(self, "settle", _positive("settle", self.settle))
        if self.observation not in OBSERVATION_MODES:
            raise ConfigError(f"observation = {self.observation!r} is not admissible: must be one of {', '.join(OBSERVATION_MODES)}")
        keys = [d.key for d in self.randomize]
        for d in self.randomize:
            self.mean(d.key)  # raises on unknown keys
            if d.key in TASK_KEYS and d.key != "task.A" and self.task.kind == "eq38":
                raise ConfigError(f"randomize.{d.key}: the eq38 task has only task.A")
            if d.key == "task.A" and self.task.kind != "eq38":
                raise ConfigError("randomize.task.A: only the eq38 task has an acceleration amplitude")
            if d.law == "gamma" and not self.mean(d.key) > 0:
                raise ConfigError(f"randomize.{d.key}: the gamma law needs a positive mean, got {self.mean(d.key)}")
        if len(set(keys)) != len(keys):
            raise ConfigError(f"randomize: a key is given twice in {keys}")

    # -- derived quantities ------------------------------------------------------------------
    def mean(self, key: str) -> float:
        """Configured (mean) value of a randomisable key; springs 'auto' resolve later (model.k_auto)."""
        if key in TASK_KEYS:
            return float(getattr(self.task, key.split(".")[1]))
        if key in ("hub.k_v", "hub.k_theta"):
            v = self.plant.get(key)
            return math.inf if v == "auto" else float(v) if v != "rigid" else 0.0
        if key == "beam.clamp_angle":
            return float(self.plant.beam.clamp_angle)
        if key.startswith(SECTION_PREFIX):
            if key.startswith("section.material."):
                from rotbeam_env.section.materials import get_material

                ply = get_material(self.plant.section.material)
                name = key.split(".", 2)[2]
                if not hasattr(ply, name) or name == "name":
                    raise ConfigError(f"randomize: unknown key {key!r} (a ply has E1, E2, G12, nu12, rho)")
                return float(getattr(ply, name))
            try:
                v = self.plant.get(key)
            except ConfigError:
                raise ConfigError(f"randomize: unknown key {key!r}") from None
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise ConfigError(f"randomize: {key} = {v!r} is not a number and cannot be random")
            return float(v)
        raise ConfigError(f"randomize: key {key!r} cannot be random: use {', '.join(HUB_KEYS + TASK_KEYS)} or a "
                          "numeric section.* key (e.g. section.material.E1)")

    @property
    def section_keys(self) -> tuple[str, ...]:
        return tuple(d.key for d in self.randomize if d.key.startswith(SECTION_PREFIX))

    def dispersion(self, key: str) -> Dispersion | None:
        return next((d for d in self.randomize if d.key == key), None)

    def support(self, key: str) -> tuple[float, float]:
        """Range a task parameter can take (its mean if it is not random)."""
        m = self.mean(key)
        d = self.dispersion(key)
        return (m, m) if d is None else d.bounds(m) if d.law == "uniform" else (0.0, math.inf)

    @property
    def manoeuvre_time_max(self) -> float:
        """Longest manoeuvre [s]: 4 s for Eq. 38, the top of T0's support for a slew."""
        if self.task.kind == "eq38":
            return 4.0
        hi = self.support("task.T0")[1]
        if not math.isfinite(hi):
            raise ConfigError("randomize.task.T0 must use the uniform law (a bounded manoeuvre time)")
        return hi

    @property
    def episode_time(self) -> float:
        """Duration of an episode [s]: the longest manoeuvre plus the settling window."""
        return self.manoeuvre_time_max + self.settle

    @property
    def max_episode_steps(self) -> int:
        return int(math.ceil(self.episode_time / self.control.dt - 1e-9))

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base: Path | None = None) -> EnvConfig:
        """From the YAML layout: plant: {file: PATH, set: [KEY=VALUE, ...]} or a full plant mapping; task, ..."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"an env config must be a mapping, got {data!r}")
        data = dict(data)
        valid = [f.name for f in dataclasses.fields(cls)] + ["name", "description", "id"]
        for k in data:
            if k not in valid:
                raise ConfigError(f"unknown key {k!r} in env config; valid keys: {', '.join(valid)}")
        kw: dict[str, Any] = {}
        plant = data.get("plant") or {}
        if isinstance(plant, Mapping) and ("file" in plant or "set" in plant):
            extra = set(plant) - {"file", "set"}
            if extra:
                raise ConfigError(f"plant: with 'file', only 'set' may be given, not {sorted(extra)}")
            path = plant.get("file")
            if path is not None and base is not None and not Path(path).is_absolute():
                path = base / path
            kw["plant"] = load_config(path, list(plant.get("set") or []))
        else:
            kw["plant"] = Config.from_dict(plant)
        parts = {"task": TaskConfig, "control": ControlConfig, "reward": RewardConfig,
                 "disturbance": DisturbanceConfig, "limits": LimitsConfig}
        for name, klass in parts.items():
            if name in data:
                values = data[name] or {}
                if not isinstance(values, Mapping):
                    raise ConfigError(f"{name} must be a mapping, got {values!r}")
                kw[name] = klass(**_fields(klass, values, name))
        rnd = data.get("randomize") or {}
        if not isinstance(rnd, Mapping):
            raise ConfigError(f"randomize must be a mapping KEY: {{law, delta}}, got {rnd!r}")
        disp = []
        for key, spec in rnd.items():
            if not isinstance(spec, Mapping) or set(spec) - {"law", "delta"} or "delta" not in spec:
                raise ConfigError(f"randomize.{key} must be {{law: gamma|uniform, delta: D}}, got {spec!r}")
            disp.append(Dispersion(key=str(key), law=spec.get("law", "gamma"), delta=spec["delta"]))
        kw["randomize"] = tuple(disp)
        for k in ("settle", "observation"):
            if k in data:
                kw[k] = data[k]
        return cls(**kw)

    def to_dict(self) -> dict:
        """Plain, YAML-safe dict; from_dict(to_dict()) rebuilds an equal config."""
        plain = lambda obj: {f.name: (dict(v) if isinstance(v := getattr(obj, f.name), Mapping) else v)  # noqa: E731
                             for f in dataclasses.fields(obj)}
        return {
            "plant": self.plant.to_dict(), "task": plain(self.task),
            "randomize": {d.key: {"law": d.law, "delta": d.delta} for d in self.randomize},
            "control": {k: v for k, v in plain(self.control).items()}, "settle": self.settle,
            "observation": self.observation, "reward": plain(self.reward), "disturbance": plain(self.disturbance),
            "limits": plain(self.limits),
        }


ENV_CONFIG_DIR = config_path("envs")


def load_env_config(path: str | Path, overrides: Mapping[str, Any] | None = None) -> EnvConfig:
    """EnvConfig from a YAML file (configs/envs/NAME.yaml or a path); `overrides` replace top-level parts."""
    p = Path(path)
    if not p.exists() and (ENV_CONFIG_DIR / f"{path}.yaml").exists():
        p = ENV_CONFIG_DIR / f"{path}.yaml"
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"env config file {str(path)!r} not found") from None
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"env config file {str(path)!r} cannot be read as YAML: {exc}") from None
    data = dict(data or {})
    for k, v in (overrides or {}).items():
        if isinstance(v, Mapping) and isinstance(data.get(k), Mapping):
            data[k] = {**data[k], **v}
        else:
            data[k] = v
    try:
        return EnvConfig.from_dict(data, base=p.parent)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None


def plant_override(config: Config, key: str, value: float) -> Config:
    """The plant config with one dotted key set (section.material.KEY expands a named material first)."""
    if key.startswith("section.material."):
        from rotbeam_env.section.materials import get_material

        ply = get_material(config.section.material)
        mat = {k: getattr(ply, k) for k in ("E1", "E2", "G12", "nu12", "rho")}
        mat[key.split(".", 2)[2]] = value
        return dataclasses.replace(config, section=dataclasses.replace(config.section, material=mat))
    return apply_overrides(config, [f"{key}={value!r}"])
