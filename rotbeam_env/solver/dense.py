"""Dense output of the exponential modal integrator: probe values at any instant inside a step.

The same exact propagators as the step, with rho interpolated linearly between the step's end
values, give the state at every requested output instant (not interpolation between steps).
Mixed into `integrator.Stepper`, whose state it reads.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rotbeam_env.solver.propagator import propagate_stiffness


def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product (B, m, n) x (B, n) -> (B, m)."""
    return np.matmul(A, x[..., None])[..., 0]


class Step(NamedTuple):
    """What dense output needs of one (sub)step: per-sample arrays."""

    t0: np.ndarray  # (B,)
    t1: np.ndarray  # (B,)
    eta0: np.ndarray  # (B, n)
    deta0: np.ndarray
    r0: np.ndarray
    r1: np.ndarray
    k_low: np.ndarray  # (B, k) stiffness of the re-linearised low modes over this step [1/s^2]
    kappa: np.ndarray | None = None  # (B, n) curvature of rho, (r1 - 2 r0 + r_prev)/2, on the stiff modes
    outputs: np.ndarray | None = None  # (m, B, n_p) the probes at the instants the compiled step was given


class DenseOutput:
    """Probe evaluation for a Stepper (uses its system, probes _P/_vel, k low modes and caches)."""

    def _project(self, eta, deta) -> np.ndarray:
        x = np.where(self._vel[None, :, None], deta[:, None, :], eta[:, None, :])
        return np.einsum("bpm,bpm->bp", self._P, x)

    def probe_now(self) -> np.ndarray:
        """Probe values of the current state, (B, n_p)."""
        return self._project(self.eta, self.deta)

    def _dense(self, st: Step, tk: float) -> np.ndarray:
        """Probe values at instant tk from the step's exact propagators, (B, n_p)."""
        span = np.maximum(st.t1 - st.t0, 0.0)
        tau = np.clip(tk - st.t0, 0.0, span)
        h = np.where(span > 0, span, 1.0)[:, None, None]
        p = self._low(self._prop(tau), tau, st.k_low)
        g = (tau[:, None, None] * p.P0 - p.P2) / h  # weight of (r1 - r0)
        dr = st.r1 - st.r0
        eta = p.E00 * st.eta0 + p.E01 * st.deta0 + p.P0[..., 0] * st.r0 + g[..., 0] * dr
        deta = p.E10 * st.eta0 + p.E11 * st.deta0 + p.P0[..., 1] * st.r0 + g[..., 1] * dr
        if st.kappa is not None:
            q = self._curvature(p, tau, span, st.k_low)
            eta, deta = eta + q[..., 0] * st.kappa, deta + q[..., 1] * st.kappa
        return self._project(eta, deta)

    def _dense_weights(self, offsets: tuple) -> np.ndarray:
        """Probe weights of (eta0, eta0', r0, r1 - r0) at the offsets of a uniform step, (B, m n_p, 4 n)."""
        if offsets not in self._dense_cache:
            if len(self._dense_cache) > 16:
                self._dense_cache.clear()
            rows = []
            for tau in offsets:
                p = self._uniform(float(tau))
                g = (tau * p.P0 - p.P2) / self.h
                disp = np.concatenate([p.E00, p.E01, p.P0[..., 0], g[..., 0]], -1)  # (B, 4n)
                vel = np.concatenate([p.E10, p.E11, p.P0[..., 1], g[..., 1]], -1)
                coef = np.where(self._vel[None, :, None], vel[:, None, :], disp[:, None, :])  # (B, n_p, 4n)
                coef = coef.reshape(coef.shape[:2] + (4, self.n))
                coef[..., : self.k] = 0.0  # the low modes are marched per step (_dense_low)
                rows.append(coef.reshape(coef.shape[:2] + (-1,)) * np.tile(self._P, (1, 1, 4)))
            self._dense_cache[offsets] = np.concatenate(rows, axis=1)
        return self._dense_cache[offsets]

    def _dense_low(self, st: Step, offsets: np.ndarray) -> np.ndarray:
        """Probe contributions of the low modes at the offsets (m,) of a uniform step, (m, B, n_p).

        Their propagators change every step: one vectorised evaluation serves all offsets.
        """
        k = self.k
        p = self._low_dense
        if p is None or p.E00.shape[0] != len(offsets):
            shape = (len(offsets),) + st.k_low.shape  # (m, B, k)
            p = propagate_stiffness(np.broadcast_to(st.k_low, shape), np.broadcast_to(self.system.c[:, :k], shape),
                                    offsets[:, None])
        ramp = offsets[:, None, None, None] * p.P0 - p.P2  # (m, B, k, 2): response to the forcing s
        r0, dr = st.r0[:, :k], (st.r1 - st.r0)[:, :k] / self.h
        e0, d0 = st.eta0[:, :k], st.deta0[:, :k]
        eta = p.E00 * e0 + p.E01 * d0 + p.P0[..., 0] * r0 + ramp[..., 0] * dr
        deta = p.E10 * e0 + p.E11 * d0 + p.P0[..., 1] * r0 + ramp[..., 1] * dr
        x = np.where(self._vel[None, None, :, None], deta[:, :, None, :], eta[:, :, None, :])  # (m, B, n_p, k)
        return np.einsum("bpk,mbpk->mbp", self._P[:, :, :k], x)

    def _dense_uniform(self, st: Step, times: np.ndarray) -> np.ndarray:
        """All outputs of a uniform step (every sample from the same t0 over h), (m, B, n_p)."""
        if self._compiled and self._low_dense is None:
            return self._compiled_dense_uniform(st, times)
        offsets = tuple(np.round(times - st.t0[0], 12))
        low = self._dense_low(st, np.array(offsets))
        x = np.concatenate([st.eta0, st.deta0, st.r0, st.r1 - st.r0], -1)
        val = _mv(self._dense_weights(offsets), x)
        out = np.swapaxes(val.reshape(self.B, len(offsets), -1), 0, 1) + low
        if st.kappa is not None:
            val = _mv(self._dense_curvature_weights(offsets), st.kappa)
            out = out + np.swapaxes(val.reshape(self.B, len(offsets), -1), 0, 1)
        return out

    def _dense_curvature_weights(self, offsets: tuple) -> np.ndarray:
        """Probe weights of the step's curvature kappa at the offsets of a uniform step, (B, m n_p, n)."""
        key = ("curvature",) + offsets
        if key not in self._dense_cache:
            rows = []
            for tau in offsets:
                q = self._curvature(self._uniform(float(tau)), np.full(self.B, tau), np.full(self.B, self.h))
                coef = np.where(self._vel[None, :, None], q[:, None, :, 1], q[:, None, :, 0])  # (B, n_p, n)
                rows.append(coef * self._P)
            self._dense_cache[key] = np.concatenate(rows, axis=1)
        return self._dense_cache[key]
