"""The shipped SlewPayload-v1 policy (agents/trained_policies/slew_payload_recurrentppo): loads by name, records its env,
and leaves less residual vibration than ZVD on fixed held-out seeds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from rotbeam_env.envs.config import load_env_config  # noqa: E402
from rotbeam_env.evaluate import evaluate  # noqa: E402
from rotbeam_env.policy_registry import resolve_policy  # noqa: E402

NAME = "slew-payload-recurrentppo"
SHIPPED = Path(__file__).resolve().parents[2] / "agents" / "trained_policies" / "slew_payload_recurrentppo"
ENV = "rotbeam_env/SlewPayload-v1"


def test_recorded_env_id_matches():
    run = yaml.safe_load((SHIPPED / "run.yaml").read_text())
    assert run["env"] == ENV
    _, policy = resolve_policy(NAME, load_env_config("slew_payload"))
    assert policy.trained_on == ENV


def test_shipped_policy_loads_by_name_and_beats_zvd():
    """8 fixed seeds outside training (small) and its evaluation (1e6+): the same plants, payloads and tasks."""
    seed, n = 3_000_000, 8
    learned = evaluate(ENV, NAME, n, seed, progress=False)
    zvd = evaluate(ENV, "zvd", n, seed, progress=False)
    assert not learned.diverged.any()
    a, b = learned.metrics["residual_rms"], zvd.metrics["residual_rms"]
    ok = ~zvd.diverged
    assert np.mean(a[ok]) < 0.5 * np.mean(b[ok]), (a, b)
    assert np.all(a[ok] < b[ok]), (a, b)  # episode by episode


def test_shipped_files_are_complete_and_small():
    for name in ("model.zip", "vecnormalize.pkl", "run.yaml", "train.json", "evaluation.md"):
        f = SHIPPED / name
        assert f.exists(), name
        assert f.stat().st_size < 2_000_000, name
