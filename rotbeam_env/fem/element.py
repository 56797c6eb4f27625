"""The interdependent Timoshenko beam element (Eq. 19): shape functions, quadrature, element arrays.

Element dofs q_e = {u1, v1, theta1, u2, v2, theta2}; xi = (x - x_e)/L_e in [0, 1].
The mesh is uniform, so one set of element arrays serves every element; only the load
vectors depend on the element's global abscissa x_e (docs/model.md).
Shapes: a leading axis S (size 1, or the batch size when the section varies per sample).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: Gauss points per element. Five points integrate polynomials of degree 9 exactly; the
#: highest integrand here (the quartic tangent B^T H B) has degree 8, so every integral is exact.
N_GAUSS = 5


def gauss_legendre(n: int = N_GAUSS) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on [0, 1]; shapes (n,), (n,)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


class ShapeFunctions(NamedTuple):
    """Eq. 19 and its x-derivatives at quadrature points, each of shape (S, n_q, 6)."""

    Nu: np.ndarray
    Nv: np.ndarray
    Nt: np.ndarray
    dNu: np.ndarray  # d/dx [1/m]
    dNv: np.ndarray
    dNt: np.ndarray


def shear_parameter(EI: np.ndarray, GAs: np.ndarray, Le: float) -> np.ndarray:
    """beta = 12 J22E / (L_e^2 J11G) (Eq. 20); exactly 0 in the Euler-Bernoulli limit GAs = inf."""
    return 12.0 * np.asarray(EI, float) / (Le**2 * np.asarray(GAs, float))


def shape_functions(xi: np.ndarray, beta: np.ndarray, Le: float) -> ShapeFunctions:
    """Eq. 19 at points `xi` (n_q,) for shear parameters `beta` (S,); returns (S, n_q, 6) arrays.

    With beta = 0 they reduce to the cubic and quadratic Hermite functions (Euler-Bernoulli).
    """
    x = np.asarray(xi, float)[None, :]
    b = np.asarray(beta, float).reshape(-1, 1)
    d = 1.0 + b
    zero = np.zeros_like(x * b)
    one = np.ones_like(zero)
    Nu = np.stack([1.0 - x + zero, zero, zero, x + zero, zero, zero], axis=-1)
    dNu = np.stack([-one, zero, zero, one, zero, zero], axis=-1) / Le
    Nv = np.stack(
        [
            zero,
            (1.0 + b * (1.0 - x) - 3.0 * x**2 + 2.0 * x**3) / d,
            (2.0 + b - (4.0 + b) * x + 2.0 * x**2) * x * Le / (2.0 * d),
            zero,
            (b * x + 3.0 * x**2 - 2.0 * x**3) / d,
            (-b + (b - 2.0) * x + 2.0 * x**2) * x * Le / (2.0 * d),
        ],
        axis=-1,
    )
    dNv = np.stack(
        [
            zero,
            (-b - 6.0 * x + 6.0 * x**2) / (d * Le),
            ((2.0 + b) - 2.0 * (4.0 + b) * x + 6.0 * x**2) / (2.0 * d),
            zero,
            (b + 6.0 * x - 6.0 * x**2) / (d * Le),
            (-b + 2.0 * (b - 2.0) * x + 6.0 * x**2) / (2.0 * d),
        ],
        axis=-1,
    )
    Nt = np.stack(
        [
            zero,
            6.0 * x * (x - 1.0) / (Le * d),
            (1.0 + b - (4.0 + b) * x + 3.0 * x**2) / d,
            zero,
            -6.0 * x * (x - 1.0) / (Le * d),
            (-2.0 + b + 3.0 * x) * x / d,
        ],
        axis=-1,
    )
    dNt = np.stack(
        [
            zero,
            6.0 * (2.0 * x - 1.0) / (Le**2 * d),
            (-(4.0 + b) + 6.0 * x) / (d * Le),
            zero,
            -6.0 * (2.0 * x - 1.0) / (Le**2 * d),
            (-2.0 + b + 6.0 * x) / (d * Le),
        ],
        axis=-1,
    )
    return ShapeFunctions(Nu, Nv, Nt, dNu, dNv, dNt)


def strain_operator(sf: ShapeFunctions) -> np.ndarray:
    """B = [N_u,x; N_v,x; N_theta,x; N_theta] (docs/model.md), shape (S, n_q, 4, 6).

    B q_e gives the generalised strains s = (a, c, b, t) = (u', v', theta', theta).
    """
    return np.stack([sf.dNu, sf.dNv, sf.dNt, sf.Nt], axis=-2)


def _outer(w: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """sum_q w_q A_q^T B_q for (S, n_q, 6) arrays; returns (S, 6, 6)."""
    return np.einsum("q,sqi,sqj->sij", w, A, B)


def element_mass(sf: ShapeFunctions, w: np.ndarray, Le: float, rhoA, rhoI) -> np.ndarray:
    """M_e of Eq. 22 [kg], shape (S, 6, 6)."""
    m = np.asarray(rhoA, float).reshape(-1, 1, 1)
    i = np.asarray(rhoI, float).reshape(-1, 1, 1)
    wl = w * Le
    return m * (_outer(wl, sf.Nu, sf.Nu) + _outer(wl, sf.Nv, sf.Nv)) + i * _outer(wl, sf.Nt, sf.Nt)


def element_stiffness(sf: ShapeFunctions, w: np.ndarray, Le: float, EA, EI, GAs) -> np.ndarray:
    """K_e of Eq. 24 (with the corrected shear term N'_v - L_e N_theta) [N/m], shape (S, 6, 6).

    In the Euler-Bernoulli limit (GAs = inf, beta = 0) the shear strain v' - theta vanishes
    identically and its energy is dropped rather than formed as inf * 0.
    """
    wl = w * Le
    EA = np.asarray(EA, float).reshape(-1, 1, 1)
    EI = np.asarray(EI, float).reshape(-1, 1, 1)
    GA = np.asarray(GAs, float).reshape(-1, 1, 1)
    K = EA * _outer(wl, sf.dNu, sf.dNu) + EI * _outer(wl, sf.dNt, sf.dNt)
    gamma = sf.dNv - sf.Nt
    GA_eff = np.where(np.isinf(GA), 0.0, GA)
    return K + GA_eff * _outer(wl, gamma, gamma)


def element_gyroscopic(sf: ShapeFunctions, w: np.ndarray, Le: float, rhoA) -> np.ndarray:
    """G_e of Eq. 23 (skew-symmetric, carries the factor 2) [kg], shape (S, 6, 6)."""
    m = np.asarray(rhoA, float).reshape(-1, 1, 1)
    A = _outer(w * Le, sf.Nu, sf.Nv)
    return 2.0 * m * (A - np.swapaxes(A, -1, -2))


class LoadBasis(NamedTuple):
    """Element integrals from which f_A and f_T (Eqs. 26-27, corrected) are formed, each (S, n_e, 6).

    f_A = mX + R0 (cos(alpha) mU - sin(alpha) mV)
    f_T = mVX + R0 (cos(alpha) mV + sin(alpha) mU) + iT
    """

    mX: np.ndarray  # int m N_u^T X dx      [kg]
    mU: np.ndarray  # int m N_u^T dx        [kg/m * m]
    mV: np.ndarray  # int m N_v^T dx
    mVX: np.ndarray  # int m N_v^T X dx
    iT: np.ndarray  # int I N_theta^T dx   [kg m]


def element_loads(sf: ShapeFunctions, xi: np.ndarray, w: np.ndarray, Le: float, n_elem: int, rhoA, rhoI) -> LoadBasis:
    """Load integrals with the element's global abscissa X = x_e + L_e xi (docs/model.md)."""
    m = np.asarray(rhoA, float).reshape(-1, 1, 1)
    i = np.asarray(rhoI, float).reshape(-1, 1, 1)
    X = Le * (np.arange(n_elem)[:, None] + xi[None, :])  # (n_e, n_q)
    wl = w * Le

    def integral(N, weight):  # N (S, n_q, 6), weight (n_e, n_q) -> (S, n_e, 6)
        return np.einsum("q,eq,sqi->sei", wl, weight, N)

    ones = np.ones_like(X)
    return LoadBasis(
        mX=m * integral(sf.Nu, X),
        mU=m * integral(sf.Nu, ones),
        mV=m * integral(sf.Nv, ones),
        mVX=m * integral(sf.Nv, X),
        iT=i * integral(sf.Nt, ones),
    )
