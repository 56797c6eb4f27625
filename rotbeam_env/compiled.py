"""The Stepper's compiled step: packs its arrays for `kernels.step` and unpacks the result.

Mixed into `integrator.Stepper`. A substep where every sample steps from the same instant over
the same length (every step of a single sample; the uniform steps of a batch) runs in one
compiled call; the rest (a batch split by per-sample breakpoints) stays on the numpy path,
which is the reference the kernels are tested against (tests/test_kernels.py).
"""
from __future__ import annotations

import numpy as np

from . import kernels
from .dense import Step


def _c(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


class CompiledStep:
    def _use_kernels(self) -> bool:
        if self.kernel not in ("auto", "numba", "numpy"):
            raise ValueError(f"Stepper.kernel: {self.kernel!r} is not one of 'auto', 'numba', 'numpy'")
        if self.kernel == "numba" and not kernels.AVAILABLE:
            raise ValueError("Stepper.kernel: 'numba' asked for, but numba is not importable")
        return self.kernel == "numba" or (self.kernel == "auto" and kernels.enabled())

    def _kernel_data(self) -> dict:
        """The step's constant arrays, contiguous (rebuilt after reset_samples)."""
        if getattr(self, "_kdata", None) is None:
            s, m = self.system, self.model
            idx, C = kernels.sparse_strain_map(m.strain_map)
            k = m.constants
            consts = np.stack([np.broadcast_to(np.asarray(a, float).reshape(-1), (m.S,)) for a in
                               (k.EA, k.EI, k.EI4, k.GA, k.GI)], -1)
            self._kdata = dict(
                omega=_c(s.omega), c=_c(s.c), fA=_c(s.fA), fT=_c(s.fT), Ghat=_c(s.Ghat), Phi=_c(s.Phi),
                PhiT=_c(s.PhiT), idx=idx, C=C, consts=_c(consts), weights=_c(m.point_weights),
                per_sample=m.S > 1 and m.S == self.B,
            )
        return self._kdata

    def _kernel_propagators(self, tau: float):
        """High-mode propagators and curvature weights over tau for every sample (cached)."""
        key = ("kernel", tau)
        if key not in self._cache:
            p = self._uniform(tau)
            t = np.full(self.B, tau)
            q = self._curvature_of(p, self.system.omega**2, self.system.c, t, t)
            E = np.stack([np.broadcast_to(a, (self.B, self.n)) for a in (p.E00, p.E01, p.E10, p.E11)])
            self._cache[key] = (_c(E), _c(np.broadcast_to(p.P0, (self.B, self.n, 2))),
                                _c(np.broadcast_to(p.P2, (self.B, self.n, 2))), _c(q))
        return self._cache[key]

    def _compiled_substep(self, t0: np.ndarray, t1: np.ndarray, tau: float) -> Step:
        """_substep for every sample from t0[0] over tau > 0, in one compiled call."""
        d = self._kernel_data()
        Eh, P0h, P2h, qh = self._kernel_propagators(tau)
        w1, a1 = self._hub(float(t1[0]), "left")
        same = self._w_end is not None and np.array_equal(self._t_end, t0)
        w0 = self._w_end if same else self._hub(float(t0[0]), "right")[0]
        self._t_end, self._w_end = t1, w1
        B, n, k = self.B, self.n, self.k
        st = self.stats
        for name in ("max_slope", "max_rotation", "q_norm2_integral"):
            setattr(st, name, _c(getattr(st, name)))
        for name in ("_r_prev", "_shift", "_q_end"):
            setattr(self, name, _c(getattr(self, name)))
        eta0, deta0 = self.eta, self.deta
        r0 = _c(self._r0).copy()
        eta1, deta1, r1 = np.empty((B, n)), np.empty((B, n)), np.empty((B, n))
        k_low, kappa = np.empty((B, k)), np.empty((B, n))
        curved, went = np.empty(B, bool), np.empty(B, bool)
        evals = np.zeros((B, 2), np.int64)
        kernels.step(
            float(tau), float(t0[0]), _c(w0), _c(w1), _c(a1), float(self.rtol), int(self.max_fixed_point),
            int(self.max_newton), 10.0 * self.model.length,
            _c(eta0), _c(deta0), r0, self._r_prev, self._tau_prev, self._has_prev, self._shift, _c(self._g1),
            d["omega"], d["c"], Eh, P0h, P2h, qh,
            d["fA"], d["fT"], d["Ghat"], d["Phi"], d["PhiT"], bool(self.model.nonlinear), bool(self.model.quartic),
            d["idx"], d["C"], d["consts"], d["weights"], d["per_sample"],
            self.newton, self.failed, self.diverged, self.t_fail, self._LU, self._piv, self._LU_ok,
            st.max_slope, st.max_rotation, st.q_norm2_integral, self._q_end,
            eta1, deta1, r1, k_low, kappa, curved, evals, went,
        )
        self.eta, self.deta, self._r0 = eta1, deta1, r1
        self._low_dense = None
        st.evaluations += int(evals[:, 0].max(initial=0))  # as the batched numpy path counts them
        st.jacobians += int(evals[:, 1].sum())
        st.newton_samples += int(went.sum())
        st.substeps += 1
        return Step(t0, t1, eta0, deta0, r0, r1, k_low, kappa if curved.any() else None)

    def _compiled_jump(self, w0, a0, w1, a1) -> None:
        """rho(t+) - rho(t-) of the hub terms added to rho and its past value (set_law(continuous))."""
        d = self._kernel_data()
        self._r0, self._r_prev = _c(self._r0).copy(), _c(self._r_prev).copy()
        kernels.hub_jump(_c(w0), _c(a0), _c(w1), _c(a1), d["fA"], d["fT"], d["Ghat"], _c(self.eta), _c(self.deta),
                         self.failed, self._r0, self._r_prev)

    def _compiled_dense_low(self, st: Step, offsets: np.ndarray) -> np.ndarray:
        d = self._kernel_data()
        return kernels.dense_low(_c(st.k_low), d["c"], _c(offsets), self.h, _c(st.eta0), _c(st.deta0), _c(st.r0),
                                 _c(st.r1), _c(self._P), np.ascontiguousarray(self._vel))
