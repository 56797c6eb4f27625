"""A step whose end-of-step solve fails is taken again as two halves, per sample.

Newton can fail to converge on a full step where the predictor is poor and the non-linearity
strong (tip deflections beyond about 2 % of L, outside the model's validated range; a coarse
Kane spin-up). A sample whose solve failed (not one that diverged) is frozen at the step's start
in a consistent state, so it can be restarted from there: it gets a breakpoint at the step's
midpoint and goes through the per-sample substeps (`Stepper.substeps_to`), the other samples
waiting at the step's end. The halves start from a better predictor and a milder non-linearity;
a half that fails again is halved again (MAX_HALVINGS in all), and a sample that still fails
stays failed, as before. The halves run on the numpy path whatever the kernel and the batch size,
so that both paths, and a sample in any batch, retry alike.
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.solver.dense import Window

#: Halvings of a failed step, at most: a half that fails again is halved once more, from its start
MAX_HALVINGS = 4


def retry_in_halves(stepper, idx: np.ndarray, T1: float, win: Window) -> None:
    """Samples idx of `stepper` failed their solve in the step to T1: unfreeze each at its failed
    step's start (t_fail) and take the rest of the step again in two halves, up to MAX_HALVINGS
    times, writing their outputs into win."""
    st = stepper.state
    bps = stepper.bps
    # the hub's rates where the step ended, as the step left them (the retry ends there too):
    # the next interval's start must not depend on whether a sample of the batch was retried
    ends = (st.hub.t, st.hub.w, st.hub.a)
    try:
        for _ in range(MAX_HALVINGS):
            start = st.records.t_fail[idx].copy()  # where the frozen state of each sample is
            st.records.failed[idx] = False
            st.records.t_fail[idx] = np.inf
            st.chord.invalidate(idx)
            st.stats.retries += idx.size
            mid = np.full((stepper.B, 1), np.nan)  # NaN: no breakpoint for the other samples
            mid[idx, 0] = start + 0.5 * (T1 - start)
            stepper.bps = np.concatenate([bps, mid], axis=1) if bps.size else mid
            cur = np.full(stepper.B, T1)
            cur[idx] = start
            try:  # (numpy substeps for any batch size: a sample's result must not depend on its batch)
                stepper.substeps_to(T1, cur, win, use_kernel=False)
            finally:
                stepper.bps = bps
            idx = idx[st.records.failed[idx] & ~st.records.diverged[idx]]
            if not idx.size:
                return
    finally:
        st.hub.t, st.hub.w, st.hub.a = ends
