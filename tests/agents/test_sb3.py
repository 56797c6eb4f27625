"""The Stable-Baselines3 adapter (agents/sb3.py): SB3's env checker, rollout equal to the native vector env, PPO."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from gymnasium.vector import AutoresetMode  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.vec_env import VecEnv  # noqa: E402

from agents.sb3 import RotbeamSB3VecEnv, make_sb3_env  # noqa: E402
from rotbeam_env.envs.registration import ENVS  # noqa: E402
from rotbeam_env.envs.vector_env import RotbeamVectorEnv  # noqa: E402

FAST = "rotbeam_env/SlewFlexible-v0"
N, STEPS, SEED = 3, 5, 11


@pytest.mark.parametrize("env_id", list(ENVS))
def test_sb3_check_env_passes(env_id):
    env = gym.make(env_id)
    try:
        check_env(env, warn=True)
    finally:
        env.close()


def _native(n=N, **kw):
    return gym.make_vec(
        FAST,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        max_episode_steps=STEPS,
        **kw,
    )


def test_adapter_is_a_vecenv_with_single_spaces():
    venv = make_sb3_env(FAST, N, SEED, max_episode_steps=STEPS)
    assert isinstance(venv, VecEnv) and venv.num_envs == N
    native = _native()
    assert venv.observation_space == native.single_observation_space
    assert venv.action_space == native.single_action_space
    assert venv.get_attr("render_mode") == [None] * N
    assert venv.render_mode is None
    assert venv.get_attr("observation_space", 1) == [native.single_observation_space]
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * N
    obs = venv.reset()
    assert obs.shape == (N,) + native.single_observation_space.shape and obs.dtype == np.float32
    metrics = venv.env_method("metrics")
    assert len(metrics) == N and all(isinstance(v, float) for v in metrics[0].values())
    venv.close()


def test_rollout_equals_native_vector_env_through_episode_ends():
    adapter = RotbeamSB3VecEnv(FAST, num_envs=N, seed=SEED, max_episode_steps=STEPS)
    native = _native()
    obs_a = adapter.reset()
    obs_n, info_n = native.reset(seed=SEED)
    np.testing.assert_array_equal(obs_a, obs_n)
    assert adapter.reset_infos[2]["hub.k_v"] == float(info_n["hub.k_v"][2])
    rng = np.random.default_rng(0)
    ends = 0
    for k in range(2 * STEPS + 2):
        actions = rng.uniform(-0.3, 0.3, (N, 1)).astype(np.float32)
        obs_a, rew_a, done_a, infos = adapter.step(actions)
        obs_n, rew_n, term_n, trunc_n, info_n = native.step(actions)
        np.testing.assert_array_equal(obs_a, obs_n)
        np.testing.assert_allclose(rew_a, rew_n, rtol=1e-6)  # SB3 rewards are float32
        np.testing.assert_array_equal(done_a, term_n | trunc_n)
        assert len(infos) == N
        for i in range(N):
            info = infos[i]
            assert all(isinstance(v, (float, bool)) for k_, v in info.items() if k_ != "terminal_observation")
            assert info["TimeLimit.truncated"] == bool(trunc_n[i] and not term_n[i])
            if done_a[i]:
                ends += 1
                assert (k + 1) % STEPS == 0 and info["TimeLimit.truncated"] is True
                np.testing.assert_array_equal(info["terminal_observation"], info_n["final_obs"][i])
                assert not np.array_equal(info["terminal_observation"], obs_a[i])  # obs is the new episode's
                # the ending step's info (not the new episode's); the new one is in reset_infos
                assert info["t"] == pytest.approx(STEPS * native.unwrapped.config.control.dt)
                assert info["peak_tip_deflection"] == float(info_n["final_info"]["peak_tip_deflection"][i])
                assert adapter.reset_infos[i]["t"] == 0.0
                assert adapter.reset_infos[i]["task.T0"] == float(info_n["task.T0"][i])
            else:
                assert "terminal_observation" not in info
                assert info["t"] == float(info_n["t"][i])
    assert ends == 2 * N
    adapter.close()
    native.close()


def test_reset_uses_seed_once_and_existing_vector_env():
    native = RotbeamVectorEnv(
        num_envs=2, preset="slew_flexible", max_episode_steps=STEPS, autoreset_mode=AutoresetMode.SAME_STEP
    )
    adapter = RotbeamSB3VecEnv(native, seed=4)
    first = adapter.reset()
    adapter.seed(4)
    np.testing.assert_array_equal(adapter.reset(), first)  # same seed, same draws
    assert not np.array_equal(adapter.reset(), first)  # the seed is used once
    ref, _ = RotbeamVectorEnv(num_envs=2, preset="slew_flexible").reset(seed=4)
    np.testing.assert_array_equal(first, ref)
    # per-environment options: exact parameters for env 0 only
    adapter.set_options([{"params": {"hub.k_v": 5e9}}, {}])
    adapter.reset()
    assert adapter.reset_infos[0]["hub.k_v"] == 5e9 and adapter.reset_infos[1]["hub.k_v"] != 5e9


def test_rejects_next_step_autoreset():
    with pytest.raises(ValueError, match="autoreset_mode"):
        RotbeamSB3VecEnv(RotbeamVectorEnv(num_envs=2))
    with pytest.raises(ValueError, match="num_envs"):
        RotbeamSB3VecEnv(_native(2), num_envs=3)


def test_termination_is_not_a_time_limit():
    venv = make_sb3_env(FAST, 2, 0, config={"limits": {"max_deflection": 1e-5, "valid_deflection": 1e-6}})
    venv.reset()
    _, rew, done, infos = venv.step(np.ones((2, 1), np.float32))
    assert done.all() and all(i["diverged"] is True for i in infos)
    assert all(i["TimeLimit.truncated"] is False for i in infos)
    assert all("terminal_observation" in i for i in infos)
    assert np.all(rew < -50)


def _tiny_ppo(seed: int) -> PPO:
    venv = make_sb3_env(FAST, 2, seed, max_episode_steps=10)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, seed=seed, device="cpu")
    model.learn(32)  # one rollout of 16 steps x 2 envs, through an episode end (10 steps)
    return model


def _parameters(model: PPO) -> np.ndarray:
    return np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])


def test_tiny_ppo_learns_on_the_environment_s_own_transitions():
    """PPO's rollout holds the env's observations for the actions it took (replayed here on a fresh
    adapter: the same seeds, the same clipping to the action space, the same reset at the episode end),
    its update changes the policy, and a run is reproducible from its seed."""
    before = _parameters(PPO("MlpPolicy", make_sb3_env(FAST, 2, 0, max_episode_steps=10), seed=0, device="cpu"))
    model = _tiny_ppo(0)
    assert model.num_timesteps == 32
    buf = model.rollout_buffer
    if buf.generator_ready:  # the update flattened the buffer to (n_envs * n_steps, ...), env-major
        observations, actions = (
            a.reshape(2, buf.buffer_size, -1).swapaxes(0, 1) for a in (buf.observations, buf.actions)
        )
    else:
        observations, actions = buf.observations, buf.actions
    replay = make_sb3_env(FAST, 2, 0, max_episode_steps=10)
    obs, ends = replay.reset(), 0
    space = replay.action_space
    for k in range(buf.buffer_size):
        np.testing.assert_array_equal(obs, observations[k], err_msg=f"step {k}")
        assert np.array_equal(buf.episode_starts[k], np.full(2, k in (0, 10)))  # SB3's flags of the env's dones
        obs, _, done, _ = replay.step(np.clip(actions[k], space.low, space.high))
        ends += int(done.sum())
    assert ends == 2  # both episodes were truncated at 10 steps
    after = _parameters(model)
    assert not np.allclose(after, before)  # the gradient step moved the policy
    np.testing.assert_array_equal(after, _parameters(_tiny_ppo(0)))
    assert not np.array_equal(after, _parameters(_tiny_ppo(1)))
