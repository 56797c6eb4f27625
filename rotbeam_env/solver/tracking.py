"""Failure flags and the validity record of the samples (largest slope and rotation, Eq. 37; for the
co-rotational model also the largest element strain and chord-relative rotation)."""

from __future__ import annotations

import numpy as np

from rotbeam_env.fem import corotational
from rotbeam_env.fem.model import BeamModel, strains
from rotbeam_env.solver.state import Records, Stats


def fail(records: Records, idx, t, diverged: bool = False) -> None:
    """Flag samples idx as failed at time(s) t [s]; their state is frozen from here on."""
    idx = np.asarray(idx, int)
    if idx.size == 0:
        return
    t = np.broadcast_to(np.asarray(t, float), idx.shape)
    new = ~records.failed[idx]
    records.failed[idx[new]] = True
    records.diverged[idx[new]] |= diverged
    records.t_fail[idx[new]] = t[new]


def track(records: Records, stats: Stats, model: BeamModel, q1: np.ndarray, tau: np.ndarray, t: float) -> None:
    """Validity (largest slope and rotation) and the Eq. 37 integrand at step ends: q1 (B, nf) the
    free dofs at the end of a step of length tau (B,) [s] (0: a sample that waited) from time t."""
    s = strains(model, q1)
    alive = ~records.failed
    stats.max_slope = np.where(alive, np.maximum(stats.max_slope, np.abs(s[:, 1]).max(-1)), stats.max_slope)
    stats.max_rotation = np.where(alive, np.maximum(stats.max_rotation, np.abs(s[:, 3]).max(-1)), stats.max_rotation)
    if model.nonlinear and model.strain == "corotational":  # its own range: small strain in each chord frame
        e, r = corotational.validity(model, q1)
        stats.max_strain = np.where(alive, np.maximum(stats.max_strain, e), stats.max_strain)
        stats.max_local_rotation = np.where(alive, np.maximum(stats.max_local_rotation, r), stats.max_local_rotation)
    n2, n2_prev = (q1**2).sum(-1), (records.q_end**2).sum(-1)
    stats.q_norm2_integral = stats.q_norm2_integral + np.where(alive, 0.5 * tau * (n2 + n2_prev), 0.0)
    records.q_end = np.where((tau > 0)[:, None], q1, records.q_end)  # (a waiting sample keeps its own)
    # a deflection of ten lengths is past anything physical: call it divergence
    too_far = alive & (np.abs(q1).max(-1) > 10.0 * model.length)
    fail(records, np.flatnonzero(too_far), t, diverged=True)
