"""Typed configuration of the control environments (configs/envs/*.yaml): plant, task, randomisation, reward.

Units SI. The plant is a simulator Config (rotbeam_env.config); everything else is the control
task (docs/environments.md): the manoeuvre, the control interval and its largest hub acceleration, the
settling window, the random parameters (dotted keys, gamma or uniform laws), sensor noise and
tip impulses, reward weights, and the limits that end or flag an episode. The parts (task, control,
reward, disturbance, limits) are in `config_parts`; the random parameters and the whole are here.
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
from rotbeam_env.envs.config_parts import (  # noqa: F401
    NOISE_SIGNALS,
    TASK_KINDS,
    TERMINATION_RULES,
    ControlConfig,
    DisturbanceConfig,
    LimitsConfig,
    RewardConfig,
    TaskConfig,
    _fields,
    _positive,
)
from rotbeam_env.resources import config_path

#: Random parameters that need the model rebuilt per sample (the section, the tip payload); the hub
#: springs and the clamping angle are arguments of the modal system; the task keys set the manoeuvre.
HUB_KEYS = ("hub.k_v", "hub.k_theta", "beam.clamp_angle")
TASK_KEYS = ("task.A", "task.psi0", "task.T0", "task.T0_ratio")
SECTION_PREFIX = "section."
PAYLOAD_KEYS = ("payload.mass", "payload.inertia")
OBSERVATION_MODES = ("measured", "full")
#: The measured observation's entries, in order (docs/environments.md): the default selection.
MEASURED = ("angle_error", "rate", "time_left", "tip_v", "tip_v_dot", "root_strain", "target", "T0", "last_action")
#: Every signal `observation.signals` can select: the measured ones and the optional tip accelerometer.
SIGNALS = MEASURED + ("tip_accel",)
DELTA_MAX = 1.0 / math.sqrt(3.0)  # uniform support stays on one side of 0; Soize's gamma bound


@dataclass(frozen=True, slots=True, kw_only=True)
class Dispersion:
    """A random parameter: mean = its configured value; `delta` = std / |mean|.

    gamma (positive parameters, Eq. 33): shape 1/delta^2, scale delta^2 mean, 0 < delta <= 1/sqrt(3);
    uniform (bounded ones, Eq. 34): on mean (1 -+ sqrt(3) delta), 0 <= delta < 1/sqrt(3); a payload key
    (which admits 0: no payload) may take delta = 1/sqrt(3), the support [0, 2 mean]."""

    key: str
    law: str
    delta: float

    def __post_init__(self) -> None:
        if self.law not in ("gamma", "uniform"):
            raise ConfigError(f"randomize.{self.key}.law = {self.law!r} is not admissible: must be gamma or uniform")
        d = _positive(f"randomize.{self.key}.delta", self.delta, zero=True)
        zero_ok = self.key in PAYLOAD_KEYS
        ok = 0.0 < d <= DELTA_MAX if self.law == "gamma" else d <= DELTA_MAX if zero_ok else d < DELTA_MAX
        if not ok:
            rule = (
                "0 < delta <= 1/sqrt(3)"
                if self.law == "gamma"
                else "0 <= delta <= 1/sqrt(3)"
                if zero_ok
                else "0 <= delta < 1/sqrt(3)"
            )
            raise ConfigError(
                f"randomize.{self.key}.delta = {self.delta!r} is not admissible: the {self.law} law needs {rule}"
            )
        object.__setattr__(self, "delta", d)

    def bounds(self, mean: float) -> tuple[float, float]:
        """Support of the uniform law (or (0, inf) for gamma)."""
        if self.law == "gamma":
            return 0.0, math.inf
        a, b = mean * (1 - math.sqrt(3) * self.delta), mean * (1 + math.sqrt(3) * self.delta)
        lo, hi = min(a, b), max(a, b)
        return (max(lo, 0.0), hi) if self.key in PAYLOAD_KEYS else (lo, hi)  # (no rounding below 0)


@dataclass(frozen=True, slots=True, kw_only=True)
class EnvConfig:
    """Everything an environment needs; `from_dict` reads the YAML layout of configs/envs/."""

    plant: Config = field(default_factory=Config)
    task: TaskConfig = field(default_factory=TaskConfig)
    randomize: tuple[Dispersion, ...] = ()
    control: ControlConfig = field(default_factory=ControlConfig)
    settle: float = 1.0  # settling window after the manoeuvre [s]
    observation: str = "measured"  # the mode; YAML also {mode: MODE, signals: [NAME, ...]}
    signals: tuple[str, ...] = MEASURED  # the observed signals, in this order (SIGNALS)
    reward: RewardConfig = field(default_factory=RewardConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    # radius of gyration k [m] of the tip payload: J_p = m_p k^2 for the plant and every episode's
    # drawn mass (a solid disc of radius r: k = r / sqrt(2)); None: payload.inertia as configured
    payload_gyration: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "settle", _positive("settle", self.settle))
        if self.observation not in OBSERVATION_MODES:
            raise ConfigError(
                f"observation = {self.observation!r} is not admissible: must be one of {', '.join(OBSERVATION_MODES)}"
            )
        self._check_signals()
        keys = [d.key for d in self.randomize]
        if self.task.T0_ratio is not None and "task.T0" in keys:
            raise ConfigError("randomize.task.T0: the manoeuvre time follows task.T0_ratio here (randomise that)")
        if self.task.T0_ratio is None and "task.T0_ratio" in keys:
            raise ConfigError("randomize.task.T0_ratio: set task.T0_ratio (its mean) first")
        if self.task.T0_ratio is not None and self.support("task.T0_ratio")[0] < 1.0:
            raise ConfigError(
                f"randomize.task.T0_ratio reaches {self.support('task.T0_ratio')[0]:.4g}: its support "
                "must stay >= 1 (use the uniform law with mean (1 - sqrt(3) delta) >= 1)"
            )
        if self.payload_gyration is not None:
            k = _positive("payload_gyration", self.payload_gyration, zero=True)
            if "payload.inertia" in keys:
                raise ConfigError(
                    "randomize.payload.inertia: the inertia follows payload.mass through payload_gyration"
                )
            object.__setattr__(self, "payload_gyration", k)
            m = float(self.plant.payload.mass)
            object.__setattr__(self, "plant", apply_overrides(self.plant, [f"payload.inertia={m * k * k!r}"]))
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

    def _check_signals(self) -> None:
        sig = (self.signals,) if isinstance(self.signals, str) else tuple(self.signals)
        bad = [x for x in sig if x not in SIGNALS]
        if bad or not sig or len(set(sig)) != len(sig):
            why = f"unknown {bad}" if bad else "empty" if not sig else "a signal is given twice"
            raise ConfigError(
                f"observation.signals = {list(sig)} is not admissible ({why}): choose distinct names "
                f"among {', '.join(SIGNALS)}"
            )
        object.__setattr__(self, "signals", sig)
        if self.disturbance.noise.get("tip_accel", 0.0) > 0 and "tip_accel" not in sig:
            raise ConfigError("disturbance.noise.tip_accel: the tip accelerometer is not in observation.signals")

    # -- derived quantities ------------------------------------------------------------------
    def min_time(self, psi0):
        """The bang-bang rest-to-rest time 2 sqrt(psi0 / control.max_accel) [s] of targets psi0 [rad]."""
        return 2.0 * (psi0 / self.control.max_accel) ** 0.5

    def mean(self, key: str) -> float:
        """Configured (mean) value of a randomisable key; springs 'auto' resolve later (model.k_auto).
        With task.T0_ratio, task.T0 is the nominal T0_ratio min_time(psi0) of the means."""
        if key == "task.T0_ratio" and self.task.T0_ratio is None:
            raise ConfigError("task.T0_ratio is not set: the manoeuvre time is task.T0")
        if key == "task.T0" and self.task.T0_ratio is not None:
            return self.task.T0_ratio * self.min_time(self.task.psi0)
        if key in TASK_KEYS:
            return float(getattr(self.task, key.split(".")[1]))
        if key in ("hub.k_v", "hub.k_theta"):
            v = self.plant.get(key)
            return math.inf if v == "auto" else float(v) if v != "rigid" else 0.0
        if key == "beam.clamp_angle":
            return float(self.plant.beam.clamp_angle)
        if key in PAYLOAD_KEYS:
            return float(self.plant.get(key))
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
        usable = ", ".join(HUB_KEYS + TASK_KEYS + PAYLOAD_KEYS)
        raise ConfigError(
            f"randomize: key {key!r} cannot be random: use {usable} or a numeric section.* key "
            "(e.g. section.material.E1)"
        )

    @property
    def section_keys(self) -> tuple[str, ...]:
        return tuple(d.key for d in self.randomize if d.key.startswith(SECTION_PREFIX))

    @property
    def payload_keys(self) -> tuple[str, ...]:
        """The random payload keys (payload.mass, payload.inertia), in PAYLOAD_KEYS order."""
        random = {d.key for d in self.randomize}
        return tuple(k for k in PAYLOAD_KEYS if k in random)

    @property
    def model_keys(self) -> tuple[str, ...]:
        """The random keys that need the model built per sample: the section's and the payload's."""
        return self.section_keys + self.payload_keys

    def dispersion(self, key: str) -> Dispersion | None:
        return next((d for d in self.randomize if d.key == key), None)

    def support(self, key: str) -> tuple[float, float]:
        """Range a task parameter can take (its mean if it is not random); T0 from T0_ratio's and psi0's."""
        if key == "task.T0" and self.task.T0_ratio is not None:
            (r0, r1), (p0, p1) = self.support("task.T0_ratio"), self.support("task.psi0")
            return r0 * self.min_time(p0), r1 * self.min_time(p1)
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
            raise ConfigError(
                "randomize.task.T0, T0_ratio and psi0 must use the uniform law (a bounded manoeuvre time)"
            )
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
        valid = [f.name for f in dataclasses.fields(cls) if f.name != "signals"] + ["name", "description", "id"]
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
        parts = {
            "task": TaskConfig,
            "control": ControlConfig,
            "reward": RewardConfig,
            "disturbance": DisturbanceConfig,
            "limits": LimitsConfig,
        }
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
        for k in ("settle", "observation", "payload_gyration"):
            if k in data:
                kw[k] = data[k]
        obs = kw.get("observation")
        if isinstance(obs, Mapping):  # {mode: measured | full, signals: [...]}
            if set(obs) - {"mode", "signals"}:
                raise ConfigError(
                    f"observation: unknown key(s) {sorted(set(obs) - {'mode', 'signals'})}; valid: mode, signals"
                )
            kw["observation"] = obs.get("mode", "measured")
            kw["signals"] = obs.get("signals", MEASURED)
        return cls(**kw)

    def to_dict(self) -> dict:
        """Plain, YAML-safe dict; from_dict(to_dict()) rebuilds an equal config."""

        def plain(obj) -> dict:
            return {
                f.name: (dict(v) if isinstance(v := getattr(obj, f.name), Mapping) else v)
                for f in dataclasses.fields(obj)
            }

        return {
            "plant": self.plant.to_dict(),
            "task": plain(self.task),
            "randomize": {d.key: {"law": d.law, "delta": d.delta} for d in self.randomize},
            "control": {k: v for k, v in plain(self.control).items()},
            "settle": self.settle,
            "observation": self.observation
            if self.signals == MEASURED
            else {"mode": self.observation, "signals": list(self.signals)},
            "reward": plain(self.reward),
            "disturbance": plain(self.disturbance),
            "limits": plain(self.limits),
            "payload_gyration": self.payload_gyration,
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
