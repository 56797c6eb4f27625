"""Exact propagators of damped modal oscillators with piecewise-linear forcing (exponential integration).

Each mode obeys  eta'' + c eta' + omega^2 eta = r(t).  Over a step of length tau from state
X0 = (eta0, eta0') with r(s) = r0 + (r1 - r0) s / h (0 <= s <= tau <= h):

    X(tau) = E(tau) X0 + P0(tau) r0 + [tau P0(tau) - P2(tau)] (r1 - r0) / h
    E  = exp(A tau),   P0 = int_0^tau exp(A(tau - s)) e2 ds,   P2 = int_0^tau exp(A(tau - s)) (tau - s) e2 ds

with A = [[0, 1], [-omega^2, -c]], e2 = (0, 1). All three come from one exponential of the
augmented 4x4 matrix [[A tau, tau e2, 0], [0, 0, 1], [0, 0, 0]] (Van Loan). It is evaluated by
Taylor series with scaling and squaring, vectorised over every mode of every sample, in the
scaled state (omega eta, eta'), where A = [[0, omega], [-omega, -c]] is nearly normal even for the
stiff hub-spring modes (omega ~ 4e6 rad/s), so the squaring phase loses no accuracy.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

_TAYLOR_TERMS = 18  # on ||Z|| <= 1/2 the remainder is below 1e-21


class Propagator(NamedTuple):
    """Step propagators, arrays of shape (..., n_modes); `E` entries and the 2-vectors P0, P2."""

    E00: np.ndarray
    E01: np.ndarray
    E10: np.ndarray
    E11: np.ndarray
    P0: np.ndarray  # (..., n_modes, 2): response (eta, eta') to unit constant forcing
    P2: np.ndarray  # (..., n_modes, 2): response to forcing (tau - s)


def _expm(Z: np.ndarray) -> np.ndarray:
    """exp of a stack of small matrices (..., k, k) by scaled Taylor series and squaring."""
    norm = np.abs(Z).sum(axis=-2).max(axis=-1)  # 1-norm per matrix
    s = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / 0.5))).astype(int)
    Zs = Z / (2.0**s)[..., None, None]
    eye = np.broadcast_to(np.eye(Z.shape[-1]), Z.shape)
    out = eye.copy()
    term = eye.copy()
    for k in range(1, _TAYLOR_TERMS + 1):
        term = term @ Zs / k
        out = out + term
    for i in range(int(s.max(initial=0))):
        sq = out @ out
        out = np.where((s > i)[..., None, None], sq, out)
    return out


def propagate(omega: np.ndarray, c: np.ndarray, tau) -> Propagator:
    """Propagators of modes `omega` [rad/s] (> 0) with damping `c` [1/s] over `tau` [s].

    omega, c: (..., n_modes); tau: scalar or broadcastable to omega.shape[:-1] (one step
    length per sample); tau = 0 gives the identity and zero forcing weights.
    """
    omega = np.asarray(omega, float)
    tau = np.broadcast_to(np.asarray(tau, float)[..., None] if np.ndim(tau) else tau, omega.shape)
    return propagate_stiffness(omega**2, c, tau)


def propagate_stiffness(k: np.ndarray, c: np.ndarray, tau) -> Propagator:
    """As `propagate`, for modal stiffnesses k = omega^2 [1/s^2] of any sign (k < 0: a mode made
    unstable by centrifugal softening, as in the linear model above its first frequency).

    Closed form (these few re-linearised modes change every step: no cache), with the scaled
    Taylor exponential where the closed form would cancel (|k| tau^2 small).
    """
    k, c = np.broadcast_arrays(np.asarray(k, float), np.asarray(c, float))
    tau = np.asarray(tau, float)
    t = np.broadcast_to(tau if tau.shape == k.shape else (tau[..., None] if tau.ndim else tau), k.shape)
    out = _closed_form(k, c, t)
    small = (np.abs(k) * t**2 < 1e-2) & (t > 0)
    if small.any():
        sigma = np.sqrt(np.maximum(np.abs(k[small]), 1e-300))
        sigma = np.where(sigma > 1e-150, sigma, 1.0)
        part = _propagate(sigma, k[small] / sigma, c[small], t[small])
        for a, b in zip(out, part):
            a[small] = b
    return out


def _closed_form(k: np.ndarray, c: np.ndarray, t: np.ndarray) -> Propagator:
    """e^{At} = e^{-sigma t} [C I + S (A + sigma I)], sigma = c/2, D = sigma^2 - k, in real arithmetic:
    D < 0: C = cos(w t), S = sin(w t)/w (w^2 = -D); D > 0: with the roots l1 = -sigma + sqrt(D)
    (= -k / (sigma + sqrt(D)), no cancellation) and l2 = -sigma - sqrt(D), e^{-sigma t} C =
    (e^{l1 t} + e^{l2 t})/2 and e^{-sigma t} S = (e^{l1 t} - e^{l2 t})/(2 sqrt(D)) (no overflow for
    the stiff overdamped modes); |D| t^2 small: the series. P0 = (G1, E01) with the step response
    G1 = (1 - E00)/k; ramp = ((t - E01 - c G1)/k, G1)."""
    sig = 0.5 * c
    D = sig**2 - k
    x2 = np.abs(D) * t**2
    with np.errstate(all="ignore"):
        w = np.sqrt(np.maximum(-D, 0.0))
        r = np.sqrt(np.maximum(D, 0.0))
        e = np.exp(-sig * t)
        # underdamped
        Cu, Su = e * np.cos(w * t), e * np.sin(w * t) / np.where(w > 0, w, 1.0)
        # overdamped
        l1 = np.where(sig + r > 0, -k / np.where(sig + r > 0, sig + r, 1.0), -sig + r)
        l2 = -sig - r
        e1, e2 = np.exp(l1 * t), np.exp(l2 * t)
        Co, So = 0.5 * (e1 + e2), 0.5 * (e1 - e2) / np.where(r > 0, r, 1.0)
        # nearly critical: e^{-sigma t} (1 + D t^2/2, t (1 + D t^2 / 6))
        Cs, Ss = e * (1.0 + D * t**2 / 2), e * t * (1.0 + D * t**2 / 6)
    series = x2 < 1e-8
    eC = np.where(series, Cs, np.where(D < 0, Cu, Co))
    eS = np.where(series, Ss, np.where(D < 0, Su, So))
    E00 = eC + sig * eS
    E01 = eS
    E10 = -k * eS
    E11 = eC - sig * eS
    with np.errstate(divide="ignore", invalid="ignore"):
        G1 = (1.0 - E00) / k
        R0 = (t - E01 - c * G1) / k
    P0 = np.stack([G1, E01], axis=-1)
    P2 = t[..., None] * P0 - np.stack([R0, G1], axis=-1)
    return Propagator(E00, E01, E10, E11, P0, P2)


def _propagate(sigma: np.ndarray, k_over_sigma: np.ndarray, c: np.ndarray, tau) -> Propagator:
    """Scaled state (sigma eta, eta'): A = [[0, sigma], [-k/sigma, -c]] (sigma = omega when k > 0);
    all arguments of one shape."""
    Z = np.zeros(sigma.shape + (4, 4))
    Z[..., 0, 1] = sigma * tau
    Z[..., 1, 0] = -k_over_sigma * tau
    Z[..., 1, 1] = -c * tau
    Z[..., 1, 2] = tau
    Z[..., 2, 3] = 1.0
    F = _expm(Z)
    # undo the scaling x1 = sigma eta: E = S^-1 E~ S, P = S^-1 P~, S = diag(sigma, 1)
    P0 = np.stack([F[..., 0, 2] / sigma, F[..., 1, 2]], axis=-1)
    # column 4 is tau phi2(A tau) e2: times tau, the response to the ramp forcing s; the
    # response to (tau - s) is tau P0 minus that
    ramp = np.stack([F[..., 0, 3] / sigma, F[..., 1, 3]], axis=-1) * tau[..., None]
    P2 = tau[..., None] * P0 - ramp
    return Propagator(
        E00=F[..., 0, 0], E01=F[..., 0, 1] / sigma, E10=F[..., 1, 0] * sigma, E11=F[..., 1, 1], P0=P0, P2=P2
    )


def curvature_response(p: Propagator, k: np.ndarray, c: np.ndarray, tau, h) -> np.ndarray:
    """Zero-state response (eta, eta') at tau to the forcing q(s) = (s/h)(s/h - 1), (..., n_modes, 2).

    With y0, y1, y2 the responses to 1, s, s^2/2 (y0 = G1 = P0[0], y1 = tau P0[0] - P2[0], and from
    the equation of motion y2 = (tau^2/2 - c y1 - y0) / k, since y2' = y1, y2'' = y0): q gives
    (2 y2 / h^2 - y1 / h, 2 y1 / h^2 - y0 / h). Used for the stiff modes only (|k| tau^2 large: no
    cancellation), where a linear interpolation of rho misses the quasi-static lag c r'/k^2 at first
    order: the curvature term q (r1 - 2 r0 + r_prev)/2 makes rho quadratic through three points.
    """
    t = np.broadcast_to(np.asarray(tau, float)[..., None] if np.ndim(tau) else tau, np.shape(k))
    y0 = p.P0[..., 0]
    y1 = t * p.P0[..., 0] - p.P2[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        y2 = (0.5 * t**2 - c * y1 - y0) / k
    h = np.asarray(h, float)
    h = h[..., 0] if h.ndim == np.ndim(k) + 1 else h  # (B, 1, 1) -> (B, 1) against (B, n)
    return np.stack([2.0 * y2 / h**2 - y1 / h, 2.0 * y1 / h**2 - y0 / h], axis=-1)
