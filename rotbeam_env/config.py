"""Typed, validated simulator configuration (SI units); loaded from YAML with dotted-key overrides by
rotbeam_env.config_io (load_config, apply_overrides, re-exported here)."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar, Literal

import numpy as np

__all__ = ["ConfigError", "Config", "BeamConfig", "BoxSection", "DirectSection", "SectionConfig", "SECTION_TYPES",
           "HubConfig", "DampingConfig", "ModelConfig", "IntegratorConfig", "PayloadConfig", "section_properties"]

_IO_NAMES = ("apply_overrides", "load_config")  # defined in rotbeam_env.config_io, which builds a Config


def __getattr__(name: str) -> Any:
    """Re-export the YAML / dotted-override loaders (PEP 562): imported on first use, as config_io imports Config."""
    if name in _IO_NAMES:
        from rotbeam_env import config_io
        return getattr(config_io, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class ConfigError(ValueError):
    """An inadmissible configuration; the message names the dotted key, the value and the admissible range."""


# ----------------------------------------------------------------------------------------------- checks
Check = Callable[[str, Any], Any]  # (dotted key, raw value) -> value to store, or raises ConfigError
_INF = ("inf", ".inf", "+inf", "infinity", "+infinity")


def _fail(key: str, value: Any, rule: str) -> None:
    raise ConfigError(f"{key} = {value!r} is not admissible: {rule}")


def _number(rule: str, ok: Callable[[float], bool], words: tuple[str, ...] = (), inf: bool = False,
            integer: bool = False) -> Check:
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
            _fail(key, value, text)
        return int(x) if integer else x

    return check


def _choice(*options: Any) -> Check:
    """One of `options`, of the same type (so 1 is not True and 'true' is not True)."""
    def check(key: str, value: Any) -> Any:
        if not any(type(value) is type(o) and value == o for o in options):
            _fail(key, value, "must be one of " + ", ".join(map(repr, options)))
        return value

    return check


def _numbers(element: Check, length: int | None = None, what: str = "", symmetric: bool = False) -> Check:
    """Non-empty list of numbers (stored as a tuple), each passing `element`; palindromic if `symmetric`."""
    def check(key: str, value: Any) -> tuple:
        items = None if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__") else list(value)
        if not items or (length is not None and len(items) != length):
            _fail(key, value, f"must be a list of {length or 'one or more'} numbers{what}")
        out = tuple(element(f"{key}[{i}]", v) for i, v in enumerate(items))
        if symmetric and out != out[::-1]:
            _fail(key, value, "must be symmetric, inner to outer = outer to inner (B = 0, docs/model.md)")
        return out

    return check


_positive = _number("> 0", lambda x: x > 0)
_nonnegative = _number(">= 0", lambda x: x >= 0)
_finite = _number("", lambda x: True)
_count = _number(">= 1", lambda x: x >= 1, integer=True)


def _material(key: str, value: Any) -> str | Mapping[str, float]:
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


def _fix(obj: Any, name: str, check: Check) -> None:
    """Validate field `name` of a frozen dataclass (in __post_init__) and store its normalised value."""
    object.__setattr__(obj, name, check(f"{obj.SECTION}.{name}", getattr(obj, name)))


# --------------------------------------------------------------------------------------------- sections
@dataclass(frozen=True, slots=True, kw_only=True)
class BeamConfig:
    """Beam geometry and mesh (docs/model.md)."""

    SECTION: ClassVar[str] = "beam"
    length: float = 1.0  # L [m]
    hub_radius: float = 0.2  # R0 [m], hub axis to the clamped root
    clamp_angle: float = 0.1  # alpha [rad], beam axis vs radial direction, counter-clockwise > 0 (A17)
    elements: int = 20  # number of finite elements [-]

    def __post_init__(self) -> None:
        _fix(self, "length", _positive)
        _fix(self, "hub_radius", _nonnegative)
        _fix(self, "clamp_angle", _number("with |alpha| < pi/2", lambda x: abs(x) < math.pi / 2))
        _fix(self, "elements", _count)

    @property
    def element_length(self) -> float:
        """L_e [m] of the uniform mesh."""
        return self.length / self.elements


@dataclass(frozen=True, slots=True, kw_only=True)
class BoxSection:
    """Thin-walled laminated box, mid-line contour dimensions (docs/model.md)."""

    SECTION: ClassVar[str] = "section"
    type: ClassVar[str] = "box"
    width: float = 0.03  # b [m], along y, in the plane of rotation
    height: float = 0.01  # h [m], along z, parallel to the hub axis
    wall: float = 0.002  # e [m], laminate thickness
    layup: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)  # ply angles [deg], inner to outer face, equal thicknesses
    material: str | Mapping[str, float] = field(default="AS4/3501", hash=False)  # name, or E1,E2,G12 [Pa],nu12,rho
    shear_coefficient: float | Literal["energy"] = "energy"  # kappa [-]; "energy": thin-walled energy method, §3.3

    def __post_init__(self) -> None:
        _fix(self, "width", _positive)
        _fix(self, "height", _positive)
        _fix(self, "wall", _positive)
        if self.wall >= min(self.width, self.height):  # the clear inner dimensions b - e, h - e must stay > 0
            _fail("section.wall", self.wall, f"must be < min(section.width, section.height) = "
                                             f"{min(self.width, self.height)!r}")
        _fix(self, "layup", _numbers(_finite, what=" (ply angles in degrees)", symmetric=True))
        _fix(self, "material", _material)
        _fix(self, "shear_coefficient", _number("> 0", lambda x: x > 0, ("energy",)))

    @property
    def ply_thickness(self) -> float:
        """Thickness of one ply [m]."""
        return self.wall / len(self.layup)


@dataclass(frozen=True, slots=True, kw_only=True)
class DirectSection:
    """Section constants J_ij given directly (docs/model.md), e.g. the Kane, Ryan & Banerjee (1987) beam."""

    SECTION: ClassVar[str] = "section"
    type: ClassVar[str] = "direct"
    EA: float  # J11E [N]
    EI: float  # J22E [N m^2]
    GAs: float  # J11G = kappa G A [N]; inf = Euler-Bernoulli limit
    rhoA: float  # J11rho, mass per length [kg/m]
    rhoI: float  # J22rho, rotary inertia per length [kg m]; 0 = none
    EI4: float = 0.0  # J33E [N m^4], quartic terms of the full model
    GI: float = 0.0  # J22G [N m^2], quartic terms of the full model

    def __post_init__(self) -> None:
        for name in ("EA", "EI", "rhoA"):
            _fix(self, name, _positive)
        _fix(self, "GAs", _number("> 0", lambda x: x > 0, inf=True))
        for name in ("rhoI", "EI4", "GI"):
            _fix(self, name, _nonnegative)


SectionConfig = BoxSection | DirectSection
SECTION_TYPES: dict[str, type] = {"box": BoxSection, "direct": DirectSection}
_spring = _number("> 0", lambda x: x > 0, ("auto", "rigid"))


@dataclass(frozen=True, slots=True, kw_only=True)
class HubConfig:
    """Hub springs on v(0) and theta(0); u(0) = 0 always (docs/model.md)."""

    SECTION: ClassVar[str] = "hub"
    # "auto": 10^2 max_i K_ii of the assembled elastic stiffness, computed by the model; "rigid": dof removed
    k_v: float | Literal["auto", "rigid"] = "auto"  # [N/m]
    k_theta: float | Literal["auto", "rigid"] = "auto"  # [N m/rad]

    def __post_init__(self) -> None:
        _fix(self, "k_v", _spring)
        _fix(self, "k_theta", _spring)


@dataclass(frozen=True, slots=True, kw_only=True)
class DampingConfig:
    """Rayleigh damping C = eta1 M + eta2 K fitted on the first two non-rotating modes (docs/model.md)."""

    SECTION: ClassVar[str] = "damping"
    zeta: tuple[float, float] = (0.01, 0.01)  # modal damping ratios xi1, xi2 [-]

    def __post_init__(self) -> None:
        _fix(self, "zeta", _numbers(_number(">= 0 and < 1", lambda x: 0 <= x < 1), 2, " in [0, 1)"))


@dataclass(frozen=True, slots=True, kw_only=True)
class ModelConfig:
    """Which strain energy is used (docs/model.md)."""

    SECTION: ClassVar[str] = "model"
    nonlinear: bool = True  # False: linear elastic forces only
    # full: cubic + quartic terms; cubic: the paper's U_DR; corotational: geometrically exact in the
    # plane, for large motion (docs/large_motion.md)
    strain: Literal["full", "cubic", "corotational"] = "full"
    # point: the membrane strain at every quadrature point (the paper's); average: its element
    # mean, a cure of membrane locking on coarse meshes of slender beams (needs strain: full)
    membrane: Literal["point", "average"] = "point"

    def __post_init__(self) -> None:
        _fix(self, "nonlinear", _choice(True, False))
        _fix(self, "strain", _choice("full", "cubic", "corotational"))
        _fix(self, "membrane", _choice("point", "average"))
        if self.membrane == "average" and self.strain != "full":
            raise ConfigError(f"model.membrane = 'average' needs model.strain = 'full' (got {self.strain!r}): the averaged "
                              "term is the full membrane energy (EA/2) eps^2")


@dataclass(frozen=True, slots=True, kw_only=True)
class IntegratorConfig:
    """Time integration (docs/integrator.md). To add a key: a field with its default and one _fix line."""

    SECTION: ClassVar[str] = "integrator"
    dt: float | Literal["auto"] = "auto"  # time step [s]; "auto": chosen by the integrator
    rtol: float = 1e-6  # relative tolerance of the end-of-step solve [-]
    max_iter: int = 8  # maximum (Newton or fixed-point) iterations per step [-]

    def __post_init__(self) -> None:
        _fix(self, "dt", _number("> 0", lambda x: x > 0, ("auto",)))
        _fix(self, "rtol", _number("> 0 and < 1", lambda x: 0 < x < 1))
        _fix(self, "max_iter", _count)


@dataclass(frozen=True, slots=True, kw_only=True)
class PayloadConfig:
    """A rigid body centred on the tip node (docs/payload.md); 0 and 0: no payload."""

    SECTION: ClassVar[str] = "payload"
    mass: float = 0.0  # m_p [kg]
    inertia: float = 0.0  # J_p [kg m^2], about the body's own centre (the tip), axis normal to the plane of rotation

    def __post_init__(self) -> None:
        _fix(self, "mass", _nonnegative)
        _fix(self, "inertia", _nonnegative)


# ----------------------------------------------------------------------------------------------- config
_SECTIONS: dict[str, tuple[type, ...]] = {"beam": (BeamConfig,), "section": (BoxSection, DirectSection),
                                          "hub": (HubConfig,), "damping": (DampingConfig,), "model": (ModelConfig,),
                                          "integrator": (IntegratorConfig,), "payload": (PayloadConfig,)}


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
        _fail(name, values, "must be a mapping of keys")
    cls = _SECTIONS[name][0]
    if name == "section":
        cls = SECTION_TYPES[_choice(*SECTION_TYPES)("section.type", values.get("type", "box"))]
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
                _fail(name, getattr(self, name), f"must be a {kinds} (Config.from_dict builds one from a mapping)")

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
            elif dataclasses.is_dataclass(node) and (part in _keys(type(node))
                                                     or (depth, part) == (1, "type") and hasattr(node, "type")):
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
