"""Reading a Config from YAML and applying "SECTION.KEY=VALUE" overrides (re-exported by rotbeam_env.config)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from rotbeam_env.config import _SECTIONS, Config, ConfigError, _build, _check_keys

__all__ = ["apply_overrides", "load_config"]


def apply_overrides(config: Config, overrides: Sequence[str]) -> Config:
    """`config` with "SECTION.KEY=VALUE" items applied (VALUE parsed by yaml.safe_load), revalidated.

    A change of section.type builds a new section from the section keys of the same list (e.g. the direct constants).
    """
    changes: dict[str, dict[str, Any]] = {}
    for item in [overrides] if isinstance(overrides, str) else overrides:
        key, sep, text = str(item).partition("=")
        name, dot, sub = key.strip().partition(".")
        if not sep or not key.strip():
            raise ConfigError(f"override {item!r} is malformed: expected KEY=VALUE, e.g. beam.length=2.5")
        if name not in _SECTIONS or not dot or not sub:
            raise ConfigError(
                f"override {item!r}: unknown key {key.strip()!r}; keys are SECTION.KEY (e.g. beam.length)"
                f" with SECTION one of {', '.join(_SECTIONS)}"
            )
        try:
            changes.setdefault(name, {})[sub] = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ConfigError(f"override {item!r}: the value of {key.strip()} is not valid YAML ({exc})") from None
    updated = {}
    for name, values in changes.items():
        current = getattr(config, name)
        if name == "section" and values.get("type", current.type) != current.type:
            updated[name] = _build(name, values)  # keys of the previous section type do not carry over
            continue
        _check_keys(type(current), values)
        updated[name] = dataclasses.replace(current, **{k: v for k, v in values.items() if k != "type"})
    return dataclasses.replace(config, **updated)


def load_config(path: str | Path | None = None, overrides: Sequence[str] = ()) -> Config:
    """Config from a YAML file (None: the paper's beam, Config()), then `overrides` as in apply_overrides."""
    if path is None:
        return apply_overrides(Config(), overrides)
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} not found") from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ConfigError(f"config file {str(path)!r} cannot be read as YAML: {exc}") from None
    try:
        return apply_overrides(Config.from_dict(data), overrides)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
