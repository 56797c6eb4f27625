"""Monte Carlo statistics over samples on axis 0: mean/std, pointwise confidence bands and the convergence of Eq. 37."""

from __future__ import annotations

import numpy as np


def _samples(x, what: str = "x", min_n: int = 2) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim < 1 or x.shape[0] < min_n:
        raise ValueError(f"{what} shape = {x.shape} is not admissible: needs at least {min_n} samples on axis 0")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{what} is not admissible: all values must be finite")
    return x


def mean_std(x, ddof: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Sample mean and standard deviation over samples: x (N, K...) -> (mean (K...), std (K...)), units of x.

    ddof = 1 (default) gives the unbiased sample variance; N >= 2 required.
    """
    x = _samples(x)
    return x.mean(axis=0), x.std(axis=0, ddof=ddof)


def quantile_band(x, level: float) -> tuple[np.ndarray, np.ndarray]:
    """Pointwise confidence band of level p: x (N, K...) -> (low (K...), high (K...)), units of x.

    low/high are the empirical quantiles (numpy 'linear' rule) at (1 - p)/2 and (1 + p)/2 across the N samples.
    """
    try:
        p = float(level)
    except (TypeError, ValueError):
        raise ValueError(f"band level = {level!r} is not a number") from None
    if not 0.0 < p < 1.0:  # also rejects NaN
        raise ValueError(f"band level = {level!r} is not admissible: needs 0 < level < 1")
    x = _samples(x)
    low, high = np.quantile(x, [(1.0 - p) / 2.0, (1.0 + p) / 2.0], axis=0)
    return low, high


def norm2_integral(t, q) -> np.ndarray:
    """Per-sample integral int_{t0}^{t1} ||Q_j(t)||^2 dt by the trapezoidal rule -> (N,) [unit(q)^2 s].

    t (K,) strictly increasing times [s]; q (N, K) (tip-only variant) or (N, K, n) (full free-dof vector).
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        raise ValueError(f"t (shape {t.shape}) is not admissible: needs (K,) finite strictly increasing times, K >= 2")
    q = _samples(q, "q", min_n=1)
    if q.ndim not in (2, 3) or q.shape[1] != t.size:
        raise ValueError(f"q shape = {q.shape} is not admissible: needs (N, K) or (N, K, n) with K = {t.size}")
    sq = q**2 if q.ndim == 2 else np.sum(q**2, axis=2)
    return np.trapezoid(sq, t, axis=1)


def convergence(q_norm2_integral) -> np.ndarray:
    """Eq. 37: conv(m) = sqrt((1/m) sum_{j<=m} int ||Q_j||^2 dt) for m = 1..N: (N,) [unit(q)^2 s] -> (N,) [unit(q) s^0.5]."""
    e = _samples(q_norm2_integral, "q_norm2_integral", min_n=1)
    if e.ndim != 1:
        raise ValueError(f"q_norm2_integral shape = {e.shape} is not admissible: needs (N,)")
    if np.any(e < 0):
        raise ValueError(
            f"q_norm2_integral min = {float(e.min())!r} is not admissible: integrals of ||Q||^2 must be >= 0"
        )
    return np.sqrt(np.cumsum(e) / np.arange(1, e.size + 1))
