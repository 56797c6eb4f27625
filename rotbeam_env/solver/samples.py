"""Replacing samples of a running Stepper by new plants (the resets of a vector environment).

Mixed into `integrator.Stepper`, whose per-sample arrays it rewrites in place.
"""
from __future__ import annotations

import numpy as np

from rotbeam_env.fem.modal import ModalSystem
from rotbeam_env.fem.model import BeamModel


class SampleReset:
    def reset_samples(self, idx, system: ModalSystem, model: BeamModel | None = None) -> None:
        """Replace samples idx by new plants at rest (`system` of len(idx) samples; `model` their
        sections when the model varies per sample): the batch of a vector environment's resets."""
        idx = np.asarray(idx, int)
        self._apply_jump()  # (the other samples' pending jump of the hub terms, with their state)
        for mine, new in zip(self.system, system):
            mine[idx] = new
        if model is not None:
            if self.model.S != self.B:
                raise ValueError(f"reset_samples: a per-sample model needs a Stepper model with S = B = {self.B} sections")
            for name in ("M", "K0", "G", "rhoA", "strain_map"):
                getattr(self.model, name)[idx] = getattr(model, name)
            for mine, new in zip(self.model.loads, model.loads):
                mine[idx] = new
            k, k_new = self.model.constants, model.constants
            for name in ("EA", "EI", "EI4", "GA", "GI"):
                getattr(k, name)[idx] = getattr(k_new, name)
        self._P[idx] = self._modal_probes(system.Phi, idx)
        full = self._stiffening_of(self.model.take(idx), system) - 1.0
        self._g1[idx] = full
        for a in (self.eta, self.deta, self._shift, self._q_end):
            a[idx] = 0.0
        self.failed[idx] = self.diverged[idx] = self.newton[idx] = False
        self.invalidate_jacobians(idx)
        self.t_fail[idx] = np.inf
        # at rest with the hub at rest: rho = 0 (no rotation terms, f_nl(0) = 0), nothing to extrapolate
        self._r0 = self._r0.copy()
        self._r_prev = self._r_prev.copy()
        self._r0[idx] = self._r_prev[idx] = 0.0
        self._has_prev[idx] = False
        w_end, a_end = (np.array(x, float) for x in self._hub_end)
        w_end[idx] = a_end[idx] = 0.0
        self._hub_end = (w_end, a_end)
        st = self.stats
        for name in ("max_slope", "max_rotation", "q_norm2_integral"):
            getattr(st, name)[idx] = 0.0
        self._kdata = None
        self._cache.clear()  # propagators hold every sample's rows
        self._dense_cache.clear()
        self._low_dense = None
        self._t_end = self._w_end = self._a_end = None

    def invalidate_jacobians(self, idx) -> None:
        """Forget the chord Jacobians of samples idx (their state jumped: a reset, an impulse)."""
        self._J_ok[idx] = self._LU_ok[idx] = False
