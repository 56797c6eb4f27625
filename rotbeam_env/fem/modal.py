"""Modal analysis: batched mass-normalised modes, Rayleigh damping, and rotating frequencies.

The non-rotating modes (K, M) are the basis of the exponential integrator (§10); the rotating
frequencies are linearised about the centrifugally pre-stressed steady state (with geometric
stiffness), optionally with the Coriolis (gyroscopic) coupling as a quadratic eigenproblem.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg

from rotbeam_env.fem import assembly
from rotbeam_env.fem.model import (
    BeamModel,
    centrifugal_load,
    internal_force,
    spin_mass,
    stiffness,
    tangent,
    tangential_load,
)


class Modes(NamedTuple):
    """omega (B, n) [rad/s] ascending; Phi (B, n, n) with Phi^T M Phi = I, Phi^T K Phi = diag(omega^2)."""

    omega: np.ndarray
    Phi: np.ndarray


def modes(M: np.ndarray, K: np.ndarray) -> Modes:
    """Generalised symmetric eigenproblem K phi = omega^2 M phi, batched; M (S, n, n), K (B, n, n)."""
    L = np.linalg.cholesky(M)
    Linv = np.linalg.inv(L)  # lower triangular, (S, n, n)
    A = Linv @ K @ np.swapaxes(Linv, -1, -2)
    A = 0.5 * (A + np.swapaxes(A, -1, -2))
    w, V = np.linalg.eigh(A)
    Phi = np.swapaxes(Linv, -1, -2) @ V
    return Modes(np.sqrt(np.maximum(w, 0.0)), Phi)


def rayleigh_coefficients(omega1, omega2, zeta1: float, zeta2: float) -> tuple[np.ndarray, np.ndarray]:
    """eta1 [1/s], eta2 [s] of C = eta1 M + eta2 K matching zeta at omega1, omega2 (Eqs. 29-30, §8)."""
    w1, w2 = np.asarray(omega1, float), np.asarray(omega2, float)
    d = w2**2 - w1**2
    eta1 = 2.0 * w1 * w2 * (zeta1 * w2 - zeta2 * w1) / d
    eta2 = 2.0 * (zeta2 * w2 - zeta1 * w1) / d
    return eta1, eta2


def kinetic_axial_fraction(model: BeamModel, Phi: np.ndarray) -> np.ndarray:
    """Share of each mode's kinetic energy phi^T M phi carried by the axial (u) dofs, (B, n)."""
    is_u = (model.free % assembly.DOFS_PER_NODE) == assembly.U
    Mu = model.M * (is_u[:, None] & is_u[None, :])
    num = np.einsum("bim,sij,bjm->bm", Phi, Mu, Phi)
    den = np.einsum("bim,sij,bjm->bm", Phi, model.M, Phi)
    return num / den


def steady_state(
    model: BeamModel, omega_hub: float, k_v, k_theta, alpha, *, tol: float = 1e-12, max_iter: int = 50
) -> np.ndarray:
    """Relative equilibrium at constant hub speed: (K - Omega^2 M_c) q + f_nl(q) = Omega^2 f_A; (B, n).

    M_c = `fem.model.spin_mass` (M, less its rotary part for the co-rotational energy). Newton on the
    consistent tangent from q = 0 (a continuation in Omega^2 for robustness).
    """
    K = stiffness(model, k_v, k_theta)
    Mc = spin_mass(model)
    fA = centrifugal_load(model, alpha)
    B = max(K.shape[0], fA.shape[0])
    q = np.zeros((B, model.n))
    for frac in (0.25, 0.5, 0.75, 1.0):
        W2 = (frac * omega_hub) ** 2
        for _ in range(max_iter):
            R = (K - W2 * Mc) @ q[..., None]
            R = R[..., 0] + internal_force(model, q) - W2 * fA
            KT = K - W2 * Mc + tangent(model, q)
            dq = np.linalg.solve(KT, R[..., None])[..., 0]
            q = q - dq
            if np.all(np.abs(dq).max(-1) <= tol * np.maximum(np.abs(q).max(-1), 1e-300)):
                break
    return q


class Spectrum(NamedTuple):
    frequencies_hz: np.ndarray  # (B, count) ascending
    kinds: np.ndarray  # (B, count) "bending" | "axial"


def rotating_frequencies(
    model: BeamModel, omega_hub: float, k_v, k_theta, alpha, *, count: int = 6, gyroscopic: bool = False
) -> Spectrum:
    """Natural frequencies [Hz] linearised about the pre-stressed state at hub speed omega_hub [rad/s].

    Tangent K_T = K + K_nl(q_s) - Omega^2 M_c (geometric stiffening through K_nl; M_c = `spin_mass`). With
    `gyroscopic`, the Coriolis term -Omega G q' is kept: M x'' - Omega G x' + K_T x = 0 solved
    as a first-order eigenproblem; its eigenvalues come in pairs +-i omega.
    """
    q = steady_state(model, omega_hub, k_v, k_theta, alpha) if omega_hub else None
    K = stiffness(model, k_v, k_theta)
    KT = K - omega_hub**2 * spin_mass(model) + (tangent(model, q) if q is not None else 0.0)
    md = modes(model.M, KT)
    frac = kinetic_axial_fraction(model, md.Phi)
    freq = md.omega / (2 * np.pi)
    if gyroscopic and omega_hub:
        out = []
        for b in range(KT.shape[0]):  # rare, small (one sample per call in practice)
            Mb = model.M[min(b, model.M.shape[0] - 1)]
            Gb = model.G[min(b, model.G.shape[0] - 1)]
            n = Mb.shape[0]
            Aa = np.block(
                [[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(Mb, KT[b]), np.linalg.solve(Mb, omega_hub * Gb)]]
            )
            lam = scipy.linalg.eigvals(Aa)
            w = np.sort(np.abs(lam.imag[lam.imag > 0]))
            out.append(w[:n] / (2 * np.pi))
        freq = np.array(out)
        # classify each gyroscopic frequency by its nearest non-gyroscopic mode
        near = np.abs(freq[:, :, None] - (md.omega / (2 * np.pi))[:, None, :]).argmin(-1)
        frac = np.take_along_axis(frac, near, axis=-1)
    kinds = np.where(frac > 0.5, "axial", "bending")
    return Spectrum(freq[:, :count], kinds[:, :count])


class ModalSystem(NamedTuple):
    """Per-sample modal data; B samples, n modes."""

    omega: np.ndarray  # (B, n) [rad/s]
    c: np.ndarray  # (B, n) modal damping eta1 + eta2 omega^2 [1/s]
    Phi: np.ndarray  # (B, n, n)
    PhiT: np.ndarray  # (B, n, n)
    Ghat: np.ndarray  # (B, n, n) skew
    fA: np.ndarray  # (B, n) Phi^T f_A
    fT: np.ndarray  # (B, n) Phi^T f_T
    rayleigh: np.ndarray  # (B, 2) eta1 [1/s], eta2 [s]


def modal_system(model: BeamModel, k_v, k_theta, alpha, zeta: tuple[float, float]) -> ModalSystem:
    """Modal data for B samples with their own springs k_v, k_theta and clamping angle alpha."""
    K = stiffness(model, k_v, k_theta)
    B = max(K.shape[0], np.size(alpha))
    K = np.broadcast_to(K, (B,) + K.shape[1:])
    md = modes(model.M, K)
    eta1, eta2 = rayleigh_coefficients(md.omega[:, 0], md.omega[:, 1], *zeta)
    c = eta1[:, None] + eta2[:, None] * md.omega**2
    PhiT = np.ascontiguousarray(np.swapaxes(md.Phi, -1, -2))
    alpha = np.broadcast_to(np.asarray(alpha, float), (B,))
    fA = (PhiT @ centrifugal_load(model, alpha)[..., None])[..., 0]
    fT = (PhiT @ tangential_load(model, alpha)[..., None])[..., 0]
    return ModalSystem(md.omega, c, md.Phi, PhiT, PhiT @ model.G @ md.Phi, fA, fT, np.stack([eta1, eta2], -1))
