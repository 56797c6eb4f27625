"""Compiled strains and strain energy at the quadrature points (numba), for `model`: the strain
map as per-point rows, the strains of a point and of an element, and the gradient and Hessian of
the non-linear energy density at a point (fem.strain_energy, the reference: tests/solver/test_kernels.py
compares them).

Shapes: P quadrature points, m the non-zero dofs of a point's strain row (6 for an interior
element), S sections (1 or B), nf free dofs.
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.solver.compiled.jit import jit as _jit


def sparse_strain_map(strain_map: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The dense strain map (S, n, 4 P) as per-point rows: dof indices (P, m) and coefficients
    (S, P, 4, m) with s[a, p] = sum_j C[., p, a, j] q[idx[p, j]] (padding: index 0, coefficient 0)."""
    S, n, four_p = strain_map.shape
    P = four_p // 4
    T = strain_map.reshape(S, n, 4, P)
    nz = np.any(T != 0.0, axis=(0, 2))  # (n, P)
    m = max(int(nz.sum(0).max(initial=0)), 1)
    idx = np.zeros((P, m), np.int64)
    C = np.zeros((S, P, 4, m))
    for p in range(P):
        dofs = np.flatnonzero(nz[:, p])
        idx[p, : dofs.size] = dofs
        C[:, p, :, : dofs.size] = np.swapaxes(T[:, :, :, p][:, dofs, :], 1, 2)
    return idx, C


# -- strain energy at a point (strain_energy.gradient / hessian, all terms) ---------------------
@_jit()
def point_gradient(a, c, b, t, EA, EI, EI4, GA, GI, quartic, g):
    """g (4,) = d e / d (a, c, b, t) of the non-linear strain energy density at one point
    (strain_energy.gradient)."""
    a2, c2, b2 = a * a, c * c, b * b
    ga = 0.5 * EA * (3.0 * a2 + c2) + 1.5 * EI * b2 - GA * ((c - t) * t)
    gc = EA * (a * c) - GA * (a * t)
    gb = 3.0 * EI * (a * b)
    gt = -GA * (a * (c - 2.0 * t))
    if quartic:
        half = 0.5 * EA * (a2 + c2)
        ga += a * (half + 1.5 * EI * b2 + GA * (t * t))
        gc += c * (half + 0.5 * EI * b2)
        gb += b * (0.5 * EI * (3.0 * a2 + c2) + 0.5 * EI4 * b2)
        gb += GI * (t * t) * b
        gt += GI * t * b2 + GA * a2 * t
    g[0], g[1], g[2], g[3] = ga, gc, gb, gt


@_jit()
def point_hessian(a, c, b, t, EA, EI, EI4, GA, GI, quartic, H):
    """H (4, 4) = d^2 e / d (a, c, b, t)^2 at one point (strain_energy.hessian)."""
    haa = 3.0 * EA * a
    hac = EA * c - GA * t
    hab = 3.0 * EI * b
    hat = -GA * (c - 2.0 * t)
    hcc = EA * a
    hcb = 0.0
    hct = -GA * a
    hbb = 3.0 * EI * a
    hbt = 0.0
    htt = 2.0 * GA * a
    if quartic:
        haa += 0.5 * EA * (3.0 * a * a + c * c) + 1.5 * EI * b * b + GA * t * t
        hac += EA * a * c
        hab += 3.0 * EI * a * b
        hat += 2.0 * GA * a * t
        hcc += 0.5 * EA * (a * a + 3.0 * c * c) + 0.5 * EI * b * b
        hcb += EI * b * c
        hbb += 1.5 * EI4 * b * b + 0.5 * EI * (3.0 * a * a + c * c) + GI * t * t
        hbt += 2.0 * GI * t * b
        htt += GA * a * a + GI * b * b
    H[0, 0], H[0, 1], H[0, 2], H[0, 3] = haa, hac, hab, hat
    H[1, 0], H[1, 1], H[1, 2], H[1, 3] = hac, hcc, hcb, hct
    H[2, 0], H[2, 1], H[2, 2], H[2, 3] = hab, hcb, hbb, hbt
    H[3, 0], H[3, 1], H[3, 2], H[3, 3] = hat, hct, hbt, htt


@_jit(inline=True)
def point_strains(p, sec, q, idx, C):
    """The strains (a, c, b, t) at point p from q (nf,), on row views of the point's coefficients
    (4D indexing in the inner loop costs 1.5x); a tuple, not an array (no view per point)."""
    ip = idx[p]
    c0, c1, c2, c3 = C[sec, p, 0], C[sec, p, 1], C[sec, p, 2], C[sec, p, 3]
    s0 = s1 = s2 = s3 = 0.0
    for j in range(idx.shape[1]):
        x = q[ip[j]]
        s0 += c0[j] * x
        s1 += c1[j] * x
        s2 += c2[j] * x
        s3 += c3[j] * x
    return s0, s1, s2, s3


@_jit(inline=True)
def green_strain(a, c):
    """The axial Green strain a + (a^2 + c^2)/2 (membrane.py)."""
    return a + 0.5 * (a * a + c * c)


@_jit(inline=True)
def element_strains(e, nq, nq_avg, sec, q, idx, C, weights, st):
    """st (nq, 4) = the strains at the nq points of pass e (an element's points when the membrane
    strain is averaged, nq_avg > 0; else the single point e); returns (eps_bar, L_e), the
    element-mean membrane strain and the element length (0, 0 when not averaged)."""
    ebar, Le = 0.0, 0.0
    for k in range(nq):
        p = e * nq + k
        s0, s1, s2, s3 = point_strains(p, sec, q, idx, C)
        st[k, 0], st[k, 1], st[k, 2], st[k, 3] = s0, s1, s2, s3
        if nq_avg > 0:
            ebar += weights[p] * green_strain(s0, s1)
            Le += weights[p]
    if nq_avg > 0:
        ebar /= Le
    return ebar, Le
