"""Non-linear strain-energy density of corrected Eq. 14, its gradient and Hessian in the strains.

Generalised strains s = (a, c, b, t) = (u', v', theta', theta) on axis -2 (size 4), points on
the last axis: s has shape (..., 4, P), so that each component is a contiguous array.
Energy per unit length e = e2 + e3 + e4 (docs/model.md):
    2 e2 = EA a^2 + EI b^2 + GA (c - t)^2                                     (quadratic: K, Eq. 24)
    2 e3 = EA (a^3 + a c^2) + 3 EI a b^2 - 2 GA (c - t) a t                   (cubic: the paper's U_DR)
    2 e4 = EA (a^2 + c^2)^2 / 4 + EI4 b^4 / 4 + EI b^2 (3 a^2 + c^2) / 2
           + GA a^2 t^2 + GI t^2 b^2                                            (quartic: `full` only)
The quadratic part lives in the linear stiffness K; here only e3 (+ e4) enter, giving the
non-linear internal force and its consistent tangent. `Constants` entries broadcast against
s[..., 0]; GA = GI = 0 encodes the Euler-Bernoulli limit (shear strain constrained away).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Constants:
    """Section constants J11E, J22E, J33E, J11G, J22G broadcastable to s[..., 0, :].

    The flags say which optional terms are present (computed once: the kernels run at every
    quadrature point of every sample at each force evaluation).
    """

    EA: np.ndarray
    EI: np.ndarray
    EI4: np.ndarray
    GA: np.ndarray
    GI: np.ndarray
    shear: bool = field(init=False)
    has_EI4: bool = field(init=False)
    has_GI: bool = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "shear", bool(np.any(np.asarray(self.GA) != 0)))
        object.__setattr__(self, "has_EI4", bool(np.any(np.asarray(self.EI4) != 0)))
        object.__setattr__(self, "has_GI", bool(np.any(np.asarray(self.GI) != 0)))


def energy(s: np.ndarray, k: Constants, quartic: bool) -> np.ndarray:
    """Non-linear energy density e3 (+ e4) [J/m], shape s[..., 0, :].shape."""
    a, c, b, t = (s[..., i, :] for i in range(4))
    e = 0.5 * (k.EA * (a**3 + a * c**2) + 3.0 * k.EI * a * b**2 - 2.0 * k.GA * (c - t) * a * t)
    if quartic:
        e = e + 0.5 * (
            0.25 * k.EA * (a**2 + c**2) ** 2
            + 0.25 * k.EI4 * b**4
            + 0.5 * k.EI * b**2 * (3.0 * a**2 + c**2)
            + k.GA * a**2 * t**2
            + k.GI * t**2 * b**2
        )
    return e


def gradient(s: np.ndarray, k: Constants, quartic: bool) -> np.ndarray:
    """d e / d s, shape s.shape (docs/model.md; the quartic part is derived likewise).

    This runs at every quadrature point of every sample each time the internal force is
    evaluated, so common factors are shared and terms whose constant is zero (no shear in the
    Euler-Bernoulli limit, EI4 = GI = 0 by default) are skipped.
    """
    a, c, b, t = (s[..., i, :] for i in range(4))
    a2, c2, b2 = a * a, c * c, b * b
    shear = k.shear
    ga = (0.5 * k.EA) * (3.0 * a2 + c2) + (1.5 * k.EI) * b2
    gc = k.EA * (a * c)
    gb = (3.0 * k.EI) * (a * b)
    gt = np.zeros_like(a)
    if shear:
        ga = ga - k.GA * ((c - t) * t)
        gc = gc - k.GA * (a * t)
        gt = -k.GA * (a * (c - 2.0 * t))
    if quartic:
        half = (0.5 * k.EA) * (a2 + c2)
        ga = ga + a * (half + (1.5 * k.EI) * b2 + (k.GA * (t * t) if shear else 0.0))
        gc = gc + c * (half + (0.5 * k.EI) * b2)
        gb = gb + b * ((0.5 * k.EI) * (3.0 * a2 + c2) + ((0.5 * k.EI4) * b2 if k.has_EI4 else 0.0))
        if k.has_GI:
            gb = gb + k.GI * (t * t) * b
            gt = gt + k.GI * t * b2
        if shear:
            gt = gt + k.GA * a2 * t
    return np.stack([ga, gc, gb, gt], axis=-2)


def hessian(s: np.ndarray, k: Constants, quartic: bool) -> np.ndarray:
    """d^2 e / d s^2 (symmetric), shape s.shape[:-1] + (4, P)."""
    a, c, b, t = (s[..., i, :] for i in range(4))
    z = np.zeros_like(a)
    haa = 3.0 * k.EA * a + z
    hac = k.EA * c - k.GA * t
    hab = 3.0 * k.EI * b + z
    hat = -k.GA * (c - 2.0 * t)
    hcc = k.EA * a + z
    hcb = z
    hct = -k.GA * a + z
    hbb = 3.0 * k.EI * a + z
    hbt = z
    htt = 2.0 * k.GA * a + z
    if quartic:
        haa = haa + 0.5 * k.EA * (3.0 * a**2 + c**2) + 1.5 * k.EI * b**2 + k.GA * t**2
        hac = hac + k.EA * a * c
        hab = hab + 3.0 * k.EI * a * b
        hat = hat + 2.0 * k.GA * a * t
        hcc = hcc + 0.5 * k.EA * (a**2 + 3.0 * c**2) + 0.5 * k.EI * b**2
        hcb = hcb + k.EI * b * c
        hbb = hbb + 1.5 * k.EI4 * b**2 + 0.5 * k.EI * (3.0 * a**2 + c**2) + k.GI * t**2
        hbt = hbt + 2.0 * k.GI * t * b
        htt = htt + k.GA * a**2 + k.GI * b**2
    rows = [[haa, hac, hab, hat], [hac, hcc, hcb, hct], [hab, hcb, hbb, hbt], [hat, hct, hbt, htt]]
    return np.stack([np.stack(r, axis=-2) for r in rows], axis=-3)
