"""Compiled LU factors and solves of a small dense matrix (numba), for the chord Newton of `step`:
the factors of its Jacobian (`model.jacobian`) and a solve per iteration.
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.solver.compiled.jit import jit as _jit


@_jit()
def lu_factor(J, LU, piv):
    """LU = P J by Doolittle with partial pivoting (row k swapped with piv[k]); NaN factors where a
    pivot is exactly zero (singular), so that a solve gives NaN, as an inverse would. Four rows
    are eliminated per pass over the pivot row (one load of it for four updates): measured on
    26 x 26, 8.8 -> 5.0 us."""
    n = J.shape[0]
    for i in range(n):
        for j in range(n):
            LU[i, j] = J[i, j]
    for k in range(n):
        p, best = k, abs(LU[k, k])
        for i in range(k + 1, n):
            a = abs(LU[i, k])
            if a > best:
                p, best = i, a
        piv[k] = p
        if best == 0.0:
            LU[:, :] = np.nan
            for i in range(k, n):  # (valid row indices for the solve, which then gives NaN)
                piv[i] = i
            return
        if p != k:
            for j in range(n):
                t = LU[k, j]
                LU[k, j] = LU[p, j]
                LU[p, j] = t
        inv = 1.0 / LU[k, k]
        i = k + 1
        while i + 3 < n:
            f0, f1, f2, f3 = LU[i, k] * inv, LU[i + 1, k] * inv, LU[i + 2, k] * inv, LU[i + 3, k] * inv
            LU[i, k], LU[i + 1, k], LU[i + 2, k], LU[i + 3, k] = f0, f1, f2, f3
            for j in range(k + 1, n):
                u = LU[k, j]
                LU[i, j] -= f0 * u
                LU[i + 1, j] -= f1 * u
                LU[i + 2, j] -= f2 * u
                LU[i + 3, j] -= f3 * u
            i += 4
        while i < n:
            f0 = LU[i, k] * inv
            LU[i, k] = f0
            for j in range(k + 1, n):
                LU[i, j] -= f0 * LU[k, j]
            i += 1


@_jit(inline=True)
def lu_solve(LU, piv, b, x):
    """x = J^-1 b from the factors of `lu_factor`."""
    n = b.shape[0]
    x[:] = b
    for k in range(n):
        p = piv[k]
        if p != k:
            x[k], x[p] = x[p], x[k]
    for i in range(n):
        y = x[i]
        for j in range(i):
            y -= LU[i, j] * x[j]
        x[i] = y
    for i in range(n - 1, -1, -1):
        y = x[i]
        for j in range(i + 1, n):
            y -= LU[i, j] * x[j]
        x[i] = y / LU[i, i]
