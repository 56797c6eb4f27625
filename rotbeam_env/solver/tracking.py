"""Failure flags and the validity record of a Stepper's samples (largest slope and rotation, Eq. 37).

Mixed into `integrator.Stepper`, whose state and stats it updates.
"""
from __future__ import annotations

import numpy as np

from rotbeam_env.fem.model import strains


class Tracking:
    def _fail(self, idx, t, diverged=False):
        """Flag samples idx as failed at time(s) t; their state is frozen from here on."""
        idx = np.asarray(idx, int)
        if idx.size == 0:
            return
        t = np.broadcast_to(np.asarray(t, float), idx.shape)
        new = ~self.failed[idx]
        self.failed[idx[new]] = True
        self.diverged[idx[new]] |= diverged
        self.t_fail[idx[new]] = t[new]

    def _track(self, q1, tau):
        """Validity (largest slope and rotation) and the Eq. 37 integrand, at step ends."""
        s = strains(self.model, q1)
        alive = ~self.failed
        st = self.stats
        st.max_slope = np.where(alive, np.maximum(st.max_slope, np.abs(s[:, 1]).max(-1)), st.max_slope)
        st.max_rotation = np.where(alive, np.maximum(st.max_rotation, np.abs(s[:, 3]).max(-1)), st.max_rotation)
        n2, n2_prev = (q1**2).sum(-1), (self._q_end**2).sum(-1)
        st.q_norm2_integral = st.q_norm2_integral + np.where(alive, 0.5 * tau * (n2 + n2_prev), 0.0)
        self._q_end = np.where((tau > 0)[:, None], q1, self._q_end)  # (a waiting sample keeps its own)
        # a deflection of ten lengths is past anything physical: call it divergence
        too_far = alive & (np.abs(q1).max(-1) > 10.0 * self.model.length)
        self._fail(np.flatnonzero(too_far), self.t, diverged=True)
