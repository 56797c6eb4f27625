"""Policy evaluation (rotbeam_env.evaluate, `rotbeam evaluate`): reproducible, batch-independent, honest intervals."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from rotbeam_env.cli import main
from rotbeam_env.envs.config import load_env_config
from rotbeam_env.envs.core import METRICS
from rotbeam_env.evaluate import EvaluationError, evaluate, mean_ci

ENV = "rotbeam_env/SlewFlexible-v1"


class Zero:
    """Does nothing: hub acceleration 0."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros((observation.shape[0], 1), np.float32), state


class PD:
    """Proportional-derivative on the scaled angle error (obs 0) and rate (obs 1)."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.clip(3.0 * observation[:, :1] - 2.0 * observation[:, 1:2], -1, 1).astype(np.float32), state


@pytest.fixture(scope="module")
def short():
    """SlewFlexible-v1 with a 0.5 s settling window (113 control intervals)."""
    return load_env_config("slew_flexible", {"settle": 0.5})


@pytest.fixture(scope="module")
def pd4(short):
    return evaluate(short, PD(), 4, 11, batch=4, progress=False)


def test_same_seed_same_metrics_and_other_seed_differs(short, pd4):
    again = evaluate(short, PD(), 4, 11, batch=4, progress=False)
    for k in METRICS:
        np.testing.assert_array_equal(again.metrics[k], pd4.metrics[k])
    np.testing.assert_array_equal(again.tip_v, pd4.tip_v)
    other = evaluate(short, PD(), 4, 12, batch=4, progress=False)
    assert not np.array_equal(other.params["task.psi0"], pd4.params["task.psi0"])
    # episode i has seed seed + i: seed 12's episode 0 is seed 11's episode 1
    assert other.params["task.psi0"][0] == pd4.params["task.psi0"][1]
    np.testing.assert_allclose(
        other.metrics["peak_tip_deflection"][:3], pd4.metrics["peak_tip_deflection"][1:], rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("batch", [1, 3])
def test_batch_size_does_not_change_episodes(short, pd4, batch):
    res = evaluate(short, PD(), 4, 11, batch=batch, progress=False)
    np.testing.assert_array_equal(res.seeds, 11 + np.arange(4))
    for k in pd4.params:
        np.testing.assert_array_equal(res.params[k], pd4.params[k])
    for k in METRICS:
        np.testing.assert_allclose(res.metrics[k], pd4.metrics[k], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(res.tip_v, pd4.tip_v, rtol=1e-9, atol=1e-15)


def test_result_shapes_and_recorded_parameters(short, pd4):
    S = short.max_episode_steps
    assert pd4.tip_v.shape == (S + 1, 4) and pd4.t.shape == (S + 1,)
    assert pd4.t[-1] == pytest.approx(S * short.control.dt)
    assert np.all(pd4.tip_v[0] == 0.0) and np.all(np.isfinite(pd4.tip_v))
    assert {"task.psi0", "task.T0", "hub.k_v", "hub.k_theta", "beam.clamp_angle", "section.material.E1"} <= set(
        pd4.params
    )
    np.testing.assert_array_equal(pd4.T0, pd4.params["task.T0"])
    assert not pd4.diverged.any() and np.all(pd4.steps == S)
    # the PD law moves the beam: the tip deflects and the peak is the max of the recorded history up to T0
    m = pd4.metrics
    assert np.all(m["peak_tip_deflection"] > 1e-3)
    for i in range(4):
        during = pd4.t <= pd4.T0[i] + 1e-9
        assert np.max(np.abs(pd4.tip_v[during, i])) <= m["peak_tip_deflection"][i] + 1e-15


def test_doing_nothing_leaves_the_target_error_and_no_vibration():
    cfg = load_env_config("slew_flexible", {"settle": 0.5, "disturbance": {"impulse_probability": 0.0}})
    res = evaluate(cfg, Zero(), 4, 3, batch=4, progress=False)
    m = res.metrics
    np.testing.assert_array_equal(m["final_angle_error"], res.params["task.psi0"])
    np.testing.assert_array_equal(m["final_angle_error"], res.target)
    for k in ("final_rate_error", "residual_rms", "residual_peak", "peak_tip_deflection", "peak_root_strain"):
        np.testing.assert_array_equal(m[k], 0.0)
    assert res.counts() == {"episodes": 4, "diverged": 0, "valid": 4, "success": 0, "never_settled": 4}
    assert np.isinf(m["settling_time"]).all()  # the angle error never enters its tolerance
    assert res.summary()["final_angle_error"]["mean"] == pytest.approx(np.mean(res.params["task.psi0"]))


def test_interval_is_the_t_interval_of_the_episodes_and_shrinks_with_more_episodes(short, pd4):
    """Each metric's interval is scipy's Student-t interval of its non-diverged episodes' values."""
    from scipy import stats

    many = evaluate(short, PD(), 16, 11, batch=16, progress=False)
    few, lots = pd4.summary(), many.summary()
    for res, s in ((pd4, few), (many, lots)):
        ok = ~res.diverged
        for k in METRICS:
            x = res.metrics[k][res.settled if k == "settling_time" else ok]  # settling: over the settled ones
            assert s[k]["n"] == x.size
            if x.size == 0:
                assert math.isnan(s[k]["mean"])
                continue
            assert s[k]["mean"] == pytest.approx(x.mean(), rel=1e-12)
            if np.ptp(x) == 0.0:  # a metric without spread (e.g. 0 for every episode): a zero-width interval
                assert s[k]["ci_low"] == s[k]["ci_high"] == pytest.approx(x[0])
                continue
            low, high = stats.t.interval(0.95, x.size - 1, loc=x.mean(), scale=stats.sem(x))
            assert (s[k]["ci_low"], s[k]["ci_high"]) == pytest.approx((low, high), rel=1e-9, abs=1e-15)
    # metrics driven by the drawn parameters (the residual ones depend mostly on the random tip impulse,
    # p = 0.5, whose 4-episode spread can be small by chance)
    for k in ("final_angle_error", "peak_tip_deflection", "peak_root_strain"):
        assert lots[k]["ci_high"] - lots[k]["ci_low"] < 0.8 * (few[k]["ci_high"] - few[k]["ci_low"])
    assert lots["counts"]["episodes"] == 16


def test_mean_ci_is_student_t():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    d = mean_ci(x)
    # t_{0.975, 3} = 3.182446; s = 1.290994
    assert d["mean"] == 2.5 and d["ci_high"] - 2.5 == pytest.approx(3.182446 * 1.290994 / 2.0, rel=1e-6)
    assert np.isnan(mean_ci([1.0])["ci_low"])


def test_mean_ci_covers_a_known_mean_at_its_level():
    """4000 samples of 5 normal values of known mean: the 95 % interval covers it 95 % of the time
    (3 binomial standard deviations, 0.010; a normal-quantile interval would cover 88 %)."""
    rng = np.random.default_rng(20240601)
    x = rng.normal(2.0, 0.7, size=(4000, 5))
    hits = np.array([(d := mean_ci(row))["ci_low"] <= 2.0 <= d["ci_high"] for row in x])
    assert abs(hits.mean() - 0.95) < 3 * np.sqrt(0.95 * 0.05 / hits.size)
    d90 = np.array([(d := mean_ci(row, level=0.9))["ci_low"] <= 2.0 <= d["ci_high"] for row in x])
    assert abs(d90.mean() - 0.90) < 3 * np.sqrt(0.90 * 0.10 / d90.size)


def test_save_writes_metrics_npz_and_plot(tmp_path, pd4):
    paths = pd4.save(tmp_path / "out")
    assert [p.name for p in paths] == ["metrics.json", "episodes.npz", "tip_bands.png"]
    data = json.loads((tmp_path / "out" / "metrics.json").read_text())
    for k in METRICS:
        assert set(data[k]) >= {"mean", "ci_low", "ci_high"}
        x = pd4.metrics[k][pd4.settled] if k == "settling_time" else pd4.metrics[k]
        # (no settled episode: no mean, written as null)
        assert data[k]["mean"] == (pytest.approx(float(np.mean(x))) if x.size else None)
    assert data["counts"]["episodes"] == data["episodes"] == 4 and data["seed"] == 11
    assert "policy" in data and "env" in data
    with np.load(tmp_path / "out" / "episodes.npz") as z:
        np.testing.assert_array_equal(z["peak_tip_deflection"], pd4.metrics["peak_tip_deflection"])
        np.testing.assert_array_equal(z["param:task.psi0"], pd4.params["task.psi0"])
        assert z["tip_v"].shape == pd4.tip_v.shape
    assert (tmp_path / "out" / "tip_bands.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "peak_tip_deflection" in pd4.table() and "rad/s" in pd4.table()


def test_bad_arguments_raise_clear_errors(short):
    with pytest.raises(EvaluationError, match="registered ids: .*SlewFlexible-v0"):
        evaluate("rotbeam_env/Nope-v0", PD(), 2, 0)
    with pytest.raises(EvaluationError, match="episodes = 0"):
        evaluate(short, PD(), 0, 0)
    with pytest.raises(EvaluationError, match="does not exist"):
        evaluate(short, "no/such/model.zip", 2, 0)


def test_rule_policy_by_name(short):
    pytest.importorskip("agents.policies")
    res = evaluate(short, "eq39", 2, 5, batch=2, progress=False)
    assert res.policy == "eq39" and not res.diverged.any()
    # Eq. 39 reaches the drawn target at rest (up to the zero-order hold)
    assert np.all(res.metrics["final_angle_error"] < 1e-3) and np.all(res.metrics["final_rate_error"] < 1e-3)


def test_cli_help():
    top = subprocess.run(
        [sys.executable, "-m", "rotbeam_env.cli", "--help"], capture_output=True, text=True, timeout=120
    )
    assert top.returncode == 0 and "evaluate" in top.stdout  # the subcommand's help string formats (no bare %)
    res = subprocess.run(
        [sys.executable, "-m", "rotbeam_env.cli", "evaluate", "--help"], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0 and "usage: rotbeam evaluate" in res.stdout
    for opt in ("--env", "--policy", "--episodes", "--seed", "--out", "--batch", "--json"):
        assert opt in res.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["--env", "rotbeam_env/Nope-v0", "--policy", "eq39"], "registered ids: rotbeam_env/Eq38-v0"),
        (["--env", ENV, "--policy", "eq39", "--episodes", "0"], "--episodes = 0 is not admissible"),
        (["--env", ENV, "--policy", "nosuchpolicy"], "nosuchpolicy"),
        (["--env", ENV, "--policy", "no/such/model.zip"], "no/such/model.zip' does not exist"),
    ],
)
def test_cli_bad_input_exits_2(capsys, args, message):
    argv = ["evaluate", "--episodes", "2", "--seed", "0"] + args
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("rotbeam: error:") and message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_cli_json(capsys):
    assert main(
        [
            "evaluate",
            "--env",
            ENV,
            "--policy",
            "eq39" if _has_policies() else "missing",
            "--episodes",
            "1",
            "--seed",
            "0",
            "--json",
        ]
    ) == (0 if _has_policies() else 2)
    if _has_policies():
        data = json.loads(capsys.readouterr().out)
        assert data["counts"]["episodes"] == 1 and set(METRICS) <= set(data)
        assert data["final_angle_error"]["ci_low"] is None  # one episode: no interval


def _has_policies() -> bool:
    try:
        import agents.policies  # noqa: F401  (presence check)
    except ImportError:
        return False
    return True


class _RecordingOracle:
    """A privileged policy that records what the evaluator hands it and holds the hub still."""

    oracle = True

    def __init__(self):
        self.given = []

    def set_plant(self, params):
        self.given.append(params)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 1), np.float32), state


def test_oracle_is_handed_the_drawn_parameters_that_a_reset_accepts():
    """SlewPayload-v0 derives task.T0 from task.T0_ratio: the oracle gets the drawn parameters only, and a
    reset with them reproduces the episode's plant (the payload) exactly."""
    import gymnasium as gym

    policy = _RecordingOracle()
    evaluate("rotbeam_env/SlewPayload-v0", policy, 2, seed=7, batch=2, progress=False)
    (params,) = policy.given
    assert "payload.mass" in params and "task.T0_ratio" in params and "task.T0" not in params
    env = gym.make("rotbeam_env/SlewPayload-v0")
    for i in range(2):
        _, info = env.reset(seed=0, options={"params": {k: float(v[i]) for k, v in params.items()}})
        assert info["payload.mass"] == params["payload.mass"][i]
