"""The checks of configuration values: each turns a raw value (from YAML, an override or code) into the
value a section stores, or raises ConfigError naming the dotted key, the value and the admissible range.

Used by the section dataclasses of rotbeam_env.config_sections; rotbeam_env.config re-exports ConfigError.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

__all__ = [
    "Check",
    "ConfigError",
    "choice",
    "count",
    "fail",
    "finite",
    "fix",
    "material",
    "nonnegative",
    "number",
    "numbers_list",
    "positive",
]


class ConfigError(ValueError):
    """An inadmissible configuration; the message names the dotted key, the value and the admissible range."""


Check = Callable[[str, Any], Any]  # (dotted key, raw value) -> value to store, or raises ConfigError
_INF = ("inf", ".inf", "+inf", "infinity", "+infinity")


def fail(key: str, value: Any, rule: str) -> None:
    """Raise the ConfigError of `value` at dotted `key`, which breaks `rule` (the admissible range)."""
    raise ConfigError(f"{key} = {value!r} is not admissible: {rule}")


def number(
    rule: str, ok: Callable[[float], bool], words: tuple[str, ...] = (), inf: bool = False, integer: bool = False
) -> Check:
    """Finite real (or integral, stored as int) number satisfying `ok`; or a literal of `words`; or +inf if `inf`."""
    allowed = [repr(w) for w in words] + ["inf"] * inf + [f"{'an integer' if integer else 'a finite number'} {rule}"]
    text = "must be " + (", ".join(allowed[:-1]) + " or " if len(allowed) > 1 else "") + allowed[-1].strip()

    def check(key: str, value: Any) -> float | int | str:
        if isinstance(value, str) and value in words:
            return value
        if inf and (value == math.inf if isinstance(value, numbers.Real) else str(value).strip().lower() in _INF):
            return math.inf
        try:  # a string is parsed too: YAML 1.1 reads 1e-8 (no dot) as a string
            real = isinstance(value, str | numbers.Real) and not isinstance(value, bool)
            x = float(value) if real else math.nan
        except (ValueError, OverflowError):
            x = math.nan
        if not math.isfinite(x) or not ok(x) or (integer and not x.is_integer()):  # 20.0 passes as an integer
            fail(key, value, text)
        return int(x) if integer else x

    return check


def choice(*options: Any) -> Check:
    """One of `options`, of the same type (so 1 is not True and 'true' is not True)."""

    def check(key: str, value: Any) -> Any:
        if not any(type(value) is type(o) and value == o for o in options):
            fail(key, value, "must be one of " + ", ".join(map(repr, options)))
        return value

    return check


def numbers_list(element: Check, length: int | None = None, what: str = "", symmetric: bool = False) -> Check:
    """Non-empty list of numbers (stored as a tuple), each passing `element`; palindromic if `symmetric`."""

    def check(key: str, value: Any) -> tuple:
        items = None if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__") else list(value)
        if not items or (length is not None and len(items) != length):
            fail(key, value, f"must be a list of {length or 'one or more'} numbers{what}")
        out = tuple(element(f"{key}[{i}]", v) for i, v in enumerate(items))
        if symmetric and out != out[::-1]:
            fail(key, value, "must be symmetric, inner to outer = outer to inner (B = 0, docs/model.md)")
        return out

    return check


positive = number("> 0", lambda x: x > 0)
nonnegative = number(">= 0", lambda x: x >= 0)
finite = number("", lambda x: True)
count = number(">= 1", lambda x: x >= 1, integer=True)


def material(key: str, value: Any) -> str | Mapping[str, float]:
    """A library name (kept as given) or a ply mapping (kept as read-only floats), checked by get_material."""
    from rotbeam_env.section.materials import (  # imported here: the ply library lives in its own module
        Ply,
        get_material,
    )

    try:
        ply = get_material(value, key=key)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if isinstance(value, str):
        return value
    return MappingProxyType({f.name: getattr(ply, f.name) for f in dataclasses.fields(Ply)})


def fix(obj: Any, name: str, check: Check) -> None:
    """Validate field `name` of a frozen dataclass (in __post_init__) and store its normalised value."""
    object.__setattr__(obj, name, check(f"{obj.SECTION}.{name}", getattr(obj, name)))
