"""Typed, validated simulator configuration (SI units): the Config of seven sections, its plain-dict form,
and the section properties it implies.

The section classes live in rotbeam_env.config_sections and the value checks in
rotbeam_env.config_checks; the sections and ConfigError are re-exported here. A Config is loaded
from YAML with dotted-key overrides by rotbeam_env.config_io (load_config, apply_overrides,
re-exported here too).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rotbeam_env import config_sections
from rotbeam_env.config_checks import ConfigError, choice, fail
from rotbeam_env.config_sections import (
    SECTION_TYPES,
    BeamConfig,
    BoxSection,
    DampingConfig,
    DirectSection,
    HubConfig,
    IntegratorConfig,
    ModelConfig,
    PayloadConfig,
    SectionConfig,
)

__all__ = ["ConfigError", "Config", *config_sections.__all__, "section_properties"]

_IO_NAMES = ("apply_overrides", "load_config")  # defined in rotbeam_env.config_io, which builds a Config


def __getattr__(name: str) -> Any:
    """Re-export the YAML / dotted-override loaders (PEP 562): imported on first use, as config_io imports Config."""
    if name in _IO_NAMES:
        from rotbeam_env import config_io

        return getattr(config_io, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_SECTIONS: dict[str, tuple[type, ...]] = {
    "beam": (BeamConfig,),
    "section": (BoxSection, DirectSection),
    "hub": (HubConfig,),
    "damping": (DampingConfig,),
    "model": (ModelConfig,),
    "integrator": (IntegratorConfig,),
    "payload": (PayloadConfig,),
}


def _keys(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def _check_keys(cls: type, values: Mapping[str, Any]) -> None:
    """Raise on keys that are not fields of section class `cls` (section.type is always valid)."""
    name = cls.SECTION
    valid = ["type", *_keys(cls)] if name == "section" else _keys(cls)
    where = f" for section.type = {cls.type!r}" if name == "section" else ""
    for key, value in values.items():
        if key not in valid:
            raise ConfigError(f"unknown key {name}.{key} = {value!r}{where}; valid keys of {name}: {', '.join(valid)}")


def _build(name: str, values: Mapping[str, Any]) -> Any:
    """Section `name` from a mapping of its keys (section.type selects the section class)."""
    if not isinstance(values, Mapping):
        fail(name, values, "must be a mapping of keys")
    cls = _SECTIONS[name][0]
    if name == "section":
        cls = SECTION_TYPES[choice(*SECTION_TYPES)("section.type", values.get("type", "box"))]
    _check_keys(cls, values)
    for f in dataclasses.fields(cls):
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING and f.name not in values:
            raise ConfigError(f"{name}.{f.name} is required for {name}.type = {cls.type!r}")
    return cls(**{k: v for k, v in values.items() if k != "type"})


def _plain(value: Any) -> Any:
    """YAML-safe copy: tuples to lists, read-only mappings to dicts."""
    return list(value) if isinstance(value, tuple) else dict(value) if isinstance(value, Mapping) else value


@dataclass(frozen=True, slots=True, kw_only=True)
class Config:
    """The complete simulator configuration; the defaults are the paper's beam (configs/paper.yaml)."""

    beam: BeamConfig = field(default_factory=BeamConfig)
    section: SectionConfig = field(default_factory=BoxSection)
    hub: HubConfig = field(default_factory=HubConfig)
    damping: DampingConfig = field(default_factory=DampingConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    integrator: IntegratorConfig = field(default_factory=IntegratorConfig)
    payload: PayloadConfig = field(default_factory=PayloadConfig)

    def __post_init__(self) -> None:
        for name, classes in _SECTIONS.items():
            if not isinstance(getattr(self, name), classes):
                kinds = " or ".join(c.__name__ for c in classes)
                fail(name, getattr(self, name), f"must be a {kinds} (Config.from_dict builds one from a mapping)")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> Config:
        """Build from a nested mapping {section: {key: value}}; absent sections and keys keep their defaults."""
        if not isinstance(data, Mapping | None):
            raise ConfigError(f"a configuration must be a mapping of sections, got {data!r}")
        for name in data or {}:
            if name not in _SECTIONS:
                raise ConfigError(f"unknown key {name} = {data[name]!r}; valid sections: {', '.join(_SECTIONS)}")
        return cls(**{name: _build(name, {} if v is None else v) for name, v in (data or {}).items()})

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain dict (lists, floats including inf, str, bool): YAML-safe; from_dict(to_dict()) == self."""
        out = {}
        for name in _SECTIONS:
            part = getattr(self, name)
            head = {"type": part.type} if name == "section" else {}
            out[name] = head | {k: _plain(getattr(part, k)) for k in _keys(type(part))}
        return out

    def get(self, key: str) -> Any:
        """Value at a dotted key, e.g. config.get("beam.length"), config.get("section.material.E1")."""
        node: Any = self
        for depth, part in enumerate(key.split(".")):
            if isinstance(node, Mapping) and part in node:
                node = node[part]
            elif dataclasses.is_dataclass(node) and (
                part in _keys(type(node)) or (depth, part) == (1, "type") and hasattr(node, "type")
            ):
                node = getattr(node, part)
            else:
                raise ConfigError(f"unknown key {key!r}")
        return node


def section_properties(cfg: Config | SectionConfig, batch: Mapping[str, np.ndarray] | None = None):
    """SectionProperties (rotbeam_env.section.constants) of the configured box or direct section (docs/model.md).

    batch: per-sample values of numeric section keys, {"section.KEY" or "section.material.KEY":
    array (S,)}, which replace the configured ones: then one SectionProperties of arrays (S,),
    the S sections computed together (as S configs with those values would give them; each value
    checked with a message naming the key and the sample)."""
    from rotbeam_env.section import (
        constants as sec,  # imported here so the configuration does not depend on the section code
    )
    from rotbeam_env.section.materials import get_material

    part = cfg.section if isinstance(cfg, Config) else cfg
    values = {k: _plain(getattr(part, k)) for k in _keys(type(part))}
    ply_values = {}  # the batch's ply moduli, set on the configured material at once below
    for key, v in (batch or {}).items():
        name = key.removeprefix("section.")
        v = np.asarray(v, dtype=float)
        if name.startswith("material.") and "material" in values:
            ply_values[name.split(".", 1)[1]] = v
        elif name in values and name not in ("type", "layup", "material"):
            values[name] = v
        else:
            raise ConfigError(f"{key}: not a numeric key of section.type = {part.type!r}")
    if ply_values:
        ply = get_material(values["material"], key="section.material")
        values["material"] = {f.name: getattr(ply, f.name) for f in dataclasses.fields(ply)} | ply_values
    if isinstance(part, DirectSection):
        return sec.direct_section(**values)
    if isinstance(values["shear_coefficient"], str):  # "energy"
        values["shear_coefficient"] = None  # box_section then computes kappa by the energy method
    return sec.box_section(**values)
