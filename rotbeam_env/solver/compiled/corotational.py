"""Compiled co-rotational strain energy (numba), element by element: the chord, the internal force
f_nl = grad U - K q, its consistent tangent and the small-strain record, for `model`'s rho and
Newton Jacobian and `step`'s tracking.

The arithmetic is fem.corotational's (the reference; tests/solver/test_kernels_corotational.py
compares them): for element e with dofs (u1, v1, theta1, u2, v2, theta2),

    d = (L_e + u2 - u1, v2 - v1),  l = |d|,  ell = (l^2 - L_e^2) / (l + L_e),  t_i = theta_i - beta
    N = k_a ell,  m1 = k_d t1 + k_o t2,  m2 = k_o t1 + k_d t2
    grad U_e = (-a_x, -a_y, m1, a_x, a_y, m2),   a = N n - (m1 + m2) z / l

with the chord direction n = (cos beta, sin beta) and its normal z = (-sin beta, cos beta). The
constants come once from the bridge (`group`), as

    corot = (on, edofs, kloc, Le, K0, band)
        on      the co-rotational energy is the model's non-linear force (nonlinear, strain = corotational)
        edofs   (n_e, 6) int64: the free-dof index of every element dof (-1: constrained, value 0)
        kloc    (S, 3): k_a = EA / L_e [N/m], k_d, k_o [N m/rad] of every section (corotational.local_stiffness)
        Le      the element length [m]
        K0      (S, nf, nf): the elastic stiffness without hub springs [N/m], for f_nl = grad U - K0 q
        band    (nf, 2) int64: row i of K0 has its non-zeros in the columns band[i, 0] <= j < band[i, 1]

Shapes: q (nf,) free dofs; S sections (1, or the batch when each sample has its own); `sec` the
sample's section.
"""

from __future__ import annotations

import math

import numpy as np

from rotbeam_env.fem import assembly
from rotbeam_env.fem import corotational as reference
from rotbeam_env.solver.compiled.jit import jit as _jit


def group(model) -> tuple:
    """The kernel's `corot` group of a model (computed once per model; no numpy mid-step). For the
    moderate energies `on` is False and the arrays are empty (the same types: one compilation)."""
    nf = model.n
    if not (model.nonlinear and model.strain == "corotational"):
        return (
            False,
            np.zeros((0, 6), np.int64),
            np.zeros((1, 3)),
            0.0,
            np.zeros((1, 1, 1)),
            np.zeros((0, 2), np.int64),
        )
    where = np.full(assembly.n_dofs(model.n_elem), -1, np.int64)
    where[model.free] = np.arange(nf)
    edofs = np.ascontiguousarray(where[assembly.element_dofs(model.n_elem)])
    k = reference.local_stiffness(model)
    kloc = np.ascontiguousarray(np.stack([np.asarray(a, float).reshape(-1) for a in k], -1))
    K0 = np.ascontiguousarray(model.K0, dtype=float)
    return (True, edofs, kloc, float(model.Le), K0, band(K0))


def band(A: np.ndarray) -> np.ndarray:
    """(n, 2) int64: the columns [lo, hi) holding row i's non-zeros of the matrices A (S, n, n)."""
    nz = np.any(A != 0.0, axis=0)
    n = nz.shape[0]
    lo = np.where(nz.any(-1), nz.argmax(-1), 0)
    hi = np.where(nz.any(-1), n - nz[:, ::-1].argmax(-1), 0)
    return np.ascontiguousarray(np.stack([lo, hi], -1).astype(np.int64))


@_jit(inline=True)
def _dof(q, i):
    """q[i], or 0 for a constrained dof (i < 0)."""
    return q[i] if i >= 0 else 0.0


@_jit(inline=True)
def _add(f, i, x):
    """f[i] += x for a free dof (i >= 0)."""
    if i >= 0:
        f[i] += x


@_jit(inline=True)
def chord(e, q, edofs, Le):
    """(cos beta, sin beta, l, ell, t1, t2) of element e from free dofs q (fem.corotational.chord: the
    stretch without cancellation, the chord angle measured from the mean nodal rotation)."""
    d = edofs[e]
    u1, v1, th1 = _dof(q, d[0]), _dof(q, d[1]), _dof(q, d[2])
    u2, v2, th2 = _dof(q, d[3]), _dof(q, d[4]), _dof(q, d[5])
    du, dv = u2 - u1, v2 - v1
    dx = Le + du
    l = math.hypot(dx, dv)  # noqa: E741
    ell = (du * (2.0 * Le + du) + dv * dv) / (l + Le)
    mean = 0.5 * (th1 + th2)
    cm, sm = math.cos(mean), math.sin(mean)
    gamma = math.atan2(cm * dv - sm * dx, cm * dx + sm * dv)  # beta - mean
    half = 0.5 * (th1 - th2)
    return dx / l, dv / l, l, ell, half - gamma, -half - gamma


@_jit(inline=True)
def _local_forces(kloc, sec, ell, t1, t2):
    """N [N], m1, m2 [N m]: the gradient of U_e in (ell, t1, t2)."""
    ka, kd, ko = kloc[sec, 0], kloc[sec, 1], kloc[sec, 2]
    return ka * ell, kd * t1 + ko * t2, ko * t1 + kd * t2


@_jit()
def force(q, corot, sec, f):
    """f (nf,) = f_nl(q) = grad U - K0 q [N] (fem.corotational.internal_force)."""
    _, edofs, kloc, Le, K0, bnd = corot
    f[:] = 0.0
    for e in range(edofs.shape[0]):
        c, s, l, ell, t1, t2 = chord(e, q, edofs, Le)  # noqa: E741
        N, m1, m2 = _local_forces(kloc, sec, ell, t1, t2)
        b = (m1 + m2) / l
        ax, ay = N * c + b * s, N * s - b * c
        d = edofs[e]
        _add(f, d[0], -ax)
        _add(f, d[1], -ay)
        _add(f, d[2], m1)
        _add(f, d[3], ax)
        _add(f, d[4], ay)
        _add(f, d[5], m2)
    for i in range(f.shape[0]):
        row = K0[sec, i]
        y = 0.0
        for j in range(bnd[i, 0], bnd[i, 1]):
            y += row[j] * q[j]
        f[i] -= y


@_jit()
def tangent(q, corot, sec, nf):
    """K_nl(q) = d^2 U / dq^2 - K0 [N/m], (nf, nf) (fem.corotational.tangent): per element the
    material part J^T k J and the geometric part (N / l) z z^T + ((m1 + m2) / l^2) (n z^T + z n^T),
    in the element dofs, with J the Jacobian of (ell, t1, t2): d ell = n . dd, d beta = z . dd / l."""
    _, edofs, kloc, Le, K0, bnd = corot
    K = np.zeros((nf, nf))
    rn, rz, r1, r2 = np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    for e in range(edofs.shape[0]):
        c, s, l, ell, t1, t2 = chord(e, q, edofs, Le)  # noqa: E741
        N, m1, m2 = _local_forces(kloc, sec, ell, t1, t2)
        ka, kd, ko = kloc[sec, 0], kloc[sec, 1], kloc[sec, 2]
        _hat(c, s, rn)  # d ell / dq_e
        _hat(-s, c, rz)  # l d beta / dq_e
        for j in range(6):
            r1[j] = -rz[j] / l
            r2[j] = -rz[j] / l
        r1[2] += 1.0
        r2[5] += 1.0
        g1, g2 = N / l, (m1 + m2) / (l * l)
        d = edofs[e]
        for a in range(6):
            if d[a] < 0:
                continue
            row = K[d[a]]
            for b in range(6):
                if d[b] < 0:
                    continue
                h = ka * rn[a] * rn[b] + kd * (r1[a] * r1[b] + r2[a] * r2[b]) + ko * (r1[a] * r2[b] + r2[a] * r1[b])
                row[d[b]] += h + g1 * rz[a] * rz[b] + g2 * (rn[a] * rz[b] + rz[a] * rn[b])
    for i in range(nf):
        row, K0i = K[i], K0[sec, i]
        for j in range(bnd[i, 0], bnd[i, 1]):
            row[j] -= K0i[j]
    return K


@_jit(inline=True)
def _hat(ax, ay, out):
    """out (6,) = (-a_x, -a_y, 0, a_x, a_y, 0): D^T a for the chord-space vector a (dd = D dq_e)."""
    out[0], out[1], out[2], out[3], out[4], out[5] = -ax, -ay, 0.0, ax, ay, 0.0


@_jit(inline=True)
def validity(q, corot):
    """(largest |ell| / L_e [-], largest |t_i| [rad]) over the elements at q (fem.corotational.validity)."""
    _, edofs, _, Le, _, _ = corot
    big_ell, big_t = 0.0, 0.0
    for e in range(edofs.shape[0]):
        _, _, _, ell, t1, t2 = chord(e, q, edofs, Le)
        big_ell = max(big_ell, abs(ell))
        big_t = max(big_t, abs(t1), abs(t2))
    return big_ell / Le, big_t
