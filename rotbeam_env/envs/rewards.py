"""Reward terms of the positioning task: pure functions of signals scaled to order one, (B,) arrays.

The reward of one control interval of length dt is

    r = -(dt / T_s) [w_vib vibration + w_pos position + w_rate rate + w_eff effort] - w_div diverged
        - w_final (position + rate) [last interval of the episode]

with T_s the nominal manoeuvre time (so that an episode's return does not depend on dt) and the
weights of RewardConfig. Position and rate count only after the manoeuvre time T0: during the
manoeuvre the hub is meant to be away from the target.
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


def reward(w: RewardConfig, dt_over_T: float, *, tip_v, angle_error, rate_, action, after, diverged,
           last=None) -> np.ndarray:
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
