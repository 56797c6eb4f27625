"""A failed end-of-step solve is retried in halves (solver.retry), on both paths alike."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from rotbeam_env.envs.config import ENV_CONFIG_DIR, load_env_config
from rotbeam_env.envs.vector_env import RotbeamVectorEnv
from rotbeam_env.solver.compiled.jit import AVAILABLE


def aggressive_episodes(monkeypatch, kernel: str, dt: float | None = None, rtol: float | None = None):
    """Four SlewFlexible-v1 episodes (the moderate-rotation energy) under a stiff PD law, which drives the tip to about 3 % of L
    (outside the model's range): on the 20 ms step Newton fails there on episode 0 unless retried.
    Returns the tip histories (steps, 4), the failure flags and the retried sample-steps."""
    monkeypatch.setenv("ROTBEAM_KERNEL", kernel)
    over = {"settle": 0.5}
    extra = ([f"integrator.dt={dt}"] if dt is not None else []) + ([f"integrator.rtol={rtol}"] if rtol else [])
    if extra:  # (a plant override goes through the preset's `set` list)
        sets = yaml.safe_load((ENV_CONFIG_DIR / "slew_flexible_v1.yaml").read_text())["plant"]["set"]
        over["plant"] = {"set": sets + extra}
    envs = RotbeamVectorEnv(4, config=load_env_config("slew_flexible_v1", over))
    obs, _ = envs.reset(seed=[11, 12, 13, 14])
    tips, failed = [], np.zeros(4, bool)
    for _ in range(60):
        a = np.clip(3.0 * obs[:, :1] - 2.0 * obs[:, 1:2], -1, 1).astype(np.float32)
        obs, _, term, _, info = envs.step(a)
        tips.append(info["tip_v"])
        failed |= term
    return np.array(tips), failed, envs.core.plant.stepper.stats.retries


def test_failed_solves_are_retried_and_agree_with_a_finer_step(monkeypatch):
    tip, failed, retries = aggressive_episodes(monkeypatch, "auto")
    assert retries > 0  # the case exercises the retry
    assert not failed.any()
    fine, failed_fine, _ = aggressive_episodes(monkeypatch, "auto", dt=0.01)
    assert not failed_fine.any()
    # the retried run is the 20 ms solution: within the step's own error of the 10 ms one
    assert np.abs(tip - fine).max() < 0.03 * np.abs(fine).max()


@pytest.mark.skipif(not AVAILABLE, reason="numba is not importable")
def test_retry_is_the_same_on_both_paths(monkeypatch):
    # a tight solve (the preset's rtol is 1e-4), so that the bound below can catch a small kernel error
    tip_np, _, r_np = aggressive_episodes(monkeypatch, "numpy", rtol=1e-6)
    tip_nb, _, r_nb = aggressive_episodes(monkeypatch, "numba", rtol=1e-6)
    assert r_nb == r_np > 0
    # At 3 % of L the chord iterations converge linearly to the solve's tolerance (rtol = 1e-6), so
    # where rounding tips one path's convergence test an iteration earlier the two differ by about
    # that much (measured: 4e-8 of the peak, from one step on); a kernel error would be far larger.
    assert np.abs(tip_nb - tip_np).max() < 1e-6 * np.abs(tip_np).max()
