"""Dense output of the exponential modal integrator: probe values at any instant inside a step.

The same exact propagators as the step, with rho interpolated linearly between the step's end
values, give the state at every requested output instant (not interpolation between steps).
Shapes: B samples, n modes, k re-linearised low modes, n_p probes, m output offsets.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rotbeam_env.solver.arrays import matvec
from rotbeam_env.solver.propagator import Propagator, propagate_stiffness
from rotbeam_env.solver.step_propagators import StepPropagators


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
    low_dense: Propagator | None = None  # (m, B, k) the low modes' propagators at a uniform step's output offsets


class Window(NamedTuple):
    """The outputs of one global step: values (K, B, n_p), written in place, at times (K,) [s]; ks
    the indices of those inside the step; eps the tolerance of time comparisons [s]."""

    values: np.ndarray
    times: np.ndarray
    ks: range
    eps: float

    @property
    def sl(self) -> slice:
        return slice(self.ks.start, self.ks.stop)


class Probes:
    """The measured signals: `rows` maps a name to (row over the free dofs (n,) or per sample (B, n),
    "disp" | "vel"); P (B, n_p, n) are the rows in the modal basis, vel (n_p,) the velocity ones."""

    def __init__(self, rows: dict, Phi: np.ndarray):
        self.rows = rows
        self.names = list(rows)
        self.vel = np.array([rows[k][1] == "vel" for k in self.names], bool)
        self.P = self.modal(Phi)

    def modal(self, Phi: np.ndarray, idx=None) -> np.ndarray:
        """The probe rows of samples idx (all: None) in the modal basis Phi (len(idx), nf, n), (len(idx), n_p, n)."""
        n = Phi.shape[-1]
        rows = [np.asarray(self.rows[k][0], float) for k in self.names]
        rows = [r if r.ndim == 1 or idx is None else r[idx] for r in rows]
        if not rows:
            return np.zeros((Phi.shape[0], 0, n))
        R = np.stack([np.broadcast_to(r, (Phi.shape[0], Phi.shape[1])) for r in rows], axis=1)
        return np.einsum("bpi,bim->bpm", R, Phi)

    def project(self, eta, deta) -> np.ndarray:
        """Probe values of modal states (B, n), (B, n_p)."""
        x = np.where(self.vel[None, :, None], deta[:, None, :], eta[:, None, :])
        return np.einsum("bpm,bpm->bp", self.P, x)


class DenseOutput:
    """Probe values inside a step of length h from the step's propagators; the weights of a
    uniform step's recurring offsets cached (`clear` after the system's rows change)."""

    def __init__(self, probes: Probes, props: StepPropagators, h: float):
        self.probes, self.props, self.h = probes, props, h
        self.cache: dict[tuple, np.ndarray] = {}

    def clear(self) -> None:
        self.cache.clear()

    def refresh_rows(self, idx) -> None:
        """Recompute the cached weights of samples idx after their modes changed (a rebase; the
        propagators' rows first: `StepPropagators.refresh_rows`)."""
        for key, value in self.cache.items():
            if key and key[0] == "curvature":
                value[idx] = self._curvature_weights(key[1:], idx)
            else:
                value[idx] = self._weights(key, idx)

    def at(self, st: Step, tk: float) -> np.ndarray:
        """Probe values at instant tk from the step's exact propagators, (B, n_p)."""
        props = self.props
        span = np.maximum(st.t1 - st.t0, 0.0)
        tau = np.clip(tk - st.t0, 0.0, span)
        h = np.where(span > 0, span, 1.0)[:, None, None]
        p = props.low(props.per_sample(tau), tau, st.k_low)
        g = (tau[:, None, None] * p.P0 - p.P2) / h  # weight of (r1 - r0)
        dr = st.r1 - st.r0
        eta = p.E00 * st.eta0 + p.E01 * st.deta0 + p.P0[..., 0] * st.r0 + g[..., 0] * dr
        deta = p.E10 * st.eta0 + p.E11 * st.deta0 + p.P0[..., 1] * st.r0 + g[..., 1] * dr
        if st.kappa is not None:
            q = props.curvature(p, tau, span, st.k_low)
            eta, deta = eta + q[..., 0] * st.kappa, deta + q[..., 1] * st.kappa
        return self.probes.project(eta, deta)

    def weights(self, offsets: tuple) -> np.ndarray:
        """Probe weights of (eta0, eta0', r0, r1 - r0) at the offsets of a uniform step, (B, m n_p, 4 n),
        zero on the k low modes (marched per step: `low`)."""
        if offsets not in self.cache:
            if len(self.cache) > 16:
                self.cache.clear()
            self.cache[offsets] = self._weights(offsets, slice(None))
        return self.cache[offsets]

    def _weights(self, offsets: tuple, rows) -> np.ndarray:
        P, vel, k = self.probes.P[rows], self.probes.vel, self.props.k
        n = P.shape[-1]
        out = []
        for tau in offsets:
            p = Propagator(*(a[rows] for a in self.props.uniform(float(tau))))
            g = (tau * p.P0 - p.P2) / self.h
            disp = np.concatenate([p.E00, p.E01, p.P0[..., 0], g[..., 0]], -1)  # (B, 4n)
            vel_row = np.concatenate([p.E10, p.E11, p.P0[..., 1], g[..., 1]], -1)
            coef = np.where(vel[None, :, None], vel_row[:, None, :], disp[:, None, :])  # (B, n_p, 4n)
            coef = coef.reshape(coef.shape[:2] + (4, n))
            coef[..., :k] = 0.0
            out.append(coef.reshape(coef.shape[:2] + (-1,)) * np.tile(P, (1, 1, 4)))
        return np.concatenate(out, axis=1)

    def curvature_weights(self, offsets: tuple) -> np.ndarray:
        """Probe weights of the step's curvature kappa at the offsets of a uniform step, (B, m n_p, n)."""
        key = ("curvature",) + offsets
        if key not in self.cache:
            self.cache[key] = self._curvature_weights(offsets, slice(None))
        return self.cache[key]

    def _curvature_weights(self, offsets: tuple, rows) -> np.ndarray:
        props, vel = self.props, self.probes.vel
        B = props.B
        out = []
        for tau in offsets:
            q = props.curvature(props.uniform(float(tau)), np.full(B, tau), np.full(B, self.h))[rows]
            coef = np.where(vel[None, :, None], q[:, None, :, 1], q[:, None, :, 0])  # (B, n_p, n)
            out.append(coef * self.probes.P[rows])
        return np.concatenate(out, axis=1)

    def low(self, st: Step, offsets: np.ndarray) -> np.ndarray:
        """Probe contributions of the low modes at the offsets (m,) of a uniform step, (m, B, n_p).

        Their propagators change every step: one vectorised evaluation serves all offsets (the
        step's own, st.low_dense, where it made them)."""
        k = self.props.k
        p = st.low_dense
        if p is None or p.E00.shape[0] != len(offsets):
            shape = (len(offsets),) + st.k_low.shape  # (m, B, k)
            c = self.props.system.c[:, :k]
            p = propagate_stiffness(np.broadcast_to(st.k_low, shape), np.broadcast_to(c, shape), offsets[:, None])
        ramp = offsets[:, None, None, None] * p.P0 - p.P2  # (m, B, k, 2): response to the forcing s
        r0, dr = st.r0[:, :k], (st.r1 - st.r0)[:, :k] / self.h
        e0, d0 = st.eta0[:, :k], st.deta0[:, :k]
        eta = p.E00 * e0 + p.E01 * d0 + p.P0[..., 0] * r0 + ramp[..., 0] * dr
        deta = p.E10 * e0 + p.E11 * d0 + p.P0[..., 1] * r0 + ramp[..., 1] * dr
        vel = self.probes.vel
        x = np.where(vel[None, None, :, None], deta[:, :, None, :], eta[:, :, None, :])  # (m, B, n_p, k)
        return np.einsum("bpk,mbpk->mbp", self.probes.P[:, :, :k], x)

    def uniform(self, st: Step, times: np.ndarray) -> np.ndarray:
        """All outputs of a uniform step (every sample from the same t0 over h), (m, B, n_p)."""
        offsets = tuple(np.round(times - st.t0[0], 12))
        low = self.low(st, np.array(offsets))
        x = np.concatenate([st.eta0, st.deta0, st.r0, st.r1 - st.r0], -1)
        val = matvec(self.weights(offsets), x)
        B = st.eta0.shape[0]
        out = np.swapaxes(val.reshape(B, len(offsets), -1), 0, 1) + low
        if st.kappa is not None:
            val = matvec(self.curvature_weights(offsets), st.kappa)
            out = out + np.swapaxes(val.reshape(B, len(offsets), -1), 0, 1)
        return out
