"""The env versions on the co-rotational beam (Eq38-v1, Slew-v1, SlewFlexible-v2) against their predecessors on the
moderate-rotation `full` energy: each version runs its own energy, and at the moderate motion of these tasks the two
agree (the co-rotational energy equals `full` to second order in the slopes), yet are not the same model."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rotbeam_env  # noqa: F401  (registers the ids)

PAIRS = [("Eq38-v0", "Eq38-v1"), ("Slew-v0", "Slew-v1"), ("SlewFlexible-v1", "SlewFlexible-v2")]
QUIET = {"disturbance": {"noise": {}, "impulse_probability": 0.0}}  # the same plant response, nothing drawn apart


def tip_history(env_id: str, steps: int = 150) -> tuple[np.ndarray, object]:
    """info["tip_v"] over `steps` control intervals of a smooth open-loop action, seed 3; and the env's config."""
    env = gym.make(f"rotbeam_env/{env_id}", config=QUIET)
    env.reset(seed=3)
    tips = []
    for k in range(steps):
        _, _, terminated, truncated, info = env.step(np.array([0.3 * np.sin(0.05 * k)], np.float32))
        tips.append(info["tip_v"])
        assert not terminated
        if truncated:
            break
    return np.array(tips), env.unwrapped.config


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # gymnasium: "out of date" for the old ids
@pytest.mark.parametrize("old, new", PAIRS, ids=[p[1] for p in PAIRS])
def test_new_version_is_the_corotational_beam_and_agrees_with_the_old(old, new):
    a, cfg_old = tip_history(old)
    b, cfg_new = tip_history(new)
    assert cfg_old.plant.model.strain == "full" and cfg_new.plant.model.strain == "corotational"
    assert cfg_new.plant.model.membrane == "point"  # no averaging: the co-rotational axial strain does not lock
    diff = np.max(np.abs(a - b)) / np.max(np.abs(a))
    assert 0.0 < diff < 1e-3  # measured 2.4e-8, 1.5e-8, 1.3e-4


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_slew_payload_v1_rebases_and_agrees_with_v0_within_the_step_error():
    """A slew near the hardest (0.2 kg, 2 rad in 1.2 times the minimum time: the tip at 5 % of L), open-loop
    bang-bang: v1 rebases its modes and v0 does not; their tips agree to the 20 ms step's own error against
    Radau (5.7e-3 and 8.9e-3 of the peak, docs/integrator.md), and are not the same integration."""
    tips, steppers = [], []
    for env_id in ("SlewPayload-v0", "SlewPayload-v1"):
        env = gym.make(f"rotbeam_env/{env_id}", config=QUIET)
        params = {"payload.mass": 0.2, "task.psi0": 2.0, "task.T0_ratio": 1.2}
        env.reset(seed=3, options={"params": params})
        core = env.unwrapped.core
        T0, a_max = 1.2 * 2.0 * np.sqrt(2.0 / core.cfg.control.max_accel), core.cfg.control.max_accel
        u = 4.0 * 2.0 / T0**2 / a_max  # the bang-bang acceleration, over the limit
        tip = []
        for k in range(200):
            t = k * core.cfg.control.dt
            action = u if t < T0 / 2 - 1e-9 else (-u if t < T0 - 1e-9 else 0.0)
            _, _, terminated, truncated, info = env.step(np.array([action], np.float32))
            assert not (terminated or truncated)
            tip.append(info["tip_v"])
        tips.append(np.array(tip))
        steppers.append(core.plant.stepper)
    assert steppers[0].rebasing is None and steppers[1].rebasing.count > 0
    peak = np.abs(tips[0]).max()
    assert peak > 0.04 * 3.5
    assert 0.0 < np.abs(tips[1] - tips[0]).max() / peak < 2e-2
