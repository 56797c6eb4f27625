"""Compiled dense output of a uniform step for `compiled` (numba): the probes at given offsets of
a step that every sample took from the same instant over the same length.

dense.DenseOutput._dense_uniform is the reference (tests/solver/test_kernels.py compares whole runs).
Shapes: B samples, n modes, k re-linearised low modes, m offsets, n_p probes.
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.solver.compiled.jit import jit as _jit
from rotbeam_env.solver.compiled.propagator import _propagate_mode


# -- dense output of a uniform step (dense.DenseOutput._dense_uniform) ------------------------------
@_jit()
def _dense_sample(bi, W, Wk, has_kappa, eta0, deta0, r0, r1, kappa, k_low, c, offsets, h, P, vel, out, pm, xe, xd, x):
    """The probes of sample bi at `offsets` (m,) of a uniform step h into out[:, bi] (m, n_p): the
    cached weights W (B, m n_p, 4 n) of (eta0, eta0', r0, r1 - r0) on the modes above k, the
    curvature weights Wk (B, m n_p, n) of kappa, and the k re-linearised low modes from their own
    propagators. Scratch: pm (8,), xe, xd (k,), x (4 n). Shared by `_dense_uniform_kernel` and
    the step (kernels._step, which writes a uniform step's outputs with it)."""
    k = k_low.shape[1]
    n = eta0.shape[1]
    n_p = P.shape[1]
    for i in range(n):
        x[i], x[n + i], x[2 * n + i], x[3 * n + i] = eta0[bi, i], deta0[bi, i], r0[bi, i], r1[bi, i] - r0[bi, i]
    for o in range(offsets.shape[0]):
        t = offsets[o]
        for j in range(k):
            _propagate_mode(k_low[bi, j], c[bi, j], t, pm)
            ramp_e, ramp_d = t * pm[4] - pm[6], t * pm[5] - pm[7]
            dr = (r1[bi, j] - r0[bi, j]) / h
            xe[j] = pm[0] * eta0[bi, j] + pm[1] * deta0[bi, j] + pm[4] * r0[bi, j] + ramp_e * dr
            xd[j] = pm[2] * eta0[bi, j] + pm[3] * deta0[bi, j] + pm[5] * r0[bi, j] + ramp_d * dr
        for p in range(n_p):
            row = o * n_p + p
            y = 0.0
            for j in range(4 * n):
                y += W[bi, row, j] * x[j]
            if has_kappa:
                for j in range(n):
                    y += Wk[bi, row, j] * kappa[bi, j]
            for j in range(k):
                y += P[bi, p, j] * (xd[j] if vel[p] else xe[j])
            out[o, bi, p] = y


@_jit()
def _dense_uniform_kernel(W, Wk, has_kappa, eta0, deta0, r0, r1, kappa, k_low, c, offsets, h, P, vel, out):
    """Probe values at `offsets` (m,) of a uniform step h into out (m, B, n_p), every sample
    (`_dense_sample`)."""
    B, k = k_low.shape
    pm = np.empty(8)
    xe = np.empty(k)
    xd = np.empty(k)
    x = np.empty(4 * eta0.shape[1])
    for bi in range(B):
        _dense_sample(
            bi, W, Wk, has_kappa, eta0, deta0, r0, r1, kappa, k_low, c, offsets, h, P, vel, out, pm, xe, xd, x
        )


def dense_uniform(W, Wk, eta0, deta0, r0, r1, kappa, k_low, c, offsets, h, P, vel) -> np.ndarray:
    """All outputs of a uniform step, (m, B, n_p) (as dense.DenseOutput._dense_uniform); Wk, kappa
    None when no sample carries the curvature term."""
    out = np.empty((offsets.shape[0], k_low.shape[0], P.shape[1]))
    has = kappa is not None
    if not has:
        Wk, kappa = np.zeros((1, 1, 1)), np.zeros((1, 1))
    _dense_uniform_kernel(W, Wk, has, eta0, deta0, r0, r1, kappa, k_low, c, offsets, float(h), P, vel, out)
    return out
