"""Training: tiny runs of each algorithm, save/load round trip, resume, bad input (needs the rl extra)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from agents.train import TrainingError, env_config_of, load_hyperparams, train  # noqa: E402
from agents.trained import PolicyLoadError, load_policy  # noqa: E402

FLEX = "rotbeam_env/SlewFlexible-v0"
TINY = {
    "ppo": {
        "n_envs": 4,
        "policy": "MlpPolicy",
        "normalize": "{'norm_obs': True, 'norm_reward': True}",
        "env_wrapper": [{"agents.residual.ResidualAction": {"base": "lqr", "scale": 0.2}}],
        "n_steps": 32,
        "batch_size": 64,
        "n_epochs": 1,
    },
    "sac": {
        "n_envs": 2,
        "policy": "MlpPolicy",
        "normalize": "{'norm_obs': True, 'norm_reward': False}",
        "learning_starts": 32,
        "batch_size": 32,
        "train_freq": 4,
        "gradient_steps": 1,
        "buffer_size": 1000,
    },
}


def _observations(n):
    """Real observations of the env (a residual base decodes the task from them)."""
    import gymnasium as gym

    env = gym.make(FLEX)
    out = []
    for s in range(n):
        env.reset(seed=s)
        for _ in range(3 * s):
            obs, *_ = env.step(np.array([0.2], np.float32))
        out.append(env.step(np.array([0.1], np.float32))[0])
    return np.array(out, np.float32)


def _config(tmp_path, algo, **extra):
    p = tmp_path / f"{algo}.yml"
    p.write_text(yaml.safe_dump({FLEX: {**TINY[algo], **extra}}))
    return p


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_tiny_training_completes_saves_and_round_trips(tmp_path, algo):
    out = tmp_path / "run"
    s = train(
        algo,
        FLEX,
        timesteps=128,
        seed=0,
        out=out,
        config=_config(tmp_path, algo),
        eval_episodes=2,
        eval_freq=16,
        progress=False,
    )
    assert s["timesteps"] >= 128
    for f in ("model.zip", "vecnormalize.pkl", "run.yaml", "train.json"):
        assert (out / f).exists(), f
    assert list((out / "tb").iterdir()), "tensorboard logs"
    run = yaml.safe_load((out / "run.yaml").read_text())
    assert run["algo"] == algo and run["env"] == FLEX and run["seed"] == 0
    # load -> the same actions as the saved model applied by hand to frozen-normalised observations
    cfg = env_config_of(FLEX, load_hyperparams(algo, FLEX, _config(tmp_path, algo)))
    policy = load_policy(out, cfg)
    again = load_policy(out / "model.zip", cfg)
    obs = _observations(5)
    a1, _ = policy.predict(obs)
    a2, _ = again.predict(obs)
    assert a1.shape == (5, 1) and np.array_equal(a1, a2) and np.all(np.abs(a1) <= 1)
    raw, _ = policy.model.predict(policy.normalize(obs), deterministic=True)
    if policy.base is None:
        assert np.array_equal(a1, np.clip(raw, -1, 1).astype(np.float32))
    else:
        b, _ = policy.base.predict(obs)
        assert np.allclose(a1, np.clip(b + 0.2 * np.clip(raw, -1, 1), -1, 1), atol=1e-6)


def test_resume_from_last_checkpoint(tmp_path):
    cfg = _config(tmp_path, "ppo")
    out = tmp_path / "run"
    train("ppo", FLEX, timesteps=128, seed=0, out=out, config=cfg, eval_episodes=2, eval_freq=16, progress=False)
    s = train("ppo", FLEX, timesteps=256, seed=0, out=out, config=cfg, eval_episodes=2, eval_freq=16, progress=False)
    assert s["resumed_from"] is not None and s["timesteps"] >= 256


@pytest.mark.parametrize(
    "args, word", [(dict(algo="dqn", env_id=FLEX), "algo"), (dict(algo="ppo", env_id="CartPole-v1"), "unknown")]
)
def test_bad_algo_or_env(args, word):
    with pytest.raises(TrainingError, match=word):
        load_hyperparams(args["algo"], args["env_id"])


def test_unknown_hyperparameter(tmp_path):
    with pytest.raises(TrainingError, match="unknown hyperparameter 'learning_rat'"):
        load_hyperparams("ppo", FLEX, _config(tmp_path, "ppo", learning_rat=1e-3))


def test_model_that_does_not_match_the_env(tmp_path):
    """A model trained on the full-state observation (17 entries) refuses the measured env (9)."""
    out = tmp_path / "full"
    cfg = _config(tmp_path, "ppo", env_kwargs={"config": {"observation": "full"}})
    train("ppo", FLEX, timesteps=128, seed=0, out=out, config=cfg, eval_episodes=2, eval_freq=10**9, progress=False)
    measured = env_config_of(FLEX, {})
    with pytest.raises(PolicyLoadError, match="does not match"):
        load_policy(out, measured)
    with pytest.raises(PolicyLoadError, match="no model file"):
        load_policy(tmp_path / "nowhere", measured)


def _held(model, name):
    """A hyperparameter as SB3 holds it: a schedule at the start of training, a TrainFreq's frequency."""
    v = getattr(model, name)
    if callable(v):  # SB3 turns constants into schedules (clip_range, learning_rate's lr_schedule twin)
        v = v(1.0)
    return getattr(v, "frequency", v)  # train_freq: TrainFreq(frequency, unit)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
@pytest.mark.parametrize("env_id", ["rotbeam_env/SlewFlexible-v0", "rotbeam_env/Slew-v0", "rotbeam_env/Eq38-v0"])
def test_shipped_hyperparameters_reach_the_trained_model(tmp_path, algo, env_id):
    """A one-rollout run with the shipped file: the saved model holds every algorithm argument of the file,
    the policy its policy_kwargs, the normalisation its `normalize`, the env its env_kwargs and wrapper."""
    import pickle

    from stable_baselines3 import PPO, SAC

    from agents.train import ZOO_KEYS, _parse, residual_spec

    hp = load_hyperparams(algo, env_id)
    out = tmp_path / "run"
    train(algo, env_id, timesteps=1, seed=0, out=out, n_envs=1, eval_episodes=1, eval_freq=10**9, progress=False)
    model = {"ppo": PPO, "sac": SAC}[algo].load(str(out / "model.zip"), device="cpu")
    args = {k: v for k, v in hp.items() if k not in ZOO_KEYS}
    assert args, "the file sets algorithm arguments"
    for k, v in args.items():
        assert _held(model, k) == pytest.approx(v), (k, _held(model, k), v)
    for k, v in _parse(hp.get("policy_kwargs", "dict()")).items():
        assert model.policy_kwargs[k] == v, k
    with open(out / "vecnormalize.pkl", "rb") as f:
        norm = pickle.load(f)
    for k, v in _parse(hp["normalize"]).items():
        assert getattr(norm, k) == v, k
    run = yaml.safe_load((out / "run.yaml").read_text())
    assert run["residual"] == residual_spec(hp)
    for k, v in ((hp.get("env_kwargs") or {}).get("config") or {}).get("reward", {}).items():
        assert run["env_config"]["reward"][k] == pytest.approx(v), k
