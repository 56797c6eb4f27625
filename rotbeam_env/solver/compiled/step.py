"""Compiled kernels of the integrator's hot path (numba): one uniform step of every sample.

The numpy `integrator.Stepper._substep` is the reference; `step` below does the same
arithmetic per sample in one compiled call (the re-linearised low-mode propagators, the
curvature term of the damped stiff modes, the fixed point, the chord Newton with backtracking,
the state update and the validity tracking), because at the sizes of this model (n ~ 30-60
modes) the numpy version spends most of its time in the ~200 array operations of a step, not
in arithmetic. Samples are independent: the kernel loops over them and releases the GIL, and a
large batch runs as one range of samples per thread (`step`, `sharing`). tests/test_kernels.py
checks it against the numpy path, on one thread and on two.

Shapes: B samples, n modes (= free dofs), k re-linearised low modes, P quadrature points, m
the non-zero dofs of a point's strain row (6 for an interior element), S sections (1 or B).
`ROTBEAM_KERNEL=numpy` in the environment switches the kernels off (the numpy path runs).
"""
from __future__ import annotations

import math
import os

import numpy as np

from rotbeam_env.solver.compiled import sharing
from rotbeam_env.solver.compiled.dense import _dense_sample
from rotbeam_env.solver.compiled.jit import AVAILABLE, FASTMATH, numba
from rotbeam_env.solver.compiled.jit import jit as _jit
from rotbeam_env.solver.compiled.lu import _lu, _lu_solve
from rotbeam_env.solver.compiled.model import (  # noqa: F401  (re-exported: the tests reach the pieces through kernels)
    _gradient,
    _hessian,
    _jacobian,
    _jump_sample,
    _norm,
    _norm_w,
    _point_strains,
    _rho,
    sparse_strain_map,
)
from rotbeam_env.solver.compiled.propagator import _curvature_mode, _propagate_mode  # noqa: F401  (re-exported, as above)


def cached() -> bool:
    """Whether machine code of the step is on disk (False: the first call compiles, about 45 s)."""
    try:  # numba's on-disk cache index of the serial step (an internal path; unknown means cached)
        return bool(step_serial.signatures) or os.path.exists(step_serial._cache._cache_file._index_path)
    except AttributeError:
        return True


# -- one uniform step of every sample -----------------------------------------------------------
def _step(tau, t0, w0, w1, a1, rtol, max_fp, max_newton, too_far,
          eta, deta, r0, r_prev, tau_prev, has_prev, shift, g1,
          omega, c, Eh, P0h, P2h, qh,
          fA, fT, Ghat, Phi, nonlinear, quartic, idx, C, consts, weights, per_sample,
          newton, failed, diverged, t_fail, LU, piv, J_ok,
          max_slope, max_rot, qn2, q_end,
          eta1_out, deta1_out, r1_out, k_low_out, kappa_out, tally, nq_avg,
          jump, jw0, ja0, jw1, ja1, dense, W, Wk, offsets, h, P, vel, out, lo, hi):
    """Advance samples lo <= b < hi by tau from t0 (integrator.Stepper._substep with all samples on one
    step; see there for the method). State arrays are updated in place; r0 (a copy) becomes the
    step's shifted start value; outputs: the new state, r1, k_low (B, k), kappa (B, n) and tally
    (B, 4), zero on entry: rho evaluations, Jacobians, curvature term used, Newton needed (one
    integer array, which one reduction sums: the caller's statistics). nq_avg: 0, or the points
    per element when the membrane strain is averaged over each element (membrane.py).
    `jump`: first add the pending jump of rho's hub terms from (jw0, ja0) to (jw1, ja1) (B,) to r0
    and r_prev (`hub_jump`, deferred by set_law(continuous) into this call). `dense`: also write
    the step's outputs at `offsets` (m,) into out (m, B, n_p) (kernels_dense._dense_sample with
    the weights W, Wk, the step h, the modal probes P and their kinds vel), as the dense output
    of a uniform step would; (otherwise those arguments are not read).
    Each sample reads and writes only its own rows, so threads may step disjoint ranges of one batch."""
    B, n = eta.shape
    k = shift.shape[1]
    nf = Phi.shape[1]
    # per-sample scratch, allocated once per call (every entry is written before it is read)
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
    rs = np.empty(n)  # the predictor: rho extrapolated linearly
    xe, xd, x = np.empty(k), np.empty(k), np.empty(4 * n)  # (the dense output's)
    for bi in range(lo, hi):
        sec = bi if per_sample else 0
        if jump and not failed[bi]:
            _jump_sample(bi, jw0[bi], ja0[bi], jw1[bi], ja1[bi], fA, fT, Ghat, eta, deta, r0, r_prev)
        mean_w2 = (w0[bi] ** 2 + w0[bi] * w1[bi] + w1[bi] ** 2) / 3.0
        for j in range(k):  # the low modes' stiffness carries this step's mean psi'^2 (g - 1)
            new = mean_w2 * g1[bi, j]
            dlt = (new - shift[bi, j]) * eta[bi, j]
            r0[bi, j] += dlt
            r_prev[bi, j] += dlt
            shift[bi, j] = new
            k_low_out[bi, j] = omega[bi, j] ** 2 + new
        curved = has_prev[bi] and abs(tau - tau_prev[bi]) <= 1e-12 * max(tau, 1e-300)
        tally[bi, 2] = curved
        slope = tau / tau_prev[bi] if has_prev[bi] else 0.0
        for i in range(n):
            if i < k:
                _propagate_mode(k_low_out[bi, i], c[bi, i], tau, pm)
                E00, E01, E10, E11 = pm[0], pm[1], pm[2], pm[3]
                p0e, p0d, p2e, p2d = pm[4], pm[5], pm[6], pm[7]
            else:
                E00, E01, E10, E11 = Eh[bi, 0, i], Eh[bi, 1, i], Eh[bi, 2, i], Eh[bi, 3, i]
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
                     weights, nq_avg, sec, r, q, f, s, g)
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
        tally[bi, 3] = not converged
        newton[bi] = not converged
        if not converged:
            ok, used, jacs = _newton(bi, w1[bi], a1[bi], be, bd, We, Wd, rs, r1, omega, fA, fT, Ghat, Phi, shift,
                               nonlinear, quartic, idx, C, consts, weights, nq_avg, sec, LU, piv, J_ok, rtol,
                               max_newton, r, q, f, s, g, e1, d1)
            ne += used
            tally[bi, 1] = jacs
            if not ok and not failed[bi]:
                failed[bi] = True
                t_fail[bi] = t0
        tally[bi, 0] = ne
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
                _, slope_p, _, rot_p = _point_strains(p, sec, q, idx, C)
                sl = max(sl, abs(slope_p))
                ro = max(ro, abs(rot_p))
            max_slope[bi], max_rot[bi] = sl, ro
            qn2[bi] += 0.5 * tau * (n2 + n2_prev)
            if big > too_far:  # a deflection of ten lengths: divergence
                failed[bi] = diverged[bi] = True
                t_fail[bi] = t0
        if dense:  # (kappa is 0 where not curved: its weights add nothing there)
            _dense_sample(bi, W, Wk, True, eta, deta, r0, r1_out, kappa_out, k_low_out, c, offsets, h, P, vel, out,
                          pm, xe, xd, x)


def _newton(bi, w, acc, be, bd, We, Wd, rs, r1, omega, fA, fT, Ghat, Phi, shift, nonlinear, quartic, idx, C,
            consts, weights, nq_avg, sec, LU, piv, J_ok, rtol, max_newton, r, q, f, s, g, e1, d1):
    """newton.ChordNewton._newton for one sample, from the predictor rs; r1 is overwritten. The
    chord matrix is kept as LU factors (LU, piv) rather than an inverse: a third of the work.
    r, q, f, s, g, e1, d1: the caller's scratch (overwritten)."""
    n = be.shape[0]
    nf = Phi.shape[1]
    qt = np.empty(nf)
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
        _rho(bi, w, acc, e1, d1, fA, fT, Ghat, Phi, shift, nonlinear, quartic, idx, C, consts, weights, nq_avg, sec, r,
             q_out, f, s, g)
        for i in range(n):
            R_out[i] = x[i] - r[i]
        return _norm_w(omega, bi, We, Wd, R_out), _norm(omega, bi, e1, d1)

    nR, scale = residual(r1, R, q)
    used += 1
    LUb, pv = LU[bi], piv[bi]
    J = np.empty((n, n))
    stale = not J_ok[bi]
    ok = False
    for it in range(max_newton + max_newton // 2):
        if stale:
            jacs += 1
            _jacobian(bi, w, acc, We, Wd, q, Ghat, Phi, shift, nonlinear, quartic, idx, C, consts, weights, nq_avg,
                      sec, J)
            _lu(J, LUb, pv)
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
        stale = slow and (not stale or it + 1 >= max_newton // 2)  # (newton.ChordNewton._newton)
    fin = True
    for i in range(n):
        for j in range(n):
            fin = fin and math.isfinite(LUb[i, j])
    J_ok[bi] = fin
    return ok, used, jacs


if AVAILABLE:
    _newton = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH)(_newton)
step_serial = _jit()(_step)


def _ranges(args, chunks, B):
    """`_step` on `chunks` equal ranges of the B samples, one OpenMP thread each (numba's parallel
    loop, on a team of numba's thread count, which `sharing.run` sets to `chunks`; the main thread
    steps the first range)."""
    for c in numba.prange(chunks):
        step_serial(*args, B * c // chunks, B * (c + 1) // chunks)


if AVAILABLE:
    _ranges = numba.njit(cache=True, nogil=True, parallel=True)(_ranges)


def step(*args):
    """`_step` (args as there, without lo and hi) on every sample, shared out over the cores for
    a large batch (`sharing.run`: the ranges share the arrays, nothing is sliced)."""
    sharing.run(step_serial, _ranges, args, args[9].shape[0])
