"""A step whose end-of-step solve fails is taken again as two halves, per sample.

Newton can fail to converge on a full step where the predictor is poor and the non-linearity
strong (tip deflections beyond about 2 % of L, outside the model's validated range; a coarse
Kane spin-up). A sample whose solve failed (not one that diverged) is frozen at the step's start
in a consistent state, so it can be restarted from there: it gets a breakpoint at the step's
midpoint and goes through the per-sample substeps (`Stepper._substeps_to`), the other samples
waiting at the step's end. The halves start from a better predictor and a milder non-linearity;
a half that fails again is halved again (MAX_HALVINGS in all), and a sample that still fails
stays failed, as before. The halves run on the numpy path whatever the kernel and the batch size,
so that both paths, and a sample in any batch, retry alike.
Mixed into `integrator.Stepper`.
"""
from __future__ import annotations

import numpy as np


#: Halvings of a failed step, at most: a half that fails again is halved once more, from its start
MAX_HALVINGS = 4


class StepRetry:
    def _retry_in_halves(self, idx: np.ndarray, T1: float, out, out_times, ks, sl, eps) -> None:
        """Samples idx failed their solve in the step to T1: unfreeze each at its failed step's
        start (t_fail) and take the rest of the step again in two halves, up to MAX_HALVINGS
        times, writing their outputs into out."""
        bps = self._bps
        # the hub's rates where the step ended, as the step left them (the retry ends there too):
        # the next interval's start must not depend on whether a sample of the batch was retried
        ends = (self._t_end, self._w_end, self._a_end)
        try:
            self._retry_loop(idx, T1, bps, out, out_times, ks, sl, eps)
        finally:
            self._t_end, self._w_end, self._a_end = ends

    def _retry_loop(self, idx, T1, bps, out, out_times, ks, sl, eps) -> None:
        for _ in range(MAX_HALVINGS):
            start = self.t_fail[idx].copy()  # where the frozen state of each sample is
            self.failed[idx] = False
            self.t_fail[idx] = np.inf
            self.invalidate_jacobians(idx)
            self.stats.retries += idx.size
            mid = np.full((self.B, 1), np.nan)  # NaN: no breakpoint for the other samples
            mid[idx, 0] = start + 0.5 * (T1 - start)
            self._bps = np.concatenate([bps, mid], axis=1) if bps.size else mid
            cur = np.full(self.B, T1)
            cur[idx] = start
            compiled, self._compiled = self._compiled, False  # (numpy substeps for any batch size: a
            try:                                               # sample's result must not depend on its batch)
                self._substeps_to(T1, cur, out, out_times, ks, sl, eps)
            finally:
                self._bps, self._compiled = bps, compiled
            idx = idx[self.failed[idx] & ~self.diverged[idx]]
            if not idx.size:
                return
