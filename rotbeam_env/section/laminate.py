"""Classical lamination theory and the closed-section wall moduli E*, G* (Eqs. 1-3)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rotbeam_env.section.materials import Ply, admissible_number

__all__ = ["reduced_stiffness", "transformed_stiffness", "laminate_abd", "WallModuli", "closed_section_wall"]

# Voigt order everywhere: (xx, ss, xs) in the wall frame, (11, 22, 66) in the ply frame.


def reduced_stiffness(ply: Ply) -> np.ndarray:
    """Plane-stress reduced stiffness Q of a ply in its material axes [Pa], shape (3, 3), or
    (S, 3, 3) for a batch of plies (array fields (S,))."""
    E1, E2, G12, nu12 = (np.asarray(getattr(ply, k), dtype=float) for k in ("E1", "E2", "G12", "nu12"))
    d = 1.0 - nu12 * (nu12 * E2 / E1)  # 1 - nu12 nu21
    q = np.zeros(np.broadcast_shapes(E1.shape, E2.shape, G12.shape, nu12.shape) + (3, 3))
    q[..., 0, 0] = E1 / d
    q[..., 0, 1] = q[..., 1, 0] = nu12 * E2 / d
    q[..., 1, 1] = E2 / d
    q[..., 2, 2] = G12
    return q


def transformed_stiffness(q: np.ndarray, angles_deg: np.ndarray | Sequence[float]) -> np.ndarray:
    """Reduced stiffness Qbar(theta) in the wall frame (x, s) [Pa], shape q.shape[:-2] + angles.shape + (3, 3).

    q: (..., 3, 3) orthotropic Q of `reduced_stiffness`; theta [deg] is the fibre angle measured
    from the beam axis x towards the contour direction s.
    """
    t = np.deg2rad(np.asarray(angles_deg, dtype=float))
    c, s = np.cos(t), np.sin(t)
    c2, s2, cs = c * c, s * s, c * s
    lead = (Ellipsis,) + (None,) * t.ndim  # q's batch axes against the angles' axes
    q11, q22, q12, q66 = (q[(Ellipsis, i, j)][lead] for i, j in ((0, 0), (1, 1), (0, 1), (2, 2)))
    b11 = q11 * c2 * c2 + 2.0 * (q12 + 2.0 * q66) * c2 * s2 + q22 * s2 * s2
    b22 = q11 * s2 * s2 + 2.0 * (q12 + 2.0 * q66) * c2 * s2 + q22 * c2 * c2
    b12 = (q11 + q22 - 4.0 * q66) * c2 * s2 + q12 * (c2 * c2 + s2 * s2)
    b66 = (q11 + q22 - 2.0 * q12 - 2.0 * q66) * c2 * s2 + q66 * (c2 * c2 + s2 * s2)
    b16 = (q11 - q12 - 2.0 * q66) * c2 * cs + (q12 - q22 + 2.0 * q66) * s2 * cs
    b26 = (q11 - q12 - 2.0 * q66) * s2 * cs + (q12 - q22 + 2.0 * q66) * c2 * cs
    rows = [np.stack([b11, b12, b16], -1), np.stack([b12, b22, b26], -1), np.stack([b16, b26, b66], -1)]
    return np.stack(rows, -2)


def _through_thickness_moment(qbar: np.ndarray, ply_thickness, power: int) -> np.ndarray:
    """sum_k Qbar_k int n^power dn over ply k, plies stacked from n = -e/2 to n = +e/2.

    qbar (..., K, 3, 3); ply_thickness a float or an array of qbar's batch shape."""
    n_ply = qbar.shape[-3]
    t = np.asarray(ply_thickness, dtype=float)[..., None]
    n = t * (np.arange(n_ply + 1) - 0.5 * n_ply)  # ply interfaces, inner to outer
    weights = np.diff(n ** (power + 1), axis=-1) / (power + 1)
    return (weights[..., None, None] * qbar).sum(-3)


def laminate_abd(
    ply: Ply, angles_deg: Sequence[float], ply_thickness: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Membrane A [N/m], coupling B [N], bending D [N m] stiffness of a laminate, each (3, 3).

    angles_deg: ply angles [deg], listed from the inner face (n = -e/2) to the outer face
    (n = +e/2); ply_thickness [m], the same for every ply.
    """
    qbar = transformed_stiffness(reduced_stiffness(ply), np.atleast_1d(np.asarray(angles_deg, dtype=float)))
    return tuple(_through_thickness_moment(qbar, ply_thickness, p) for p in (0, 1, 2))


@dataclass(frozen=True, slots=True, kw_only=True)
class WallModuli:
    """Closed-section (N_ss = M_ss = 0) moduli of one symmetric laminate wall (Eqs. 1, 3).

    Abar11, Abar66 [N/m]: condensed membrane axial and shear stiffness; Dbar11, Dbar66 [N m]:
    condensed bending and twisting stiffness; Fbar11 [N m^3]: condensed n^4 moment of the
    axial modulus (needed only by J33E); rho [kg/m^3]; thickness e [m].
    """

    Abar11: float
    Abar66: float
    Dbar11: float
    Dbar66: float
    Fbar11: float
    rho: float
    thickness: float

    @property
    def E_membrane(self) -> float:
        """E* = Abar11/e [Pa] (Eq. 3), used for every membrane section integral."""
        return self.Abar11 / self.thickness

    @property
    def E_bending(self) -> float:
        """E*_b = 12 Dbar11/e^3 [Pa]; equals E* only for a through-thickness homogeneous laminate."""
        return 12.0 * self.Dbar11 / self.thickness**3

    @property
    def G_membrane(self) -> float:
        """G* = Abar66/e [Pa] (Eq. 3)."""
        return self.Abar66 / self.thickness


def _check_layup(angles_deg: Sequence[float]) -> np.ndarray:
    try:
        angles = np.asarray(angles_deg, dtype=float)
    except (TypeError, ValueError):
        angles = None
    if angles is None or angles.ndim != 1 or angles.size == 0:
        raise ValueError(
            f"section.layup = {angles_deg!r} is not admissible: must be a non-empty list of ply angles [deg]"
        )
    if not np.all(np.isfinite(angles)):
        raise ValueError(f"section.layup = {angles.tolist()} is not admissible: every ply angle must be finite [deg]")
    # Symmetry makes B = 0, so membrane and bending condense separately (Eq. 1 is diagonal).
    if not np.allclose(angles, angles[::-1], rtol=0.0, atol=1e-9):
        raise ValueError(
            f"section.layup = {angles.tolist()} is not admissible: must be symmetric, i.e. read the same "
            f"reversed (e.g. [0, 90, 90, 0])"
        )
    return angles


def closed_section_wall(ply: Ply, angles_deg: Sequence[float], wall_thickness: float) -> WallModuli:
    """Condensed moduli of a closed-section wall of symmetric layup `angles_deg` [deg].

    The wall of thickness e = wall_thickness [m] is made of len(angles_deg) plies of equal
    thickness, listed inner to outer. A closed wall carries no hoop resultants, so the hoop
    strain and curvature are condensed out (Cortínez & Piovan 2002; docs/model.md):
    Abar11 = A11 - A12^2/A22, Abar66 = A66 - A26^2/A22, Dbar11 = D11 - D12^2/D22,
    Dbar66 = D66 - D26^2/D22. The same rule applied to the n^4 moments F = sum Qbar int n^4 dn
    gives Fbar11 = F11 - F12^2/F22 (each through-thickness mode with its own free hoop
    strain), which reduces to E* e^5/80 for a homogeneous laminate, like Dbar11 to E* e^3/12.
    A batch of plies (array fields (S,)) or of wall thicknesses gives moduli of shape (S,).
    """
    angles = _check_layup(angles_deg)
    e = admissible_number("section.wall", wall_thickness)
    qbar = transformed_stiffness(reduced_stiffness(ply), angles)  # (..., K, 3, 3)
    e = np.broadcast_to(e, qbar.shape[:-3]) if qbar.ndim > 3 else e
    a, d, f = (_through_thickness_moment(qbar, e / angles.size, p) for p in (0, 2, 4))
    out = lambda x: float(x) if np.ndim(x) == 0 else x  # noqa: E731  (floats for one ply, arrays for a batch)
    return WallModuli(
        Abar11=out(a[..., 0, 0] - a[..., 0, 1] ** 2 / a[..., 1, 1]),
        Abar66=out(a[..., 2, 2] - a[..., 1, 2] ** 2 / a[..., 1, 1]),
        Dbar11=out(d[..., 0, 0] - d[..., 0, 1] ** 2 / d[..., 1, 1]),
        Dbar66=out(d[..., 2, 2] - d[..., 1, 2] ** 2 / d[..., 1, 1]),
        Fbar11=out(f[..., 0, 0] - f[..., 0, 1] ** 2 / f[..., 1, 1]),
        rho=ply.rho,
        thickness=e,
    )
