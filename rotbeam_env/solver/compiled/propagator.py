"""Compiled exact propagators of one mode for the step kernel (numba): propagator.propagate_stiffness
and propagator.curvature_response per mode (tests/solver/test_kernels.py compares them)."""

from __future__ import annotations

import math

import numpy as np

from rotbeam_env.solver.compiled.jit import jit as _jit


# -- propagators of one mode (propagator.propagate_stiffness) -----------------------------------
@_jit()
def _expm4(Z, F):
    """exp of a 4x4 matrix by scaled Taylor series (18 terms) and squaring (propagator._expm)."""
    norm = 0.0
    for j in range(4):
        col = 0.0
        for i in range(4):
            col += abs(Z[i, j])
        norm = max(norm, col)
    s = max(0, int(math.ceil(math.log2(max(norm, 1e-300) / 0.5))))
    Zs = Z / (2.0**s)
    term = np.eye(4)
    F[:, :] = np.eye(4)
    for k in range(1, 19):
        term = (term @ Zs) / k
        F += term
    for _ in range(s):
        F[:, :] = F @ F


@_jit()
def propagate_mode(k, c, t, out):
    """out = (E00, E01, E10, E11, P0_eta, P0_deta, P2_eta, P2_deta) of a mode of stiffness k [1/s^2]."""
    if abs(k) * t * t < 1e-2 and t > 0.0:
        sigma = math.sqrt(max(abs(k), 1e-300))
        if not sigma > 1e-150:
            sigma = 1.0
        Z = np.zeros((4, 4))
        F = np.empty((4, 4))
        Z[0, 1] = sigma * t
        Z[1, 0] = -(k / sigma) * t
        Z[1, 1] = -c * t
        Z[1, 2] = t
        Z[2, 3] = 1.0
        _expm4(Z, F)
        p0e, p0d = F[0, 2] / sigma, F[1, 2]
        out[0], out[1], out[2], out[3] = F[0, 0], F[0, 1] / sigma, F[1, 0] * sigma, F[1, 1]
        out[4], out[5] = p0e, p0d
        out[6], out[7] = t * p0e - F[0, 3] / sigma * t, t * p0d - F[1, 3] * t
        return
    sig = 0.5 * c
    D = sig * sig - k
    if abs(D) * t * t < 1e-8:
        e = math.exp(-sig * t)
        eC, eS = e * (1.0 + D * t * t / 2), e * t * (1.0 + D * t * t / 6)
    elif D < 0.0:
        w = math.sqrt(-D)
        e = math.exp(-sig * t)
        eC, eS = e * math.cos(w * t), e * math.sin(w * t) / w
    else:
        r = math.sqrt(D)
        l1 = -k / (sig + r) if sig + r > 0.0 else -sig + r
        l2 = -sig - r
        e1, e2 = math.exp(l1 * t), math.exp(l2 * t)
        eC, eS = 0.5 * (e1 + e2), 0.5 * (e1 - e2) / r
    E00 = eC + sig * eS
    G1 = (1.0 - E00) / k
    R0 = (t - eS - c * G1) / k
    out[0], out[1], out[2], out[3] = E00, eS, -k * eS, eC - sig * eS
    out[4], out[5] = G1, eS
    out[6], out[7] = t * G1 - R0, t * eS - G1


@_jit()
def curvature_mode(pe, k, c, omega, t, h, out2):
    """propagator.curvature_response of one mode with the mask of step_propagators.masked_curvature."""
    y0 = pe[4]
    y1 = t * pe[4] - pe[6]
    y2 = (0.5 * t * t - c * y1 - y0) / k
    qe = 2.0 * y2 / (h * h) - y1 / h
    qd = 2.0 * y1 / (h * h) - y0 / h
    zeta = c / (2.0 * omega)
    if not (k * h * h > 4.0 and zeta >= 0.05) or not (math.isfinite(qe) and math.isfinite(qd)):
        qe = qd = 0.0
    out2[0], out2[1] = qe, qd
