"""Compiled dense output of a uniform step (numba): the probes at given offsets of a step that every
sample took from the same instant over the same length.

solver.dense.DenseOutput.uniform is the reference (tests/solver/test_kernels.py compares whole runs). The
outputs come as one group, as `bridge` packs it:

    dense = (on, W, Wk, offsets, h, P, vel, out)   whether to write them; the weights (B, m n_p, 4 n)
            of (eta0, eta0', r0, r1 - r0) on the modes above k and (B, m n_p, n) of kappa; the
            offsets (m,) into a step of length h; the modal probes (B, n_p, n), which are
            velocities (n_p,); the outputs (m, B, n_p)

Shapes: B samples, n modes, k re-linearised low modes, m offsets, n_p probes.
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.solver.compiled.jit import jit as _jit
from rotbeam_env.solver.compiled.propagator import propagate_mode


@_jit()
def dense_sample(bi, dense, has_kappa, start, end, c, scratch):
    """The probes of sample bi at the offsets of a uniform step into out[:, bi] (m, n_p): the cached
    weights on the modes above k, the curvature weights of kappa where has_kappa, and the k
    re-linearised low modes from their own propagators. start = (eta0, deta0, r0), end = (r1,
    kappa, k_low) (B, n) and (B, k); c (B, n) the damping; scratch = (pm (8,), xe, xd (k,), x (4 n)).
    Shared by `dense_uniform` and the step kernel, which writes a uniform step's outputs with it."""
    _, W, Wk, offsets, h, P, vel, out = dense
    eta0, deta0, r0 = start
    r1, kappa, k_low = end
    pm, xe, xd, x = scratch
    k = k_low.shape[1]
    n = eta0.shape[1]
    n_p = P.shape[1]
    for i in range(n):
        x[i], x[n + i], x[2 * n + i], x[3 * n + i] = eta0[bi, i], deta0[bi, i], r0[bi, i], r1[bi, i] - r0[bi, i]
    for o in range(offsets.shape[0]):
        t = offsets[o]
        for j in range(k):
            propagate_mode(k_low[bi, j], c[bi, j], t, pm)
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
def _dense_uniform_kernel(dense, has_kappa, start, end, c):
    """Probe values at the offsets of a uniform step into dense's out (m, B, n_p), every sample."""
    B, k = end[2].shape
    scratch = (np.empty(8), np.empty(k), np.empty(k), np.empty(4 * start[0].shape[1]))
    for bi in range(B):
        dense_sample(bi, dense, has_kappa, start, end, c, scratch)


def dense_uniform(W, Wk, start, end, c, offsets, h, P, vel) -> np.ndarray:
    """All outputs of a uniform step, (m, B, n_p) (as DenseOutput.uniform); start = (eta0, deta0, r0),
    end = (r1, kappa, k_low) with Wk and kappa None when no sample carries the curvature term."""
    r1, kappa, k_low = end
    out = np.empty((offsets.shape[0], k_low.shape[0], P.shape[1]))
    has = kappa is not None
    if not has:
        Wk, kappa = np.zeros((1, 1, 1)), np.zeros((1, 1))
    _dense_uniform_kernel((True, W, Wk, offsets, float(h), P, vel, out), has, start, (r1, kappa, k_low), c)
    return out
