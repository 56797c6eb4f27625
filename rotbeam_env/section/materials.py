"""Orthotropic ply properties, the built-in material library and the shared admissibility check."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

__all__ = ["Ply", "MATERIALS", "get_material", "admissible_number"]


def admissible_number(key: str, value: Any, *, strict: bool = True, allow_inf: bool = False) -> float:
    """Return ``value`` as a float if it is a number > 0 (``strict``) or >= 0, else raise.

    ``allow_inf`` admits +inf (a limit such as rigid shear); NaN and -inf are never admissible.
    The message names the key, the value and the admissible range, so a bad config entry
    is found without a debugger. A numpy array of numbers (a batch of samples, as the per-sample
    sections of a vector env) is checked entry by entry and returned as a float array; the
    message then names the first inadmissible entry and its sample index.
    """
    bound = "> 0" if strict else ">= 0"
    rule = f"must be a number {bound} (+inf allowed)" if allow_inf else f"must be a finite number {bound}"
    if isinstance(value, np.ndarray) and value.ndim > 0:
        if value.dtype.kind not in "iuf":
            raise ValueError(f"{key} = {value!r} is not admissible: {rule}")
        x = value.astype(float)
        ok = ~np.isnan(x) & (np.isfinite(x) | allow_inf & (x > 0)) & ((x > 0.0) if strict else (x >= 0.0))
        if not ok.all():
            i = int(np.flatnonzero(~ok.ravel())[0])
            raise ValueError(f"{key} = {x.ravel()[i]} (sample {i}) is not admissible: {rule}")
        return x
    # bool is an int subclass; True as a modulus is always a mistake.
    number = None if isinstance(value, bool) else _as_float(value)
    ok = (
        number is not None
        and not math.isnan(number)
        and (allow_inf or math.isfinite(number))
        and (number > 0.0 if strict else number >= 0.0)
    )
    if not ok:
        raise ValueError(f"{key} = {value} is not admissible: {rule}")
    return number


def _as_float(value: Any) -> float | None:
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


@dataclass(frozen=True, slots=True, kw_only=True)
class Ply:
    """Unidirectional ply in its material axes (1 = fibre, 2 = transverse, in-plane).

    E1, E2: Young's moduli [Pa]; G12: in-plane shear modulus [Pa]; nu12: major Poisson
    ratio [-]; rho: density [kg/m^3]; each a float, or a numpy array (S,) for a batch of S plies
    (the laminate and section functions then broadcast over it). Transverse-shear and out-of-plane constants
    (G13, G23, nu13, nu23) are not needed: the wall's transverse shear is neglected (§2).
    """

    E1: float
    E2: float
    G12: float
    nu12: float
    rho: float

    def __post_init__(self) -> None:
        for name in ("E1", "E2", "G12", "nu12", "rho"):
            object.__setattr__(self, name, admissible_number(f"ply.{name}", getattr(self, name)))
        # Positive-definite plane-stress compliance needs nu12 * nu21 = nu12^2 E2/E1 < 1.
        bound = np.sqrt(self.E1 / self.E2)
        ok = self.nu12 < bound
        if not np.all(ok):
            if np.ndim(ok) == 0:
                raise ValueError(
                    f"ply.nu12 = {self.nu12} is not admissible: must satisfy 0 < nu12 < sqrt(E1/E2) = "
                    f"{float(bound):.6g}"
                )
            # fields may be arrays (a batch of plies, one per sample): name the first bad one
            nu, b = (np.ravel(x) for x in np.broadcast_arrays(self.nu12, bound))
            i = int(np.flatnonzero(~np.ravel(ok))[0])
            raise ValueError(
                f"ply.nu12 = {nu[i]} (sample {i}) is not admissible: must satisfy 0 < nu12 < sqrt(E1/E2) = {b[i]:.6g}"
            )

    @property
    def nu21(self) -> float:
        """Minor Poisson ratio nu21 = nu12 E2/E1 [-]."""
        return self.nu12 * self.E2 / self.E1


MATERIALS: dict[str, Ply] = {
    # Graphite/epoxy of the paper's numerical studies (Piovan & Sampaio, §5).
    "AS4/3501": Ply(E1=144e9, E2=9.65e9, G12=4.14e9, nu12=0.3, rho=1389.0)
}

_PLY_KEYS = tuple(f.name for f in fields(Ply))


def get_material(name_or_mapping: str | Mapping[str, Any] | Ply, *, key: str = "material") -> Ply:
    """Return a `Ply` from a library name, a mapping {E1, E2, G12, nu12, rho} or a `Ply`.

    ``key`` is the configuration key quoted in error messages (e.g. "section.material").
    Raises ValueError on an unknown name, on unknown or missing mapping keys, and on
    inadmissible property values.
    """
    if isinstance(name_or_mapping, Ply):
        return name_or_mapping
    if isinstance(name_or_mapping, str):
        if name_or_mapping not in MATERIALS:
            raise ValueError(
                f"{key} = {name_or_mapping!r} is not admissible: must be one of the known materials "
                f"{sorted(MATERIALS)} or a mapping with keys {list(_PLY_KEYS)}"
            )
        return MATERIALS[name_or_mapping]
    if isinstance(name_or_mapping, Mapping):
        given = set(name_or_mapping)
        unknown = sorted(map(str, given - set(_PLY_KEYS)))
        missing = [k for k in _PLY_KEYS if k not in given]
        if unknown or missing:
            raise ValueError(
                f"{key} = {dict(name_or_mapping)} is not admissible: a material mapping needs exactly "
                f"the keys {list(_PLY_KEYS)} (unknown: {unknown}, missing: {missing})"
            )
        try:
            return Ply(**{k: name_or_mapping[k] for k in _PLY_KEYS})
        except ValueError as err:
            raise ValueError(f"{key}: {err}") from err
    raise ValueError(
        f"{key} = {name_or_mapping!r} is not admissible: must be a material name "
        f"{sorted(MATERIALS)}, a mapping with keys {list(_PLY_KEYS)} or a Ply"
    )
