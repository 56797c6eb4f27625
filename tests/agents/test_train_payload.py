"""Training on SlewPayload-v1 from scratch: PPO, RecurrentPPO and a frame-stacked history (tiny runs: they complete,
save, resume, and the loaded policy acts as the saved model does; needs the rl extra)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from agents.train import TrainingError, env_config_of, frame_stack_of, load_hyperparams, train  # noqa: E402
from agents.trained import load_policy  # noqa: E402

PAYLOAD = "rotbeam_env/SlewPayload-v1"
TINY = {
    "ppo": {"n_envs": 2, "policy": "MlpPolicy", "n_steps": 32, "batch_size": 32, "n_epochs": 1},
    "recurrentppo": {
        "n_envs": 2,
        "policy": "MlpLstmPolicy",
        "n_steps": 32,
        "batch_size": 32,
        "n_epochs": 1,
        "policy_kwargs": "dict(lstm_hidden_size=8, net_arch=dict(pi=[8], vf=[8]))",
    },
}


def _config(tmp_path, algo, **extra):
    p = tmp_path / f"{algo}.yml"
    p.write_text(
        yaml.safe_dump({PAYLOAD: {**TINY[algo], "normalize": "{'norm_obs': True, 'norm_reward': True}", **extra}})
    )
    return p


def _observations(steps: int, n: int = 2):
    """(steps, n, obs) real observations of SlewPayload-v1 under a constant action."""
    from agents.sb3 import make_sb3_env

    venv = make_sb3_env(PAYLOAD, n, seed=7)
    out = [venv.reset()]
    for _ in range(steps - 1):
        venv.step_async(np.full((n, 1), 0.3, np.float32))
        out.append(venv.step_wait()[0])
    venv.close()
    return np.array(out, np.float32)


@pytest.mark.parametrize("algo", ["ppo", "recurrentppo"])
def test_tiny_from_scratch_run_completes_saves_and_resumes(tmp_path, algo):
    cfg, out = _config(tmp_path, algo), tmp_path / "run"
    kw = dict(seed=0, out=out, config=cfg, eval_episodes=2, eval_freq=32, progress=False)
    first = train(algo, PAYLOAD, timesteps=64, **kw)
    assert first["resumed_from"] is None and first["timesteps"] >= 64
    for f in ("model.zip", "vecnormalize.pkl", "run.yaml", "train.json"):
        assert (out / f).exists(), f
    assert list((out / "checkpoints").glob("rl_model_*_steps.zip")), "checkpoints for a resume"
    run = yaml.safe_load((out / "run.yaml").read_text())
    assert run["algo"] == algo and run["env"] == PAYLOAD and run["residual"] is None
    again = train(algo, PAYLOAD, timesteps=128, **kw)
    assert again["resumed_from"] is not None and again["timesteps"] >= 128  # went on from the checkpoint


def test_recurrent_policy_carries_its_lstm_state(tmp_path):
    """The loaded recurrent policy equals the saved model stepped by hand with its LSTM state, and its actions
    depend on the history (the same observation after two different pasts gives two different actions)."""
    cfg, out = _config(tmp_path, "recurrentppo"), tmp_path / "run"
    train(
        "recurrentppo",
        PAYLOAD,
        timesteps=64,
        seed=0,
        out=out,
        config=cfg,
        eval_episodes=2,
        eval_freq=10**9,
        progress=False,
    )
    policy = load_policy(out, env_config_of(PAYLOAD, load_hyperparams("recurrentppo", PAYLOAD, cfg)))
    assert policy.recurrent
    obs = _observations(6)
    state, lstm, start = None, None, np.ones(2, bool)
    for o in obs:
        a, state = policy.predict(o, state, episode_start=start)
        raw, lstm = policy.model.predict(policy.normalize(o), state=lstm, episode_start=start, deterministic=True)
        assert np.array_equal(a, np.clip(raw, -1, 1).astype(np.float32))
        start = np.zeros(2, bool)
    fresh, _ = policy.predict(obs[-1], None, episode_start=np.ones(2, bool))
    carried, _ = policy.predict(obs[-1], state, episode_start=np.zeros(2, bool))
    assert not np.allclose(fresh, carried)


def test_frame_stacked_history_equals_vecframestack(tmp_path):
    """The loaded policy's stacked history (agents.trained) equals SB3's VecFrameStack on the same normalised
    observations, a reset zeroing the row's history; the model sees frame_stack x obs entries."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import VecFrameStack
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    k = 3
    cfg, out = _config(tmp_path, "ppo", frame_stack=k), tmp_path / "run"
    train("ppo", PAYLOAD, timesteps=64, seed=0, out=out, config=cfg, eval_episodes=2, eval_freq=10**9, progress=False)
    policy = load_policy(out, env_config_of(PAYLOAD, load_hyperparams("ppo", PAYLOAD, cfg)))
    obs = _observations(7)
    d = obs.shape[-1]
    assert policy.frame_stack == k and policy.model.observation_space.shape == (k * d,)
    starts = [np.ones(2, bool)] + [np.array([i == 4, False]) for i in range(1, 7)]  # row 0 restarts at step 4

    class Replay(VecEnv):  # feeds the recorded, normalised observations to VecFrameStack
        def __init__(self):
            super().__init__(2, gym.spaces.Box(-np.inf, np.inf, (d,), np.float32), gym.spaces.Box(-1, 1, (1,)))
            self.k = 0

        def reset(self):
            self.k = 0
            return policy.normalize(obs[0])

        def step_async(self, actions):
            pass

        def step_wait(self):
            self.k += 1
            done = starts[self.k].copy()
            info = [{"terminal_observation": policy.normalize(obs[self.k])[i]} if done[i] else {} for i in range(2)]
            return policy.normalize(obs[self.k]), np.zeros(2, np.float32), done, info

        def get_attr(self, name, indices=None):
            return [None, None]

        close = set_attr = env_method = env_is_wrapped = lambda self, *a, **kw: None

    stacked = VecFrameStack(Replay(), k)
    expected, history = [stacked.reset()], None
    for _ in range(1, 7):
        stacked.step_async(np.zeros((2, 1)))
        expected.append(stacked.step_wait()[0])
    for o, s, e in zip(obs, starts, expected):
        history = policy.stacked(policy.normalize(o), history, s)
        assert np.array_equal(history, e)


def test_frame_stack_must_be_a_small_integer():
    with pytest.raises(TrainingError, match="frame_stack = 0.5"):
        frame_stack_of({"frame_stack": 0.5})
    assert frame_stack_of({}) == 1


def _held(model, name):
    """A hyperparameter as SB3 holds it: a schedule at the start of training, a TrainFreq's frequency."""
    v = getattr(model, name)
    if callable(v):
        v = v(1.0)
    return getattr(v, "frequency", v)


@pytest.mark.parametrize(
    "algo, file",
    [
        ("ppo", None),
        ("sac", None),
        ("recurrentppo", None),
        ("ppo", "ppo_residual_lqr.yml"),
        ("recurrentppo", "recurrentppo_residual_lqr_settle.yml"),
    ],
)
def test_shipped_payload_hyperparameters_reach_the_trained_model(tmp_path, algo, file):
    """A one-step run with each shipped SlewPayload-v1 file: the saved model holds every algorithm argument,
    the policy its policy_kwargs, run.yaml the residual base and the frame stack."""
    from agents.train import CONFIG_DIR, OWN_KEYS, ZOO_KEYS, _algo_class, _parse, residual_spec

    path = CONFIG_DIR / file if file else None
    hp = load_hyperparams(algo, PAYLOAD, path)
    out = tmp_path / "run"
    train(
        algo,
        PAYLOAD,
        timesteps=1,
        seed=0,
        out=out,
        config=path,
        n_envs=1,
        eval_episodes=1,
        eval_freq=10**9,
        progress=False,
    )
    model = _algo_class(algo).load(str(out / "model.zip"), device="cpu")
    for k, v in ((k, v) for k, v in hp.items() if k not in ZOO_KEYS + OWN_KEYS):
        assert _held(model, k) == pytest.approx(v), (k, _held(model, k), v)
    for k, v in _parse(hp.get("policy_kwargs", "dict()")).items():
        assert model.policy_kwargs[k] == v, k
    run = yaml.safe_load((out / "run.yaml").read_text())
    assert run["residual"] == residual_spec(hp) and run["frame_stack"] == frame_stack_of(hp)
    for k in OWN_KEYS:  # this project's keys act on the training env, and run.yaml records them
        assert run["hyperparams"].get(k) == hp.get(k), k
    d = load_policy(out, env_config_of(PAYLOAD, hp)).model.observation_space.shape[0]
    assert d == frame_stack_of(hp) * 7  # the 7 measured signals of configs/envs/slew_payload.yaml, stacked


def test_every_evaluation_scores_the_same_episodes():
    """The evaluation env restarts the same seeded episodes at each reset (the same draws, the same noise), while
    the training env goes on to new ones."""
    from agents.train import make_env

    hp = load_hyperparams("ppo", PAYLOAD)
    ev, _ = make_env(PAYLOAD, hp, 2, 1_000_000, same_episodes=True)
    tr, _ = make_env(PAYLOAD, hp, 2, 1_000_000)
    runs = []
    for venv in (ev, ev, tr, tr):
        obs = [venv.reset()]
        for _ in range(3):
            venv.step_async(np.full((2, 1), 0.5, np.float32))
            obs.append(venv.step_wait()[0])
        runs.append(np.array(obs))
    assert np.array_equal(runs[0], runs[1])
    assert np.array_equal(runs[0], runs[2])  # the first reset of a seeded env: the same episodes
    assert not np.array_equal(runs[2], runs[3])


def test_settle_vibration_charges_the_tip_after_the_manoeuvre_only():
    """The training reward's extra term: zero up to T0, then -w (dt / T_s) (v(L) / v_s)^2 of the step's tip, with
    the env's scales; observations and dones are the env's own (the same seeds with and without it)."""
    from agents.train import make_env

    hp = load_hyperparams("ppo", PAYLOAD)
    plain, cfg = make_env(PAYLOAD, hp, 2, 5)
    weighted, _ = make_env(PAYLOAD, {**hp, "settle_vibration": 50.0}, 2, 5)
    plain.reset(), weighted.reset()
    v_s, T_s = 0.01 * 3.5, 1.5 * 2 * np.sqrt(1.25 / 2.0)  # 1 % of L; T0_ratio 2 sqrt(psi0 / a_max) at the means
    seen_after = False
    for _ in range(150):
        a = np.full((2, 1), 0.4, np.float32)
        plain.step_async(a), weighted.step_async(a)
        o1, r1, d1, i1 = plain.step_wait()
        o2, r2, d2, i2 = weighted.step_wait()
        assert np.array_equal(o1, o2) and np.array_equal(d1, d2)
        after = np.array([i["t"] > i["T0"] for i in i1])
        tip = np.array([i["tip_v"] for i in i1])
        expected = np.where(after, -50.0 * cfg.control.dt / T_s * (tip / v_s) ** 2, 0.0)
        np.testing.assert_allclose(r2 - r1, expected, rtol=1e-4, atol=1e-6)  # float32 rewards
        seen_after |= after.any()
    assert seen_after
    with pytest.raises(TrainingError, match="settle_vibration = -1"):
        make_env(PAYLOAD, {**hp, "settle_vibration": -1.0}, 1, 0)
