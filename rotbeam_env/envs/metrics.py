"""The episodes' running metrics: the reward-independent METRICS, the numpy bookkeeping of one control
interval (divergence, end-of-interval signals, the metric accumulators, settling, strain violations)
and the metrics' values from the accumulators.

rotbeam_env.envs.core.Core keeps the accumulators and calls these; interval_end is the numpy
reference of the compiled rotbeam_env.envs.kernels.interval_end (the same arithmetic per episode).
Shapes: B episodes, m recorded instants of an interval.
"""

from __future__ import annotations

import numpy as np

__all__ = ["METRICS", "finite", "interval_end", "metric_values"]

#: Reward-independent metrics (docs/agents.md), one value per episode.
METRICS = (
    "final_angle_error",
    "final_rate_error",
    "residual_rms",
    "residual_peak",
    "peak_tip_deflection",
    "peak_root_strain",
    "settling_time",
    "constraint_violations",
)


def finite(x: np.ndarray) -> np.ndarray:
    """x with every non-finite entry replaced by 0."""
    return np.where(np.isfinite(x), x, 0.0)


def interval_end(
    rec: np.ndarray,
    t0: np.ndarray,
    offsets: np.ndarray,
    T0: np.ndarray,
    settle: float,
    max_v: float,
    failed: np.ndarray,
    failed_before: np.ndarray,
    diverged: np.ndarray,
    signals: np.ndarray,
    m: dict[str, np.ndarray],
    target: np.ndarray,
    psi0: np.ndarray,
    w0: np.ndarray,
    accel: np.ndarray,
    tol: tuple[float, float, float],
):
    """The bookkeeping of an interval that started at t0 (B,) [s], from its recorded instants rec (m, B, 3)
    (tip_v [m], tip_v_dot [m/s], root strain [-]) at t0 + offsets (m, 1) [s].

    T0 (B,) [s]: the manoeuvres' ends, after which the settling window of `settle` [s] runs; max_v [m]:
    the tip deflection that ends an episode; failed, failed_before (B,): the solver's flags after and
    before the interval; target, psi0, w0, accel (B,): psi* [rad] and the hub's angle [rad], rate [rad/s]
    at the start and its constant acceleration [rad/s^2] over the interval; tol: the settling
    tolerances (tip [m], angle [rad]) and the allowable root strain [-].

    Updates `diverged` (B,) in place and the accumulators of `m` (each (B,)); returns (newly, signals):
    the episodes that diverged in this interval (B,) and the signals at its end (B, 3), kept at their
    last values once diverged (finite by construction).
    """
    tol_v, tol_e, allow = tol
    n_rec, B = rec.shape[0], rec.shape[1]
    end = rec[-1]
    bad = (failed & ~failed_before) | ~np.isfinite(end).all(-1) | (np.abs(end[:, 0]) > max_v)
    newly = bad & ~diverged
    diverged |= bad
    signals = np.where(diverged[:, None], signals, end)
    t_rec = t0[None, :] + offsets
    av = np.abs(finite(rec[..., 0]))
    ae = np.abs(finite(rec[..., 2]))
    T0 = T0[None, :] + 1e-9
    during = t_rec <= T0
    settling = ~during & (t_rec <= T0 + settle)
    sv = av * settling  # (|v| >= 0 and finite: the product masks like np.where)
    m["peak_tip"] = np.maximum(m["peak_tip"], (av * during).max(0))
    m["peak_strain"] = np.maximum(m["peak_strain"], (ae * during).max(0))
    m["res_sq"] += (sv * sv).sum(0)
    m["res_time"] += settling.sum(0)
    m["res_peak"] = np.maximum(m["res_peak"], sv.max(0))
    m["max_abs"] = np.maximum(m["max_abs"], av.max(0))
    # settling: the first instant of the last run inside both tolerances (inf while outside);
    # hub angle at the recorded instants exactly, under the interval's constant acceleration
    tau = offsets
    e = np.abs(target - (psi0 + w0 * tau + 0.5 * accel * tau**2))
    out = (av > tol_v) | (e > tol_e)  # (m, B)
    s = np.where(np.isinf(m["settled"]), t_rec[0], m["settled"])  # (if inside throughout)
    if out.any():
        k = n_rec - 1 - np.argmax(out[::-1], 0)  # the last instant outside
        after = np.where(k + 1 < n_rec, t_rec[np.minimum(k + 1, n_rec - 1), np.arange(B)], np.inf)
        s = np.where(out.any(0), after, s)
    m["settled"] = s
    m["violations"] += (ae > allow).any(0)  # control intervals, not instants
    return newly, signals


def metric_values(
    m: dict[str, np.ndarray], target: np.ndarray, psi: np.ndarray, omega: np.ndarray, diverged: np.ndarray
) -> dict[str, np.ndarray]:
    """METRICS from the accumulators `m` and the hub's state: psi* and psi [rad], psi' [rad/s], each (B,)."""
    return {
        "final_angle_error": np.abs(target - psi),
        "final_rate_error": np.abs(omega),
        "residual_rms": np.sqrt(m["res_sq"] / np.maximum(m["res_time"], 1)),
        "residual_peak": m["res_peak"].copy(),
        "peak_tip_deflection": m["peak_tip"].copy(),
        "peak_root_strain": m["peak_strain"].copy(),
        "settling_time": np.where(diverged, np.inf, m["settled"]),
        "constraint_violations": m["violations"].copy(),
    }
