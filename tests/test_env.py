"""The Gymnasium environments: API conformance, determinism, batching, limits, bad input."""
from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import rotbeam_env
from rotbeam_env.envs.core import MEASURED
from rotbeam_env.envs.config import ConfigError, load_env_config

FLEX = "rotbeam_env/SlewFlexible-v0"
QUIET = {"disturbance": {"noise": {}, "impulse_probability": 0.0}}


@pytest.mark.parametrize("env_id", sorted(rotbeam_env.envs.registration.ENVS))
def test_check_env(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == env.unwrapped.config.max_episode_steps


def test_module_prefixed_id():
    env = gym.make("rotbeam_env:rotbeam_env/SlewFlexible-v0")
    assert env.unwrapped.config.task.kind == "slew"


def _rollout(env, seed, n, actions_seed=0):
    rng = np.random.default_rng(actions_seed)
    obs, info = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-0.5, 0.5, size=(1,)).astype(np.float32))
        out.append(np.append(obs, r))
        if term or trunc:
            break
    return np.concatenate(out), info


def test_seeded_determinism():
    a, ia = _rollout(gym.make(FLEX), 3, 20)
    b, ib = _rollout(gym.make(FLEX), 3, 20)
    c, ic = _rollout(gym.make(FLEX), 4, 20)
    assert np.array_equal(a, b) and ia == ib
    assert ia["task.psi0"] != ic["task.psi0"]  # another seed draws another task


def test_reset_draws_and_echoes_parameters():
    env = gym.make(FLEX)
    draws = [env.reset(seed=s)[1] for s in range(40)]
    E1 = np.array([d["section.material.E1"] for d in draws])
    T0 = np.array([d["task.T0"] for d in draws])
    cfg = env.unwrapped.config
    lo, hi = cfg.support("task.T0")
    assert np.all((T0 >= lo) & (T0 <= hi)) and T0.std() > 0
    # E1 gamma with delta 0.05 about the ply's E1: the sample mean within 4 standard errors
    m = cfg.mean("section.material.E1")
    assert abs(E1.mean() - m) < 4 * 0.05 * m / np.sqrt(E1.size) and E1.std() > 0


def test_exact_params_change_the_plant():
    """A stiffer ply raises the first frequency: the tip rings faster under the same hub motion."""
    def zero_crossings(E1):
        env = gym.make(FLEX, config=QUIET)
        obs, info = env.reset(seed=0, options={"params": {"section.material.E1": E1, "task.T0": 1.5, "task.psi0": 0.3}})
        assert info["section.material.E1"] == E1
        env.step(np.array([1.0], np.float32))  # one kick, then coast
        v = []
        for _ in range(60):
            obs, *_ , info = env.step(np.array([0.0], np.float32))
            v.append(info["tip_v"])
        v = np.array(v) - np.mean(v)
        return np.sum(np.diff(np.sign(v)) != 0)
    assert zero_crossings(200e9) > zero_crossings(100e9)


def test_pickle_round_trip():
    env = gym.make(FLEX)
    env.reset(seed=1)
    env.step(np.array([0.3], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    a = env.step(np.array([-0.2], np.float32))
    b = clone.step(np.array([-0.2], np.float32))
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_equals_single_envs(mode):
    """gym.make_vec (native, one batched integrator) equals SyncVectorEnv of singles, through resets."""
    n, steps = 3, 12
    native = gym.make_vec(FLEX, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=5,
                          autoreset_mode=mode)
    sync = SyncVectorEnv([lambda: gym.make(FLEX, max_episode_steps=5) for _ in range(n)], autoreset_mode=mode)
    assert native.metadata["autoreset_mode"] == mode
    o1, i1 = native.reset(seed=7)
    o2, i2 = sync.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        a = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        r1 = native.step(a)
        r2 = sync.step(a)
        np.testing.assert_allclose(r1[0], r2[0], rtol=1e-5, atol=1e-6)  # float32 observations
        np.testing.assert_allclose(r1[1], r2[1], rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(r1[2], r2[2])
        np.testing.assert_array_equal(r1[3], r2[3])
        np.testing.assert_allclose(r1[4]["tip_v"], r2[4]["tip_v"], rtol=1e-9, atol=1e-15)
        np.testing.assert_array_equal(r1[4]["task.T0"], r2[4]["task.T0"])


def test_observations_stay_in_space_over_long_random_rollouts():
    env = gym.make(FLEX)
    space = env.observation_space
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        done = False
        while not done:
            assert space.contains(obs), obs
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            assert np.isfinite(r)
            done = term or trunc
        assert space.contains(obs)


def test_observation_scaling_is_order_one_on_a_rule_manoeuvre():
    """Under a bang-bang slew at the nominal task, every measured signal peaks between 0.05 and 20."""
    env = gym.make(FLEX, config=QUIET)
    obs, info = env.reset(seed=0, options={"params": {"task.psi0": 0.3, "task.T0": 1.5}})
    cfg = env.unwrapped.config
    a = 4 * 0.3 / 1.5**2 / cfg.control.max_accel
    peaks = np.abs(obs)
    for k in range(cfg.max_episode_steps):
        t = k * cfg.control.dt
        act = a if t < 0.75 else (-a if t < 1.5 else 0.0)
        obs, *_ = env.step(np.array([act], np.float32))
        peaks = np.maximum(peaks, np.abs(obs))
    for name, p in zip(MEASURED, peaks):
        if name != "last_action":
            assert 0.05 < p < 20, (name, p)


def test_forced_divergence_ends_the_episode_with_the_flag():
    env = gym.make(FLEX, config={"control": {"max_accel": 500.0}, **QUIET})
    env.reset(seed=0)
    for k in range(200):
        obs, r, term, trunc, info = env.step(np.array([1.0 if (k // 10) % 2 == 0 else -1.0], np.float32))
        if term:
            break
    assert term and info["diverged"] and not info["valid"]
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    assert r < -50  # the divergence penalty


def test_validity_flag_on_a_large_slew():
    env = gym.make(FLEX, config=QUIET)
    env.reset(seed=0, options={"params": {"task.psi0": 0.3, "task.T0": 1.5}})
    for _ in range(30):
        *_, info = env.step(np.array([1.0], np.float32))
    assert info["valid"] == (info["peak_tip_deflection"] <= 0.01 * 3.5 and abs(info["tip_v"]) <= 0.035) or not info["valid"]
    env.reset(seed=0, options={"params": {"task.psi0": 0.3, "task.T0": 1.5}})
    *_, info = env.step(np.array([0.0], np.float32))
    assert info["valid"]


def test_impulse_disturbance_excites_the_beam_at_rest():
    cfg = {"disturbance": {"noise": {}, "impulse_probability": 1.0, "impulse": 0.05}}
    env = gym.make(FLEX, config=cfg)
    env.reset(seed=2)
    peak = 0.0
    for _ in range(env.spec.max_episode_steps):
        *_, info = env.step(np.array([0.0], np.float32))  # the hub never moves
        peak = max(peak, abs(info["tip_v"]))
    assert peak > 1e-4


# -- bad input ---------------------------------------------------------------------------------

def test_step_before_reset():
    env = gym.make(FLEX, disable_env_checker=True)
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.unwrapped.step(np.array([0.0], np.float32))


@pytest.mark.parametrize("action, word", [
    (np.array([np.nan], np.float32), "finite"),
    (np.array([np.inf], np.float32), "finite"),
    (np.zeros(3, np.float32), "shape"),
])
def test_bad_actions(action, word):
    env = gym.make(FLEX)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=word):
        env.unwrapped.step(action)


@pytest.mark.parametrize("options, word", [
    ({"params": {"nonsense": 1.0}}, "unknown parameter"),
    ({"params": {"task.T0": -1.0}}, "> 0"),
    ({"params": {"task.T0": 10.0}}, "T0 must be"),
    ({"params": {"hub.k_v": float("nan")}}, "finite"),
    ({"seedling": 1}, "unknown key"),
])
def test_bad_reset_options(options, word):
    env = gym.make(FLEX)
    with pytest.raises(ValueError, match=word):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize("config, word", [
    ({"control": {"dt": -0.01}}, "control.dt"),
    ({"control": {"dt": 0.02, "record_dt": 0.015}}, "record_dt"),
    ({"randomize": {"beam.elements": {"law": "gamma", "delta": 0.1}}}, "beam.elements"),
    ({"randomize": {"hub.k_v": {"law": "gamma", "delta": 0.9}}}, "delta"),
    ({"reward": {"vibration": -1}}, "reward.vibration"),
    ({"limits": {"max_deflection": 0.001}}, "max_deflection"),
    ({"observation": "pixels"}, "observation"),
    ({"bogus": 1}, "unknown key"),
])
def test_bad_env_config(config, word):
    with pytest.raises(ConfigError, match=word):
        gym.make(FLEX, config=config)


def test_bad_vector_arguments():
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec(FLEX, num_envs=0, vectorization_mode="vector_entry_point")
    envs = gym.make_vec(FLEX, num_envs=2, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        envs.step(np.zeros((3, 1), np.float32))


def test_env_config_round_trip():
    cfg = load_env_config("slew_flexible")
    from rotbeam_env.envs.config import EnvConfig

    assert EnvConfig.from_dict(cfg.to_dict()) == cfg


def test_flexible_arm_solve_tolerance_is_small_against_its_step_error():
    """SlewFlexible-v0 solves each step to rtol 1e-4, not 1e-6 (README "Environments"): that must
    stay far inside the 20 ms step's own truncation error. Eight quiet episodes of random actions
    at 0.3 of the range: the preset against a solve to 1e-7 on the same step (the solve's error)
    and against 5 ms substeps (the step's error)."""
    import dataclasses

    from rotbeam_env.envs.vector_env import RotbeamVectorEnv

    base = load_env_config("slew_flexible", QUIET)
    assert base.plant.integrator.rtol == 1e-4

    def tips(dt, rtol):
        p = base.plant
        cfg = dataclasses.replace(base, plant=dataclasses.replace(p, integrator=dataclasses.replace(
            p.integrator, dt=dt, rtol=rtol)))
        envs = RotbeamVectorEnv(8, config=cfg)
        envs.reset(seed=40)
        out = []
        for a in 0.3 * np.random.default_rng(41).uniform(-1.0, 1.0, (120, 8, 1)):
            out.append(envs.step(a.astype(np.float32))[4]["tip_v"].copy())
        assert envs.core.plant.stepper.stats.retries == 0
        return np.array(out)

    preset, tight, fine = tips(0.02, 1e-4), tips(0.02, 1e-7), tips(0.005, 1e-7)
    peak = np.abs(fine).max(0)
    solve = (np.abs(preset - tight).max(0) / peak).max()
    step = (np.abs(tight - fine).max(0) / peak).max()
    assert step > 1e-3  # the comparison means something: the 20 ms step is visibly inexact
    assert solve < 0.02 * step, (solve, step)
