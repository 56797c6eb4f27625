"""Compiled pieces of the environment's step (numba): an interval's bookkeeping and the observations.

Each mirrors a numpy branch of `core.Core` that stays the reference (tests/solver/test_kernels.py holds
them equal); they are used where the integrator's kernels are. Shapes: B episodes, m recorded
instants of an interval.
"""

from __future__ import annotations

import math

import numpy as np

from rotbeam_env.solver.compiled.jit import jit as _jit


# -- the environment's bookkeeping of an interval (core.Core._interval_end) -------------------------
@_jit()
def interval_end(
    rec,
    t0,
    offsets,
    T0,
    settle,
    max_v,
    failed,
    failed_before,
    diverged,
    signals,
    peak_tip,
    peak_strain,
    res_sq,
    res_time,
    res_peak,
    max_abs,
    newly,
    target,
    psi0,
    w0,
    accel,
    tol_v,
    tol_e,
    allow,
    settled,
    violations,
):
    """core.Core._interval_end per episode, in place: rec (m, B, 3) the interval's recorded
    instants at t0 (B,) + offsets (m,); divergence flags, the end signals (B, 3) and the running
    metrics (B,): peaks during the manoeuvre (t <= T0), the residual's sum of squares, count and
    peak over the settling window (T0, T0 + settle], the largest |tip_v|; `settled` [s], the first
    instant since which |tip_v| <= tol_v [m] and |target - psi| <= tol_e [rad] (inf while outside;
    psi from the interval's start psi0, w0 and its acceleration accel, each (B,)), and `violations`,
    the intervals with |root strain| > allow somewhere. Non-finite records (a failed sample) count
    as 0. newly (B,): the episodes that diverged in this interval."""
    m, B = rec.shape[0], rec.shape[1]
    for b in range(B):
        e0, e1, e2 = rec[m - 1, b, 0], rec[m - 1, b, 1], rec[m - 1, b, 2]
        finite = math.isfinite(e0) and math.isfinite(e1) and math.isfinite(e2)
        bad = (failed[b] and not failed_before[b]) or not finite or abs(e0) > max_v
        newly[b] = bad and not diverged[b]
        diverged[b] = diverged[b] or bad
        if not diverged[b]:
            signals[b, 0], signals[b, 1], signals[b, 2] = e0, e1, e2
        T = T0[b] + 1e-9
        hit = False
        for k in range(m):
            v, e = rec[k, b, 0], rec[k, b, 2]
            av = abs(v) if math.isfinite(v) else 0.0
            ae = abs(e) if math.isfinite(e) else 0.0
            t = t0[b] + offsets[k]
            tau = offsets[k]
            err = abs(target[b] - (psi0[b] + w0[b] * tau + 0.5 * accel[b] * tau**2))
            if av > tol_v or err > tol_e:
                settled[b] = math.inf
            elif math.isinf(settled[b]):
                settled[b] = t
            hit = hit or ae > allow
            if t <= T:
                peak_tip[b] = max(peak_tip[b], av)
                peak_strain[b] = max(peak_strain[b], ae)
            elif t <= T + settle:
                res_sq[b] += av * av
                res_time[b] += 1.0
                res_peak[b] = max(res_peak[b], av)
            max_abs[b] = max(max_abs[b], av)
        if hit:
            violations[b] += 1.0


# -- the environment's observations (core.Core.observe) ----------------------------------------------
@_jit()
def observe(
    idx,
    target,
    psi,
    omega,
    T0,
    t,
    signals,
    signal_scales,
    obs_task,
    last_action,
    psi_s,
    rate_s,
    T_s,
    noise_cols,
    noise_std,
    noise,
    extra,
    bound,
    out,
):
    """core.Core.observe's arithmetic for the episodes idx into out (len(idx), 9 + e) float32: the
    measured entries scaled to order one, the entries extra (B, e) after them (the tip acceleration,
    the "full" mode's), the noise rows (len(idx), k) added to the columns noise_cols (k = 0: none);
    non-finite entries set to 0, all clipped to +-bound."""
    m = 9 + extra.shape[1]
    row = np.empty(m)
    for r in range(idx.shape[0]):
        b = idx[r]
        row[0] = (target[b] - psi[b]) / psi_s
        row[1] = omega[b] / rate_s
        row[2] = (T0[b] - t[b]) / T_s
        for j in range(3):
            row[3 + j] = signals[b, j] / signal_scales[j]
        row[6], row[7] = obs_task[b, 0], obs_task[b, 1]
        row[8] = last_action[b]
        for j in range(extra.shape[1]):
            row[9 + j] = extra[b, j]
        if noise.shape[1] > 0:
            for c in range(noise_cols.shape[0]):
                row[noise_cols[c]] += noise_std[c] * noise[r, c]
        for j in range(m):
            v = row[j]
            if not math.isfinite(v):
                v = 0.0
            out[r, j] = min(max(v, -bound), bound)
