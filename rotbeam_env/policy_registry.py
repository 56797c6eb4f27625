"""Policies by name, from any installed package: the entry-point group `rotbeam_env.policies`.

A package registers a policy in its pyproject.toml,

    [project.entry-points."rotbeam_env.policies"]
    my-policy = "my_package.module:factory"

where `factory(config)` takes the environment's EnvConfig and returns an object with the
Stable-Baselines3 signature `predict(observation, state=None, episode_start=None,
deterministic=True) -> (actions, state)`. The first line of the factory's docstring is the
policy's description (`rotbeam evaluate --list-policies`). A policy trained on one environment
may say so in an attribute `trained_on` (a registered env id); evaluating it on another id warns
(`check_trained_on`). This repository's agents/ package registers the rule policies, the
classical baselines (`lqr`) and each shipped learned policy (pyproject.toml).

Saved run folders are loaded by the group `rotbeam_env.policy_loaders`: `loader(path, config)`
returns such an object or raises. rotbeam_env itself imports no policy package.
"""

from __future__ import annotations

import warnings
from importlib import metadata
from pathlib import Path
from typing import Any

GROUP = "rotbeam_env.policies"
LOADER_GROUP = "rotbeam_env.policy_loaders"


class PolicyError(ValueError):
    """An unknown policy name, an unloadable plugin or saved run; reported by the CLI in one line."""


class PolicyEnvWarning(UserWarning):
    """A policy evaluated on another environment id than the one it was trained on."""


def _entry_points(group: str) -> dict[str, metadata.EntryPoint]:
    """name -> entry point of `group`, in discovery order; the first of a duplicated name wins."""
    out: dict[str, metadata.EntryPoint] = {}
    for ep in metadata.entry_points(group=group):
        out.setdefault(ep.name, ep)
    return out


def policy_names() -> tuple[str, ...]:
    """The names of the registered policies."""
    return tuple(_entry_points(GROUP))


def _load(ep: metadata.EntryPoint):
    try:
        return ep.load()
    except Exception as exc:  # a broken plugin: name it instead of a traceback
        raise PolicyError(f"policy {ep.name!r} ({ep.value}) cannot be imported: {type(exc).__name__}: {exc}") from None


def describe(obj) -> str:
    """The first line of obj's docstring ('' if none)."""
    doc = (getattr(obj, "__doc__", None) or "").strip()
    return doc.splitlines()[0].strip() if doc else ""


def list_policies() -> list[tuple[str, str]]:
    """(name, description) of every registered policy (imports each factory's module). A policy whose
    module cannot be imported (an optional dependency missing) is listed with the reason."""
    out = []
    for name, ep in _entry_points(GROUP).items():
        try:
            out.append((name, describe(_load(ep))))
        except PolicyError as err:
            out.append((name, f"(not available: {err})"))
    return out


def make_policy(name: str, config) -> Any:
    """The registered policy `name` for the environment config `config` (an EnvConfig)."""
    eps = _entry_points(GROUP)
    if name not in eps:
        known = ", ".join(eps) or "none (is the agents package installed?)"
        raise PolicyError(
            f"policy {name!r} is unknown; registered policies: {known} "
            "(rotbeam evaluate --list-policies), or give the path of a saved run folder"
        )
    return _load(eps[name])(config)


def load_saved(path: str | Path, config) -> Any:
    """A saved run folder (or its model file) through the registered loaders, tried in turn."""
    p = Path(path)
    if not (p.exists() or p.with_name(p.name + ".zip").exists()):
        raise PolicyError(f"policy path {str(path)!r} does not exist")
    loaders = _entry_points(LOADER_GROUP)
    if not loaders:
        raise PolicyError(
            f"policy path given ({str(path)!r}) but no saved-run loader is installed "
            f"(entry-point group {LOADER_GROUP}; the agents package registers one)"
        )
    errors = []
    for name, ep in loaders.items():
        try:
            return _load(ep)(str(path), config)
        except Exception as exc:  # a corrupt or foreign file: one clear line, not a traceback
            errors.append(f"{name}: {type(exc).__name__}: {exc}")
    raise PolicyError(f"policy path {str(path)!r} cannot be loaded: {'; '.join(errors)}")


def _looks_like_path(text: str) -> bool:
    p = Path(text)
    return p.exists() or p.with_name(p.name + ".zip").exists() or "/" in text or "\\" in text or p.suffix == ".zip"


def resolve_policy(policy: Any, config) -> tuple[str, Any]:
    """(label, object with predict) from a policy object, a registered name or a saved-run path."""
    if hasattr(policy, "predict") and not isinstance(policy, (str, Path)):
        return type(policy).__name__, policy
    if not isinstance(policy, (str, Path)):
        raise PolicyError(f"policy {policy!r} is not admissible: give a name, a path or an object with predict()")
    text = str(policy)
    if isinstance(policy, str) and text in _entry_points(GROUP):
        return text, make_policy(text, config)
    if _looks_like_path(text):
        return text, load_saved(text, config)
    return text, make_policy(text, config)  # unknown: the error lists the registered names


def check_trained_on(policy: Any, label: str, env_id: str | None) -> None:
    """Warn (PolicyEnvWarning) when `policy.trained_on` names another env id than `env_id`.

    Nothing is checked for a policy without `trained_on` or an environment without an id (a
    custom EnvConfig)."""
    trained_on = getattr(policy, "trained_on", None)
    if trained_on and env_id and trained_on != env_id:
        warnings.warn(
            f"policy {label!r} was trained on {trained_on} but is evaluated on {env_id}: another plant or "
            f"task than its training (evaluate it on {trained_on} for its own results)",
            PolicyEnvWarning,
            stacklevel=3,
        )  # the caller of evaluate()
