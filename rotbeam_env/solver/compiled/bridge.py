"""The Stepper's compiled step: packs its arrays for `kernels.step` and unpacks the result.

Mixed into `integrator.Stepper`. A substep where every sample steps from the same instant over
the same length (every step of a single sample; the uniform steps of a batch) runs in one
compiled call; the rest (a batch split by per-sample breakpoints) stays on the numpy path,
which is the reference the kernels are tested against (tests/test_kernels.py).
"""
from __future__ import annotations

import sys

import numpy as np

from rotbeam_env.solver.compiled import step as kernels

from rotbeam_env.solver.compiled import dense as kernels_dense

from rotbeam_env.solver.compiled import model as kernels_model
from rotbeam_env.solver.dense import Step

_NOTICE_GIVEN = False  # the first-compilation notice is printed once per process
#: The step kernel's arguments for no pending jump (jw0, ja0, jw1, ja1) and no outputs (offsets, W, Wk, out)
_NO_JUMP = (np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))
_NO_DENSE = (np.zeros(0), np.zeros((1, 1, 1)), np.zeros((1, 1, 1)), np.zeros((0, 1, 1)))


def _c(a) -> np.ndarray:
    """a as a C-contiguous float array (numba compiles one specialisation per memory layout)."""
    return np.ascontiguousarray(a, dtype=float)


class CompiledStep:
    def _use_kernels(self) -> bool:
        if self.kernel not in ("auto", "numba", "numpy"):
            raise ValueError(f"Stepper.kernel: {self.kernel!r} is not one of 'auto', 'numba', 'numpy'")
        if self.kernel == "numba" and not kernels.AVAILABLE:
            raise ValueError("Stepper.kernel: 'numba' asked for, but numba is not importable")
        if self.model.strain == "corotational" and self.model.nonlinear:  # the numpy path only, for now
            if self.kernel == "numba":
                raise ValueError("Stepper.kernel: 'numba' asked for, but model.strain = 'corotational' runs on the "
                                 "numpy path only (use kernel 'auto' or 'numpy')")
            return False
        use = self.kernel == "numba" or (self.kernel == "auto" and kernels.enabled())
        global _NOTICE_GIVEN
        if use and not _NOTICE_GIVEN and sys.stderr.isatty() and not kernels.cached():
            print("rotbeam_env: compiling the integrator's kernels (first run on this machine: about a minute; "
                  "cached afterwards)", file=sys.stderr, flush=True)
            _NOTICE_GIVEN = True
        return use

    def _kernel_data(self) -> dict:
        """The step's constant arrays, contiguous (rebuilt after reset_samples)."""
        if self._kdata is None:
            s, m = self.system, self.model
            idx, C = kernels.sparse_strain_map(m.strain_map)
            k = m.constants
            consts = np.stack([np.broadcast_to(np.asarray(a, float).reshape(-1), (m.S,)) for a in
                               (k.EA, k.EI, k.EI4, k.GA, k.GI)], -1)
            self._kdata = dict(
                omega=_c(s.omega), c=_c(s.c), fA=_c(s.fA), fT=_c(s.fT), Ghat=_c(s.Ghat), Phi=_c(s.Phi),
                idx=idx, C=C, consts=_c(consts), weights=_c(m.point_weights),
                per_sample=m.S > 1 and m.S == self.B, nonlinear=bool(m.nonlinear), quartic=bool(m.quartic),
                too_far=10.0 * m.length,
                nq_avg=m.point_weights.size // m.n_elem if m.membrane_average else 0,
            )
            # the state the kernel updates in place, contiguous from here on
            st = self.stats
            for name in ("max_slope", "max_rotation", "q_norm2_integral"):
                setattr(st, name, _c(getattr(st, name)))
            for name in ("eta", "deta", "_r0", "_r_prev", "_shift", "_q_end", "_g1", "_tau_prev"):
                setattr(self, name, _c(getattr(self, name)))
        return self._kdata

    def _kernel_propagators(self, tau: float):
        """High-mode propagators and curvature weights over tau for every sample (cached)."""
        key = ("kernel", tau)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        p = self._uniform(tau)
        t = np.full(self.B, tau)
        q = self._curvature_of(p, self.system.omega**2, self.system.c, t, t)
        E = np.stack([np.broadcast_to(a, (self.B, self.n)) for a in (p.E00, p.E01, p.E10, p.E11)], axis=1)  # (B, 4, n)
        hit = self._cache[key] = (_c(E), _c(np.broadcast_to(p.P0, (self.B, self.n, 2))),
                                  _c(np.broadcast_to(p.P2, (self.B, self.n, 2))), _c(q))
        return hit

    def _compiled_substep(self, t0: np.ndarray, t1: np.ndarray, tau: float, times: np.ndarray | None = None) -> Step:
        """_substep for every sample from t0[0] over tau > 0, in one compiled call, which first adds
        a pending jump of the hub terms (`_compiled_jump`) and, given `times` (a uniform step's
        output instants), writes the step's outputs too (Step.outputs, (m, B, n_p): the values of
        dense.DenseOutput._dense_uniform, in the same parallel call instead of another one).

        The state arrays are C-contiguous by construction (the kernel and the numpy path both
        make new contiguous arrays; resets write in place), so they are passed as they are."""
        d = self._kernel_data()
        Eh, P0h, P2h, qh = self._kernel_propagators(tau)
        w1, a1 = self._hub(float(t1[0]), "left")
        same = self._w_end is not None and self._t_end[0] == t0[0]
        w0 = self._w_end if same else self._hub(float(t0[0]), "right")[0]
        self._t_end, self._w_end, self._a_end = t1, w1, a1
        B, n = self.B, self.n
        st = self.stats
        eta0, deta0 = self.eta, self.deta
        r0 = self._r0.copy()
        eta1, deta1, r1, kappa = np.empty((B, n)), np.empty((B, n)), np.empty((B, n)), np.empty((B, n))
        k_low = np.empty((B, self.k))
        tally = np.zeros((B, 4), np.int64)  # rho evaluations, Jacobians, curved, went to Newton
        jump = self._jump is not None
        jw0, ja0, jw1, ja1 = self._jump if jump else _NO_JUMP
        self._jump = None
        if times is not None:
            offsets, offsets_array = self._offsets_of(times, float(t0[0]))
            W, Wk = self._dense_weights(offsets), self._dense_curvature_weights(offsets)
            outputs = np.empty((offsets_array.shape[0], B, self._P.shape[1]))
        else:
            offsets_array, W, Wk, outputs = _NO_DENSE
        args = (
            tau, float(t0[0]), w0, w1, a1, self.rtol, self.max_fixed_point, self.max_newton, d["too_far"],
            eta0, deta0, r0, self._r_prev, self._tau_prev, self._has_prev, self._shift, self._g1,
            d["omega"], d["c"], Eh, P0h, P2h, qh, d["fA"], d["fT"], d["Ghat"], d["Phi"],
            d["nonlinear"], d["quartic"], d["idx"], d["C"], d["consts"], d["weights"], d["per_sample"],
            self.newton, self.failed, self.diverged, self.t_fail, self._LU, self._piv, self._LU_ok,
            st.max_slope, st.max_rotation, st.q_norm2_integral, self._q_end,
            eta1, deta1, r1, k_low, kappa, tally, d["nq_avg"],
            jump, jw0, ja0, jw1, ja1, times is not None, W, Wk, offsets_array, self.h, self._P, self._vel, outputs,
        )
        kernels.step(*args)
        self.eta, self.deta, self._r0 = eta1, deta1, r1
        self._low_dense = None
        # the statistics from one reduction (after the parallel call each numpy call costs several us);
        # the evaluations as the batched numpy path counts them, the most of any sample
        _, jacobians, curved, newton = tally.sum(0).tolist()
        st.evaluations += int(tally[:, 0].max())
        st.jacobians += jacobians
        st.newton_samples += newton
        st.substeps += 1
        return Step(t0, t1, eta0, deta0, r0, r1, k_low, kappa if curved else None,
                    outputs if times is not None else None)

    def _defer_jump(self, w0, a0, w1, a1) -> None:
        """set_law(continuous)'s jump of the hub terms (B,) each, left to the next compiled step,
        which adds it first (one parallel call instead of two); `_apply_jump` adds it at once where
        anything else reads rho first (set_law itself, the numpy substeps, reset_samples)."""
        self._jump = tuple(_c(x) for x in (w0, a0, w1, a1))  # ((B,) each: the law's rates, the last step's)

    def _apply_jump(self) -> None:
        """Add the pending jump of the hub terms now, if there is one (`_defer_jump`)."""
        if self._jump is not None:
            w0, a0, w1, a1 = self._jump
            self._jump = None
            self._compiled_jump(w0, a0, w1, a1)

    def _compiled_jump(self, w0, a0, w1, a1) -> None:
        """rho(t+) - rho(t-) of the hub terms added to rho and its past value (set_law(continuous))."""
        d = self._kernel_data()
        # in place: the last Step's r1 (this r0) has served its dense output already
        kernels_model.hub_jump(w0, a0, w1, a1, d["fA"], d["fT"], d["Ghat"], self.eta, self.deta, self.failed,
                               self._r0, self._r_prev)

    def _offsets_of(self, times: np.ndarray, t0: float) -> tuple[tuple, np.ndarray]:
        """The offsets of output instants in a step from t0, as a tuple (the weights' cache key) and
        an array; the same offsets recur every step."""
        key = (times.tobytes(), t0)
        if key not in self._offset_keys:
            if len(self._offset_keys) > 64:
                self._offset_keys.clear()
            offsets = tuple(np.round(times - t0, 12))
            self._offset_keys[key] = (offsets, np.array(offsets))
        return self._offset_keys[key]

    def _compiled_dense_uniform(self, st: Step, times: np.ndarray) -> np.ndarray:
        """dense.DenseOutput._dense_uniform in one compiled call, (m, B, n_p)."""
        offsets, offsets_array = self._offsets_of(times, float(st.t0[0]))
        W = self._dense_weights(offsets)
        Wk = None if st.kappa is None else self._dense_curvature_weights(offsets)
        d = self._kernel_data()
        return kernels_dense.dense_uniform(W, Wk, st.eta0, st.deta0, st.r0, st.r1, st.kappa, st.k_low, d["c"],
                                     offsets_array, self.h, self._P, self._vel)
