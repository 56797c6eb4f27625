"""Compiled kernels of the integrator's hot path (numba): one uniform step of every sample.

The numpy `integrator.Stepper._substep` is the reference; `step` below does the same
arithmetic per sample in one compiled call (the re-linearised low-mode propagators, the
curvature term of the damped stiff modes, the fixed point, the chord Newton with backtracking,
the state update and the validity tracking), because at the sizes of this model (n ~ 30-60
modes) the numpy version spends most of its time in the ~200 array operations of a step, not
in arithmetic. Samples are independent, so the batch loop is a `prange` (the parallel variant)
or a plain loop that releases the GIL (the serial one, for small batches and for callers that
run their own threads). tests/test_kernels.py checks both against the numpy path.

Shapes: B samples, n modes (= free dofs), k re-linearised low modes, P quadrature points, m
the non-zero dofs of a point's strain row (6 for an interior element), S sections (1 or B).
`ROTBEAM_KERNEL=numpy` in the environment switches the kernels off (the numpy path runs).
"""
from __future__ import annotations

import math
import os
import threading

import numpy as np

try:  # numba is a dependency; the numpy path remains for platforms without it
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover
    numba = None
    AVAILABLE = False

#: Batches at least this large use the parallel (prange) variant of `step`.
PARALLEL_MIN_BATCH = 8


def enabled() -> bool:
    """Whether the compiled kernels are used (numba importable and ROTBEAM_KERNEL != 'numpy')."""
    return AVAILABLE and os.environ.get("ROTBEAM_KERNEL", "numba").lower() != "numpy"


def _jit(parallel=False, inline=False):
    def wrap(f):
        if not AVAILABLE:
            return f
        kw = dict(inline="always") if inline else {}
        return numba.njit(cache=True, nogil=True, parallel=parallel, error_model="numpy", **kw)(f)

    return wrap


def _prange(n):  # replaced by numba.prange inside compiled code
    return range(n)


prange = numba.prange if AVAILABLE else _prange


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


@_jit()
def _point_strains(p, sec, q, idx, C, s):
    for a in range(4):
        acc = 0.0
        for j in range(idx.shape[1]):
            acc += C[sec, p, a, j] * q[idx[p, j]]
        s[a] = acc


# -- rho (integrator.Stepper.rho) for one sample -------------------------------------------------
@_jit()
def _rho(bi, w, acc, eta, deta, fA, fT, Ghat, Phi, shift, nonlinear, quartic, idx, C, consts, weights,
         sec, r, q, f, s, g):
    """r = rho of sample bi at (eta, eta') under psi' = w, psi'' = acc; q = Phi eta (scratch f, s, g)."""
    n = eta.shape[0]
    rot = w != 0.0 or acc != 0.0
    for i in range(n):
        x = 0.0
        if rot:
            x = w * w * (fA[bi, i] + eta[i]) - acc * fT[bi, i]
            y = 0.0
            for j in range(n):
                y += Ghat[bi, i, j] * (0.5 * acc * eta[j] + w * deta[j])
            x += y
        r[i] = x
    for i in range(q.shape[0]):
        y = 0.0
        for j in range(n):
            y += Phi[bi, i, j] * eta[j]
        q[i] = y
    if nonlinear:
        EA, EI, EI4, GA, GI = consts[sec, 0], consts[sec, 1], consts[sec, 2], consts[sec, 3], consts[sec, 4]
        f[:] = 0.0
        for p in range(idx.shape[0]):
            _point_strains(p, sec, q, idx, C, s)
            _gradient(s[0], s[1], s[2], s[3], EA, EI, EI4, GA, GI, quartic, g)
            for j in range(idx.shape[1]):
                y = 0.0
                for a in range(4):
                    y += C[sec, p, a, j] * g[a]
                f[idx[p, j]] += weights[p] * y
        for j in range(f.shape[0]):  # r -= Phi^T f, row by row of Phi (no stored transpose: memory)
            fj = f[j]
            for i in range(n):
                r[i] -= Phi[bi, j, i] * fj
    for i in range(shift.shape[1]):
        r[i] += shift[bi, i] * eta[i]


@_jit()
def _norm(omega, bi, de, dd):
    acc = 0.0
    for i in range(de.shape[0]):
        acc += (omega[bi, i] * de[i]) ** 2 + dd[i] ** 2
    return math.sqrt(acc)


@_jit()
def _norm_w(omega, bi, We, Wd, x):
    """_norm(W_eta x, W_eta' x)."""
    acc = 0.0
    for i in range(x.shape[0]):
        acc += (omega[bi, i] * We[i] * x[i]) ** 2 + (Wd[i] * x[i]) ** 2
    return math.sqrt(acc)


# -- the Newton Jacobian (newton.ChordNewton._jacobian_inverse), as LU factors -----------------------
@_jit()
def _lu(J, LU, piv):
    """LU = P J by Doolittle with partial pivoting (row k swapped with piv[k]); NaN factors where a
    pivot is exactly zero (singular), so that a solve gives NaN, as an inverse would."""
    n = J.shape[0]
    LU[:, :] = J
    for k in range(n):
        p, best = k, abs(LU[k, k])
        for i in range(k + 1, n):
            if abs(LU[i, k]) > best:
                p, best = i, abs(LU[i, k])
        piv[k] = p
        if best == 0.0:
            LU[:, :] = np.nan
            return
        if p != k:
            for j in range(n):
                LU[k, j], LU[p, j] = LU[p, j], LU[k, j]
        inv = 1.0 / LU[k, k]
        for i in range(k + 1, n):
            f = LU[i, k] * inv
            LU[i, k] = f
            if f != 0.0:
                for j in range(k + 1, n):
                    LU[i, j] -= f * LU[k, j]


@_jit()
def _lu_solve(LU, piv, b, x):
    """x = J^-1 b from the factors of `_lu`."""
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


@_jit()
def _jacobian_lu(bi, w, acc, We, Wd, q, Ghat, Phi, shift, nonlinear, quartic, idx, C, consts, weights, sec,
                 LU, piv):
    """LU factors of the Newton Jacobian J = I - (d rho/d eta) W_eta - (d rho/d eta') W_eta' of sample bi
    at q (newton.ChordNewton._jacobian_inverse, which forms the inverse instead)."""
    n = We.shape[0]
    D = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            D[i, j] = 0.5 * acc * Ghat[bi, i, j]
        D[i, i] += w * w
    for i in range(shift.shape[1]):
        D[i, i] += shift[bi, i]
    if nonlinear:
        # K_nl(q) assembled point by point over the point's dofs (C_p^T H_p C_p, m x m), then
        # Phi^T K_nl Phi by two small GEMMs
        EA, EI, EI4, GA, GI = consts[sec, 0], consts[sec, 1], consts[sec, 2], consts[sec, 3], consts[sec, 4]
        nf = Phi.shape[1]
        m = idx.shape[1]
        K = np.zeros((nf, nf))
        s = np.empty(4)
        H = np.empty((4, 4))
        HC = np.empty((4, m))
        for p in range(idx.shape[0]):
            _point_strains(p, sec, q, idx, C, s)
            _hessian(s[0], s[1], s[2], s[3], EA, EI, EI4, GA, GI, quartic, H)
            for a in range(4):
                for j in range(m):
                    y = 0.0
                    for e in range(4):
                        y += H[a, e] * C[sec, p, e, j]
                    HC[a, j] = weights[p] * y
            for i in range(m):
                for j in range(m):
                    y = 0.0
                    for a in range(4):
                        y += C[sec, p, a, i] * HC[a, j]
                    K[idx[p, i], idx[p, j]] += y
        # D -= Phi^T K Phi: K is banded (a point couples one element's dofs), KPhi first
        KP = np.zeros((nf, n))
        for i in range(nf):
            for j in range(nf):
                x = K[i, j]
                if x != 0.0:
                    for col in range(n):
                        KP[i, col] += x * Phi[bi, j, col]
        D -= np.dot(Phi[bi].T, KP)
    J = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            J[i, j] = -D[i, j] * We[j] - w * Ghat[bi, i, j] * Wd[j]
        J[i, i] += 1.0
    _lu(J, LU, piv)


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
def _propagate_mode(k, c, t, out):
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
def _curvature_mode(pe, k, c, omega, t, h, out2):
    """propagator.curvature_response of one mode with the mask of Stepper._curvature_of."""
    y0 = pe[4]
    y1 = t * pe[4] - pe[6]
    y2 = (0.5 * t * t - c * y1 - y0) / k
    qe = 2.0 * y2 / (h * h) - y1 / h
    qd = 2.0 * y1 / (h * h) - y0 / h
    zeta = c / (2.0 * omega)
    if not (k * h * h > 4.0 and zeta >= 0.05) or not (math.isfinite(qe) and math.isfinite(qd)):
        qe = qd = 0.0
    out2[0], out2[1] = qe, qd


# -- one uniform step of every sample -----------------------------------------------------------
def _step(tau, t0, w0, w1, a1, rtol, max_fp, max_newton, too_far,
          eta, deta, r0, r_prev, tau_prev, has_prev, shift, g1,
          omega, c, Eh, P0h, P2h, qh,
          fA, fT, Ghat, Phi, nonlinear, quartic, idx, C, consts, weights, per_sample,
          newton, failed, diverged, t_fail, LU, piv, J_ok,
          max_slope, max_rot, qn2, q_end,
          eta1_out, deta1_out, r1_out, k_low_out, kappa_out, flags, evals):
    """Advance every sample by tau from t0 (integrator.Stepper._substep with all samples on one
    step; see there for the method). State arrays are updated in place; r0 (a copy) becomes the
    step's shifted start value; outputs: the new state, r1, k_low (B, k), kappa (B, n), flags (B, 2)
    (curvature term used, Newton needed) and counts (B, 2) (rho evaluations, Jacobians)."""
    B, n = eta.shape
    k = shift.shape[1]
    nf = Phi.shape[1]
    for bi in prange(B):
        sec = np.int64(bi) if per_sample else np.int64(0)  # (the prange index may be unsigned)
        We = np.empty(n)  # W_eta, W_eta': weights of r1 in the end state
        Wd = np.empty(n)
        be = np.empty(n)  # the end state without r1
        bd = np.empty(n)
        kk = np.empty(n)  # kappa_known
        pm = np.empty(8)
        q2 = np.empty(2)
        r = np.empty(n)
        q = np.empty(nf)
        f = np.empty(nf)
        s = np.empty(4)
        g = np.empty(4)
        e1 = np.empty(n)
        d1 = np.empty(n)
        mean_w2 = (w0[bi] ** 2 + w0[bi] * w1[bi] + w1[bi] ** 2) / 3.0
        for j in range(k):  # the low modes' stiffness carries this step's mean psi'^2 (g - 1)
            new = mean_w2 * g1[bi, j]
            dlt = (new - shift[bi, j]) * eta[bi, j]
            r0[bi, j] += dlt
            r_prev[bi, j] += dlt
            shift[bi, j] = new
            k_low_out[bi, j] = omega[bi, j] ** 2 + new
        curved = has_prev[bi] and abs(tau - tau_prev[bi]) <= 1e-12 * max(tau, 1e-300)
        flags[bi, 0] = curved
        slope = tau / tau_prev[bi] if has_prev[bi] else 0.0
        for i in range(n):
            if i < k:
                _propagate_mode(k_low_out[bi, i], c[bi, i], tau, pm)
                E00, E01, E10, E11 = pm[0], pm[1], pm[2], pm[3]
                p0e, p0d, p2e, p2d = pm[4], pm[5], pm[6], pm[7]
            else:
                E00, E01, E10, E11 = Eh[0, bi, i], Eh[1, bi, i], Eh[2, bi, i], Eh[3, bi, i]
                p0e, p0d, p2e, p2d = P0h[bi, i, 0], P0h[bi, i, 1], P2h[bi, i, 0], P2h[bi, i, 1]
            w0e, w0d = p2e / tau, p2d / tau
            We[i], Wd[i] = p0e - w0e, p0d - w0d
            be[i] = E00 * eta[bi, i] + E01 * deta[bi, i] + w0e * r0[bi, i]
            bd[i] = E10 * eta[bi, i] + E11 * deta[bi, i] + w0d * r0[bi, i]
            if curved:
                if i < k:
                    _curvature_mode(pm, k_low_out[bi, i], c[bi, i], omega[bi, i], tau, tau, q2)
                    qe, qd = q2[0], q2[1]
                else:
                    qe, qd = qh[bi, i, 0], qh[bi, i, 1]
                kk[i] = 0.5 * r_prev[bi, i] - r0[bi, i]
                be[i] += qe * kk[i]
                bd[i] += qd * kk[i]
                We[i] += 0.5 * qe
                Wd[i] += 0.5 * qd
        r1 = r1_out[bi]
        rs = np.empty(n)  # the predictor: rho extrapolated linearly
        for i in range(n):
            rs[i] = r0[bi, i] + slope * (r0[bi, i] - r_prev[bi, i])
            r1[i] = rs[i]
        ne = 0
        converged = failed[bi]
        if not newton[bi] and not failed[bi]:
            err_prev = np.inf
            for _ in range(max_fp):
                for i in range(n):
                    e1[i] = be[i] + We[i] * r1[i]
                    d1[i] = bd[i] + Wd[i] * r1[i]
                _rho(bi, w1[bi], a1[bi], e1, d1, fA, fT, Ghat, Phi, shift, nonlinear, quartic, idx, C, consts,
                     weights, sec, r, q, f, s, g)
                ne += 1
                acc = 0.0
                for i in range(n):
                    dr = r[i] - r1[i]
                    acc += (omega[bi, i] * We[i] * dr) ** 2 + (Wd[i] * dr) ** 2
                err = math.sqrt(acc)
                scale = _norm(omega, bi, e1, d1) + _norm_w(omega, bi, We, Wd, r)
                if not (math.isfinite(err) and err <= 0.5 * err_prev):
                    break  # not contracting: Newton, from the predictor
                r1[:] = r
                if err <= rtol * scale:
                    converged = True
                    break
                err_prev = err
        flags[bi, 1] = not converged
        newton[bi] = not converged
        if not converged:
            ok, used, jacs = _newton(bi, w1[bi], a1[bi], be, bd, We, Wd, rs, r1, omega, fA, fT, Ghat, Phi, shift,
                               nonlinear, quartic, idx, C, consts, weights, sec, LU, piv, J_ok, rtol, max_newton)
            ne += used
            evals[bi, 1] = jacs
            if not ok and not failed[bi]:
                failed[bi] = True
                t_fail[bi] = t0
        evals[bi, 0] = ne
        finite = True
        for i in range(n):
            e1[i] = be[i] + We[i] * r1[i]
            d1[i] = bd[i] + Wd[i] * r1[i]
            finite = finite and math.isfinite(e1[i]) and math.isfinite(d1[i])
        if not finite and not failed[bi]:
            failed[bi] = diverged[bi] = True
            t_fail[bi] = t0
        if failed[bi]:  # frozen
            for i in range(n):
                eta1_out[bi, i], deta1_out[bi, i], r1[i] = eta[bi, i], deta[bi, i], r0[bi, i]
        else:
            for i in range(n):
                eta1_out[bi, i], deta1_out[bi, i] = e1[i], d1[i]
                r_prev[bi, i] = r0[bi, i]
            tau_prev[bi] = tau
            has_prev[bi] = True
        for i in range(n):
            kappa_out[bi, i] = 0.5 * r1[i] + kk[i] if curved else 0.0
        # validity and the Eq. 37 integrand at the step end (integrator.Stepper._track)
        for i in range(nf):
            y = 0.0
            for j in range(n):
                y += Phi[bi, i, j] * eta1_out[bi, j]
            q[i] = y
        alive = not failed[bi]
        n2, n2_prev, big = 0.0, 0.0, 0.0
        for i in range(nf):
            n2 += q[i] * q[i]
            n2_prev += q_end[bi, i] * q_end[bi, i]
            big = max(big, abs(q[i]))
            q_end[bi, i] = q[i]
        if alive:
            sl, ro = max_slope[bi], max_rot[bi]
            for p in range(idx.shape[0]):
                _point_strains(p, sec, q, idx, C, s)
                sl = max(sl, abs(s[1]))
                ro = max(ro, abs(s[3]))
            max_slope[bi], max_rot[bi] = sl, ro
            qn2[bi] += 0.5 * tau * (n2 + n2_prev)
            if big > too_far:  # a deflection of ten lengths: divergence
                failed[bi] = diverged[bi] = True
                t_fail[bi] = t0


def _newton(bi, w, acc, be, bd, We, Wd, rs, r1, omega, fA, fT, Ghat, Phi, shift, nonlinear, quartic, idx, C,
            consts, weights, sec, LU, piv, J_ok, rtol, max_newton):
    """newton.ChordNewton._newton for one sample, from the predictor rs; r1 is overwritten. The
    chord matrix is kept as LU factors (LU, piv) rather than an inverse: a third of the work."""
    n = be.shape[0]
    nf = Phi.shape[1]
    r = np.empty(n)
    q = np.empty(nf)
    qt = np.empty(nf)
    f = np.empty(nf)
    s = np.empty(4)
    g = np.empty(4)
    e1 = np.empty(n)
    d1 = np.empty(n)
    R = np.empty(n)
    Rt = np.empty(n)
    dr = np.empty(n)
    trial = np.empty(n)
    r1[:] = rs
    used = 0
    jacs = 0

    def residual(x, R_out, q_out):
        for i in range(n):
            e1[i] = be[i] + We[i] * x[i]
            d1[i] = bd[i] + Wd[i] * x[i]
        _rho(bi, w, acc, e1, d1, fA, fT, Ghat, Phi, shift, nonlinear, quartic, idx, C, consts, weights, sec, r,
             q_out, f, s, g)
        for i in range(n):
            R_out[i] = x[i] - r[i]
        return _norm_w(omega, bi, We, Wd, R_out), _norm(omega, bi, e1, d1)

    nR, scale = residual(r1, R, q)
    used += 1
    LUb, pv = LU[bi], piv[bi]
    stale = not J_ok[bi]
    ok = False
    for it in range(max_newton + max_newton // 2):
        if stale:
            jacs += 1
            _jacobian_lu(bi, w, acc, We, Wd, q, Ghat, Phi, shift, nonlinear, quartic, idx, C, consts, weights,
                         sec, LUb, pv)
        _lu_solve(LUb, pv, R, dr)
        err = _norm_w(omega, bi, We, Wd, dr)
        if math.isfinite(err) and err <= rtol * (scale + _norm_w(omega, bi, We, Wd, r1)):
            for i in range(n):
                r1[i] -= dr[i]
            ok = True
            break
        # backtracking: halve the update until the residual does not grow
        lam = 1.0
        nRt, scale_t = np.inf, np.inf
        for _ in range(6):
            for i in range(n):
                trial[i] = r1[i] - lam * dr[i]
            nRt, scale_t = residual(trial, Rt, qt)
            used += 1
            worse = not ((nRt <= nR) or (nRt <= 0.1 * rtol * scale_t)) and math.isfinite(nR)
            if not worse:
                break
            lam *= 0.5
        slow = (lam < 1.0) or not (nRt <= 0.25 * nR)
        r1[:] = trial
        R[:] = Rt
        q[:] = qt
        nR, scale = nRt, scale_t
        stale = (not stale and slow) or (it + 1 >= max_newton // 2)
    fin = True
    for i in range(n):
        for j in range(n):
            fin = fin and math.isfinite(LUb[i, j])
    J_ok[bi] = fin
    return ok, used, jacs


if AVAILABLE:
    _newton = numba.njit(cache=True, nogil=True, error_model="numpy")(_newton)
step_serial = _jit()(_step)
step_parallel = _jit(parallel=True)(_step)


def step(*args):
    """`_step` on the serial or the parallel variant (args as `_step`).

    The parallel one for a large batch called from the main thread only: numba's default
    (workqueue) threading layer must not be entered by two threads at once, and a caller that
    runs its own threads (simulate's chunks, a threaded dask worker) parallelises already; the
    serial variant releases the GIL for them."""
    eta = args[9]  # (B, n)
    parallel = eta.shape[0] >= PARALLEL_MIN_BATCH and threading.current_thread() is threading.main_thread()
    return (step_parallel if parallel else step_serial)(*args)


@_jit()
def hub_jump(w0, a0, w1, a1, fA, fT, Ghat, eta, deta, failed, r0, r_prev):
    """Add the jump of rho's hub terms from (psi', psi'') = (w0, a0) to (w1, a1) to r0 and r_prev
    in place (integrator.Stepper.set_law(continuous=True)); failed samples are left alone."""
    B, n = eta.shape
    for bi in range(B):
        if failed[bi]:
            continue
        dw2, da, dw = w1[bi] ** 2 - w0[bi] ** 2, a1[bi] - a0[bi], w1[bi] - w0[bi]
        for i in range(n):
            y = dw2 * (fA[bi, i] + eta[bi, i]) - da * fT[bi, i]
            for j in range(n):
                y += Ghat[bi, i, j] * (0.5 * da * eta[bi, j] + dw * deta[bi, j])
            r0[bi, i] += y
            r_prev[bi, i] += y


# -- dense output of a uniform step (dense.DenseOutput._dense_uniform) ------------------------------
@_jit()
def _dense_uniform_kernel(W, Wk, has_kappa, eta0, deta0, r0, r1, kappa, k_low, c, offsets, h, P, vel, out):
    """Probe values at `offsets` (m,) of a uniform step h into out (m, B, n_p): the cached weights W
    (B, m n_p, 4 n) of (eta0, eta0', r0, r1 - r0) on the modes above k, the curvature weights Wk
    (B, m n_p, n) of kappa, and the k re-linearised low modes from their own propagators."""
    B, k = k_low.shape
    n = eta0.shape[1]
    n_p = P.shape[1]
    pm = np.empty(8)
    xe = np.empty(k)
    xd = np.empty(k)
    x = np.empty(4 * n)
    for bi in range(B):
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


def dense_uniform(W, Wk, eta0, deta0, r0, r1, kappa, k_low, c, offsets, h, P, vel) -> np.ndarray:
    """All outputs of a uniform step, (m, B, n_p) (as dense.DenseOutput._dense_uniform); Wk, kappa
    None when no sample carries the curvature term."""
    out = np.empty((offsets.shape[0], k_low.shape[0], P.shape[1]))
    has = kappa is not None
    if not has:
        Wk, kappa = np.zeros((1, 1, 1)), np.zeros((1, 1))
    _dense_uniform_kernel(W, Wk, has, eta0, deta0, r0, r1, kappa, k_low, c, offsets, float(h), P, vel, out)
    return out
