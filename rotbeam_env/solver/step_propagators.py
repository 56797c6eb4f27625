"""Propagators of a step for the Stepper: cached per step length, per-sample lengths, the
re-linearised low modes, and the curvature response of the damped stiff modes.

Mixed into `integrator.Stepper` (its system, k low modes, step h and caches); the formulas are
in `propagator`.
"""
from __future__ import annotations

import numpy as np

from rotbeam_env.solver.propagator import Propagator, curvature_response, propagate, propagate_stiffness


class StepPropagators:
    def _uniform(self, tau: float) -> Propagator:
        """Propagators of every sample over tau, cached (the uniform step and dense offsets recur)."""
        if tau not in self._cache:
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[tau] = propagate(self.system.omega, self.system.c, tau)
        return self._cache[tau]

    def _prop(self, tau: np.ndarray) -> Propagator:
        """Propagators for per-sample step lengths tau (B,): cached where all share one length,
        rows computed only for the samples that differ (breakpoints, the last step)."""
        if (tau == tau[0]).all():
            return self._uniform(float(tau[0]))
        common = float(np.median(tau))
        base = self._uniform(common)
        odd = np.flatnonzero(tau != common)
        arrays = [a.copy() for a in base]
        for a, part in zip(arrays, propagate(self.system.omega[odd], self.system.c[odd], tau[odd])):
            a[odd] = part
        return Propagator(*arrays)

    def _curvature(self, p: Propagator, tau, h=None, k_low=None) -> np.ndarray:
        """curvature_response at tau (B,) into a step of length h (B,) (default tau: the step's end)
        of the modes with k h^2 > 4, the quasi-static ones whose damping lag matters; 0 elsewhere
        (there the linear interpolation is second order already, and the formula would cancel).
        `k_low`: the re-linearised stiffness of the first k modes in p (their columns are redone)."""
        s = self.system
        tau = np.broadcast_to(np.asarray(tau, float), (self.B,))
        h = tau if h is None else np.broadcast_to(np.asarray(h, float), (self.B,))
        uniform = (tau == tau[0]).all() and (h == h[0]).all()
        key = ("curvature", float(tau[0]), float(h[0]))
        if uniform and key in self._cache:  # uniform steps and dense offsets recur: cached like the propagators
            q = self._cache[key]
        else:
            q = self._curvature_of(p, s.omega**2, s.c, tau, h)
            if uniform:
                self._cache[key] = q
        if k_low is not None:
            k = self.k
            low = Propagator(*(a[:, :k] for a in p))
            q = q.copy()
            q[:, :k] = self._curvature_of(low, k_low, s.c[:, :k], tau, h, s.omega[:, :k])
        return q

    @staticmethod
    def _curvature_of(p, k, c, tau, h, omega=None) -> np.ndarray:
        q = curvature_response(p, k, c, tau, np.where(h > 0, h, 1.0)[:, None, None])
        # only where the lag c r'/k^2 is there to be missed: damping ratio >= 0.05 (the stiffness-
        # proportional Rayleigh damping of the stiff modes). Lightly damped stiff modes ring instead,
        # and a quadratic through the past value would feed that ringing (measured: the undamped
        # energy drift doubles).
        omega = np.sqrt(np.maximum(k, 0.0)) if omega is None else omega
        with np.errstate(divide="ignore", invalid="ignore"):
            zeta = c / (2.0 * omega)
        q = np.where(((k * h[:, None] ** 2 > 4.0) & (zeta >= 0.05))[..., None], q, 0.0)
        return np.where(np.isfinite(q), q, 0.0)

    def _low(self, p: Propagator, tau, k_low: np.ndarray) -> Propagator:
        """p with the first k modes replaced by the re-linearised ones of stiffness k_low (B, k)."""
        return self._with_low(p, propagate_stiffness(k_low, self.system.c[:, : self.k], tau))

    def _with_low(self, p: Propagator, low: Propagator) -> Propagator:
        out = []
        for full, part in zip(p, low):
            arr = full.copy()
            arr[:, : self.k] = part
            out.append(arr)
        return Propagator(*out)
