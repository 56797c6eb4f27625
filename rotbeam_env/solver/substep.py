"""One (sub)step of the exponential modal integrator on the numpy path, per sample lengths allowed.

The stages, as in docs/integrator.md ("The scheme"): re-linearise the low modes for the step's
mean psi'^2; propagate exactly, with rho linear over the step (and quadratic through its past
value on the damped stiff modes), which leaves the end state X1 = base + W r1; predict r1 by
extrapolating rho; solve r1 = rho(X1) by fixed point, and by chord Newton for the samples whose
fixed point does not contract; accept the end state (or freeze a failed sample) and track it.
Shapes: B samples, n modes, k re-linearised low modes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rotbeam_env.fem.model import BeamModel
from rotbeam_env.solver.arrays import energy_norm, matvec
from rotbeam_env.solver.dense import Step
from rotbeam_env.solver.newton import EndOfStep, Tolerance, chord_newton
from rotbeam_env.solver.propagator import Propagator, propagate_stiffness
from rotbeam_env.solver.rho import ModalRHS
from rotbeam_env.solver.state import StepperState
from rotbeam_env.solver.step_propagators import StepPropagators
from rotbeam_env.solver.tracking import fail, track


class Weights(NamedTuple):
    """X1 = (base_e + W_eta r1, base_d + W_eta' r1): base_e, base_d (B, n), w1 (B, n, 2); with the
    stiff modes' curvature term (curved (B,), kappa_known (B, n): kappa = r1 / 2 + kappa_known)."""

    base_e: np.ndarray
    base_d: np.ndarray
    w1: np.ndarray
    curved: np.ndarray
    kappa_known: np.ndarray | None


class NumpySubstep:
    """The numpy step of a model's samples: `__call__(state, ...)` advances them and returns the Step."""

    def __init__(self, model: BeamModel, rhs: ModalRHS, props: StepPropagators, max_fixed_point: int, tol: Tolerance):
        self.model, self.rhs, self.props = model, rhs, props
        self.max_fixed_point, self.tol = max_fixed_point, tol

    def __call__(self, state: StepperState, hub, w0, t0, t1, t: float, offsets=None) -> Step:
        """Advance every sample from t0 to t1 (B,) (t1 = t0: the sample waits) under psi' w0 at the
        start and hub = (psi', psi'') at the end, from the global step's time t; `offsets` (m,):
        output offsets of a uniform step, whose low-mode propagators are then made with the step's."""
        tau = t1 - t0
        moving = tau > 0
        k_low = self._relinearise(state, w0, hub[0], moving)
        p, low_dense = self._propagators(tau, k_low, offsets)
        hist = state.history
        eta0, deta0, r0 = state.modal.eta, state.modal.deta, hist.r0
        wts = self._weights(state, p, tau, moving, k_low)
        slope = np.where(hist.has_prev, tau / np.where(hist.has_prev, hist.tau_prev, 1.0), 0.0)[:, None]
        r_start = r0 + slope * (r0 - hist.r_prev)  # linear extrapolation of rho: the predictor
        r1, converged = self._fixed_point(state, hub, wts, r_start, moving)
        r1 = self._newton(state, hub, wts, r_start, r1, converged, moving, t0)
        self._accept(state, wts, r1, moving, tau, t0, t)
        kappa = None
        if wts.kappa_known is not None:
            kappa = np.where(wts.curved[:, None], 0.5 * hist.r0 + wts.kappa_known, 0.0)
        return Step(t0, t1, eta0, deta0, r0, hist.r0.copy(), k_low, kappa, low_dense=low_dense)

    def _relinearise(self, state: StepperState, w0, w1, moving) -> np.ndarray:
        """The low modes' stiffness for this step, k_low (B, k): omega^2 + the step's mean psi'^2
        (g - 1) (exact for psi' linear in t; any remainder stays in rho); rho(t0) and its past
        value rewritten for the new split."""
        low, hist, eta = state.low, state.history, state.modal.eta
        new = ((w0**2 + w0 * w1 + w1**2) / 3.0)[:, None] * low.g1
        # (a sample that waits, tau = 0, keeps its split: its numbers must not depend on whether
        # others in its batch take substeps here)
        new = np.where(moving[:, None], new, low.shift)
        delta = (new - low.shift) * eta[:, : low.k]
        hist.r0 = hist.r0.copy()
        hist.r0[:, : low.k] += delta  # rho(t0) with the new split
        hist.r_prev = hist.r_prev.copy()
        hist.r_prev[:, : low.k] += delta
        low.shift = new
        return self.props.system.omega[:, : low.k] ** 2 + new

    def _propagators(self, tau, k_low, offsets):
        """The step's propagators (B, n) with the re-linearised low modes; and, for a uniform step
        whose end is its last output, the low modes' at every output offset (one evaluation serves
        both), else None."""
        props = self.props
        c_low = props.system.c[:, : props.k]
        if offsets is not None and abs(offsets[-1] - tau[0]) <= 1e-12:
            shape = (len(offsets),) + k_low.shape
            low_dense = propagate_stiffness(
                np.broadcast_to(k_low, shape), np.broadcast_to(c_low, shape), offsets[:, None]
            )
            low = Propagator(*(a[-1] for a in low_dense))
        else:
            low_dense = None
            low = propagate_stiffness(k_low, c_low, tau)
        return props.with_low(props.per_sample(tau), low), low_dense

    def _weights(self, state: StepperState, p: Propagator, tau, moving, k_low) -> Weights:
        """The end state's parts: rho linear from r0 to r1 over the step; on the stiff modes, where
        the last step had this length, quadratic through r_prev, r0, r1 (the modes are quasi-static
        with the damping lag c r'/omega^4, which the linear interpolation gets only to first order;
        docs/integrator.md, "The scheme")."""
        hist, eta0, deta0 = state.history, state.modal.eta, state.modal.deta
        safe = np.where(moving, tau, 1.0)[:, None, None]
        w0 = np.where(moving[:, None, None], p.P2 / safe, 0.0)  # weight of r0
        w1 = p.P0 - w0  # weight of r1
        r0 = hist.r0
        base_e = p.E00 * eta0 + p.E01 * deta0 + w0[..., 0] * r0
        base_d = p.E10 * eta0 + p.E11 * deta0 + w0[..., 1] * r0
        curved = hist.has_prev & moving & (np.abs(tau - hist.tau_prev) <= 1e-12 * np.maximum(tau, 1e-300))
        kappa_known = None
        if curved.any():
            q = np.where(curved[:, None, None], self.props.curvature(p, tau, k_low=k_low), 0.0)  # (B, n, 2)
            kappa_known = 0.5 * hist.r_prev - r0  # kappa = r1 / 2 + this
            base_e = base_e + q[..., 0] * kappa_known
            base_d = base_d + q[..., 1] * kappa_known
            w1 = w1 + 0.5 * q
        return Weights(base_e, base_d, w1, curved, kappa_known)

    def _fixed_point(self, state: StepperState, hub, wts: Weights, r_start, moving):
        """r1 <- rho(base + W r1) for the samples not on Newton; (r1, converged (B,)). A correction
        that does not shrink by half per iteration means the moved terms are not small: Newton."""
        omega = self.props.system.omega
        failed = state.records.failed
        base_e, base_d, w1 = wts.base_e, wts.base_d, wts.w1
        r1 = r_start.copy()
        active = ~state.chord.newton & ~failed & moving
        converged = ~moving | failed
        err_prev = np.full(r1.shape[0], np.inf)
        for _ in range(self.max_fixed_point if active.any() else 0):
            eta1 = base_e + w1[..., 0] * r1
            deta1 = base_d + w1[..., 1] * r1
            r_new, _ = self.rhs(hub, eta1, deta1)
            dr = r_new - r1
            err = energy_norm(omega, w1[..., 0] * dr, w1[..., 1] * dr)
            scale = energy_norm(omega, eta1, deta1) + energy_norm(omega, w1[..., 0] * r_new, w1[..., 1] * r_new)
            active &= np.isfinite(err) & (err <= 0.5 * err_prev)
            r1 = np.where(active[:, None], r_new, r1)
            converged |= active & (err <= self.tol.rtol * scale)
            active &= ~converged
            err_prev = err
            if not active.any():
                break
        return r1, converged

    def _newton(self, state: StepperState, hub, wts: Weights, r_start, r1, converged, moving, t0):
        """Chord Newton from the predictor (not from a diverging iterate) for the samples not
        converged; a sample whose Newton fails is flagged (it is retried in halves: `retry`)."""
        chord = state.chord
        nwt = np.flatnonzero(~converged)
        chord.newton = chord.newton & ~moving  # (a waiting sample stays as its last step left it)
        if nwt.size:
            eq = EndOfStep(
                nwt,
                (hub[0][nwt], hub[1][nwt]),
                wts.base_e[nwt],
                wts.base_d[nwt],
                wts.w1[nwt],
                self.props.system.omega[nwt],
            )
            r1[nwt], ok, jacobians = chord_newton(self.rhs, eq, r_start[nwt], chord, self.tol)
            state.stats.jacobians += jacobians
            fail(state.records, nwt[~ok], t0[nwt[~ok]])
            chord.newton[nwt] = True
            state.stats.newton_samples += nwt.size
        return r1

    def _accept(self, state: StepperState, wts: Weights, r1, moving, tau, t0, t: float) -> None:
        """The end state where it is finite (else: divergence) and the sample did not fail (a failed
        sample stays frozen at the step's start); the history of rho moves on; the validity records."""
        modal, hist, records = state.modal, state.history, state.records
        eta1 = wts.base_e + wts.w1[..., 0] * r1
        deta1 = wts.base_d + wts.w1[..., 1] * r1
        finite = np.isfinite(eta1).all(-1) & np.isfinite(deta1).all(-1)
        fail(records, np.flatnonzero(~finite), t0[~finite], diverged=True)
        keep = records.failed[:, None]
        modal.eta = np.where(keep, modal.eta, eta1)
        modal.deta = np.where(keep, modal.deta, deta1)
        upd = moving & ~records.failed
        r0 = hist.r0
        hist.r_prev = np.where(upd[:, None], r0, hist.r_prev)
        hist.tau_prev = np.where(upd, tau, hist.tau_prev)
        hist.has_prev |= upd
        hist.r0 = np.where(keep, r0, r1)
        # the final state's q (not the last iterate's: a sample's records must not depend on
        # how many iterations the rest of its batch needed)
        track(records, state.stats, self.model, matvec(self.props.system.Phi, modal.eta), np.where(upd, tau, 0.0), t)
        state.stats.substeps += 1
