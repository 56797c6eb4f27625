"""Ending an episode by divergence never pays (reward.termination = "bound", rewards.termination_bound)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rotbeam_env  # noqa: F401  (registers the ids)
from rotbeam_env.config import ConfigError
from rotbeam_env.envs import rewards
from rotbeam_env.envs.config import RewardConfig

W = RewardConfig(vibration=1.0, position=300.0, rate=300.0, effort=0.01, divergence=100.0, final=3000.0)


def test_the_bound_covers_every_continuation_and_never_grows():
    """From random hub states, random bounded continuations (kinematic hub, tip within the limit)
    cost at most the bound; the bound at a later state plus the costs on the way never exceeds the
    bound at the earlier one (so diverging later does not pay either)."""
    rng = np.random.default_rng(7)
    B, n_steps, dt, T_s, a_max, psi_s, rate_s, v_max = 256, 60, 0.02, 1.5, 2.5, 0.3, 0.4, 10.0
    T0 = rng.uniform(0.0, 1.2, B)
    k0 = rng.integers(0, n_steps, B)  # the interval at whose end the episode would diverge
    t = k0 * dt
    e = rng.normal(0.0, 1.0, B)  # scaled angle error and rate there
    w = rng.normal(0.0, 1.0, B)
    steps_left = n_steps - k0
    kw = dict(dt=dt, T0=T0, accel=(a_max / psi_s, a_max / rate_s), vibration_max=v_max**2)
    bound0 = rewards.termination_bound(W, dt / T_s, steps_left=steps_left, t=t, angle_error=e, rate_=w, **kw)
    cost = np.zeros(B)
    for j in range(1, n_steps + 1):
        live = j <= steps_left
        u = rng.choice([-1.0, 1.0], B) * rng.uniform(0.5, 1.0, B)  # aggressive actions, |u| <= 1
        # psi* - psi and psi' in scaled units under psi'' = a_max u held over dt
        e = e - (w * rate_s * dt + 0.5 * a_max * u * dt**2) / psi_s * live
        w = w + a_max * u * dt / rate_s * live
        t = t + dt * live
        tip = rng.uniform(-v_max, v_max, B)
        last = live & (j == steps_left)
        r = rewards.reward(
            W,
            dt / T_s,
            tip_v=tip,
            angle_error=e,
            rate_=w,
            action=u,
            after=t > T0 + 1e-9,
            diverged=np.zeros(B, bool),
            last=last,
        )
        cost += np.where(live, -r, 0.0)
        if j in (5, 20):  # a later divergence: the bound from there plus the costs so far
            later = rewards.termination_bound(
                W, dt / T_s, steps_left=np.maximum(steps_left - j, 0), t=t, angle_error=e, rate_=w, **kw
            )
            assert np.all(cost + np.where(steps_left > j, later, 0.0) <= bound0 * (1 + 1e-12) + 1e-9)
    assert np.all(cost <= bound0 * (1 + 1e-12) + 1e-9)
    assert np.all(bound0[steps_left > 0] > 0)
    assert np.all(bound0[steps_left == 0] == 0)


def test_no_policy_gains_by_diverging():
    """A full-acceleration hub drive whose tip exceeds a tight deflection limit diverges; with the
    bound its return is below that of doing nothing for the whole episode (which never diverges but
    pays the whole positioning cost); with no charge it would have been above (the bug)."""
    overrides = {
        "reward": {
            "vibration": 1.0,
            "position": 300.0,
            "rate": 300.0,
            "effort": 0.01,
            "divergence": 100.0,
            "final": 3000.0,
        },
        "limits": {"valid_deflection": 0.001, "max_deflection": 0.002, "observation_bound": 100.0},
        "disturbance": {"noise": {}, "impulse_probability": 0.0, "impulse": 0.0},
    }

    def episode_return(action, termination):
        cfg = dict(overrides, reward=dict(overrides["reward"], termination=termination))
        env = gym.make("rotbeam_env/SlewFlexible-v0", config=cfg)
        env.reset(seed=3)
        total, diverged = 0.0, False
        while True:
            _, r, terminated, truncated, info = env.step(np.array([action], np.float32))
            total += r
            if terminated or truncated:
                diverged = bool(info["diverged"])
                break
        env.close()
        return total, diverged

    still, d_still = episode_return(0.0, "bound")
    crash, d_crash = episode_return(1.0, "bound")
    crash_free, _ = episode_return(1.0, "none")
    assert not d_still and d_crash
    assert crash < still
    assert crash_free > still  # the old rule made crashing the cheaper way out


def test_an_unknown_termination_rule_is_refused():
    with pytest.raises(ConfigError, match="reward.termination"):
        RewardConfig(termination="free")
