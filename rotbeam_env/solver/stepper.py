"""Exponential modal integrator for Eq. 28, batched, with fixed-point and Newton corrections.

In the mass-normalised modes of the non-rotating elastic model, q = Phi eta, Eq. 28 reads

    eta'' + diag(c) eta' + diag(omega^2) eta = rho(t, eta, eta')
    rho = psi'^2 Phi^T f_A - psi'' Phi^T f_T + psi'^2 eta + Ghat (psi''/2 eta + psi' eta') - Phi^T f_nl(Phi eta)

(Phi^T M Phi = I makes the centrifugal softening psi'^2 eta diagonal; Ghat = Phi^T G Phi; Rayleigh
damping is diagonal, c = eta1 + eta2 omega^2). The left side is integrated exactly per mode
(`propagator`), so neither the stiff hub-spring and axial modes nor the phase of the 60 Hz
bending mode limit the step; rho is interpolated linearly over each step and its end value
solved for: X1 = base + W rho(X1) (`substep`; docs/integrator.md).

* The low modes (those the step resolves) are re-linearised every step: their stiffness
  carries the step's mean centrifugal term psi'^2 (g - 1) (softening and the diagonal of the
  geometric stiffening), so that the frequency shift, which accumulates phase over hundreds of
  periods, is integrated exactly (measured on Eq. 38 at 20 ms steps: error 1e-2 -> 4e-5).
* Fixed point solves this when the moved terms are small against the modal stiffness (the
  paper's beam: psi'^2 / omega_1^2 ~ 1e-3): about two evaluations a step.
* Newton on the same equation, with the consistent tangent, takes over for a sample whose
  fixed point does not contract (large slopes couple the stiff axial modes strongly into
  bending: the Kane spin-up, slender beams), from the predictor, not from a diverging iterate
  (`newton`: a sample's last inverse Jacobian is reused while it contracts).
* On the damped stiff modes rho is quadratic through the previous step's value: they follow
  rho quasi-statically with the lag c r'/omega^4 of stiffness-proportional damping, which a
  linear interpolation gets only to first order (measured on a slender arm: 2.6e-2 -> 7.1e-3 at
  20 ms, and second order instead of first).
* Steps restart at every breakpoint of the law, per sample (psi'' jumps there; rho and its past
  value shift by the same jump, as at a zero-order-hold boundary, `set_law(continuous=True)`);
  outputs come from the same exact propagators at the requested instants (dense output).

This is the numpy reference. Where the compiled path is on (`compiled`), the uniform steps run
in one compiled call each (`backend` makes the compiled stepper), on the same state objects.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rotbeam_env.fem.modal import ModalSystem, modal_system  # noqa: F401  (re-exported)
from rotbeam_env.fem.model import BeamModel
from rotbeam_env.solver import backend, samples
from rotbeam_env.solver.dense import DenseOutput, Probes, Step, Window
from rotbeam_env.solver.newton import Tolerance
from rotbeam_env.solver.rebase import Rebasing
from rotbeam_env.solver.retry import retry_in_halves
from rotbeam_env.solver.rho import ModalRHS, stiffening
from rotbeam_env.solver.state import ChordState, HubEnd, LowModes, ModalState, Records, RhoHistory, Stats, StepperState  # noqa: F401
from rotbeam_env.solver.step_propagators import StepPropagators
from rotbeam_env.solver.substep import NumpySubstep


@dataclass
class Stepper:
    """Advances B samples of Eq. 28 under a hub law; the state is (eta, eta') in the modal basis.

    `h` step [s]; `rtol` tolerance of the end-of-step solve (relative, modal energy norm);
    `max_fixed_point` iterations before Newton; `probes` maps a name to (row over the free
    dofs (n,), "disp" | "vel"); `kernel`: "auto" (the compiled path where numba is importable
    and ROTBEAM_KERNEL is not "numpy"), "numba" or "numpy"; `rebase_angle` [rad]: rebase a sample's
    modes on the tangent of its deformed state when a section rotation has moved by more than
    this since its last basis (`rebase`; None: the undeformed modes throughout).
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
    rebase_angle: float | None = None

    def __post_init__(self):
        B, n = self.system.omega.shape
        self.B, self.n = B, n
        # Re-linearisation of the low modes (those the step resolves, omega h < 4 pi): their
        # stiffness carries the step's mean centrifugal term psi'^2 (g - 1), softening (-1)
        # and geometric stiffening (g, diagonal of Phi^T K_nl Phi per unit psi'^2 at the
        # centrifugal pre-stress), so that the frequency shift that accumulates phase over
        # many periods is integrated exactly and only a small remainder is interpolated.
        k = int(max(1, min(n, np.sum(np.median(self.system.omega, 0) * self.h < 4.0 * np.pi))))
        low = LowModes(k, stiffening(self.model, self.system, k) - 1.0, np.zeros((B, k)))
        self.state = StepperState(
            ModalState.at_rest(B, n), None, low, HubEnd(), ChordState.empty(B, n), Records.clean(B, n), Stats.of(B)
        )
        self.rhs = ModalRHS(self.model, self.system, low, self.state.stats)
        self.rebasing = None if self.rebase_angle is None else Rebasing(self.model, self.system, self.rebase_angle)
        self.rhs.rebasing = self.rebasing
        self.props = StepPropagators(self.system, k)
        self.signals = Probes(self.probes, self.system.Phi)
        self.dense = DenseOutput(self.signals, self.props, self.h)
        self.numpy_substep = NumpySubstep(
            self.model, self.rhs, self.props, self.max_fixed_point, Tolerance(self.rtol, self.max_newton)
        )
        self._kernel = backend.compiled_stepper(self) if backend.use_compiled(self.kernel, self.model) else None
        self.set_law(self.law)
        self.state.hub.advance = tuple(np.array(v, float) for v in self._hub(self.t, "left"))

    # -- the state, by its public names ------------------------------------------------------
    eta = property(
        lambda self: self.state.modal.eta,
        lambda self, v: setattr(self.state.modal, "eta", v),
        doc="(B, n) modal amplitudes",
    )
    deta = property(
        lambda self: self.state.modal.deta,
        lambda self, v: setattr(self.state.modal, "deta", v),
        doc="(B, n) modal velocities [1/s]",
    )
    failed = property(lambda self: self.state.records.failed, doc="(B,) the sample's state is frozen")
    diverged = property(lambda self: self.state.records.diverged, doc="(B,) the failure was a divergence")
    t_fail = property(lambda self: self.state.records.t_fail, doc="(B,) when a sample failed [s] (inf: it did not)")
    newton = property(lambda self: self.state.chord.newton, doc="(B,) the samples on Newton")
    stats = property(lambda self: self.state.stats, doc="the run's statistics and per-sample validity records")
    k = property(lambda self: self.state.low.k, doc="the number of re-linearised low modes")
    probe_names = property(lambda self: self.signals.names, doc="the probes' names, in the order of the probe axis")

    @property
    def compiled(self) -> bool:
        """Whether the uniform steps run on the compiled path. Setting it False detaches the
        compiled stepper (the numpy reference steps from then on); True attaches one."""
        return self._kernel is not None

    @compiled.setter
    def compiled(self, on: bool) -> None:
        if on and self._kernel is None:
            self._kernel = backend.compiled_stepper(self, required=True)
        elif not on and self._kernel is not None:
            self._kernel.apply_jump(self.state)
            self._kernel = None

    def probe_now(self) -> np.ndarray:
        """Probe values of the current state, (B, n_p)."""
        return self.signals.project(self.eta, self.deta)

    def refresh_probes(self, idx) -> None:
        """Recompute the modal probe rows of samples idx after their rows in `probes` changed."""
        self.signals.P[idx] = self.signals.modal(self.system.Phi[idx], idx)

    def invalidate_jacobians(self, idx) -> None:
        """Forget the chord Jacobians of samples idx (their state jumped: a reset, an impulse)."""
        self.state.chord.invalidate(idx)

    def reset_samples(self, idx, system: ModalSystem, model: BeamModel | None = None) -> None:
        """Replace samples idx by new plants at rest (`system` of len(idx) samples; `model` their
        sections when the model varies per sample): the batch of a vector environment's resets."""
        idx = np.asarray(idx, int)
        self._apply_jump()  # (the other samples' pending jump of the hub terms, with their state)
        samples.replace_plants(self.system, self.model, idx, system, model, self.B)
        if self.rebasing is not None:
            self.rebasing.reset(idx, system)
        self.refresh_probes(idx)
        samples.reset_state(self.state, idx, stiffening(self.model.take(idx), system, self.k) - 1.0)
        self.props.clear()  # the propagators hold every sample's rows
        self.dense.clear()
        if self._kernel is not None:
            self._kernel.refresh()

    def rho(self, hub, eta, deta, idx=None):
        """rho for hub = (psi', psi'') and the state of all samples or the subset idx; (rho, q)."""
        return self.rhs(hub, eta, deta, idx)

    def rebase(self) -> None:
        """Rebase the samples that are due (`rebase`) at the current state: their coordinates, rho,
        its past value and the low modes' split move to the new modes; the propagators, the chord
        Jacobians and the probe rows that held the old ones are recomputed. A sample whose last step
        was split (a breakpoint, a retry) has no past state to rewrite rho's past value with, and
        its next step starts without one (a constant predictor, rho linear on its stiff modes)."""
        st = self.state
        idx = self.rebasing.due(self.eta, ~st.records.failed)
        if not idx.size:
            return
        self._apply_jump()
        low, hist, k = st.low, st.history, self.k
        split = np.zeros((idx.size, self.n))
        split[:, :k] = low.shift[idx] * self.eta[idx, :k]  # the low modes' split, taken out of rho
        r0, rp = hist.r0[idx] - split, hist.r_prev[idx] - split
        last = self.rebasing.last_start
        whole = hist.has_prev[idx].copy()
        if last is None:
            whole[:] = False
        else:  # rho's past value was taken at the last step's start: that step was not split
            whole &= np.abs(last[0] + hist.tau_prev[idx] - self.t) <= 1e-9 * max(self.h, abs(self.t))
        past = (rp, last[1][idx], last[2][idx]) if last is not None else None
        xi, dxi, r0, rp, sel = self.rebasing.rebase(
            self.model, self.system, idx, self.eta[idx], self.deta[idx], r0, past
        )
        if not sel.size:
            return
        done = np.isin(idx, sel)
        hist.r0, hist.r_prev = hist.r0.copy(), hist.r_prev.copy()
        hist.r0[idx] = np.where(done[:, None], r0, hist.r0[idx])
        if rp is not None:
            hist.r_prev[idx] = np.where(done[:, None], rp, hist.r_prev[idx])
        hist.has_prev[idx] = np.where(done, whole, hist.has_prev[idx])
        self.eta[idx], self.deta[idx] = xi, dxi
        part = self.model if self.model.S == 1 else self.model.take(sel)
        low.g1[sel] = stiffening(part, ModalSystem(*(a[sel] for a in self.system)), k, geometric=False) - 1.0
        low.shift[sel] = 0.0
        self.invalidate_jacobians(sel)
        self.refresh_probes(sel)
        self.props.refresh_rows(sel)
        self.dense.refresh_rows(sel)
        if self._kernel is not None:
            self._kernel.refresh_rows(sel)

    # -- the hub law ----------------------------------------------------------------------------
    def _hub(self, t, side: str, idx=None):
        """psi' [rad/s], psi'' [rad/s^2] at t (scalar or per sample), (B,) or (len(idx),)."""
        if idx is None and isinstance(t, (float, int)):
            return self.law.rates(t, side)
        law = self.law if idx is None else self.law.take(idx)
        size = self.B if idx is None else len(idx)
        _, w, a = law.evaluate(t, side=side)
        return np.broadcast_to(w, (size,)), np.broadcast_to(a, (size,))

    def _breakpoints(self, law) -> np.ndarray:
        bps = law.breakpoints()
        if bps.ndim == 2 and bps.dtype == float:
            return bps
        return np.asarray(bps, float).reshape(self.B, -1)

    def _apply_jump(self) -> None:
        if self._kernel is not None:
            self._kernel.apply_jump(self.state)

    def set_law(self, law, continuous: bool = False) -> None:
        """Switch the hub law at the current time (e.g. a new zero-order-hold interval).

        `continuous`: the new law has the same psi' at this instant (only psi'' jumps), as at a
        zero-order-hold boundary. rho(t+) then follows from the last rho by the jump of its hub
        terms alone, and the extrapolation of rho carries over (shifted by the jump), so that the
        next step starts from a second-order predictor instead of a constant one. On the compiled
        path the jump is added by the next step's call (`defer_jump`)."""
        self._apply_jump()  # (a jump still pending from the last switch comes first)
        self.law = law
        st = self.state
        if continuous and st.history is not None:
            before = st.hub.advance  # the last law's values where the last advance ended
            after = self._hub(self.t, "right")
            if self._kernel is not None:
                self._kernel.defer_jump(before, after)
                self.bps = self._breakpoints(law)
                st.hub.t, st.hub.w, st.hub.a = np.full(self.B, float(self.t)), after[0], None  # psi' is continuous
                return
            jump = self.rhs.hub_jump(before, after, self.eta, self.deta)
            st.history.add_jump(np.where(self.failed[:, None], 0.0, jump))
        else:
            r0, st.records.q_end = self.rho(self._hub(self.t, "right"), self.eta, self.deta)
            st.history = RhoHistory.starting_at(r0)
        self.bps = np.asarray(law.breakpoints(), float).reshape(self.B, -1)
        st.hub.forget_step()

    # -- one (sub)step ------------------------------------------------------------------------
    def _rates(self, t0: np.ndarray, t1: np.ndarray, uniform: bool):
        """psi' at the step's start (B,) and (psi', psi'') at its end, (B,) each, remembered for the
        next step: psi' is continuous, so the last step's end value serves as this step's start.
        `uniform`: every sample steps from t0[0] to t1[0] (the law evaluated once, at scalars)."""
        end = self.state.hub
        if uniform:
            w1, a1 = self._hub(float(t1[0]), "left")
            same = end.w is not None and end.t[0] == t0[0]
            w0 = end.w if same else self._hub(float(t0[0]), "right")[0]
            end.t, end.w, end.a = t1, w1, a1
        else:
            w1, a1 = self._hub(t1, "left")
            same = end.w is not None and np.array_equal(end.t, t0)
            w0 = end.w if same else self._hub(t0, "right")[0]
            end.t, end.w, end.a = t1, w1, None
        return w0, w1, a1

    def _compiled_substep(self, t0, t1, tau: float, times=None) -> Step:
        w0, w1, a1 = self._rates(t0, t1, uniform=True)
        return self._kernel.substep(self.state, t0, t1, tau, (w0, w1, a1), times)

    def _substep(self, t0: np.ndarray, t1: np.ndarray, offsets=None, use_kernel: bool = True) -> Step:
        """Advance every sample from t0 to t1 (B,) (t1 = t0: identity); `offsets` (m,): output offsets
        of a uniform step, whose low-mode propagators are then evaluated with the step's."""
        tau = t1 - t0
        if use_kernel and self._kernel is not None and tau[0] > 0 and (tau == tau[0]).all() and (t0 == t0[0]).all():
            return self._compiled_substep(t0, t1, float(tau[0]))
        w0, w1, a1 = self._rates(t0, t1, uniform=False)
        return self.numpy_substep(self.state, (w1, a1), w0, t0, t1, self.t, offsets)

    def _dense_uniform(self, st: Step, times: np.ndarray, use_kernel: bool = True) -> np.ndarray:
        if use_kernel and self._kernel is not None and st.low_dense is None:
            return self._kernel.dense_uniform(st, times)
        return self.dense.uniform(st, times)

    def substeps_to(self, T1: float, cur: np.ndarray, win: Window, use_kernel: bool = True) -> None:
        """Advance to the step end T1 through every sample's breakpoints on the way (substeps that
        restart with the law's right limit), writing the outputs of (t, T1] into win."""
        bps, eps = self.bps, win.eps
        while np.any(cur < T1 - eps):
            later = np.where(bps > cur[:, None] + eps, bps, np.inf).min(-1, initial=np.inf)
            # a breakpoint within eps of the step end becomes the step end, exactly, so
            # that the one-sided law values there are the right ones
            nxt = np.where(later <= T1 + eps, later, T1)
            done = np.where(cur >= T1 - eps, cur, nxt)  # samples already at the step end wait
            uniform = np.all(cur == self.t) and np.all(done == T1) and abs(T1 - self.t - self.h) <= eps
            offsets = np.round(win.times[win.sl] - self.t, 12) if (uniform and len(win.ks)) else None
            st = self._substep(cur, done, offsets, use_kernel)
            if len(win.ks) and uniform:
                win.values[win.sl] = self._dense_uniform(st, win.times[win.sl], use_kernel)
            else:
                for k in win.ks:
                    inside = (win.times[k] > cur + eps) & (win.times[k] <= done + eps) & (done > cur)
                    if inside.any():
                        win.values[k] = np.where(inside[:, None], self.dense.at(st, win.times[k]), win.values[k])
            # restart with the right limit of the law where a breakpoint was reached
            hit = np.any(np.abs(bps - done[:, None]) <= eps, axis=-1) & (done > cur)
            if hit.any():
                # psi' is continuous at every breakpoint, only psi'' jumps: the right limit of
                # rho, and the past value shifted by the same jump (as set_law(continuous)), so
                # that a law's breakpoint and a zero-order-hold boundary are integrated alike
                r_right, _ = self.rho(self._hub(done, "right"), self.eta, self.deta)
                hist = self.state.history
                hist.add_jump(np.where(hit[:, None] & ~self.failed[:, None], r_right - hist.r0, 0.0))
            cur = np.where(done >= T1 - eps, T1, done)

    def _uniform_step(self, T1: float, win: Window) -> None:
        """One substep of all samples to T1 (no breakpoint inside for any), its outputs into win,
        and the samples whose solve failed in it taken again in halves (`retry`)."""
        cur, end = np.full(self.B, self.t), np.full(self.B, T1)
        rec = self.state.records
        failed, diverged = rec.failed.copy(), rec.diverged.copy()
        sl = win.sl
        want = len(win.ks) and abs(T1 - self.t - self.h) <= win.eps  # (a uniform step's outputs, all at once)
        times = win.times[sl] if want else None
        if self._kernel is not None and T1 > self.t:  # (the outputs come with the compiled step)
            st = self._compiled_substep(cur, end, T1 - self.t, times)
        else:
            self._apply_jump()
            st = self._substep(cur, end, np.round(times - self.t, 12) if want else None)
        if want:
            win.values[sl] = self._dense_uniform(st, times) if st.outputs is None else st.outputs
        else:
            for k in win.ks:
                win.values[k] = self.dense.at(st, win.times[k])
        # (no sample failed: nothing to retry, the common case, without the four operations)
        retry = np.flatnonzero(rec.failed & ~failed & ~rec.diverged & ~diverged) if rec.failed.any() else ()
        if len(retry) and T1 > self.t:
            retry_in_halves(self, retry, T1, win)

    # -- public -----------------------------------------------------------------------------
    def advance(self, t_target: float, out_times=(), callback: Callable | None = None) -> np.ndarray:
        """Integrate to t_target [s]; probes at `out_times` in (t, t_target], shape (K, B, n_p)."""
        out_times = np.asarray(out_times, float)
        out = np.full((out_times.size, self.B, len(self.probe_names)), np.nan)
        bps = self.bps
        eps = 1e-12 * max(1.0, abs(t_target))
        K = out_times.size
        # (the searches are skipped when every output lies ahead, the usual case)
        k_next = (
            0 if not K or out_times[0] > self.t + eps else int(np.searchsorted(out_times, self.t + eps, side="left"))
        )
        t_start = self.t
        n_steps = max(int(np.ceil((t_target - t_start) / self.h - 1e-6)), 0)
        for i in range(n_steps):
            # global step nodes from the start (no drift); the last one is t_target exactly
            T1 = t_target if i == n_steps - 1 else t_start + (i + 1) * self.h
            k_end = K if not K or out_times[-1] <= T1 + eps else int(np.searchsorted(out_times, T1 + eps, side="right"))
            win = Window(out, out_times, range(k_next, k_end), eps)
            if self.rebasing is not None:
                self.rebase()
                self.rebasing.last_start = (self.t, self.eta.copy(), self.deta.copy())
            if not bps.size or not ((bps > self.t + eps) & (bps <= T1 + eps)).any():
                self._uniform_step(T1, win)  # no breakpoint in this step for any sample: the common case
            else:
                self._apply_jump()
                self.substeps_to(T1, np.full(self.B, self.t), win)
            k_next = k_end
            self.t = T1
            self.stats.steps += 1
            if callback is not None:
                callback(self)
        end = self.state.hub
        if self._kernel is not None and end.t is not None and end.t[0] == self.t and end.a is not None:
            end.advance = (end.w, end.a)  # the last compiled substep ended here, from the left
        else:
            w, a = self._hub(float(self.t), "left")
            end.advance = (np.array(w, float), np.array(a, float))
        return out
