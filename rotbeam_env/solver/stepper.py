"""Exponential modal integrator for Eq. 28, batched, with fixed-point and Newton corrections.

In the mass-normalised modes of the non-rotating elastic model, q = Phi eta, Eq. 28 reads

    eta'' + diag(c) eta' + diag(omega^2) eta = rho(t, eta, eta')
    rho = psi'^2 Phi^T f_A - psi'' Phi^T f_T + psi'^2 eta + Ghat (psi''/2 eta + psi' eta') - Phi^T f_nl(Phi eta)

(Phi^T M Phi = I makes the centrifugal softening psi'^2 eta diagonal; Ghat = Phi^T G Phi; Rayleigh
damping is diagonal, c = eta1 + eta2 omega^2). The left side is integrated exactly per mode
(`propagator`), so neither the stiff hub-spring and axial modes nor the phase of the 60 Hz
bending mode limit the step; rho is interpolated linearly over each step and its end value
solved for: X1 = base + W rho(X1).

* The low modes (those the step resolves) are re-linearised every step: their stiffness
  carries the step's mean centrifugal term psi'^2 (g - 1) (softening and the diagonal of the
  geometric stiffening), so that the frequency shift, which accumulates phase over hundreds of
  periods, is integrated exactly (measured on Eq. 38 at 20 ms steps: error 1e-2 -> 4e-5).
* Fixed point solves this when the moved terms are small against the modal stiffness (the
  paper's beam: psi'^2 / omega_1^2 ~ 1e-3): about two evaluations a step.
* Newton on the same equation, with the consistent tangent, takes over for a sample whose
  fixed point does not contract (large slopes couple the stiff axial modes strongly into
  bending: the Kane spin-up, slender beams), from the predictor, not from a diverging iterate
  (`newton.ChordNewton`: a sample's last inverse Jacobian is reused while it contracts).
* On the damped stiff modes rho is quadratic through the previous step's value: they follow
  rho quasi-statically with the lag c r'/omega^4 of stiffness-proportional damping, which a
  linear interpolation gets only to first order (measured on a slender arm: 2.6e-2 -> 7.1e-3 at
  20 ms, and second order instead of first).
* Steps restart at every breakpoint of the law, per sample (psi'' jumps there; rho and its past
  value shift by the same jump, as at a zero-order-hold boundary, `set_law(continuous=True)`);
  outputs come from the same exact propagators at the requested instants (dense output).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from rotbeam_env.solver.compiled.bridge import CompiledStep
from rotbeam_env.solver.dense import DenseOutput, Step, _mv
from rotbeam_env.fem.modal import ModalSystem, modal_system  # noqa: F401  (re-exported)
from rotbeam_env.fem.model import BeamModel, internal_force, tangent
from rotbeam_env.solver.newton import ChordNewton
from rotbeam_env.solver.propagator import Propagator, propagate_stiffness
from rotbeam_env.solver.retry import StepRetry
from rotbeam_env.solver.tracking import Tracking
from rotbeam_env.solver.samples import SampleReset
from rotbeam_env.solver.step_propagators import StepPropagators


@dataclass
class Stats:
    steps: int = 0  # global steps taken
    substeps: int = 0  # steps including restarts at breakpoints
    evaluations: int = 0  # evaluations of rho (batched)
    newton_samples: int = 0  # sample-steps that needed Newton
    jacobians: int = 0  # Newton Jacobians formed (per sample)
    retries: int = 0  # sample-steps taken again in halves after a failed solve (retry)
    max_slope: np.ndarray | None = None  # (B,) max |v'| over the beam and time [rad]
    max_rotation: np.ndarray | None = None  # (B,) max |theta| [rad]
    q_norm2_integral: np.ndarray | None = None  # (B,) int ||q||^2 dt (Eq. 37 integrand) [m^2 s]


@dataclass
class Stepper(StepPropagators, SampleReset, StepRetry, Tracking, DenseOutput, ChordNewton, CompiledStep):
    """Advances B samples of Eq. 28 under a hub law; the state is (eta, eta') in the modal basis.

    `h` step [s]; `rtol` tolerance of the end-of-step solve (relative, modal energy norm);
    `max_fixed_point` iterations before Newton; `probes` maps a name to (row over the free
    dofs (n,), "disp" | "vel").
    """

    model: BeamModel
    system: ModalSystem
    law: object
    h: float
    rtol: float = 1e-6
    max_fixed_point: int = 6
    max_newton: int = 12
    probes: dict = field(default_factory=dict)
    t: float = 0.0
    kernel: str = "auto"

    def __post_init__(self):
        B, n = self.system.omega.shape
        self.B, self.n = B, n
        self.eta = np.zeros((B, n))
        self.deta = np.zeros((B, n))
        self.failed = np.zeros(B, bool)
        self.diverged = np.zeros(B, bool)
        self.t_fail = np.full(B, np.inf)
        self.newton = np.zeros(B, bool)  # samples on Newton (they needed it in their last step)
        self._Jinv = np.full((B, n, n), np.nan)  # each sample's last inverse Newton Jacobian (chord method)
        self._J_ok = np.zeros(B, bool)
        self._LU = np.full((B, n, n), np.nan)  # the compiled path's chord matrix, as LU factors
        self._piv = np.zeros((B, n), np.int64)
        self._LU_ok = np.zeros(B, bool)
        self.stats = Stats(max_slope=np.zeros(B), max_rotation=np.zeros(B), q_norm2_integral=np.zeros(B))
        self._cache: dict[tuple, Propagator] = {}
        self._dense_cache: dict[tuple, np.ndarray] = {}
        names = list(self.probes)
        self.probe_names = names
        self._vel = np.array([self.probes[k][1] == "vel" for k in names], bool)
        self._P = self._modal_probes(self.system.Phi)  # (B, n_p, n) modal probes
        self._q_end = np.zeros((B, n))
        # Re-linearisation of the low modes (those the step resolves, omega h < 4 pi): their
        # stiffness carries the step's mean centrifugal term psi'^2 (g - 1), softening (-1)
        # and geometric stiffening (g, diagonal of Phi^T K_nl Phi per unit psi'^2 at the
        # centrifugal pre-stress), so that the frequency shift that accumulates phase over
        # many periods is integrated exactly and only a small remainder is interpolated.
        self.k = int(max(1, min(n, np.sum(np.median(self.system.omega, 0) * self.h < 4.0 * np.pi))))
        self._g1 = self._stiffening() - 1.0
        self._shift = np.zeros((B, self.k))
        self._t_end = self._w_end = self._a_end = None  # psi' (psi'') at the end of the last step
        self._low_dense = None
        self._r0 = None
        self._kdata = None
        self._jump = None  # a jump of rho's hub terms left to the next compiled step (set_law)
        self._offset_keys: dict = {}  # dense-output offsets of recurring output instants
        self._compiled = self._use_kernels()
        self.set_law(self.law)
        self._hub_end = tuple(np.array(v, float) for v in self._hub(self.t, "left"))

    def _modal_probes(self, Phi: np.ndarray, idx=None) -> np.ndarray:
        """Probe rows in the modal basis, (B, n_p, n); a probe row is (n,) or per sample (B, n)."""
        rows = [np.asarray(self.probes[k][0], float) for k in self.probe_names]
        rows = [r if r.ndim == 1 or idx is None else r[idx] for r in rows]
        R = np.stack([np.broadcast_to(r, (Phi.shape[0], self.n)) for r in rows], axis=1) if rows else np.zeros((Phi.shape[0], 0, self.n))
        return np.einsum("bpi,bim->bpm", R, Phi)

    def _stiffening(self) -> np.ndarray:
        return self._stiffening_of(self.model, self.system)

    def _stiffening_of(self, model: BeamModel, s: ModalSystem) -> np.ndarray:
        """g (B, k): diag(Phi^T K_nl(q_1) Phi) of the k low modes, q_1 = K^-1 f_A the centrifugal
        deflection per unit psi'^2.

        K_nl of the cubic energy is linear in q, so the geometric stiffness at hub speed Omega
        is Omega^2 K_nl(q_1) to first order."""
        if not model.nonlinear:
            return np.zeros((s.omega.shape[0], self.k))
        q1 = _mv(s.Phi, s.fA / s.omega**2)
        # only the re-linearised modes use it: the tangent projected on them (the full tangent
        # took 5.4 of a 64-env reset's 15 ms)
        return np.diagonal(tangent(model, q1, s.Phi[..., : self.k]), axis1=-2, axis2=-1).copy()

    # -- the modal right-hand side ------------------------------------------------------
    def _hub(self, t, side: str, idx=None):
        """psi' [rad/s], psi'' [rad/s^2] at t (scalar or per sample), (B,) or (len(idx),)."""
        if idx is None and isinstance(t, (float, int)):
            return self.law.rates(t, side)
        law = self.law if idx is None else self.law.take(idx)
        size = self.B if idx is None else len(idx)
        _, w, a = law.evaluate(t, side=side)
        return np.broadcast_to(w, (size,)), np.broadcast_to(a, (size,))

    def rho(self, hub, eta, deta, idx=None):
        """rho for hub = (psi', psi'') and the state of all samples or the subset idx; (rho, q)."""
        s = self.system
        sl = slice(None) if idx is None else idx
        w, a = hub[0][:, None], hub[1][:, None]
        if np.any(w) or np.any(a):
            r = w**2 * (s.fA[sl] + eta) - a * s.fT[sl] + _mv(s.Ghat[sl], 0.5 * a * eta + w * deta)
        else:  # hub at rest (after a manoeuvre): no rotation-induced terms
            r = np.zeros_like(eta)
        q = _mv(s.Phi[sl], eta)
        if self.model.nonlinear:
            r = r - _mv(s.PhiT[sl], internal_force(self.model if idx is None else self.model.take(idx), q))
        r[:, : self.k] += self._shift[sl] * eta[:, : self.k]  # moved into the propagator
        self.stats.evaluations += 1
        return r, q

    def set_law(self, law, continuous: bool = False) -> None:
        """Switch the hub law at the current time (e.g. a new zero-order-hold interval).

        `continuous`: the new law has the same psi' at this instant (only psi'' jumps), as at a
        zero-order-hold boundary. rho(t+) then follows from the last rho by the jump of its hub
        terms alone, and the extrapolation of rho carries over (shifted by the jump), so that the
        next step starts from a second-order predictor instead of a constant one. On the compiled
        path the jump is added by the next step's call (`_defer_jump`)."""
        self._apply_jump()  # (a jump still pending from the last switch comes first)
        self.law = law
        if continuous and self._r0 is not None:
            w0, a0 = self._hub_end  # the last law's values where the last advance ended
            w1, a1 = self._hub(self.t, "right")
            s = self.system
            if self._compiled:
                self._defer_jump(w0, a0, w1, a1)
                bps = law.breakpoints()
                self._bps = bps if bps.ndim == 2 and bps.dtype == float else np.asarray(bps, float).reshape(self.B, -1)
                self._t_end, self._w_end, self._a_end = np.full(self.B, float(self.t)), w1, None  # psi' is continuous
                return
            else:
                dw2, da, dw = (w1**2 - w0**2)[:, None], (a1 - a0)[:, None], (w1 - w0)[:, None]
                jump = dw2 * (s.fA + self.eta) - da * s.fT + _mv(s.Ghat, 0.5 * da * self.eta + dw * self.deta)
                jump = np.where(self.failed[:, None], 0.0, jump)
                self._r0 = self._r0 + jump
                self._r_prev = self._r_prev + jump
        else:
            self._r0, self._q_end = self.rho(self._hub(self.t, "right"), self.eta, self.deta)
            self._r_prev = np.zeros_like(self._r0)
            self._tau_prev = np.ones(self.B)
            self._has_prev = np.zeros(self.B, bool)  # a previous step to extrapolate rho from
        self._bps = np.asarray(law.breakpoints(), float).reshape(self.B, -1)
        self._t_end = self._w_end = self._a_end = None

    # -- one (sub)step ------------------------------------------------------------------
    def _norm(self, d_eta, d_deta, sl=slice(None)):
        """Modal energy norm sqrt(sum omega^2 eta^2 + eta'^2), (B,)."""
        return np.sqrt(((self.system.omega[sl] * d_eta) ** 2 + d_deta**2).sum(-1))

    def _substep(self, t0: np.ndarray, t1: np.ndarray, offsets: np.ndarray | None = None) -> Step:
        """Advance every sample from t0 to t1 (B,) (t1 = t0: identity); `offsets` (m,): output offsets
        of a uniform step, whose low-mode propagators are then evaluated with the step's."""
        tau = t1 - t0
        if self._compiled and tau[0] > 0 and (tau == tau[0]).all() and (t0 == t0[0]).all():
            return self._compiled_substep(t0, t1, float(tau[0]))
        moving = tau > 0
        hub = self._hub(t1, "left")
        # the step's mean psi'^2 sets the low modes' stiffness for this step (exact for psi'
        # linear in t; any remainder stays in rho). psi' is continuous, so the last step's end
        # value serves as this step's start value.
        same = self._w_end is not None and np.array_equal(self._t_end, t0)
        w0 = self._w_end if same else self._hub(t0, "right")[0]
        w1 = hub[0]
        self._t_end, self._w_end, self._a_end = t1, w1, None
        new = ((w0**2 + w0 * w1 + w1**2) / 3.0)[:, None] * self._g1
        # (a sample that waits, tau = 0, keeps its split: its numbers must not depend on whether
        # others in its batch take substeps here)
        new = np.where(moving[:, None], new, self._shift)
        delta = (new - self._shift) * self.eta[:, : self.k]
        self._r0 = self._r0.copy()
        self._r0[:, : self.k] += delta  # rho(t0) with the new split
        self._r_prev = self._r_prev.copy()
        self._r_prev[:, : self.k] += delta
        self._shift = new
        k_low = self.system.omega[:, : self.k] ** 2 + new
        if offsets is not None and abs(offsets[-1] - tau[0]) <= 1e-12:
            # a uniform step whose end is its last output: one evaluation serves both
            shape = (len(offsets),) + k_low.shape
            self._low_dense = propagate_stiffness(np.broadcast_to(k_low, shape),
                                                  np.broadcast_to(self.system.c[:, : self.k], shape), offsets[:, None])
            low = Propagator(*(a[-1] for a in self._low_dense))
        else:
            self._low_dense = None
            low = propagate_stiffness(k_low, self.system.c[:, : self.k], tau)
        p = self._with_low(self._prop(tau), low)
        safe = np.where(moving, tau, 1.0)[:, None, None]
        w0 = np.where(moving[:, None, None], p.P2 / safe, 0.0)  # weight of r0
        w1 = p.P0 - w0  # weight of r1
        eta0, deta0, r0 = self.eta, self.deta, self._r0
        base_e = p.E00 * eta0 + p.E01 * deta0 + w0[..., 0] * r0
        base_d = p.E10 * eta0 + p.E11 * deta0 + w0[..., 1] * r0
        # Stiff modes: rho quadratic through r_prev, r0, r1 where the last step had this length
        # (the modes are quasi-static with the damping lag c r'/omega^4, which the linear
        # interpolation gets only to first order; physics.md §10 and README "SlewFlexible")
        curved = self._has_prev & moving & (np.abs(tau - self._tau_prev) <= 1e-12 * np.maximum(tau, 1e-300))
        kappa_known = None
        if curved.any():
            q = np.where(curved[:, None, None], self._curvature(p, tau, k_low=k_low), 0.0)  # (B, n, 2)
            kappa_known = 0.5 * self._r_prev - r0  # kappa = r1 / 2 + this
            base_e = base_e + q[..., 0] * kappa_known
            base_d = base_d + q[..., 1] * kappa_known
            w1 = w1 + 0.5 * q
        slope = np.where(self._has_prev, tau / np.where(self._has_prev, self._tau_prev, 1.0), 0.0)[:, None]
        r_start = r0 + slope * (r0 - self._r_prev)  # linear extrapolation of rho
        # Fixed point r1 <- rho(base + W r1) for the samples not on Newton. A correction that
        # does not shrink by half per iteration means the moved terms are not small: Newton.
        r1 = r_start.copy()
        active = ~self.newton & ~self.failed & moving
        converged = ~moving | self.failed
        err_prev = np.full(self.B, np.inf)
        for _ in range(self.max_fixed_point if active.any() else 0):
            eta1 = base_e + w1[..., 0] * r1
            deta1 = base_d + w1[..., 1] * r1
            r_new, _ = self.rho(hub, eta1, deta1)
            dr = r_new - r1
            err = self._norm(w1[..., 0] * dr, w1[..., 1] * dr)
            scale = self._norm(eta1, deta1) + self._norm(w1[..., 0] * r_new, w1[..., 1] * r_new)
            active &= np.isfinite(err) & (err <= 0.5 * err_prev)
            r1 = np.where(active[:, None], r_new, r1)
            converged |= active & (err <= self.rtol * scale)
            active &= ~converged
            err_prev = err
            if not active.any():
                break
        nwt = np.flatnonzero(~converged)
        self.newton = self.newton & ~moving  # (a waiting sample stays as its last step left it)
        if nwt.size:
            r1[nwt], ok = self._newton(nwt, (hub[0][nwt], hub[1][nwt]), base_e[nwt], base_d[nwt], w1[nwt], r_start[nwt])
            self._fail(nwt[~ok], t0[nwt[~ok]])
            self.newton[nwt] = True
            self.stats.newton_samples += nwt.size
        eta1 = base_e + w1[..., 0] * r1
        deta1 = base_d + w1[..., 1] * r1
        finite = np.isfinite(eta1).all(-1) & np.isfinite(deta1).all(-1)
        self._fail(np.flatnonzero(~finite), t0[~finite], diverged=True)
        keep = self.failed[:, None]
        self.eta = np.where(keep, self.eta, eta1)
        self.deta = np.where(keep, self.deta, deta1)
        upd = moving & ~self.failed
        self._r_prev = np.where(upd[:, None], r0, self._r_prev)
        self._tau_prev = np.where(upd, tau, self._tau_prev)
        self._has_prev |= upd
        self._r0 = np.where(keep, r0, r1)
        # the final state's q (not the last iterate's: a sample's records must not depend on
        # how many iterations the rest of its batch needed)
        self._track(_mv(self.system.Phi, self.eta), np.where(upd, tau, 0.0))
        self.stats.substeps += 1
        kappa = None
        if kappa_known is not None:
            kappa = np.where(curved[:, None], 0.5 * self._r0 + kappa_known, 0.0)
        return Step(t0, t1, eta0, deta0, r0, self._r0.copy(), k_low, kappa)

    def _substeps_to(self, T1, cur, out, out_times, ks, sl, eps) -> None:
        """Advance to the step end T1 through every sample's breakpoints on the way (substeps that
        restart with the law's right limit), writing the outputs `ks` of (t, T1] into out."""
        bps = self._bps
        while np.any(cur < T1 - eps):
            later = np.where(bps > cur[:, None] + eps, bps, np.inf).min(-1, initial=np.inf)
            # a breakpoint within eps of the step end becomes the step end, exactly, so
            # that the one-sided law values there are the right ones
            nxt = np.where(later <= T1 + eps, later, T1)
            nxt = np.where(cur >= T1 - eps, cur, nxt)  # samples already at the step end wait
            done = nxt
            uniform = np.all(cur == self.t) and np.all(done == T1) and abs(T1 - self.t - self.h) <= eps
            offsets = np.round(out_times[sl] - self.t, 12) if (uniform and len(ks)) else None
            st = self._substep(cur, nxt, offsets)
            if len(ks) and uniform:
                out[sl] = self._dense_uniform(st, out_times[sl])
            else:
                for k in ks:
                    inside = (out_times[k] > cur + eps) & (out_times[k] <= done + eps) & (done > cur)
                    if inside.any():
                        out[k] = np.where(inside[:, None], self._dense(st, out_times[k]), out[k])
            # restart with the right limit of the law where a breakpoint was reached
            hit = np.any(np.abs(bps - done[:, None]) <= eps, axis=-1) & (done > cur)
            if hit.any():
                # psi' is continuous at every breakpoint, only psi'' jumps: the right limit of
                # rho, and the past value shifted by the same jump (as set_law(continuous)), so
                # that a law's breakpoint and a zero-order-hold boundary are integrated alike
                r_right, _ = self.rho(self._hub(done, "right"), self.eta, self.deta)
                jump = np.where(hit[:, None] & ~self.failed[:, None], r_right - self._r0, 0.0)
                self._r0 = self._r0 + jump
                self._r_prev = self._r_prev + jump
            cur = np.where(done >= T1 - eps, T1, done)

    # -- public -----------------------------------------------------------------------------
    def advance(self, t_target: float, out_times=(), callback: Callable | None = None) -> np.ndarray:
        """Integrate to t_target [s]; probes at `out_times` in (t, t_target], shape (K, B, n_p)."""
        out_times = np.asarray(out_times, float)
        out = np.full((out_times.size, self.B, len(self.probe_names)), np.nan)
        bps = self._bps
        eps = 1e-12 * max(1.0, abs(t_target))
        K = out_times.size
        # (the searches are skipped when every output lies ahead, the usual case)
        k_next = 0 if not K or out_times[0] > self.t + eps else int(np.searchsorted(out_times, self.t + eps, side="left"))
        t_start = self.t
        n_steps = max(int(np.ceil((t_target - t_start) / self.h - 1e-6)), 0)
        for i in range(n_steps):
            # global step nodes from the start (no drift); the last one is t_target exactly
            T1 = t_target if i == n_steps - 1 else t_start + (i + 1) * self.h
            cur = np.full(self.B, self.t)
            k_end = K if not K or out_times[-1] <= T1 + eps else int(np.searchsorted(out_times, T1 + eps, side="right"))
            ks = range(k_next, k_end)
            sl = slice(k_next, k_end)
            if not bps.size or not ((bps > self.t + eps) & (bps <= T1 + eps)).any():
                # no breakpoint in this step for any sample: one substep of all (the common case)
                end = np.full(self.B, T1)
                failed, diverged = self.failed.copy(), self.diverged.copy()
                uniform = abs(T1 - self.t - self.h) <= eps
                if self._compiled and T1 > self.t:  # (a uniform step's outputs come with it)
                    st = self._compiled_substep(cur, end, T1 - self.t, out_times[sl] if (uniform and len(ks)) else None)
                else:
                    self._apply_jump()
                    offsets = np.round(out_times[sl] - self.t, 12) if (uniform and len(ks)) else None
                    st = self._substep(cur, end, offsets)
                if len(ks) and uniform:
                    out[sl] = self._dense_uniform(st, out_times[sl]) if st.outputs is None else st.outputs
                else:
                    for k in ks:
                        out[k] = self._dense(st, out_times[k])
                # (no sample failed: nothing to retry, the common case, without the four operations)
                retry = np.flatnonzero(self.failed & ~failed & ~self.diverged & ~diverged) if self.failed.any() else ()
                if len(retry) and T1 > self.t:
                    self._retry_in_halves(retry, T1, out, out_times, ks, sl, eps)
            else:
                self._apply_jump()
                self._substeps_to(T1, cur, out, out_times, ks, sl, eps)
            k_next = k_end
            self.t = T1
            self.stats.steps += 1
            if callback is not None:
                callback(self)
        if self._compiled and self._t_end is not None and self._t_end[0] == self.t and self._a_end is not None:
            self._hub_end = (self._w_end, self._a_end)  # the last compiled substep ended here, from the left
        else:
            w, a = self._hub(float(self.t), "left")
            self._hub_end = (np.array(w, float), np.array(a, float))
        return out
