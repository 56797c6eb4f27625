"""Compiled pieces of the model for `kernels` (numba): per-sample rho and the jump of its hub terms
at a law switch, the Newton Jacobian, the strain energy at a point (the propagator of one mode:
`kernels_propagator`; the LU factors: `kernels_lu`).

Each function mirrors a numpy reference named in its docstring (tests/solver/test_kernels.py compares
them). Shapes as in `kernels`: B samples, n modes, P quadrature points, m dofs per point row.
"""

from __future__ import annotations

import math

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
def _gradient(a, c, b, t, EA, EI, EI4, GA, GI, quartic, g):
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
def _hessian(a, c, b, t, EA, EI, EI4, GA, GI, quartic, H):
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
def _point_strains(p, sec, q, idx, C):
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
def _eps(a, c):
    """The axial Green strain a + (a^2 + c^2)/2 (membrane.py)."""
    return a + 0.5 * (a * a + c * c)


@_jit(inline=True)
def _element_strains(e, nq, nq_avg, sec, q, idx, C, weights, st):
    """st (nq, 4) = the strains at the nq points of pass e (an element's points when the membrane
    strain is averaged, nq_avg > 0; else the single point e); returns (eps_bar, L_e), the
    element-mean membrane strain and the element length (0, 0 when not averaged)."""
    ebar, Le = 0.0, 0.0
    for k in range(nq):
        p = e * nq + k
        s0, s1, s2, s3 = _point_strains(p, sec, q, idx, C)
        st[k, 0], st[k, 1], st[k, 2], st[k, 3] = s0, s1, s2, s3
        if nq_avg > 0:
            ebar += weights[p] * _eps(s0, s1)
            Le += weights[p]
    if nq_avg > 0:
        ebar /= Le
    return ebar, Le


@_jit(inline=True)
def _dot(a, b, n):
    """sum_j a[j] b[j] over j < n, on row views (unit stride: LLVM vectorises the sum, which
    FASTMATH lets it reassociate; four scalar partial sums, as before, kept it scalar: 20 rows of
    120 products took 1.2 us against 0.45 us, measured)."""
    s = 0.0
    for j in range(n):
        s += a[j] * b[j]
    return s


# -- rho (integrator.Stepper.rho) for one sample -------------------------------------------------
@_jit(inline=True)
def _rho(
    bi,
    w,
    acc,
    eta,
    deta,
    fA,
    fT,
    Ghat,
    Phi,
    shift,
    nonlinear,
    quartic,
    idx,
    C,
    consts,
    weights,
    nq_avg,
    sec,
    r,
    q,
    f,
    s,
    g,
):
    """r = rho of sample bi at (eta, eta') under psi' = w, psi'' = acc; q = Phi eta (scratch f, s, g).
    nq_avg: 0, or the points per element when the membrane strain is averaged over each element
    (membrane.py: the gradient gains EA (eps_bar - eps_p) d eps_p / d s)."""
    n = eta.shape[0]
    rot = w != 0.0 or acc != 0.0
    if rot:
        for j in range(n):  # Ghat's argument, once (f is free until the point loop; nf >= n)
            f[j] = 0.5 * acc * eta[j] + w * deta[j]
        for i in range(n):
            r[i] = w * w * (fA[bi, i] + eta[i]) - acc * fT[bi, i] + _dot(Ghat[bi, i], f, n)
    else:
        r[:] = 0.0
    for i in range(q.shape[0]):
        q[i] = _dot(Phi[bi, i], eta, n)
    if nonlinear:
        EA, EI, EI4, GA, GI = consts[sec, 0], consts[sec, 1], consts[sec, 2], consts[sec, 3], consts[sec, 4]
        f[:] = 0.0
        m = idx.shape[1]
        nq = nq_avg if nq_avg > 0 else 1  # points per pass: an element's (averaged) or one
        st = np.empty((nq, 4))
        for e in range(idx.shape[0] // nq):
            # the points' strains from their dofs, the energy gradient, and back onto the dofs
            ebar, Le = _element_strains(e, nq, nq_avg, sec, q, idx, C, weights, st)
            for k in range(nq):
                p = e * nq + k
                ip = idx[p]
                c0, c1, c2, c3 = C[sec, p, 0], C[sec, p, 1], C[sec, p, 2], C[sec, p, 3]
                s0, s1 = st[k, 0], st[k, 1]
                _gradient(s0, s1, st[k, 2], st[k, 3], EA, EI, EI4, GA, GI, quartic, g)
                wp = weights[p]
                g0, g1, g2, g3 = wp * g[0], wp * g[1], wp * g[2], wp * g[3]
                if nq_avg > 0:  # the element-mean membrane strain (membrane.gradient)
                    x = wp * EA * (ebar - _eps(s0, s1))
                    g0 += x * (1.0 + s0)
                    g1 += x * s1
                for j in range(m):
                    f[ip[j]] += c0[j] * g0 + c1[j] * g1 + c2[j] * g2 + c3[j] * g3
        for j in range(f.shape[0]):  # r -= Phi^T f, row by row of Phi (no stored transpose: memory)
            fj = f[j]
            row = Phi[bi, j]
            for i in range(n):
                r[i] -= row[i] * fj
    for i in range(shift.shape[1]):
        r[i] += shift[bi, i] * eta[i]


# -- the jump of rho's hub terms at a law switch (integrator.Stepper.set_law(continuous)) ---------
@_jit()
def _jump_sample(bi, w0, a0, w1, a1, fA, fT, Ghat, eta, deta, r0, r_prev):
    """Sample bi's jump of rho's hub terms from (psi', psi'') = (w0, a0) to (w1, a1), added to r0
    and r_prev in place (`hub_jump`; the step applies a pending one first)."""
    n = eta.shape[1]
    dw2, da, dw = w1**2 - w0**2, a1 - a0, w1 - w0
    for i in range(n):
        y = dw2 * (fA[bi, i] + eta[bi, i]) - da * fT[bi, i]
        for j in range(n):
            y += Ghat[bi, i, j] * (0.5 * da * eta[bi, j] + dw * deta[bi, j])
        r0[bi, i] += y
        r_prev[bi, i] += y


@_jit()
def hub_jump(w0, a0, w1, a1, fA, fT, Ghat, eta, deta, failed, r0, r_prev):
    """Add the jump of rho's hub terms from (psi', psi'') = (w0, a0) to (w1, a1) to r0 and r_prev
    in place (integrator.Stepper.set_law(continuous=True)); failed samples are left alone."""
    for bi in range(eta.shape[0]):
        if not failed[bi]:
            _jump_sample(bi, w0[bi], a0[bi], w1[bi], a1[bi], fA, fT, Ghat, eta, deta, r0, r_prev)


@_jit(inline=True)
def _norm(omega, bi, de, dd):
    acc = 0.0
    for i in range(de.shape[0]):
        acc += (omega[bi, i] * de[i]) ** 2 + dd[i] ** 2
    return math.sqrt(acc)


@_jit(inline=True)
def _norm_w(omega, bi, We, Wd, x):
    """_norm(W_eta x, W_eta' x)."""
    acc = 0.0
    for i in range(x.shape[0]):
        acc += (omega[bi, i] * We[i] * x[i]) ** 2 + (Wd[i] * x[i]) ** 2
    return math.sqrt(acc)


# -- the Newton Jacobian (newton.ChordNewton._jacobian_inverse) --------------------------------------
@_jit()
def _jacobian(bi, w, acc, We, Wd, q, Ghat, Phi, shift, nonlinear, quartic, idx, C, consts, weights, nq_avg, sec, J):
    """J (n, n) = the Newton Jacobian I - (d rho/d eta) W_eta - (d rho/d eta') W_eta' of sample bi at q
    (newton.ChordNewton._jacobian_inverse, which inverts it; the compiled chord keeps its LU factors,
    kernels_lu); nq_avg as in `_rho` (the averaged membrane adds its pointwise Hessian terms and,
    per element, (EA / L_e) G_e G_e^T)."""
    n = We.shape[0]
    D = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            D[i, j] = 0.5 * acc * Ghat[bi, i, j]
        D[i, i] += w * w
    for i in range(shift.shape[1]):
        D[i, i] += shift[bi, i]
    if nonlinear:
        # K_nl(q) assembled point by point over the point's dofs (C_p^T H_p C_p, m x m, on row
        # views of the coefficients: 1.6x faster than 4D indexing), then
        # Phi^T K_nl Phi by two small GEMMs
        EA, EI, EI4, GA, GI = consts[sec, 0], consts[sec, 1], consts[sec, 2], consts[sec, 3], consts[sec, 4]
        nf = Phi.shape[1]
        m = idx.shape[1]
        K = np.zeros((nf, nf))
        H = np.empty((4, 4))
        h0, h1, h2, h3 = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
        nq = nq_avg if nq_avg > 0 else 1
        st = np.empty((nq, 4))
        G = np.zeros(nf)  # an element's G_e = sum_p w_p T_p d eps_p (averaged membrane)
        mark = np.full(nf, -1, np.int64)  # the element that last listed a dof
        ud = np.empty(nq * m, np.int64)  # the element's distinct dofs
        for e in range(idx.shape[0] // nq):
            ebar, Le = _element_strains(e, nq, nq_avg, sec, q, idx, C, weights, st)
            nu = 0
            for k in range(nq):
                p = e * nq + k
                ip = idx[p]
                c0, c1, c2, c3 = C[sec, p, 0], C[sec, p, 1], C[sec, p, 2], C[sec, p, 3]
                s0, s1 = st[k, 0], st[k, 1]
                _hessian(s0, s1, st[k, 2], st[k, 3], EA, EI, EI4, GA, GI, quartic, H)
                if nq_avg > 0:  # membrane.tangent, pointwise part
                    x = EA * (ebar - _eps(s0, s1))
                    da, dc = 1.0 + s0, s1
                    for j in range(m):  # G_e, and the element's distinct dofs
                        G[ip[j]] += weights[p] * (c0[j] * da + c1[j] * dc)
                        if mark[ip[j]] != e:  # (padding repeats index 0: list each dof once)
                            mark[ip[j]] = e
                            ud[nu] = ip[j]
                            nu += 1
                    H[0, 0] += x - EA * da * da
                    H[1, 1] += x - EA * dc * dc
                    H[0, 1] -= EA * da * dc
                    H[1, 0] -= EA * da * dc
                wp = weights[p]
                for j in range(m):  # (w H C_p), row by row of H
                    h0[j] = wp * (H[0, 0] * c0[j] + H[0, 1] * c1[j] + H[0, 2] * c2[j] + H[0, 3] * c3[j])
                    h1[j] = wp * (H[1, 0] * c0[j] + H[1, 1] * c1[j] + H[1, 2] * c2[j] + H[1, 3] * c3[j])
                    h2[j] = wp * (H[2, 0] * c0[j] + H[2, 1] * c1[j] + H[2, 2] * c2[j] + H[2, 3] * c3[j])
                    h3[j] = wp * (H[3, 0] * c0[j] + H[3, 1] * c1[j] + H[3, 2] * c2[j] + H[3, 3] * c3[j])
                for i in range(m):
                    a0, a1, a2, a3 = c0[i], c1[i], c2[i], c3[i]
                    row = K[ip[i]]
                    for j in range(m):
                        row[ip[j]] += a0 * h0[j] + a1 * h1[j] + a2 * h2[j] + a3 * h3[j]
            if nq_avg > 0:  # the rank-one part of the mean, (EA / L_e) G_e G_e^T, on the element's dofs
                x = EA / Le
                for i in range(nu):
                    gi = x * G[ud[i]]
                    row = K[ud[i]]
                    for j in range(nu):
                        row[ud[j]] += gi * G[ud[j]]
                for i in range(nu):
                    G[ud[i]] = 0.0
        # D -= Phi^T K Phi: K is banded (a point couples one element's dofs), KPhi first
        KP = np.zeros((nf, n))
        for i in range(nf):
            for j in range(nf):
                x = K[i, j]
                if x != 0.0:
                    for col in range(n):
                        KP[i, col] += x * Phi[bi, j, col]
        D -= np.dot(Phi[bi].T, KP)
    for i in range(n):
        for j in range(n):
            J[i, j] = -D[i, j] * We[j] - w * Ghat[bi, i, j] * Wd[j]
        J[i, i] += 1.0
