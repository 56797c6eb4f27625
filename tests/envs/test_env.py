"""The Gymnasium environments: API conformance, determinism, batching, limits, bad input."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import rotbeam_env
from rotbeam_env.envs.config import ConfigError, load_env_config
from rotbeam_env.envs.core import MEASURED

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
            obs, *_, info = env.step(np.array([0.0], np.float32))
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
    native = gym.make_vec(
        FLEX, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=5, autoreset_mode=mode
    )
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
    """Bang-bang slew of the nominal task, noise off: each entry is its physical signal over the scale of
    the environment's documentation, and the peaks are the ones the mechanics predicts.

    Hub (an exact double integrator): the error starts at psi0 (entry 1), the rate peaks at u t1 with
    t1 = 38 intervals of +u (t < 0.75 s), u = 4 psi0 / T0^2 (entry 2 t1 / T0). Beam: the hub acceleration
    u loads it by rhoA u (R0 + x); its static tip deflection is v_qs = rhoA u (R0 L^4/8 + 11 L^5/120) / EI
    and root strain eps_qs = c rhoA u (R0 L^2/2 + L^3/3) / EI. The load switches +u, -2u, +u (at 0, t1,
    T0): a lightly damped first mode peaks between 2 v_qs (the suddenly applied load, before t1; half a
    period is 0.24 s) and (1 + 2 + 1) v_qs = 4 v_qs (all three steps in phase)."""
    from rotbeam_env.config import section_properties

    env = gym.make(FLEX, config=QUIET)
    psi0, T0 = 0.3, 1.5
    obs, info = env.reset(seed=0, options={"params": {"task.psi0": psi0, "task.T0": T0}})
    cfg = env.unwrapped.config
    p, dt = cfg.plant, cfg.control.dt
    L, R0, c = p.beam.length, p.beam.hub_radius, 0.5 * p.section.width
    sec = section_properties(p)
    EI, rhoA = float(np.ravel(sec.EI)[0]), float(np.ravel(sec.rhoA)[0])
    w1 = 1.875104**2 * np.sqrt(EI / (rhoA * L**4))  # Euler-Bernoulli cantilever [rad/s]
    v_s = 0.01 * L  # scales: 1 % of L, v_s w1, the root strain of a tip-loaded cantilever at v_s
    scale = {"tip_v": v_s, "tip_v_dot": v_s * w1, "root_strain": 3 * v_s / L**2 * c}
    u = 4 * psi0 / T0**2  # [rad/s^2]
    a = u / cfg.control.max_accel
    peaks, t1 = np.abs(obs), 0.0
    for k in range(cfg.max_episode_steps):
        t = k * dt
        act = a if t < 0.75 else (-a if t < T0 else 0.0)
        t1 += dt * (t < 0.75)
        obs, _, term, _, info = env.step(np.array([act], np.float32))
        assert not term
        entry = dict(zip(MEASURED, obs))
        assert entry["angle_error"] == pytest.approx((psi0 - info["psi"]) / psi0, rel=1e-5, abs=1e-6)
        assert entry["rate"] == pytest.approx(info["psi_dot"] / (2 * psi0 / T0), rel=1e-5, abs=1e-6)
        assert entry["time_left"] == pytest.approx((T0 - info["t"]) / T0, rel=1e-5, abs=1e-6)
        assert entry["tip_v"] == pytest.approx(info["tip_v"] / scale["tip_v"], rel=1e-5, abs=1e-6)
        assert entry["root_strain"] == pytest.approx(info["root_strain"] / scale["root_strain"], rel=1e-5, abs=1e-6)
        # the scale uses the plant's first frequency (shear, rotary inertia, hub springs: 0.1 % off Euler-Bernoulli)
        assert entry["tip_v_dot"] == pytest.approx(info["tip_v_dot"] / scale["tip_v_dot"], rel=5e-3, abs=1e-6)
        peaks = np.maximum(peaks, np.abs(obs))
    peak = dict(zip(MEASURED, peaks))
    assert peak["angle_error"] == pytest.approx(1.0, rel=1e-6) and peak["target"] == peak["T0"] == pytest.approx(1.0)
    assert peak["rate"] == pytest.approx(u * t1 / (2 * psi0 / T0), rel=1e-5)
    assert peak["last_action"] == pytest.approx(a, rel=1e-6)
    v_qs = rhoA * u / EI * (R0 * L**4 / 8 + 11 * L**5 / 120)
    eps_qs = c * rhoA * u / EI * (R0 * L**2 / 2 + L**3 / 3)
    assert 1.9 * v_qs <= peak["tip_v"] * scale["tip_v"] <= 4.0 * v_qs, (peak["tip_v"] * scale["tip_v"], v_qs)
    assert 1.9 * eps_qs <= peak["root_strain"] * scale["root_strain"] <= 4.0 * eps_qs
    # first mode: after the first step it swings about v_qs with amplitude v_qs (speed w1 v_qs), after the
    # switches with up to 3 v_qs
    assert 0.9 * w1 * v_qs <= peak["tip_v_dot"] * scale["tip_v_dot"] <= 4.0 * w1 * v_qs
    for name in ("tip_v", "root_strain", "tip_v_dot"):  # order one: the scales are those of this manoeuvre
        assert 0.3 < peak[name] < 3.0, (name, peak[name])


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
    """valid <=> max |tip_v| so far <= limits.valid_deflection L, and it stays False once lost.

    Full acceleration for 5 intervals, full braking for 5, then coast: the tip passes 1 % of L,
    then swings back through zero. The manoeuvre lasts T0 = 1.5 s > 0.8 s, so the running peak
    `peak_tip_deflection` (over t <= T0, same recorded instants) is the maximum the flag must use."""
    env = gym.make(FLEX, config=QUIET)
    env.reset(seed=0, options={"params": {"task.psi0": 0.3, "task.T0": 1.5}})
    cfg = env.unwrapped.config
    limit = cfg.limits.valid_deflection * cfg.plant.beam.length  # [m]
    flags, small_after_loss = [], False
    for k in range(40):
        *_, term, _, info = env.step(np.array([1.0 if k < 5 else -1.0 if k < 10 else 0.0], np.float32))
        assert not term and not info["diverged"] and info["t"] <= 1.5
        assert info["valid"] == (info["peak_tip_deflection"] <= limit), (k, info["peak_tip_deflection"])
        small_after_loss |= bool(flags and not flags[-1] and abs(info["tip_v"]) < limit)
        flags.append(bool(info["valid"]))
    assert flags[0] and not flags[-1], "the slew must cross the limit for the test to mean anything"
    assert flags == sorted(flags, reverse=True)  # True ... True False ... False: never regained
    assert small_after_loss  # the tip came back inside the limit while the flag stayed False
    env.reset(seed=0, options={"params": {"task.psi0": 0.3, "task.T0": 1.5}})
    *_, info = env.step(np.array([0.0], np.float32))
    assert info["valid"] and info["peak_tip_deflection"] == 0.0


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


@pytest.mark.parametrize(
    "action, word",
    [
        (np.array([np.nan], np.float32), "finite"),
        (np.array([np.inf], np.float32), "finite"),
        (np.zeros(3, np.float32), "shape"),
    ],
)
def test_bad_actions(action, word):
    env = gym.make(FLEX)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=word):
        env.unwrapped.step(action)


@pytest.mark.parametrize(
    "options, word",
    [
        ({"params": {"nonsense": 1.0}}, "unknown parameter"),
        ({"params": {"task.T0": -1.0}}, "> 0"),
        ({"params": {"task.T0": 10.0}}, "T0 must be"),
        ({"params": {"hub.k_v": float("nan")}}, "finite"),
        ({"seedling": 1}, "unknown key"),
    ],
)
def test_bad_reset_options(options, word):
    env = gym.make(FLEX)
    with pytest.raises(ValueError, match=word):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize(
    "config, word",
    [
        ({"control": {"dt": -0.01}}, "control.dt"),
        ({"control": {"dt": 0.02, "record_dt": 0.015}}, "record_dt"),
        ({"randomize": {"beam.elements": {"law": "gamma", "delta": 0.1}}}, "beam.elements"),
        ({"randomize": {"hub.k_v": {"law": "gamma", "delta": 0.9}}}, "delta"),
        ({"reward": {"vibration": -1}}, "reward.vibration"),
        ({"limits": {"max_deflection": 0.001}}, "max_deflection"),
        ({"observation": "pixels"}, "observation"),
        ({"bogus": 1}, "unknown key"),
    ],
)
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
        cfg = dataclasses.replace(
            base, plant=dataclasses.replace(p, integrator=dataclasses.replace(p.integrator, dt=dt, rtol=rtol))
        )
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
