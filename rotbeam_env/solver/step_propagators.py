"""Propagators of a step: cached per step length, per-sample lengths, the re-linearised low modes,
and the curvature response of the damped stiff modes (the formulas: `propagator`).

Shapes: B samples, n modes, the first k re-linearised (`state.LowModes`).
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.fem.modal import ModalSystem
from rotbeam_env.solver.propagator import Propagator, curvature_response, propagate, propagate_stiffness


def masked_curvature(p: Propagator, k, c, tau, h, omega=None) -> np.ndarray:
    """curvature_response (B, n, 2) at tau (B,) into a step of length h (B,) of modes of stiffness k
    and damping c (B, n) with propagators p, where the damping lag c r'/k^2 is there to be missed:
    k h^2 > 4 (quasi-static) and damping ratio >= 0.05 (the stiffness-proportional Rayleigh
    damping of the stiff modes); 0 elsewhere. There the linear interpolation is second order
    already, and the formula would cancel; lightly damped stiff modes ring instead, and a
    quadratic through the past value would feed that ringing (measured: the undamped energy
    drift doubles)."""
    q = curvature_response(p, k, c, tau, np.where(h > 0, h, 1.0)[:, None, None])
    omega = np.sqrt(np.maximum(k, 0.0)) if omega is None else omega
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = c / (2.0 * omega)
    q = np.where(((k * h[:, None] ** 2 > 4.0) & (zeta >= 0.05))[..., None], q, 0.0)
    return np.where(np.isfinite(q), q, 0.0)


class StepPropagators:
    """The propagators of a modal system's steps, the uniform ones cached (the step and the dense
    output offsets recur); `clear` after the system's rows change (a reset of samples)."""

    def __init__(self, system: ModalSystem, k: int):
        self.system, self.k = system, k
        self.cache: dict[tuple, object] = {}

    @property
    def B(self) -> int:
        return self.system.omega.shape[0]

    def clear(self) -> None:
        self.cache.clear()

    def refresh_rows(self, idx) -> None:
        """Recompute the cached propagators of samples idx, whose modes changed (a rebase,
        `solver.rebase`); the other samples' rows stay."""
        s = self.system
        rows = {}
        for key, value in self.cache.items():
            if not isinstance(key, tuple):  # a step length: the propagators
                rows[key] = propagate(s.omega[idx], s.c[idx], key)
                for a, part in zip(value, rows[key]):
                    a[idx] = part
        for key, value in self.cache.items():
            if isinstance(key, tuple):  # ("curvature", tau, h)
                _, tau, h = key
                p = rows[tau] if tau in rows else propagate(s.omega[idx], s.c[idx], tau)
                t, hh = np.full(len(idx), tau), np.full(len(idx), h)
                value[idx] = masked_curvature(p, s.omega[idx] ** 2, s.c[idx], t, hh)

    def uniform(self, tau: float) -> Propagator:
        """Propagators of every sample over tau, cached."""
        if tau not in self.cache:
            if len(self.cache) > 64:
                self.cache.clear()
            self.cache[tau] = propagate(self.system.omega, self.system.c, tau)
        return self.cache[tau]

    def per_sample(self, tau: np.ndarray) -> Propagator:
        """Propagators for per-sample step lengths tau (B,): cached where all share one length,
        rows computed only for the samples that differ (breakpoints, the last step)."""
        if (tau == tau[0]).all():
            return self.uniform(float(tau[0]))
        common = float(np.median(tau))
        base = self.uniform(common)
        odd = np.flatnonzero(tau != common)
        arrays = [a.copy() for a in base]
        for a, part in zip(arrays, propagate(self.system.omega[odd], self.system.c[odd], tau[odd])):
            a[odd] = part
        return Propagator(*arrays)

    def curvature(self, p: Propagator, tau, h=None, k_low=None) -> np.ndarray:
        """masked_curvature at tau (B,) into a step of length h (B,) (default tau: the step's end),
        (B, n, 2). `k_low`: the re-linearised stiffness of the first k modes in p (their columns
        are redone)."""
        s = self.system
        tau = np.broadcast_to(np.asarray(tau, float), (self.B,))
        h = tau if h is None else np.broadcast_to(np.asarray(h, float), (self.B,))
        uniform = (tau == tau[0]).all() and (h == h[0]).all()
        key = ("curvature", float(tau[0]), float(h[0]))
        if uniform and key in self.cache:  # uniform steps and dense offsets recur: cached like the propagators
            q = self.cache[key]
        else:
            q = masked_curvature(p, s.omega**2, s.c, tau, h)
            if uniform:
                self.cache[key] = q
        if k_low is not None:
            k = self.k
            low = Propagator(*(a[:, :k] for a in p))
            q = q.copy()
            q[:, :k] = masked_curvature(low, k_low, s.c[:, :k], tau, h, s.omega[:, :k])
        return q

    def low(self, p: Propagator, tau, k_low: np.ndarray) -> Propagator:
        """p with the first k modes replaced by the re-linearised ones of stiffness k_low (B, k)."""
        return self.with_low(p, propagate_stiffness(k_low, self.system.c[:, : self.k], tau))

    def with_low(self, p: Propagator, low: Propagator) -> Propagator:
        """p with its first k modes' columns replaced by those of `low`."""
        out = []
        for full, part in zip(p, low):
            arr = full.copy()
            arr[:, : self.k] = part
            out.append(arr)
        return Propagator(*out)
