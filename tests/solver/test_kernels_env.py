"""The environment's compiled parts (envs.kernels) against Core's numpy branches: an episode's running
metrics and rewards, and the observations bit for bit.

Neighbours: test_kernels_pieces.py (the step piece by piece), test_kernels.py (whole runs),
test_kernels_sharing.py (a batch shared out on threads).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from conftest import both
from rotbeam_env.envs.config import load_env_config
from rotbeam_env.solver.compiled.jit import AVAILABLE

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="numba is not importable")


def test_episode_metrics_equal_numpy(monkeypatch):
    """A whole SlewFlexible episode (impulse, settling window) on both paths: the running metrics
    (kernels_env.interval_end against Core's numpy bookkeeping) and the rewards agree."""

    def run():
        env = gym.make("rotbeam_env/SlewFlexible-v0")
        env.reset(seed=5, options={"params": {"task.T0": 1.4}})
        actions = np.random.default_rng(6).uniform(-0.4, 0.4, (env.unwrapped.config.max_episode_steps, 1))
        rewards = [env.step(a.astype(np.float32))[1] for a in actions]
        return env.unwrapped.metrics(), np.array(rewards)

    (m_ref, r_ref), (m_new, r_new) = both(monkeypatch, run)
    assert m_ref["residual_rms"] > 0 and m_ref["peak_tip_deflection"] > 0
    for k in m_ref:
        assert m_new[k] == pytest.approx(m_ref[k], rel=1e-8, abs=1e-15), k
    np.testing.assert_allclose(r_new, r_ref, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("mode", ["measured", "full"])
def test_observations_equal_numpy_bit_for_bit(mode):
    """kernels_env.observe against Core.observe's numpy branch on the same state and noise: all
    episodes and a subset (as an autoreset asks), with sensor noise, in both observation modes."""
    import copy

    from rotbeam_env.envs.core import Core

    cfg = load_env_config("slew_flexible", {"observation": mode})
    core = Core(cfg, 5)
    rngs = [np.random.default_rng(70 + i) for i in range(5)]
    core.reset(np.arange(5), rngs)
    for a in np.random.default_rng(7).uniform(-1.0, 1.0, (12, 5)):
        core.step(a)
    assert core.plant.stepper.compiled
    for idx in (np.arange(5), np.array([1, 3])):
        new = core.observe(copy.deepcopy(rngs), idx)
        core.plant.stepper.compiled = False  # the numpy reference from here
        ref = core.observe(copy.deepcopy(rngs), idx)
        core.plant.stepper.compiled = True
        assert new.dtype == np.float32 and new.shape == (idx.size, core.obs_size)
        np.testing.assert_array_equal(new, ref)
