"""Compiled pieces of the model for the step kernel (numba): per-sample rho, the jump of its hub
terms at a law switch, the modal energy norms and the Newton Jacobian (the strains and the
energy at a point: `strain`; the propagator of one mode: `propagator`; the LU factors: `lu`).

Each function mirrors a numpy reference named in its docstring (tests/solver/test_kernels.py compares
whole runs). Arguments come in groups (tuples of arrays, as `bridge` packs them):

    modal = (omega, c, fA, fT, Ghat, Phi, N, eta2, rebased)   the modal system: (B, n) x 4,
            (B, n, n), (B, nf, n); and the rebased modes' term N (xi + eta2 xi') of rho
            (solver.rebase): N (B, n, n), eta2 (B,) [s], rebased (B,) (N is read only there)
    force = (nonlinear, quartic, idx, C, consts, weights, nq_avg, corot, rotary)   the non-linear
            internal force: flags, the strain rows (P, m) and (S, P, 4, m), the section constants
            (S, 5), the point weights (P,), 0 or the points per element when the membrane strain is
            averaged, the co-rotational energy's group (`corotational`), which replaces the moderate
            energies where its flag is on, and
    rotary = (on, R, band)   the rotary-inertia part R (S, nf, nf) of M that does not soften
            (fem.model.spin_mass: the co-rotational model's), its rows' non-zero columns (nf, 2):
            the softening is psi'^2 (I - Ihat) eta, Ihat = Phi^T R Phi, applied as the load
            psi'^2 R q beside f_nl (rho.rotary_load)

and `sec`, the sample's section (its own, or 0 when all share one). Shapes: B samples, n modes,
nf free dofs, P quadrature points, m dofs per point row, S sections.
"""

from __future__ import annotations

import math

import numpy as np

from rotbeam_env.solver.compiled import corotational
from rotbeam_env.solver.compiled.jit import jit as _jit
from rotbeam_env.solver.compiled.strain import element_strains, green_strain, point_gradient, point_hessian


@_jit(inline=True)
def _dot(a, b, n):
    """sum_j a[j] b[j] over j < n, on row views (unit stride: LLVM vectorises the sum, which
    FASTMATH lets it reassociate; four scalar partial sums, as before, kept it scalar: 20 rows of
    120 products took 1.2 us against 0.45 us, measured)."""
    s = 0.0
    for j in range(n):
        s += a[j] * b[j]
    return s


# -- rho (rho.ModalRHS) for one sample -----------------------------------------------------------
@_jit(inline=True)
def rho_sample(bi, w, acc, eta, deta, modal, force, shift, sec, r, q, f, g):
    """r (n,) = rho of sample bi at (eta, eta') under psi' = w, psi'' = acc; q (nf,) = Phi eta
    (scratch f (nf,), g (4,))."""
    fA, fT, Ghat, Phi = modal[2], modal[3], modal[4], modal[5]
    n = eta.shape[0]
    if w != 0.0 or acc != 0.0:
        for j in range(n):  # Ghat's argument, once (f is free until the point loop; nf >= n)
            f[j] = 0.5 * acc * eta[j] + w * deta[j]
        for i in range(n):
            r[i] = w * w * (fA[bi, i] + eta[i]) - acc * fT[bi, i] + _dot(Ghat[bi, i], f, n)
    else:
        r[:] = 0.0
    for i in range(q.shape[0]):
        q[i] = _dot(Phi[bi, i], eta, n)
    rotary = force[8][0] and w != 0.0
    if force[0] or rotary:
        if not force[0]:
            f[:] = 0.0
        elif force[7][0]:
            corotational.force(q, force[7], sec, f)
        else:
            _internal_force(q, force, sec, f, g)
        if rotary:
            _add_banded(force[8][1], force[8][2], sec, w * w, q, f)
        for j in range(f.shape[0]):  # r -= Phi^T f, row by row of Phi (no stored transpose: memory)
            fj = f[j]
            row = Phi[bi, j]
            for i in range(n):
                r[i] -= row[i] * fj
    for i in range(shift.shape[1]):
        r[i] += shift[bi, i] * eta[i]
    if modal[8][bi]:  # a rebased sample: N (xi + eta2 xi')
        N, e2 = modal[6], modal[7][bi]
        for j in range(n):
            f[j] = eta[j] + e2 * deta[j]
        for i in range(n):
            r[i] += _dot(N[bi, i], f, n)


@_jit(inline=True)
def _internal_force(q, force, sec, f, g):
    """f (nf,) = f_nl(q), point by point: the strains from the point's dofs, the energy gradient,
    and back onto the dofs (fem.model.internal_force). With the element-mean membrane strain
    (nq_avg > 0) the gradient gains EA (eps_bar - eps_p) d eps_p / d s (membrane.gradient)."""
    quartic, idx, C, consts, weights, nq_avg = force[1], force[2], force[3], force[4], force[5], force[6]
    EA, EI, EI4, GA, GI = consts[sec, 0], consts[sec, 1], consts[sec, 2], consts[sec, 3], consts[sec, 4]
    f[:] = 0.0
    m = idx.shape[1]
    nq = nq_avg if nq_avg > 0 else 1  # points per pass: an element's (averaged) or one
    st = np.empty((nq, 4))
    for e in range(idx.shape[0] // nq):
        ebar, _ = element_strains(e, nq, nq_avg, sec, q, idx, C, weights, st)
        for k in range(nq):
            p = e * nq + k
            ip = idx[p]
            c0, c1, c2, c3 = C[sec, p, 0], C[sec, p, 1], C[sec, p, 2], C[sec, p, 3]
            s0, s1 = st[k, 0], st[k, 1]
            point_gradient(s0, s1, st[k, 2], st[k, 3], EA, EI, EI4, GA, GI, quartic, g)
            wp = weights[p]
            g0, g1, g2, g3 = wp * g[0], wp * g[1], wp * g[2], wp * g[3]
            if nq_avg > 0:
                x = wp * EA * (ebar - green_strain(s0, s1))
                g0 += x * (1.0 + s0)
                g1 += x * s1
            for j in range(m):
                f[ip[j]] += c0[j] * g0 + c1[j] * g1 + c2[j] * g2 + c3[j] * g3


@_jit(inline=True)
def _add_banded(A, bnd, sec, x, q, f):
    """f (nf,) += x A[sec] q for a banded matrix A (S, nf, nf) whose row i lives in bnd[i, 0] <= j < bnd[i, 1]."""
    for i in range(f.shape[0]):
        row = A[sec, i]
        y = 0.0
        for j in range(bnd[i, 0], bnd[i, 1]):
            y += row[j] * q[j]
        f[i] += x * y


# -- the jump of rho's hub terms at a law switch (Stepper.set_law(continuous)) -------------------
@_jit()
def jump_sample(bi, before, after, modal, rotary, sec, eta, deta, r0, r_prev):
    """Sample bi's jump of rho's hub terms from (psi', psi'') = before to after (scalars), added
    to r0 and r_prev (B, n) in place (rho.ModalRHS.hub_jump); with the rotary group on, the
    softening's jump is (psi1'^2 - psi0'^2) (I - Ihat) eta."""
    (w0, a0), (w1, a1) = before, after
    fA, fT, Ghat, Phi = modal[2], modal[3], modal[4], modal[5]
    n = eta.shape[1]
    dw2, da, dw = w1**2 - w0**2, a1 - a0, w1 - w0
    z = np.zeros(n)  # Ihat eta dw2 = Phi^T (dw2 R q)
    if rotary[0] and dw2 != 0.0:
        nf = Phi.shape[1]
        q, Rq = np.empty(nf), np.zeros(nf)
        for i in range(nf):
            q[i] = _dot(Phi[bi, i], eta[bi], n)
        _add_banded(rotary[1], rotary[2], sec, dw2, q, Rq)
        for j in range(nf):
            row = Phi[bi, j]
            for i in range(n):
                z[i] += row[i] * Rq[j]
    for i in range(n):
        y = dw2 * (fA[bi, i] + eta[bi, i]) - da * fT[bi, i]
        for j in range(n):
            y += Ghat[bi, i, j] * (0.5 * da * eta[bi, j] + dw * deta[bi, j])
        y -= z[i]
        r0[bi, i] += y
        r_prev[bi, i] += y


@_jit()
def hub_jump(jump, modal, rotary, per_sample, eta, deta, failed, r0, r_prev):
    """Add the jump of rho's hub terms, jump = (w0, a0, w1, a1) (B,) each, to r0 and r_prev in place
    (Stepper.set_law(continuous=True)); failed samples are left alone. per_sample: sample b has
    section b (else all have section 0)."""
    w0, a0, w1, a1 = jump
    for bi in range(eta.shape[0]):
        if not failed[bi]:
            sec = bi if per_sample else 0
            jump_sample(bi, (w0[bi], a0[bi]), (w1[bi], a1[bi]), modal, rotary, sec, eta, deta, r0, r_prev)


# -- the modal energy norm (arrays.energy_norm) --------------------------------------------------
@_jit(inline=True)
def norm(omega, bi, de, dd):
    """sqrt(sum omega^2 de^2 + dd^2) of sample bi."""
    acc = 0.0
    for i in range(de.shape[0]):
        acc += (omega[bi, i] * de[i]) ** 2 + dd[i] ** 2
    return math.sqrt(acc)


@_jit(inline=True)
def norm_w(omega, bi, We, Wd, x):
    """norm(W_eta x, W_eta' x)."""
    acc = 0.0
    for i in range(x.shape[0]):
        acc += (omega[bi, i] * We[i] * x[i]) ** 2 + (Wd[i] * x[i]) ** 2
    return math.sqrt(acc)


# -- the Newton Jacobian (rho.ModalRHS.jacobian_inverse) ------------------------------------------
@_jit()
def jacobian(bi, w, acc, We, Wd, q, modal, force, shift, sec, J):
    """J (n, n) = the Newton Jacobian I - (d rho/d eta) W_eta - (d rho/d eta') W_eta' of sample bi at
    q (rho.ModalRHS.jacobian_inverse, which inverts it; the compiled chord keeps its LU factors)."""
    Ghat, Phi = modal[4], modal[5]
    n = We.shape[0]
    D = np.empty((n, n))  # d rho / d eta
    for i in range(n):
        for j in range(n):
            D[i, j] = 0.5 * acc * Ghat[bi, i, j]
        D[i, i] += w * w
    for i in range(shift.shape[1]):
        D[i, i] += shift[bi, i]
    nf = Phi.shape[1]
    if force[0] or force[8][0]:  # d f / dq of f = f_nl(q) + psi'^2 R q (rho_sample)
        if not force[0]:
            K = np.zeros((nf, nf))
        elif force[7][0]:
            K = corotational.tangent(q, force[7], sec, nf)
        else:
            K = _tangent_stiffness(q, force, sec, nf)
        if force[8][0]:
            R, bnd = force[8][1], force[8][2]
            for i in range(nf):
                for j in range(bnd[i, 0], bnd[i, 1]):
                    K[i, j] += w * w * R[sec, i, j]
        D -= _projected(K, Phi, bi)
    if modal[8][bi]:  # a rebased sample: d/d eta and d/d eta' of N (xi + eta2 xi')
        N, e2 = modal[6], modal[7][bi]
        for i in range(n):
            for j in range(n):
                D[i, j] += N[bi, i, j]
                J[i, j] = -D[i, j] * We[j] - (w * Ghat[bi, i, j] + e2 * N[bi, i, j]) * Wd[j]
            J[i, i] += 1.0
        return
    for i in range(n):
        for j in range(n):
            J[i, j] = -D[i, j] * We[j] - w * Ghat[bi, i, j] * Wd[j]
        J[i, i] += 1.0


@_jit(inline=True)
def _projected(K, Phi, bi):
    """Phi^T K Phi (n, n) of sample bi: K is banded (a point couples one element's dofs), so K Phi
    first, skipping its zeros, then one small GEMM."""
    n = Phi.shape[2]
    KP = np.zeros((K.shape[0], n))
    for i in range(K.shape[0]):
        for j in range(K.shape[1]):
            x = K[i, j]
            if x != 0.0:
                for col in range(n):
                    KP[i, col] += x * Phi[bi, j, col]
    return np.dot(Phi[bi].T, KP)


@_jit(inline=True)
def _tangent_stiffness(q, force, sec, nf):
    """K_nl(q) (nf, nf) assembled point by point over the point's dofs (C_p^T H_p C_p, m x m, on row
    views of the point's coefficients: 1.6x faster than 4D indexing, measured; fem.model.tangent).
    The averaged membrane adds its pointwise Hessian terms and, per element, (EA / L_e) G_e G_e^T
    (membrane.tangent)."""
    quartic, idx, C, consts, weights, nq_avg = force[1], force[2], force[3], force[4], force[5], force[6]
    EA, EI, EI4, GA, GI = consts[sec, 0], consts[sec, 1], consts[sec, 2], consts[sec, 3], consts[sec, 4]
    m = idx.shape[1]
    K = np.zeros((nf, nf))
    H = np.empty((4, 4))
    hs = (np.empty(m), np.empty(m), np.empty(m), np.empty(m))  # w H C_p, row by row of H
    nq = nq_avg if nq_avg > 0 else 1
    st = np.empty((nq, 4))
    G = np.zeros(nf)  # an element's G_e = sum_p w_p T_p d eps_p (averaged membrane)
    mark = np.full(nf, -1, np.int64)  # the element that last listed a dof
    ud = np.empty(nq * m, np.int64)  # the element's distinct dofs
    for e in range(idx.shape[0] // nq):
        ebar, Le = element_strains(e, nq, nq_avg, sec, q, idx, C, weights, st)
        nu = 0
        for k in range(nq):
            p = e * nq + k
            ip = idx[p]
            c0, c1, c2, c3 = C[sec, p, 0], C[sec, p, 1], C[sec, p, 2], C[sec, p, 3]
            s0, s1 = st[k, 0], st[k, 1]
            point_hessian(s0, s1, st[k, 2], st[k, 3], EA, EI, EI4, GA, GI, quartic, H)
            if nq_avg > 0:
                nu = _membrane_point(e, s0, s1, ebar, EA, ip, c0, c1, weights[p], H, G, mark, ud, nu)
            _add_point_tangent(ip, c0, c1, c2, c3, weights[p], H, hs, K)
        if nq_avg > 0:
            _add_rank_one(EA / Le, G, ud, nu, K)
    return K


@_jit(inline=True)
def _membrane_point(e, s0, s1, ebar, EA, ip, c0, c1, wp, H, G, mark, ud, nu):
    """The averaged membrane's pointwise part at a point of element e with strains (s0, s1, ...)
    (membrane.tangent): H gains EA (eps_bar - eps_p) d2 eps_p - EA d eps_p d eps_p^T; G_e gains
    w_p T_p d eps_p, and the element's distinct dofs are listed in ud (nu of them so far; returns
    the new count)."""
    x = EA * (ebar - green_strain(s0, s1))
    da, dc = 1.0 + s0, s1
    for j in range(ip.shape[0]):
        G[ip[j]] += wp * (c0[j] * da + c1[j] * dc)
        if mark[ip[j]] != e:  # (padding repeats index 0: list each dof once)
            mark[ip[j]] = e
            ud[nu] = ip[j]
            nu += 1
    H[0, 0] += x - EA * da * da
    H[1, 1] += x - EA * dc * dc
    H[0, 1] -= EA * da * dc
    H[1, 0] -= EA * da * dc
    return nu


@_jit(inline=True)
def _add_point_tangent(ip, c0, c1, c2, c3, wp, H, hs, K):
    """K[ip, ip] += w_p C_p^T H C_p for a point's dofs ip (m,) and coefficient rows c0..c3 (m,);
    hs: four (m,) scratch rows."""
    h0, h1, h2, h3 = hs
    m = ip.shape[0]
    for j in range(m):
        h0[j] = wp * (H[0, 0] * c0[j] + H[0, 1] * c1[j] + H[0, 2] * c2[j] + H[0, 3] * c3[j])
        h1[j] = wp * (H[1, 0] * c0[j] + H[1, 1] * c1[j] + H[1, 2] * c2[j] + H[1, 3] * c3[j])
        h2[j] = wp * (H[2, 0] * c0[j] + H[2, 1] * c1[j] + H[2, 2] * c2[j] + H[2, 3] * c3[j])
        h3[j] = wp * (H[3, 0] * c0[j] + H[3, 1] * c1[j] + H[3, 2] * c2[j] + H[3, 3] * c3[j])
    for i in range(m):
        a0, a1, a2, a3 = c0[i], c1[i], c2[i], c3[i]
        row = K[ip[i]]
        for j in range(m):
            row[ip[j]] += a0 * h0[j] + a1 * h1[j] + a2 * h2[j] + a3 * h3[j]


@_jit(inline=True)
def _add_rank_one(x, G, ud, nu, K):
    """K += x G_e G_e^T on an element's nu distinct dofs ud (the averaged membrane's mean, x =
    EA / L_e); G_e is cleared for the next element."""
    for i in range(nu):
        gi = x * G[ud[i]]
        row = K[ud[i]]
        for j in range(nu):
            row[ud[j]] += gi * G[ud[j]]
    for i in range(nu):
        G[ud[i]] = 0.0
