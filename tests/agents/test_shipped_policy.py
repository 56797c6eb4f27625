"""The shipped learned policy (agents/trained_policies/slew_flexible_ppo) loads and does its job."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from rotbeam_env.evaluate import evaluate  # noqa: E402

SHIPPED = Path(__file__).resolve().parents[2] / "agents" / "trained_policies" / "slew_flexible_ppo"
ENV = "rotbeam_env/SlewFlexible-v0"


@pytest.fixture(scope="module")
def runs():
    if not (SHIPPED / "model.zip").exists():
        pytest.fail(f"the shipped policy is missing: {SHIPPED}")
    seed, n = 3_000_000, 8  # fixed seeds, outside training (small) and its evaluation (1e6+)
    return evaluate(ENV, str(SHIPPED), n, seed, progress=False), evaluate(ENV, "eq39", n, seed, progress=False)


def test_shipped_policy_beats_eq39_on_residual_vibration(runs):
    learned, eq39 = runs
    a, b = learned.metrics["residual_rms"], eq39.metrics["residual_rms"]
    assert np.all(a < b), (a, b)  # episode by episode, the same plants and tasks
    assert a.mean() < 0.5 * b.mean()


def test_shipped_policy_reaches_the_target(runs):
    learned, _ = runs
    assert not learned.diverged.any()
    assert np.all(learned.metrics["final_angle_error"] < 1e-3)
    assert np.all(learned.metrics["final_rate_error"] < 1e-3)


def test_shipped_files_are_complete_and_small():
    for name in ("model.zip", "vecnormalize.pkl", "run.yaml", "evaluation.md"):
        f = SHIPPED / name
        assert f.exists(), name
        assert f.stat().st_size < 2_000_000, name
