"""Compiled kernel of the integrator's hot path (numba): one uniform step of every sample.

The numpy `solver.substep.NumpySubstep` is the reference; `step` below does the same arithmetic
per sample in one compiled call, in the same stages (docs/integrator.md, "The scheme"): add a
pending jump of the hub terms, re-linearise the low modes, propagate (the step's weights, with
the curvature term of the damped stiff modes), predict, fixed point, chord Newton with
backtracking, accept the end state, track validity, and write the dense output. At the sizes of
this model (n ~ 30-60 modes) the numpy version spends most of its time in the ~200 array
operations of a step, not in arithmetic. Samples are independent: the kernel loops over them and
releases the GIL, and a large batch runs as one range of samples per thread (`step`, `sharing`).
tests/solver/test_kernels.py checks it against the numpy path, serially and shared out.

Arguments come in groups (tuples, as `bridge` packs them; `model` and `dense` describe theirs):

    step    = (tau, t0, rtol, max_fixed_point, max_newton, too_far, per_sample)   scalars
    hub     = (w0, w1, a1)             psi' at the start, (psi', psi'') at the end, (B,) each
    modal, force                       the modal system and the internal force (`model`)
    high    = (E (B, 4, n), P0, P2, q (B, n, 2))   the propagators and curvature weights of every mode over tau
    state   = (eta, deta)              the state at the start, (B, n), read only
    history = (r0, r_prev, tau_prev, has_prev)   rho's history (state.RhoHistory), in place
    low     = (shift, g1)              the low modes' split (state.LowModes), (B, k), in place
    chord   = (newton, LU, piv, LU_ok) the chord Newton's state (state.ChordState), in place
    records = (failed, diverged, t_fail, q_end, max_slope, max_rotation, q_norm2_integral, max_strain,
               max_local_rotation)   in place (the last two: the co-rotational model's, state.Stats)
    result  = (eta1, deta1, r1, k_low, kappa, tally)   outputs: the end state and rho, (B, n); the low
              modes' stiffness (B, k); the curvature of rho (B, n); tally (B, 4), zero on entry: rho
              evaluations, Jacobians, curvature term used, Newton needed (the caller's statistics)
    jump    = (on, w0, a0, w1, a1)     a jump of rho's hub terms to add first (set_law(continuous))
    dense   = (on, W, Wk, offsets, h, P, vel, out)   the outputs to write (`dense`)

Shapes: B samples, n modes (= free dofs nf), k re-linearised low modes, S sections (1 or B).
"""

from __future__ import annotations

import math
import os

import numpy as np

from rotbeam_env.solver.compiled import corotational, sharing
from rotbeam_env.solver.compiled.dense import dense_sample
from rotbeam_env.solver.compiled.jit import AVAILABLE, numba
from rotbeam_env.solver.compiled.jit import jit as _jit
from rotbeam_env.solver.compiled.lu import lu_factor, lu_solve
from rotbeam_env.solver.compiled.model import jacobian, jump_sample, norm, norm_w, rho_sample
from rotbeam_env.solver.compiled.propagator import curvature_mode, propagate_mode
from rotbeam_env.solver.compiled.strain import point_strains


def cached() -> bool:
    """Whether machine code of the step is on disk (False: the first call compiles, about 45 s)."""
    try:  # numba's on-disk cache index of the serial step (an internal path; unknown means cached)
        return bool(step_serial.signatures) or os.path.exists(step_serial._cache._cache_file._index_path)
    except AttributeError:
        return True


# -- the stages of one sample's step ----------------------------------------------------------------
# Measured on 64 slender arms (callgrind's instruction and data-access counts of the serial step,
# and wall time): groups passed into these stages, inlined, cost nothing; small helper calls inside
# the loop over the modes, helpers taking groups inside the fixed-point and Newton loops, and
# scalars or the chord's arrays grouped in the signature of `_newton` (not inlined) each left the
# step 3-10 % slower (more loads and stores). So the loops keep their arithmetic in place and
# `_newton` takes its scalars and the chord's arrays one by one.
@_jit(inline=True)
def _relinearise(bi, hub, modal, state, history, low, k_low):
    """The low modes' stiffness k_low[bi] = omega^2 + the step's mean psi'^2 (g - 1), and rho(t0) and
    its past value rewritten for the new split (NumpySubstep._relinearise)."""
    w0, w1 = hub[0][bi], hub[1][bi]
    omega, eta = modal[0], state[0]
    r0, r_prev = history[0], history[1]
    shift, g1 = low
    mean_w2 = (w0**2 + w0 * w1 + w1**2) / 3.0
    for j in range(shift.shape[1]):
        new = mean_w2 * g1[bi, j]
        dlt = (new - shift[bi, j]) * eta[bi, j]
        r0[bi, j] += dlt
        r_prev[bi, j] += dlt
        shift[bi, j] = new
        k_low[bi, j] = omega[bi, j] ** 2 + new


@_jit(inline=True)
def _propagate(bi, tau, curved, modal, high, state, history, k_low, wts, pm, q2):
    """The end state's parts, X1 = (be + We r1, bd + Wd r1) (wts = (We, Wd, be, bd, kk) (n,)): rho
    linear from r0 to r1 over the step, and on the damped stiff modes, where curved, quadratic
    through r_prev, r0, r1 (kappa = r1 / 2 + kk) (NumpySubstep._weights). A low mode's
    propagators come from its re-linearised stiffness (propagate_mode), a high mode's from the
    cache `high`."""
    omega, c = modal[0], modal[1]
    eta, deta = state
    r0, r_prev = history[0], history[1]
    Eh, P0h, P2h, qh = high
    We, Wd, be, bd, kk = wts
    k = k_low.shape[1]
    for i in range(eta.shape[1]):
        if i < k:
            propagate_mode(k_low[bi, i], c[bi, i], tau, pm)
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
                curvature_mode(pm, k_low[bi, i], c[bi, i], omega[bi, i], tau, tau, q2)
                qe, qd = q2[0], q2[1]
            else:
                qe, qd = qh[bi, i, 0], qh[bi, i, 1]
            kk[i] = 0.5 * r_prev[bi, i] - r0[bi, i]
            be[i] += qe * kk[i]
            bd[i] += qd * kk[i]
            We[i] += 0.5 * qe
            Wd[i] += 0.5 * qd


@_jit(inline=True)
def _predict(bi, slope, r0, r_prev, rs, r1):
    """The predictor rs = r1 = rho extrapolated linearly through r_prev and r0 (slope: tau / tau_prev)."""
    for i in range(rs.shape[0]):
        rs[i] = r0[bi, i] + slope * (r0[bi, i] - r_prev[bi, i])
        r1[i] = rs[i]


@_jit(inline=True)
def _fixed_point(bi, sec, w, acc, rtol, max_fp, eq, r1, work):
    """r1 <- rho(X1(r1)) while the correction halves at least; (converged, rho evaluations)
    (NumpySubstep._fixed_point). A correction that does not shrink by half means the moved terms
    are not small: Newton, from the predictor. eq = (wts, modal, force, shift): the end-of-step
    equation, of the sample's section sec; work = (r, q, f, g, e1, d1)."""
    wts, modal, force, shift = eq
    omega = modal[0]
    We, Wd, be, bd, _ = wts
    r, q, f, g, e1, d1 = work
    n = r.shape[0]
    err_prev = np.inf
    for it in range(max_fp):
        for i in range(n):
            e1[i] = be[i] + We[i] * r1[i]
            d1[i] = bd[i] + Wd[i] * r1[i]
        rho_sample(bi, w, acc, e1, d1, modal, force, shift, sec, r, q, f, g)
        acc2 = 0.0
        for i in range(n):
            dr = r[i] - r1[i]
            acc2 += (omega[bi, i] * We[i] * dr) ** 2 + (Wd[i] * dr) ** 2
        err = math.sqrt(acc2)
        scale = norm(omega, bi, e1, d1) + norm_w(omega, bi, We, Wd, r)
        if not (math.isfinite(err) and err <= 0.5 * err_prev):
            return False, it + 1
        r1[:] = r
        if err <= rtol * scale:
            return True, it + 1
        err_prev = err
    return False, max_fp


@_jit(inline=True)
def _accept(bi, t0, tau, curved, state, history, records, result, wts, e1, d1):
    """The end state where it is finite (else: divergence) and the sample did not fail (a failed
    sample stays frozen at the step's start, and so does its rho); rho's history moves on; the
    curvature of rho for the dense output (NumpySubstep._accept)."""
    eta, deta = state
    r0, r_prev, tau_prev, has_prev = history
    failed, diverged, t_fail = records[0], records[1], records[2]
    eta1, deta1, r1_out, _, kappa, _ = result
    r1 = r1_out[bi]
    We, Wd, be, bd, kk = wts
    finite = True
    for i in range(r1.shape[0]):
        e1[i] = be[i] + We[i] * r1[i]
        d1[i] = bd[i] + Wd[i] * r1[i]
        finite = finite and math.isfinite(e1[i]) and math.isfinite(d1[i])
    if not finite and not failed[bi]:
        failed[bi] = diverged[bi] = True
        t_fail[bi] = t0
    if failed[bi]:  # frozen
        for i in range(r1.shape[0]):
            eta1[bi, i], deta1[bi, i], r1[i] = eta[bi, i], deta[bi, i], r0[bi, i]
    else:
        for i in range(r1.shape[0]):
            eta1[bi, i], deta1[bi, i] = e1[i], d1[i]
            r_prev[bi, i] = r0[bi, i]
        tau_prev[bi] = tau
        has_prev[bi] = True
    for i in range(r1.shape[0]):
        kappa[bi, i] = 0.5 * r1[i] + kk[i] if curved else 0.0


@_jit(inline=True)
def _track(bi, t0, tau, too_far, Phi, idx, C, corot, sec, records, eta1, q):
    """Validity (largest slope and rotation; for the co-rotational model also the largest element
    strain and chord-relative rotation) and the Eq. 37 integrand at the step end; a deflection of
    ten lengths (too_far) is divergence (tracking.track). q (nf,): scratch."""
    failed, diverged, t_fail, q_end, max_slope, max_rot, qn2, max_strain, max_lrot = records
    n = eta1.shape[1]
    for i in range(q.shape[0]):
        y = 0.0
        for j in range(n):
            y += Phi[bi, i, j] * eta1[bi, j]
        q[i] = y
    n2, n2_prev, big = 0.0, 0.0, 0.0
    for i in range(q.shape[0]):
        n2 += q[i] * q[i]
        n2_prev += q_end[bi, i] * q_end[bi, i]
        big = max(big, abs(q[i]))
        q_end[bi, i] = q[i]
    if not failed[bi]:
        sl, ro = max_slope[bi], max_rot[bi]
        for p in range(idx.shape[0]):
            _, slope_p, _, rot_p = point_strains(p, sec, q, idx, C)
            sl = max(sl, abs(slope_p))
            ro = max(ro, abs(rot_p))
        max_slope[bi], max_rot[bi] = sl, ro
        if corot[0]:
            strain, rot = corotational.validity(q, corot)
            max_strain[bi] = max(max_strain[bi], strain)
            max_lrot[bi] = max(max_lrot[bi], rot)
        qn2[bi] += 0.5 * tau * (n2 + n2_prev)
        if big > too_far:
            failed[bi] = diverged[bi] = True
            t_fail[bi] = t0


# -- chord Newton (newton.chord_newton) for one sample ----------------------------------------------
@_jit()
def _newton(bi, sec, w, acc, eq, rs, r1, LU, piv, LU_ok, rtol, max_newton, work):
    """newton.chord_newton for one sample from the predictor rs; r1 is overwritten; returns
    (converged, rho evaluations, Jacobians). (w, acc) = (psi', psi'') at the step end; eq = (wts,
    modal, force, shift), the end-of-step equation, of the sample's section sec; the chord matrix
    is kept as LU factors (LU, piv, usable where LU_ok) rather than an inverse: a third of the
    work. work: the caller's scratch (overwritten). Backtracking halves an update until the
    residual does not grow (a poor predictor in a strongly non-linear step otherwise sends plain
    Newton astray); a residual already below the tolerance is not "worse" (rounding)."""
    wts, modal, force, shift = eq
    We, Wd, be, bd, _ = wts
    omega, Phi = modal[0], modal[5]
    r, q, f, g, e1, d1 = work
    n, nf = rs.shape[0], Phi.shape[1]
    qt = np.empty(nf)
    R, Rt, dr, trial = np.empty(n), np.empty(n), np.empty(n), np.empty(n)

    def residual(x, R_out, q_out):
        """R_out = x - rho(X1(x)), q_out = Phi X1's eta; (norm of W R, norm of X1)."""
        for i in range(n):
            e1[i] = be[i] + We[i] * x[i]
            d1[i] = bd[i] + Wd[i] * x[i]
        rho_sample(bi, w, acc, e1, d1, modal, force, shift, sec, r, q_out, f, g)
        for i in range(n):
            R_out[i] = x[i] - r[i]
        return norm_w(omega, bi, We, Wd, R_out), norm(omega, bi, e1, d1)

    r1[:] = rs
    nR, scale = residual(r1, R, q)
    used, jacs = 1, 0
    LUb, pv = LU[bi], piv[bi]
    J = np.empty((n, n))
    stale = not LU_ok[bi]
    ok = False
    for it in range(max_newton + max_newton // 2):
        if stale:
            jacs += 1
            jacobian(bi, w, acc, We, Wd, q, modal, force, shift, sec, J)
            lu_factor(J, LUb, pv)
        lu_solve(LUb, pv, R, dr)
        err = norm_w(omega, bi, We, Wd, dr)
        if math.isfinite(err) and err <= rtol * (scale + norm_w(omega, bi, We, Wd, r1)):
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
        stale = slow and (not stale or it + 1 >= max_newton // 2)  # (newton.chord_newton)
    LU_ok[bi] = _finite(LUb)
    return ok, used, jacs


@_jit(inline=True)
def _finite(A):
    """Whether every entry of the matrix A is finite."""
    fin = True
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            fin = fin and math.isfinite(A[i, j])
    return fin


# -- one uniform step of samples lo <= b < hi -------------------------------------------------------
def _step(step, hub, modal, force, high, state, history, low, chord, records, result, jump, dense, lo, hi):
    """Advance samples lo <= b < hi by tau from t0 (NumpySubstep with all samples on one step;
    arguments: the module docstring). Each sample reads and writes only its own rows, so threads
    may step disjoint ranges of one batch."""
    tau, t0, rtol, max_fp, max_newton, too_far, per_sample = step
    w0, w1, a1 = hub
    c, Phi = modal[1], modal[5]
    eta, deta = state
    r0, r_prev, tau_prev, has_prev = history
    shift, g1 = low
    newton, LU, piv, LU_ok = chord
    failed, t_fail = records[0], records[2]
    eta1, deta1, r1_out, k_low, kappa, tally = result
    idx, C, corot = force[2], force[3], force[7]
    n, nf, k = eta.shape[1], Phi.shape[1], shift.shape[1]
    # per-sample scratch, allocated once per call (every entry is written before it is read)
    wts = (np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n))  # We, Wd, be, bd, kk
    work = (np.empty(n), np.empty(nf), np.empty(nf), np.empty(4), np.empty(n), np.empty(n))  # r, q, f, g, e1, d1
    pm, q2, rs = np.empty(8), np.empty(2), np.empty(n)
    scratch = (pm, np.empty(k), np.empty(k), np.empty(4 * n))  # (the dense output's)
    eq = (wts, modal, force, shift)  # the end-of-step equation r1 = rho(X1(r1)), with a sample's section
    for bi in range(lo, hi):
        sec = bi if per_sample else 0
        if jump[0] and not failed[bi]:  # a pending jump of the hub terms first (set_law(continuous))
            before, after = (jump[1][bi], jump[2][bi]), (jump[3][bi], jump[4][bi])
            jump_sample(bi, before, after, modal, force[8], sec, eta, deta, r0, r_prev)
        _relinearise(bi, hub, modal, state, history, low, k_low)
        curved = has_prev[bi] and abs(tau - tau_prev[bi]) <= 1e-12 * max(tau, 1e-300)
        tally[bi, 2] = curved
        _propagate(bi, tau, curved, modal, high, state, history, k_low, wts, pm, q2)
        r1 = r1_out[bi]
        _predict(bi, tau / tau_prev[bi] if has_prev[bi] else 0.0, r0, r_prev, rs, r1)
        converged, ne = failed[bi], 0
        if not newton[bi] and not failed[bi]:
            converged, ne = _fixed_point(bi, sec, w1[bi], a1[bi], rtol, max_fp, eq, r1, work)
        tally[bi, 3] = not converged
        newton[bi] = not converged
        if not converged:
            ok, used, jacs = _newton(bi, sec, w1[bi], a1[bi], eq, rs, r1, LU, piv, LU_ok, rtol, max_newton, work)
            ne += used
            tally[bi, 1] = jacs
            if not ok and not failed[bi]:
                failed[bi] = True
                t_fail[bi] = t0
        tally[bi, 0] = ne
        _accept(bi, t0, tau, curved, state, history, records, result, wts, work[4], work[5])
        _track(bi, t0, tau, too_far, Phi, idx, C, corot, sec, records, eta1, work[1])
        if dense[0]:  # (kappa is 0 where not curved: its weights add nothing there)
            dense_sample(bi, dense, True, (eta, deta, r0), (r1_out, kappa, k_low), c, scratch)


step_serial = _jit()(_step)


def _ranges(groups, chunks, B):
    """`_step` on `chunks` equal ranges of the B samples, one OpenMP thread each (numba's parallel
    loop, on a team of numba's thread count, which `sharing.run` sets to `chunks`; the main thread
    steps the first range). (The groups are unpacked first: numba's parallel loop takes a tuple
    variable, not an element of an enclosing tuple, and no tuple nested in one: the force group's
    co-rotational and rotary groups are unpacked too and the force group built again inside the loop.)"""
    step, hub, modal, force, high, state, history, low, chord, records, result, jump, dense = groups
    nonlinear, quartic, idx, C, consts, weights, nq_avg, corot, rotary = force
    on, edofs, kloc, Le, K0, bnd = corot
    rot_on, R, rot_band = rotary
    for c in numba.prange(chunks):
        lo, hi = B * c // chunks, B * (c + 1) // chunks
        corot_c, rotary_c = (on, edofs, kloc, Le, K0, bnd), (rot_on, R, rot_band)
        force_c = (nonlinear, quartic, idx, C, consts, weights, nq_avg, corot_c, rotary_c)
        step_serial(step, hub, modal, force_c, high, state, history, low, chord, records, result, jump, dense, lo, hi)


if AVAILABLE:
    _ranges = numba.njit(cache=True, nogil=True, parallel=True)(_ranges)


def step(groups: tuple) -> None:
    """`_step` on every sample (groups: the module docstring's, in order), shared out over the cores
    for a large batch (`sharing.run`: the ranges share the arrays, nothing is sliced)."""
    sharing.run(step_serial, _ranges, groups, groups[5][0].shape[0])
