"""The outcome of a Monte Carlo run: its samples' tip histories and scalars, and their statistics.

MonteCarloResult is what rotbeam_env.uq.montecarlo.run_monte_carlo returns; the statistics come from
rotbeam_env.uq.statistics (mean, deviation, quantile bands, the convergence measure of Eq. 37).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rotbeam_env.uq import statistics

__all__ = ["MonteCarloResult"]


@dataclass
class MonteCarloResult:
    """N Monte Carlo samples: tip histories tip_v (N, K) [m] at t (K,) [s], drawn params (N, n_vars) (columns `names`).

    Per-sample scalars (N,): failed, q_norm2_integral [m^2 s] (Eq. 37 integrand, full dof vector),
    max_slope [rad], peak_tip_v = max_t |tip_v| [m] (NaN only if no output survived). Statistics use
    the non-failed samples only (a failed sample's history is NaN after its failure time).
    """

    t: np.ndarray
    tip_v: np.ndarray
    params: np.ndarray
    names: tuple[str, ...]
    failed: np.ndarray
    q_norm2_integral: np.ndarray
    max_slope: np.ndarray
    peak_tip_v: np.ndarray
    seed: int
    chunk_size: int
    chunks_loaded: int = 0  # chunks read back from out_dir (resume)
    chunks_simulated: int = 0  # chunks simulated by this call
    meta: dict = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        return int(self.failed.size)

    @property
    def n_failed(self) -> int:
        """Number of samples whose integration failed (Newton did not converge or the motion diverged)."""
        return int(self.failed.sum())

    def _ok(self, what: str) -> np.ndarray:
        ok = ~self.failed
        if ok.sum() < 2:
            raise ValueError(f"{what}: only {int(ok.sum())} of {self.n_samples} samples did not fail; needs at least 2")
        return ok

    def mean(self) -> np.ndarray:
        """Sample mean of tip_v over the non-failed samples, (K,) [m]."""
        return statistics.mean_std(self.tip_v[self._ok("mean")])[0]

    def std(self) -> np.ndarray:
        """Sample standard deviation (ddof = 1) of tip_v over the non-failed samples, (K,) [m]."""
        return statistics.mean_std(self.tip_v[self._ok("std")])[1]

    def band(self, level: float = 0.98) -> tuple[np.ndarray, np.ndarray]:
        """Pointwise quantile band (low, high) of level `level` of tip_v over the non-failed samples, each (K,) [m]."""
        return statistics.quantile_band(self.tip_v[self._ok("band")], level)

    def convergence(self) -> np.ndarray:
        """Eq. 37 over the non-failed samples in drawing order: conv(m), m = 1..N_ok, [m s^0.5]."""
        return statistics.convergence(self.q_norm2_integral[self._ok("convergence")])
