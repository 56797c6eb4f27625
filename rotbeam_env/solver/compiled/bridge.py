"""A Stepper's compiled stepper: packs the state and the step's constants into the step kernel's
groups (`step.step`; the groups are described there) and unpacks the result.

A substep where every sample steps from the same instant over the same length (every step of a
single sample; the uniform steps of a batch) runs in one compiled call; the rest (a batch split
by per-sample breakpoints) stays on the numpy path, which is the reference the kernels are
tested against (tests/solver/test_kernels.py). The arrays the kernels need beyond the state (the high
modes' propagators over a step length, the dense output's weights) are computed once by the
numpy modules and cached here; nothing of the numpy path runs in the middle of a step.
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.fem.modal import ModalSystem
from rotbeam_env.fem.model import BeamModel
from rotbeam_env.solver.arrays import contiguous
from rotbeam_env.solver.compiled import corotational as kernels_corotational
from rotbeam_env.solver.compiled import dense as kernels_dense
from rotbeam_env.solver.compiled import model as kernels_model
from rotbeam_env.solver.compiled import step as kernels
from rotbeam_env.solver.compiled.strain import sparse_strain_map
from rotbeam_env.solver.dense import DenseOutput, Step
from rotbeam_env.solver.propagator import Propagator
from rotbeam_env.solver.state import Stats, StepperState
from rotbeam_env.solver.step_propagators import StepPropagators, masked_curvature

#: The step kernel's groups for no pending jump and no outputs (their arrays are not read)
_NO_JUMP = (False, np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))
_NO_DENSE = (
    False,
    np.zeros((1, 1, 1)),
    np.zeros((1, 1, 1)),
    np.zeros(0),
    1.0,
    np.zeros((1, 1, 1)),
    np.zeros(1, bool),
    np.zeros((0, 1, 1)),
)


class CompiledStepper:
    """The compiled path of one Stepper: its model and modal system, the numpy propagators and
    dense output (for the arrays computed once), and the solve's tolerances. The state is passed
    to each call (`StepperState`) and updated in place, as the numpy path updates it."""

    def __init__(
        self,
        model: BeamModel,
        system: ModalSystem,
        props: StepPropagators,
        dense: DenseOutput,
        *,
        max_fixed_point: int,
        rtol: float,
        max_newton: int,
        rebasing=None,
    ):
        self.model, self.system, self.props, self.dense = model, system, props, dense
        self.rebasing = rebasing  # a solver.rebase.Rebasing, or None
        self.max_fixed_point, self.rtol, self.max_newton = max_fixed_point, rtol, max_newton
        self.constants = None  # the step's constant arrays, contiguous (`_constants`)
        self.cache: dict[float, tuple] = {}  # the high modes' propagators per step length
        self.offset_keys: dict = {}  # dense-output offsets of recurring output instants
        self.jump = None  # a jump of rho's hub terms left to the next step (`defer_jump`)

    def refresh(self) -> None:
        """Forget the packed constants and propagators (the system's rows changed: a reset)."""
        self.constants = None
        self.cache.clear()

    def _constants(self, state: StepperState) -> dict:
        """The step's constant arrays, contiguous (rebuilt after `refresh`); the state's arrays the
        kernel updates in place made contiguous too (from here on every path keeps them so: the
        kernel and the numpy path make new contiguous arrays, resets write in place)."""
        if self.constants is None:
            s, m = self.system, self.model
            idx, C = sparse_strain_map(m.strain_map)
            k = m.constants
            consts = np.stack(
                [np.broadcast_to(np.asarray(a, float).reshape(-1), (m.S,)) for a in (k.EA, k.EI, k.EI4, k.GA, k.GI)], -1
            )
            self.constants = dict(
                modal=self._modal_group(),
                force=(
                    bool(m.nonlinear),
                    bool(m.quartic),
                    idx,
                    C,
                    contiguous(consts),
                    contiguous(m.point_weights),
                    m.point_weights.size // m.n_elem if m.membrane_average else 0,
                    kernels_corotational.group(m),
                    _rotary_group(m),
                ),
                too_far=10.0 * m.length,
                per_sample=m.S > 1 and m.S == s.omega.shape[0],
            )
            _contiguous_state(state)
        return self.constants

    def refresh_rows(self, idx) -> None:
        """Samples idx have new modes, the model is the same (a rebase, `solver.rebase`): the modal
        group re-packed, and their rows of the cached propagators recomputed (from the numpy
        propagators, whose rows are refreshed first: `StepPropagators.refresh_rows`)."""
        if self.constants is not None:
            self.constants["modal"] = self._modal_group()
        s = self.system
        for tau, (E, P0, P2, q) in self.cache.items():
            p = Propagator(*(a[idx] for a in self.props.uniform(tau)))
            E[idx] = np.stack([p.E00, p.E01, p.E10, p.E11], axis=1)
            P0[idx], P2[idx] = p.P0, p.P2
            t = np.full(len(idx), tau)
            q[idx] = masked_curvature(p, s.omega[idx] ** 2, s.c[idx], t, t)

    def _modal_group(self) -> tuple:
        s = self.system
        return (
            contiguous(s.omega),
            contiguous(s.c),
            contiguous(s.fA),
            contiguous(s.fT),
            contiguous(s.Ghat),
            contiguous(s.Phi),
            *_rebased_group(self.rebasing, s.omega.shape[0]),
        )

    def _high_propagators(self, tau: float) -> tuple:
        """The propagators (E (B, 4, n), P0, P2 (B, n, 2)) and curvature weights (B, n, 2) over tau of
        every mode, cached per step length (the kernel redoes the low modes' own)."""
        hit = self.cache.get(tau)
        if hit is None:
            B, n = self.system.omega.shape
            p = self.props.uniform(tau)
            t = np.full(B, tau)
            q = masked_curvature(p, self.system.omega**2, self.system.c, t, t)
            E = np.stack([np.broadcast_to(a, (B, n)) for a in (p.E00, p.E01, p.E10, p.E11)], axis=1)
            hit = self.cache[tau] = (
                contiguous(E),
                np.array(np.broadcast_to(p.P0, (B, n, 2)), dtype=float),  # (own copies: `refresh_rows` writes them)
                np.array(np.broadcast_to(p.P2, (B, n, 2)), dtype=float),
                contiguous(q),
            )
        return hit

    def substep(
        self,
        state: StepperState,
        t0: np.ndarray,
        t1: np.ndarray,
        tau: float,
        rates: tuple,
        times: np.ndarray | None = None,
    ) -> Step:
        """Every sample from t0[0] over tau > 0 in one compiled call, under psi' w0 at the start and
        (psi', psi'') = (w1, a1) at the end (rates, (B,) each); the call first adds a pending jump
        of the hub terms (`defer_jump`) and, given `times` (a uniform step's output instants),
        writes the step's outputs too (Step.outputs, (m, B, n_p): the values of
        DenseOutput.uniform, in the same parallel call instead of another one)."""
        d = self._constants(state)
        modal, hist, low, chord, rec, st = (
            state.modal,
            state.history,
            state.low,
            state.chord,
            state.records,
            state.stats,
        )
        B, n = modal.eta.shape
        eta0, deta0 = modal.eta, modal.deta
        r0 = hist.r0.copy()
        result = (
            np.empty((B, n)),
            np.empty((B, n)),
            np.empty((B, n)),
            np.empty((B, low.k)),
            np.empty((B, n)),
            np.zeros((B, 4), np.int64),
        )  # eta1, deta1, r1, k_low, kappa, tally
        jump, self.jump = (_NO_JUMP if self.jump is None else (True, *self.jump)), None
        dense = _NO_DENSE if times is None else self._dense_group(times, float(t0[0]), B)
        kernels.step(
            (
                (tau, float(t0[0]), self.rtol, self.max_fixed_point, self.max_newton, d["too_far"], d["per_sample"]),
                rates,
                d["modal"],
                d["force"],
                self._high_propagators(tau),
                (eta0, deta0),
                (r0, hist.r_prev, hist.tau_prev, hist.has_prev),
                (low.shift, low.g1),
                (chord.newton, chord.LU, chord.piv, chord.LU_ok),
                (
                    rec.failed,
                    rec.diverged,
                    rec.t_fail,
                    rec.q_end,
                    st.max_slope,
                    st.max_rotation,
                    st.q_norm2_integral,
                    st.max_strain,
                    st.max_local_rotation,
                ),
                result,
                jump,
                dense,
            )
        )
        eta1, deta1, r1, k_low, kappa, tally = result
        modal.eta, modal.deta, hist.r0 = eta1, deta1, r1
        curved = _count(st, tally)
        return Step(
            t0, t1, eta0, deta0, r0, r1, k_low, kappa if curved else None, dense[-1] if times is not None else None
        )

    def _dense_group(self, times: np.ndarray, t0: float, B: int) -> tuple:
        """The step kernel's dense group for the output instants `times` of a step from t0."""
        offsets, offsets_array = self._offsets(times, t0)
        probes = self.dense.probes
        out = np.empty((offsets_array.shape[0], B, probes.P.shape[1]))
        return (
            True,
            self.dense.weights(offsets),
            self.dense.curvature_weights(offsets),
            offsets_array,
            self.dense.h,
            probes.P,
            probes.vel,
            out,
        )

    def defer_jump(self, before: tuple, after: tuple) -> None:
        """set_law(continuous)'s jump of the hub terms from (psi', psi'') = before to after ((B,)
        each), left to the next step's call, which adds it first (one parallel call instead of
        two); `apply_jump` adds it at once where anything else reads rho first (set_law itself,
        the numpy substeps, reset_samples)."""
        self.jump = tuple(contiguous(x) for x in (*before, *after))

    def apply_jump(self, state: StepperState) -> None:
        """Add the pending jump of the hub terms now, if there is one (`defer_jump`): rho(t+) - rho(t-)
        added to rho and its past value, in place (the last Step's r1, this r0, has served its
        dense output already); failed samples are left alone."""
        if self.jump is None:
            return
        jump, self.jump = self.jump, None
        d = self._constants(state)
        m, h = state.modal, state.history
        rotary = d["force"][8]
        kernels_model.hub_jump(
            jump, d["modal"], rotary, d["per_sample"], m.eta, m.deta, state.records.failed, h.r0, h.r_prev
        )

    def _offsets(self, times: np.ndarray, t0: float) -> tuple[tuple, np.ndarray]:
        """The offsets of output instants in a step from t0, as a tuple (the weights' cache key) and
        an array; the same offsets recur every step."""
        key = (times.tobytes(), t0)
        if key not in self.offset_keys:
            if len(self.offset_keys) > 64:
                self.offset_keys.clear()
            offsets = tuple(np.round(times - t0, 12))
            self.offset_keys[key] = (offsets, np.array(offsets))
        return self.offset_keys[key]

    def dense_uniform(self, st: Step, times: np.ndarray) -> np.ndarray:
        """DenseOutput.uniform in one compiled call, (m, B, n_p)."""
        offsets, offsets_array = self._offsets(times, float(st.t0[0]))
        W = self.dense.weights(offsets)
        Wk = None if st.kappa is None else self.dense.curvature_weights(offsets)
        c = contiguous(self.system.c) if self.constants is None else self.constants["modal"][1]
        probes = self.dense.probes
        return kernels_dense.dense_uniform(
            W,
            Wk,
            (st.eta0, st.deta0, st.r0),
            (st.r1, st.kappa, st.k_low),
            c,
            offsets_array,
            self.dense.h,
            probes.P,
            probes.vel,
        )


def _rebased_group(rebasing, B: int) -> tuple:
    """The modal group's tail (N, eta2, rebased) of the rebased modes (solver.rebase), or none
    rebased, with empty arrays of the same types."""
    if rebasing is None:
        return (np.zeros((1, 1, 1)), np.zeros(B), np.zeros(B, bool))
    return (contiguous(rebasing.N), contiguous(rebasing.base.rayleigh[:, 1]), rebasing.on.copy())


def _rotary_group(model: BeamModel) -> tuple:
    """The kernel's rotary group (on, R, band): the part R of M that does not soften (rho.rotary_load;
    the co-rotational model's), or off with empty arrays of the same types."""
    if model.rotary_mass is None:
        return (False, np.zeros((1, 1, 1)), np.zeros((0, 2), np.int64))
    R = contiguous(model.rotary_mass)
    return (True, R, kernels_corotational.band(R))


def _contiguous_state(state: StepperState) -> None:
    """The state arrays the kernel reads and updates in place, C-contiguous."""
    m, h, low = state.modal, state.history, state.low
    m.eta, m.deta = contiguous(m.eta), contiguous(m.deta)
    h.r0, h.r_prev, h.tau_prev = contiguous(h.r0), contiguous(h.r_prev), contiguous(h.tau_prev)
    low.shift, low.g1 = contiguous(low.shift), contiguous(low.g1)
    state.records.q_end = contiguous(state.records.q_end)
    for name in Stats.RECORDS:
        setattr(state.stats, name, contiguous(getattr(state.stats, name)))


def _count(st: Stats, tally: np.ndarray) -> int:
    """The statistics from one reduction of the kernel's tally (B, 4) (after the parallel call each
    numpy call costs several us); the evaluations as the batched numpy path counts them, the most
    of any sample. Returns the samples that took the curvature term."""
    _, jacobians, curved, newton = tally.sum(0).tolist()
    st.evaluations += int(tally[:, 0].max())
    st.jacobians += jacobians
    st.newton_samples += newton
    st.substeps += 1
    return curved
