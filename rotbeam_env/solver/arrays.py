"""Small batched array helpers shared by the integrator's modules."""

from __future__ import annotations

import numpy as np


def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product (B, m, n) x (B, n) -> (B, m)."""
    return np.matmul(A, x[..., None])[..., 0]


def contiguous(a) -> np.ndarray:
    """a as a C-contiguous float array (numba compiles one specialisation per memory layout)."""
    return np.ascontiguousarray(a, dtype=float)


def energy_norm(omega: np.ndarray, d_eta: np.ndarray, d_deta: np.ndarray) -> np.ndarray:
    """The modal energy norm sqrt(sum omega^2 eta^2 + eta'^2) over the last axis, (B,)."""
    return np.sqrt(((omega * d_eta) ** 2 + d_deta**2).sum(-1))
