"""Cross-section stiffness and inertia constants J of the beam (Eq. 16), for a box or given directly."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rotbeam_env.section.laminate import closed_section_wall
from rotbeam_env.section.materials import Ply, admissible_number, get_material

__all__ = ["SectionProperties", "box_shear_coefficient", "box_section", "direct_section"]


@dataclass(frozen=True, slots=True, kw_only=True)
class SectionProperties:
    """Section integrals of Eq. 16, J = int {E*, kappa G*, rho} g g^T dA with g = {1, y, y^2}.

    EA = J11E [N], EI = J22E [N m^2], EI4 = J33E [N m^4] (quartic terms only),
    GAs = J11G [N] (math.inf: Euler-Bernoulli limit), GI = J22G [N m^2] (quartic terms only),
    rhoA = J11rho [kg/m], rhoI = J22rho [kg m] (0 drops the rotary inertia).
    Each a float, or an array (S,) for a batch of S sections (`box_section` of batched inputs).
    For a doubly symmetric section J12 = J23 = 0 and J13 = J22, so these are all there are.
    """

    EA: float
    EI: float
    EI4: float
    GAs: float
    GI: float
    rhoA: float
    rhoI: float

    def __post_init__(self) -> None:
        rules = {
            "EA": {},
            "EI": {},
            "rhoA": {},
            "GAs": {"allow_inf": True},
            "EI4": {"strict": False},
            "GI": {"strict": False},
            "rhoI": {"strict": False},
        }
        for name, rule in rules.items():
            object.__setattr__(self, name, admissible_number(f"section.{name}", getattr(self, name), **rule))
        shape = np.broadcast_shapes(*(np.shape(getattr(self, name)) for name in rules))
        if shape:  # a batch: every constant (S,), also those that do not vary (rhoA of a random E1)
            for name in rules:
                object.__setattr__(self, name, np.broadcast_to(getattr(self, name), shape).copy())

    @property
    def euler_bernoulli(self) -> bool:
        """True when the shear stiffness is infinite (beta = 0 in Eq. 20)."""
        return bool(np.all(np.isinf(self.GAs)))


def box_shear_coefficient(width: float, height: float) -> float:
    """Shear coefficient kappa [-] of a thin-walled box for a shear force along y (docs/model.md; Cowper 1966).

    width b [m] along y (parallel to the force), height h [m] along z; mid-line dimensions of a
    uniform wall. Energy equivalence kappa = Q^2 / (A oint q^2/e ds) with the exact thin-walled
    shear flow q = Q S(s)/I and A the full wall area. The wall thickness cancels. Equals
    Cowper's (1966) thin-walled box formula with nu = 0.
    """
    b = admissible_number("section.width", width)
    h = admissible_number("section.height", height)
    # Per unit wall thickness: I = int Y^2 ds, A = oint ds, first moment S from the cut at z = 0.
    inertia = b**3 / 6.0 + h * b**2 / 2.0
    area = 2.0 * (b + h)
    # Four half-flanges (Y = +-b/2, 0 <= |z| <= h/2): S = (b/2)|z|.
    flanges = 4.0 * (b / 2.0) ** 2 * (h / 2.0) ** 3 / 3.0
    # Two webs (z = +-h/2): S = p - Y^2/2, p = S at Y = 0; int over Y in [-b/2, b/2].
    p = b * h / 4.0 + b**2 / 8.0
    webs = 2.0 * (p**2 * b - p * b**3 / 12.0 + b**5 / 320.0)
    return inertia**2 / (area * (flanges + webs))


def box_section(
    *,
    width: float,
    height: float,
    wall: float,
    layup: Sequence[float],
    material: str | Mapping[str, Any] | Ply,
    shear_coefficient: float | None = None,
) -> SectionProperties:
    """Section constants of a box of one uniform symmetric laminate (docs/model.md).

    width b [m]: mid-line side along y (in the plane of rotation); height h [m]: mid-line side
    along z; wall e [m]: wall thickness, 0 < e < min(b, h); layup: ply angles [deg], inner to
    outer, equal ply thickness e/len(layup); material: a Ply, a library name or a mapping
    {E1, E2, G12, nu12, rho}; shear_coefficient: kappa [-], computed by
    `box_shear_coefficient` when None.

    The two webs (length b, at z = +-h/2) have y = Y; the two flanges (length h, at
    Y = +-b/2) have y = Y - n dZ/ds = +-(b/2 + n) across their thickness (Eq. 7). The
    through-thickness moments of the flanges take the condensed laminate moduli (Abar11,
    Dbar11, Fbar11), so the flange n^2 term is Dbar11, not E* e^3/12 (Eq. 3 holds only for
    homogeneous laminates).

    Batched: numpy arrays (S,) for any of the numbers (width, height, wall, shear_coefficient, the
    material's moduli) give the S sections at once, as one SectionProperties of arrays (S,), with
    the same arithmetic as S calls (a vector env's per-sample sections: one call per reset).
    """
    b = admissible_number("section.width", width)
    h = admissible_number("section.height", height)
    e = admissible_number("section.wall", wall)
    inner = np.minimum(b, h)
    if not np.all(e < inner):
        rule = "is not admissible: must be a finite number in (0, min(width, height)) = (0, {}) m"
        if np.ndim(e) == 0 and np.ndim(inner) == 0:
            raise ValueError(f"section.wall = {wall} " + rule.format(min(b, h)))
        ee, ii = np.broadcast_arrays(e, inner)
        i = int(np.flatnonzero(~(ee < ii))[0])
        raise ValueError(f"section.wall = {ee[i]} (sample {i}) " + rule.format(ii[i]))
    if shear_coefficient is None:
        kappa = box_shear_coefficient(b, h)
    else:
        kappa = admissible_number("section.shear_coefficient", shear_coefficient)
    ply = get_material(material, key="section.material")
    w = closed_section_wall(ply, layup, e)

    c = b / 2.0  # flange offset from the neutral axis z
    perimeter = 2.0 * (b + h)
    y2_contour = 2.0 * b**3 / 12.0 + 2.0 * h * c**2  # oint Y^2 ds
    y4_contour = 2.0 * b**5 / 80.0 + 2.0 * h * c**4  # oint Y^4 ds
    # int y^2 dA over the wall; the flanges add their own e^3/12 (odd n-moments vanish).
    y2_area = e * y2_contour + 2.0 * h * e**3 / 12.0
    return SectionProperties(
        EA=w.Abar11 * perimeter,
        EI=w.Abar11 * y2_contour + 2.0 * h * w.Dbar11,
        # (b/2 + n)^4 = c^4 + 6 c^2 n^2 + n^4 + odd terms, each n-moment condensed as in J22E.
        EI4=w.Abar11 * y4_contour + 2.0 * h * (6.0 * c**2 * w.Dbar11 + w.Fbar11),
        GAs=kappa * w.Abar66 * perimeter,
        # G* is a membrane modulus, uniform through the wall, so J22G = kappa G* int y^2 dA.
        GI=kappa * w.G_membrane * y2_area,
        rhoA=w.rho * e * perimeter,
        rhoI=w.rho * y2_area,
    )


def direct_section(
    *, EA: float, EI: float, GAs: float, rhoA: float, rhoI: float, EI4: float = 0.0, GI: float = 0.0
) -> SectionProperties:
    """Section constants given directly (units as in `SectionProperties`; GAs = math.inf for
    Euler-Bernoulli). EI4 and GI only enter the quartic terms of the `full` energy (Eq. 14)."""
    return SectionProperties(EA=EA, EI=EI, EI4=EI4, GAs=GAs, GI=GI, rhoA=rhoA, rhoI=rhoI)
