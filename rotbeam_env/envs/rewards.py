"""Reward terms of the positioning task: pure functions of signals scaled to order one, (B,) arrays.

The reward of one control interval of length dt is

    r = -(dt / T_s) [w_vib vibration + w_pos position + w_rate rate + w_eff effort] - w_div diverged
        - w_final (position + rate) [last interval of the episode]

with T_s the nominal manoeuvre time (so that an episode's return does not depend on dt) and the
weights of RewardConfig. Position and rate count only after the manoeuvre time T0: during the
manoeuvre the hub is meant to be away from the target.

Termination never pays (`reward.termination = "bound"`). An episode that diverges ends, so without a
further charge it would skip every cost it would still have accrued, and a policy could learn to end
episodes early. A diverged episode is therefore also charged `termination_bound`: an upper bound on
the costs of any continuation from the state where it diverged. The hub is driven kinematically, so
from angle error e and rate w at divergence, after a further time tau under accelerations bounded by
a_max,

    |e(tau)| <= |e| + |w| tau + a_max tau^2 / 2,        |w(tau)| <= |w| + a_max tau,

the tip of an episode that goes on stays within limits.max_deflection (beyond it the episode
diverges), and |action| <= 1. The bound sums the per-interval costs with these extremes over the
remaining intervals, and adds the final-state term with them at the episode's end. It never
increases along a trajectory (the reachable set from a later state lies inside the one from an
earlier state), so diverging later instead of now does not pay either.
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.envs.config import RewardConfig


def vibration(tip_v_scaled: np.ndarray) -> np.ndarray:
    """(tip_v / v_s)^2: tip deflection in the beam frame, v_s = 1 % of the length."""
    return tip_v_scaled**2


def position(angle_error_scaled: np.ndarray, after: np.ndarray) -> np.ndarray:
    """((psi* - psi) / psi_s)^2 once the manoeuvre time has passed."""
    return np.where(after, angle_error_scaled**2, 0.0)


def rate(rate_scaled: np.ndarray, after: np.ndarray) -> np.ndarray:
    """(psi' / rate_s)^2 once the manoeuvre time has passed (rest-to-rest)."""
    return np.where(after, rate_scaled**2, 0.0)


def effort(action: np.ndarray) -> np.ndarray:
    """Normalised hub acceleration squared, action in [-1, 1]."""
    return action**2


def reward(
    w: RewardConfig, dt_over_T: float, *, tip_v, angle_error, rate_, action, after, diverged, last=None
) -> np.ndarray:
    """The weighted sum above; every signal scaled, shape (B,); `last`: the episode's last interval."""
    cost = w.vibration * vibration(tip_v)
    if w.position:  # (terms of zero weight are skipped: every signal here is finite)
        cost = cost + w.position * position(angle_error, after)
    if w.rate:
        cost = cost + w.rate * rate(rate_, after)
    if w.effort:
        cost = cost + w.effort * effort(action)
    r = -dt_over_T * cost
    if w.divergence:
        r = r - w.divergence * diverged

    if w.final and last is not None:
        r = r - w.final * (position(angle_error, last) + rate(rate_, last))
    return r


def termination_bound(
    w: RewardConfig,
    dt_over_T: float,
    *,
    dt: float,
    steps_left: np.ndarray,
    t: np.ndarray,
    T0: np.ndarray,
    angle_error: np.ndarray,
    rate_: np.ndarray,
    accel: float,
    vibration_max: float,
    after_pad: float = 1e-9,
) -> np.ndarray:
    """Upper bound on the cost a diverged episode would still have accrued (module docstring), (B,).

    `steps_left` (B,) control intervals that were left after the one that diverged; `t` (B,) [s] the
    time at its end; `T0` (B,) [s] the manoeuvre times; `angle_error`, `rate_` (B,) the scaled hub
    errors there; `accel` = (a_max / psi_s, a_max / rate_s) [1/s^2, 1/s], the largest hub acceleration
    in the units of the two scaled signals; `vibration_max` the scaled squared tip deflection at
    limits.max_deflection, the largest an episode that goes on can have."""
    a_e, a_w = accel
    n = int(np.max(steps_left, initial=0))
    out = np.zeros(np.shape(t))
    if n == 0:
        return out
    j = np.arange(1, n + 1)
    tau = dt * j  # (n,) time after the divergence at each later interval's end [s]
    live = j[None, :] <= steps_left[:, None]  # (B, n)
    after = (t[:, None] + tau) > T0[:, None] + after_pad
    e = np.abs(angle_error)[:, None] + np.abs(rate_)[:, None] * (a_e / a_w) * tau + 0.5 * a_e * tau**2
    r = np.abs(rate_)[:, None] + a_w * tau
    per = w.vibration * vibration_max + w.effort + (w.position * e**2 + w.rate * r**2) * after
    out = dt_over_T * np.where(live, per, 0.0).sum(-1)
    if w.final:
        last = np.maximum(steps_left - 1, 0)
        idx = np.arange(len(out))
        final = w.final * (e[idx, last] ** 2 + r[idx, last] ** 2)
        out = out + np.where(steps_left > 0, final, 0.0)
    return out
