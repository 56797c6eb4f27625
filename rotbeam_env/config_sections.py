"""The sections of a simulator configuration (SI units): beam, section (box or direct), hub, damping,
model, integrator and payload, each a frozen dataclass that checks its fields on construction.

The checks are rotbeam_env.config_checks'; rotbeam_env.config assembles the sections into a Config
(and re-exports these classes).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar, Literal

from rotbeam_env.config_checks import (
    ConfigError,
    choice,
    count,
    fail,
    finite,
    fix,
    material,
    nonnegative,
    number,
    numbers_list,
    positive,
)

__all__ = [
    "BeamConfig",
    "BoxSection",
    "DirectSection",
    "SectionConfig",
    "SECTION_TYPES",
    "HubConfig",
    "DampingConfig",
    "ModelConfig",
    "IntegratorConfig",
    "PayloadConfig",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class BeamConfig:
    """Beam geometry and mesh (docs/model.md)."""

    SECTION: ClassVar[str] = "beam"
    length: float = 1.0  # L [m]
    hub_radius: float = 0.2  # R0 [m], hub axis to the clamped root
    clamp_angle: float = 0.1  # alpha [rad], beam axis vs radial direction, counter-clockwise > 0 (A17)
    elements: int = 20  # number of finite elements [-]

    def __post_init__(self) -> None:
        fix(self, "length", positive)
        fix(self, "hub_radius", nonnegative)
        fix(self, "clamp_angle", number("with |alpha| < pi/2", lambda x: abs(x) < math.pi / 2))
        fix(self, "elements", count)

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
        fix(self, "width", positive)
        fix(self, "height", positive)
        fix(self, "wall", positive)
        if self.wall >= min(self.width, self.height):  # the clear inner dimensions b - e, h - e must stay > 0
            fail(
                "section.wall",
                self.wall,
                f"must be < min(section.width, section.height) = {min(self.width, self.height)!r}",
            )
        fix(self, "layup", numbers_list(finite, what=" (ply angles in degrees)", symmetric=True))
        fix(self, "material", material)
        fix(self, "shear_coefficient", number("> 0", lambda x: x > 0, ("energy",)))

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
            fix(self, name, positive)
        fix(self, "GAs", number("> 0", lambda x: x > 0, inf=True))
        for name in ("rhoI", "EI4", "GI"):
            fix(self, name, nonnegative)


SectionConfig = BoxSection | DirectSection
SECTION_TYPES: dict[str, type] = {"box": BoxSection, "direct": DirectSection}
_spring = number("> 0", lambda x: x > 0, ("auto", "rigid"))


@dataclass(frozen=True, slots=True, kw_only=True)
class HubConfig:
    """Hub springs on v(0) and theta(0); u(0) = 0 always (docs/model.md)."""

    SECTION: ClassVar[str] = "hub"
    # "auto": 10^2 max_i K_ii of the assembled elastic stiffness, computed by the model; "rigid": dof removed
    k_v: float | Literal["auto", "rigid"] = "auto"  # [N/m]
    k_theta: float | Literal["auto", "rigid"] = "auto"  # [N m/rad]

    def __post_init__(self) -> None:
        fix(self, "k_v", _spring)
        fix(self, "k_theta", _spring)


@dataclass(frozen=True, slots=True, kw_only=True)
class DampingConfig:
    """Rayleigh damping C = eta1 M + eta2 K fitted on the first two non-rotating modes (docs/model.md)."""

    SECTION: ClassVar[str] = "damping"
    zeta: tuple[float, float] = (0.01, 0.01)  # modal damping ratios xi1, xi2 [-]

    def __post_init__(self) -> None:
        fix(self, "zeta", numbers_list(number(">= 0 and < 1", lambda x: 0 <= x < 1), 2, " in [0, 1)"))


@dataclass(frozen=True, slots=True, kw_only=True)
class ModelConfig:
    """Which strain energy is used (docs/model.md)."""

    SECTION: ClassVar[str] = "model"
    nonlinear: bool = True  # False: linear elastic forces only
    # full: cubic + quartic terms; cubic: the paper's U_DR; corotational: geometrically exact in the
    # plane, for large motion (docs/large_motion.md)
    strain: Literal["full", "cubic", "corotational"] = "corotational"
    # point: the membrane strain at every quadrature point (the paper's); average: its element
    # mean, a cure of membrane locking on coarse meshes of slender beams (needs strain: full)
    membrane: Literal["point", "average"] = "point"

    def __post_init__(self) -> None:
        fix(self, "nonlinear", choice(True, False))
        fix(self, "strain", choice("full", "cubic", "corotational"))
        fix(self, "membrane", choice("point", "average"))
        if self.membrane == "average" and self.strain != "full":
            raise ConfigError(
                f"model.membrane = 'average' needs model.strain = 'full' (got {self.strain!r}): the averaged "
                "term is the full membrane energy (EA/2) eps^2"
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class IntegratorConfig:
    """Time integration (docs/integrator.md). To add a key: a field with its default and one fix line."""

    SECTION: ClassVar[str] = "integrator"
    dt: float | Literal["auto"] = "auto"  # time step [s]; "auto": chosen by the integrator
    rtol: float = 1e-6  # relative tolerance of the end-of-step solve [-]
    max_iter: int = 8  # maximum (Newton or fixed-point) iterations per step [-]
    # rebase a sample's modes on its deformed state's tangent when a section rotation has moved by
    # more than this since the last basis [rad]; inf: the undeformed modes throughout
    rebase_angle: float = math.inf

    def __post_init__(self) -> None:
        fix(self, "dt", number("> 0", lambda x: x > 0, ("auto",)))
        fix(self, "rtol", number("> 0 and < 1", lambda x: 0 < x < 1))
        fix(self, "max_iter", count)
        fix(self, "rebase_angle", number("> 0 and < 1", lambda x: 0 < x < 1, inf=True))

    @property
    def rebase(self) -> float | None:
        """rebase_angle [rad] as the Stepper takes it (None: never)."""
        return None if math.isinf(self.rebase_angle) else float(self.rebase_angle)


@dataclass(frozen=True, slots=True, kw_only=True)
class PayloadConfig:
    """A rigid body centred on the tip node (docs/payload.md); 0 and 0: no payload."""

    SECTION: ClassVar[str] = "payload"
    mass: float = 0.0  # m_p [kg]
    inertia: float = 0.0  # J_p [kg m^2], about the body's own centre (the tip), axis normal to the plane of rotation

    def __post_init__(self) -> None:
        fix(self, "mass", nonnegative)
        fix(self, "inertia", nonnegative)
