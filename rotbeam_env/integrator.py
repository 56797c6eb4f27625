"""Exponential modal integrator for Eq. 28, batched, with fixed-point and Newton corrections.

In the mass-normalised modes of the non-rotating elastic model, q = Phi eta, Eq. 28 reads

    eta'' + diag(c) eta' + diag(omega^2) eta = rho(t, eta, eta')
    rho = psi'^2 Phi^T f_A - psi'' Phi^T f_T + psi'^2 eta + Ghat (psi''/2 eta + psi' eta') - Phi^T f_nl(Phi eta)

(Phi^T M Phi = I makes the centrifugal softening psi'^2 eta diagonal; Ghat = Phi^T G Phi; Rayleigh
damping is diagonal, c = eta1 + eta2 omega^2). The left side is integrated exactly per mode
(`propagator`), so neither the stiff hub-spring and axial modes nor the phase of the 60 Hz
bending mode limit the step; rho is interpolated linearly over each step and the end value
solved for: X1 = base + W rho(X1). A fixed-point iteration solves this when the moved terms are
small against the modal stiffness (the paper's beam: psi'^2/omega_1^2 ~ 1e-3); where they are
not (large slopes couple the stiff axial modes strongly into bending), a sample falls back to
Newton on the same equation with the consistent tangent, so the scheme stays correct
(physics.md §10). Steps restart at every breakpoint of the law, per sample; outputs come from
the same exact propagators at the requested instants (dense output, not interpolation).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numpy as np

from .model import BeamModel, centrifugal_load, internal_force, stiffness, tangent, tangential_load
from .modal import modes, rayleigh_coefficients
from .propagator import Propagator, propagate


class ModalSystem(NamedTuple):
    """Per-sample modal data; B samples, n modes."""

    omega: np.ndarray  # (B, n) [rad/s]
    c: np.ndarray  # (B, n) modal damping eta1 + eta2 omega^2 [1/s]
    Phi: np.ndarray  # (B, n, n)
    PhiT: np.ndarray  # (B, n, n)
    Ghat: np.ndarray  # (B, n, n) skew
    fA: np.ndarray  # (B, n) Phi^T f_A
    fT: np.ndarray  # (B, n) Phi^T f_T
    rayleigh: np.ndarray  # (B, 2) eta1 [1/s], eta2 [s]


def modal_system(model: BeamModel, k_v, k_theta, alpha, zeta: tuple[float, float]) -> ModalSystem:
    """Modal data for B samples with their own springs k_v, k_theta and clamping angle alpha."""
    K = stiffness(model, k_v, k_theta)
    B = max(K.shape[0], np.size(alpha))
    K = np.broadcast_to(K, (B,) + K.shape[1:])
    md = modes(model.M, K)
    eta1, eta2 = rayleigh_coefficients(md.omega[:, 0], md.omega[:, 1], *zeta)
    c = eta1[:, None] + eta2[:, None] * md.omega**2
    PhiT = np.ascontiguousarray(np.swapaxes(md.Phi, -1, -2))
    alpha = np.broadcast_to(np.asarray(alpha, float), (B,))
    fA = (PhiT @ centrifugal_load(model, alpha)[..., None])[..., 0]
    fT = (PhiT @ tangential_load(model, alpha)[..., None])[..., 0]
    return ModalSystem(md.omega, c, md.Phi, PhiT, PhiT @ model.G @ md.Phi, fA, fT, np.stack([eta1, eta2], -1))


def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.matmul(A, x[..., None])[..., 0]


@dataclass
class Stats:
    steps: int = 0  # global steps taken
    substeps: int = 0  # steps including restarts at breakpoints
    evaluations: int = 0  # evaluations of rho
    newton_samples: int = 0  # sample-steps that needed Newton
    max_slope: np.ndarray | None = None  # (B,) max |v'| over the beam and time
    max_rotation: np.ndarray | None = None  # (B,) max |theta|
    q_norm2_integral: np.ndarray | None = None  # (B,) int ||q||^2 dt (Eq. 37 integrand)


@dataclass
class Stepper:
    """Advances B samples of Eq. 28 under a hub law; state is (eta, eta') in the modal basis.

    Parameters: `h` the step [s]; `rtol` the tolerance of the implicit end-of-step solve
    (relative, in the modal energy norm); `max_fixed_point` iterations before Newton.
    `probes` maps a name to (row over the free dofs (n,), "disp" | "vel").
    """

    model: BeamModel
    system: ModalSystem
    law: object
    h: float
    rtol: float = 1e-8
    max_fixed_point: int = 6
    max_newton: int = 12
    probes: dict = field(default_factory=dict)
    t: float = 0.0

    def __post_init__(self):
        B, n = self.system.omega.shape
        self.B, self.n = B, n
        self.eta = np.zeros((B, n))
        self.deta = np.zeros((B, n))
        self.failed = np.zeros(B, bool)
        self._newton_next = np.zeros(B, bool)  # samples that needed Newton in the last step
        self.diverged = np.zeros(B, bool)
        self.t_fail = np.full(B, np.inf)
        self.stats = Stats(max_slope=np.zeros(B), max_rotation=np.zeros(B), q_norm2_integral=np.zeros(B))
        self._cache: dict[float, Propagator] = {}
        self._r_prev = None
        names = list(self.probes)
        rows = np.array([self.probes[k][0] for k in names]).reshape(len(names), self.n)
        self._probe_names = names
        self._probe_vel = np.array([self.probes[k][1] == "vel" for k in names], bool)
        self._P = np.einsum("pi,bim->bpm", rows, self.system.Phi)  # (B, n_p, n)
        self._q_end = np.zeros((B, n))
        self.set_law(self.law)

    # -- the modal right-hand side ------------------------------------------------------
    def _hub(self, t, side: str, idx=None):
        law = self.law if idx is None else self.law.take(idx)
        _, w, a = law.evaluate(t if np.ndim(t) == 0 else np.asarray(t), side=side)
        return np.broadcast_to(w, (self.B if idx is None else len(idx),)), np.broadcast_to(a, (self.B if idx is None else len(idx),))

    def rho(self, t, side, eta, deta, idx=None):
        """rho(t, eta, eta') for all samples or the subset `idx`; returns (rho, q)."""
        s = self.system
        sl = slice(None) if idx is None else idx
        w, a = self._hub(t, side, idx)
        w, a = w[:, None], a[:, None]
        r = w**2 * (s.fA[sl] + eta) - a * s.fT[sl] + _mv(s.Ghat[sl], 0.5 * a * eta + w * deta)
        q = _mv(s.Phi[sl], eta)
        if self.model.nonlinear:
            r = r - _mv(s.PhiT[sl], internal_force(self.model, q))
        self.stats.evaluations += 1
        return r, q

    def set_law(self, law) -> None:
        """Switch the hub law at the current time (e.g. a new zero-order-hold interval)."""
        self.law = law
        self._r0, self._q_end = self.rho(self.t, "right", self.eta, self.deta)
        self._r_prev = None

    # -- propagators ----------------------------------------------------------------------
    def _prop(self, tau: np.ndarray) -> Propagator:
        """Propagators for per-sample step lengths tau (B,), reusing the cached uniform ones."""
        key = float(tau[0])
        if np.all(tau == key):
            if key not in self._cache:
                if len(self._cache) > 64:
                    self._cache.clear()
                self._cache[key] = propagate(self.system.omega, self.system.c, key)
            return self._cache[key]
        vals, inv = np.unique(tau, return_inverse=True)
        common = vals[np.bincount(inv).argmax()]
        base = self._prop(np.full(self.B, common))
        odd = np.flatnonzero(tau != common)
        sub = propagate(self.system.omega[odd], self.system.c[odd], tau[odd])
        out = []
        for full, part in zip(base, sub):
            arr = full.copy()
            arr[odd] = part
            out.append(arr)
        return Propagator(*out)

    # -- one (sub)step ------------------------------------------------------------------
    def _energy_norm(self, d_eta, d_deta, sl=slice(None)):
        return np.sqrt(((self.system.omega[sl] * d_eta) ** 2 + d_deta**2).sum(-1))

    def _substep(self, t0: np.ndarray, t1: np.ndarray, restart: bool):
        """Advance every sample from t0 to t1 (B,) (t1 = t0 allowed); returns the propagator weights."""
        tau = t1 - t0
        p = self._prop(tau)
        safe = np.where(tau > 0, tau, 1.0)[:, None, None]
        w0 = np.where(tau[:, None, None] > 0, p.P2 / safe, 0.0)  # weight of r0
        w1 = p.P0 - w0  # weight of r1
        eta0, deta0, r0 = self.eta, self.deta, self._r0
        base_e = p.E00 * eta0 + p.E01 * deta0 + w0[..., 0] * r0
        base_d = p.E10 * eta0 + p.E11 * deta0 + w0[..., 1] * r0
        if self._r_prev is not None and not restart:
            r1 = 2.0 * r0 - self._r_prev  # linear predictor
        else:
            r1 = r0.copy()
        t_end = t1 if np.ndim(t1) else np.full(self.B, t1)
        r_start = r1.copy()
        # Fixed point r1 <- rho(base + W r1), for the samples that did not need Newton last
        # step. It contracts when the moved terms are small against the modal stiffness; a
        # sample whose correction does not shrink at least by half per iteration is handed
        # to Newton from the predictor (a diverging iterate would be a useless start).
        active = ~self._newton_next & ~self.failed
        converged = np.zeros(self.B, bool)
        err_prev = np.full(self.B, np.inf)
        for _ in range(self.max_fixed_point if active.any() else 0):
            eta1 = base_e + w1[..., 0] * r1
            deta1 = base_d + w1[..., 1] * r1
            r_new, _ = self.rho(t_end, "left", eta1, deta1)
            dr = r_new - r1
            err = self._energy_norm(w1[..., 0] * dr, w1[..., 1] * dr)
            scale = self._energy_norm(eta1, deta1) + self._energy_norm(w1[..., 0] * r_new, w1[..., 1] * r_new)
            active &= np.isfinite(err) & (err <= 0.5 * err_prev)
            r1 = np.where(active[:, None], r_new, r1)
            converged |= active & (err <= self.rtol * scale)
            active &= ~converged
            err_prev = err
            if not active.any():
                break
        bad = np.flatnonzero(~converged & ~self.failed)
        self._newton_next[:] = False
        if bad.size:
            r1[bad], ok = self._newton(bad, t_end[bad], base_e[bad], base_d[bad], w1[bad], r_start[bad])
            self._fail(bad[~ok], t0[bad[~ok]])
            self._newton_next[bad] = True
            self.stats.newton_samples += bad.size
        eta1 = base_e + w1[..., 0] * r1
        deta1 = base_d + w1[..., 1] * r1
        q1 = _mv(self.system.Phi, eta1)
        finite = np.isfinite(eta1).all(-1) & np.isfinite(deta1).all(-1)
        self._fail(np.flatnonzero(~finite), t0[~finite], diverged=True)
        keep = self.failed[:, None]
        self.eta = np.where(keep, self.eta, eta1)
        self.deta = np.where(keep, self.deta, deta1)
        self._r_prev = None if restart else r0
        self._r0 = np.where(keep, r0, r1)
        self._track(q1, tau)
        self.stats.substeps += 1
        return p, w0, w1, r0, r1, eta0, deta0

    def _newton(self, idx, t1, base_e, base_d, w1, r1):
        """Newton on R(r1) = r1 - rho(base + W r1) for the samples idx; returns (r1, converged)."""
        s = self.system
        ok = np.zeros(idx.size, bool)
        eye = np.eye(self.n)
        for _ in range(self.max_newton):
            eta1 = base_e + w1[..., 0] * r1
            deta1 = base_d + w1[..., 1] * r1
            r_new, q1 = self.rho(t1, "left", eta1, deta1, idx)
            R = r1 - r_new
            w, a = self._hub(t1, "left", idx)
            D_eta = (w**2)[:, None, None] * eye + 0.5 * a[:, None, None] * s.Ghat[idx]
            if self.model.nonlinear:
                D_eta = D_eta - s.PhiT[idx] @ tangent(self.model, q1) @ s.Phi[idx]
            D_deta = w[:, None, None] * s.Ghat[idx]
            J = eye - D_eta * w1[:, None, :, 0] - D_deta * w1[:, None, :, 1]
            with np.errstate(all="ignore"):
                try:
                    dr = np.linalg.solve(J, R[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    break
            r1 = r1 - dr
            err = self._energy_norm(w1[..., 0] * dr, w1[..., 1] * dr, idx)
            scale = self._energy_norm(eta1, deta1, idx) + self._energy_norm(w1[..., 0] * r1, w1[..., 1] * r1, idx)
            ok = np.isfinite(err) & (err <= self.rtol * scale)
            if ok.all():
                break
        return r1, ok

    def _fail(self, idx, t, diverged=False):
        """Flag samples idx as failed at time(s) t; their state is frozen from here on."""
        idx = np.asarray(idx, int)
        t = np.broadcast_to(np.asarray(t, float), idx.shape)
        new = ~self.failed[idx]
        self.failed[idx[new]] = True
        self.diverged[idx[new]] |= diverged
        self.t_fail[idx[new]] = t[new]

    def _track(self, q1, tau):
        """Validity (largest slope and rotation) and the Eq. 37 integrand, at step ends."""
        from .model import _strains  # local: strains at quadrature points

        s = _strains(self.model, q1)
        alive = ~self.failed
        st = self.stats
        st.max_slope = np.where(alive, np.maximum(st.max_slope, np.abs(s[..., 1]).max(axis=(1, 2))), st.max_slope)
        st.max_rotation = np.where(alive, np.maximum(st.max_rotation, np.abs(s[..., 3]).max(axis=(1, 2))), st.max_rotation)
        n2 = (q1**2).sum(-1)
        n2_prev = (self._q_end**2).sum(-1)
        st.q_norm2_integral = st.q_norm2_integral + np.where(alive, 0.5 * tau * (n2 + n2_prev), 0.0)
        self._q_end = q1
        too_far = alive & (np.abs(q1).max(-1) > 10.0 * self.model.length)  # far past any physical deflection
        self._fail(np.flatnonzero(too_far), self.t, diverged=True)

    # -- dense output ---------------------------------------------------------------------
    def _dense(self, t0, t1, tk, p_step, w0_unused, r0, r1, eta0, deta0):
        """Probe values at instant tk for samples with t0 < tk <= t1; NaN-free only there. (B, n_p)."""
        tau = np.clip(tk - t0, 0.0, np.maximum(t1 - t0, 0.0))
        h = np.where(t1 > t0, t1 - t0, 1.0)[:, None]
        p = self._prop(tau)
        g = (tau[:, None, None] * p.P0 - p.P2) / h[..., None]  # weight of (r1 - r0)
        dr = r1 - r0
        eta = p.E00 * eta0 + p.E01 * deta0 + p.P0[..., 0] * r0 + g[..., 0] * dr
        deta = p.E10 * eta0 + p.E11 * deta0 + p.P0[..., 1] * r0 + g[..., 1] * dr
        x = np.where(self._probe_vel[None, :, None], deta[:, None, :], eta[:, None, :])
        return np.einsum("bpm,bpm->bp", self._P, x)

    def probe_now(self) -> np.ndarray:
        x = np.where(self._probe_vel[None, :, None], self.deta[:, None, :], self.eta[:, None, :])
        return np.einsum("bpm,bpm->bp", self._P, x)

    # -- public -----------------------------------------------------------------------------
    def advance(self, t_target: float, out_times=(), callback: Callable | None = None) -> np.ndarray:
        """Integrate to t_target; returns probes at `out_times` in (t, t_target], shape (K, B, n_p)."""
        out_times = np.asarray(out_times, float)
        out = np.full((out_times.size, self.B, len(self._probe_names)), np.nan)
        bps = np.asarray(self.law.breakpoints(), float).reshape(self.B, -1) if self.B else None
        eps = 1e-12 * max(1.0, abs(t_target))
        k_next = int(np.searchsorted(out_times, self.t + eps, side="left"))
        t_start = self.t
        n_steps = max(int(np.ceil((t_target - t_start) / self.h - 1e-6)), 0)
        for i in range(n_steps):
            # global step nodes from the start (no drift); the last one is t_target exactly
            T1 = t_target if i == n_steps - 1 else t_start + (i + 1) * self.h
            cur = np.full(self.B, self.t)
            k_end = int(np.searchsorted(out_times, T1 + eps, side="right"))
            while np.any(cur < T1 - eps):
                if bps.size:
                    later = np.where(bps > cur[:, None] + eps, bps, np.inf).min(-1)
                    # a breakpoint within eps of the step end becomes the step end, exactly, so
                    # that the one-sided law values at the step end are the right ones
                    nxt = np.where(later <= T1 + eps, later, T1)
                    at_bp = np.any(np.abs(bps - cur[:, None]) <= eps, axis=-1)
                else:
                    nxt = np.full(self.B, T1)
                    at_bp = np.zeros(self.B, bool)
                nxt = np.where(cur >= T1 - eps, cur, nxt)  # samples already at the step end wait
                p, w0, w1, r0, r1, eta0, deta0 = self._substep(cur, nxt, restart=bool(at_bp.any()))
                for k in range(k_next, k_end):
                    tk = out_times[k]
                    inside = (tk > cur + eps) & (tk <= nxt + eps)
                    if inside.any():
                        val = self._dense(cur, nxt, tk, p, w0, r0, r1, eta0, deta0)
                        out[k] = np.where(inside[:, None], val, out[k])
                # restart with the right limit of the law where a breakpoint was reached
                hit = np.any(np.abs(bps - nxt[:, None]) <= eps, axis=-1) & (nxt > cur) if bps.size else None
                if hit is not None and hit.any():
                    r_right, _ = self.rho(nxt, "right", self.eta, self.deta)
                    self._r0 = np.where(hit[:, None] & ~self.failed[:, None], r_right, self._r0)
                    self._r_prev = None
                cur = np.where(nxt >= T1 - eps, T1, nxt)
            k_next = k_end
            self.t = T1
            self.stats.steps += 1
            if callback is not None:
                callback(self)
        out[:, self.failed] = np.where(np.isfinite(out[:, self.failed]), out[:, self.failed], np.nan)
        return out
