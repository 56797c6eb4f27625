"""Rule and classical baseline policies (agents.policies) and input shapers (agents.shaping)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import cumulative_trapezoid

import rotbeam_env  # noqa: F401  (registers the environments)
from agents.policies import POLICIES, make_policy
from agents.shaping import UNSHAPED, nominal_first_mode, shaped_bangbang, zv, zvd
from rotbeam_env.laws import make_law
from rotbeam_env.simulate import ValidityWarning, simulate

OFF = {"disturbance": {"noise": {}, "impulse_probability": 0.0}}  # no sensor noise, no tip impulse


# -- (1) shapers: residual vibration of a single oscillator ------------------------------------------
def oscillator_state(omega: float, zeta: float, amplitudes, times) -> np.ndarray:
    """(omega0 x, x') at the last impulse of x'' + 2 zeta omega x' + omega^2 x = sum A_i delta(t - t_i),
    from rest, by the exact transition matrix (no shaper formula used); omega0 scales x to a velocity."""
    F = np.array([[0.0, 1.0], [-(omega**2), -2.0 * zeta * omega]])
    s = np.zeros(2)
    t_prev = 0.0
    for A, t in zip(amplitudes, times):
        s = scipy.linalg.expm(F * (t - t_prev)) @ s
        s[1] += A  # an impulse A changes the velocity by A
        t_prev = t
    return s


@pytest.mark.parametrize("omega, zeta", [(13.3, 0.0), (13.3, 0.01), (2 * np.pi * 0.7, 0.1)])
def test_shapers_cancel_the_tuned_mode(omega, zeta):
    for make in (zv, zvd):
        sh = make(omega, zeta)
        assert sum(sh.amplitudes) == pytest.approx(1.0, abs=1e-14)
        assert all(a > 0 for a in sh.amplitudes)
        x, v = oscillator_state(omega, zeta, sh.amplitudes, sh.times)
        # a unit impulse leaves |(omega x, x')| = 1 just after it: the shaped train leaves ~0
        assert np.hypot(omega * x, v) < 1e-10, (sh.name, x, v)
    # the check can fail: a single impulse (no shaping) leaves the full unit amplitude
    x, v = oscillator_state(omega, zeta, UNSHAPED.amplitudes, UNSHAPED.times)
    assert np.hypot(omega * x, v) == pytest.approx(1.0)


@pytest.mark.parametrize("zeta", [0.0, 0.05])
def test_zvd_is_insensitive_to_the_frequency_and_zv_is_not(zeta):
    """d(residual state)/d omega at the tuned frequency: ~0 for ZVD (its defining constraint), O(1) for ZV."""
    omega = 13.3

    def slope(sh):
        h = 1e-4 * omega
        sp = oscillator_state(omega + h, zeta, sh.amplitudes, sh.times) * [omega, 1.0]
        sm = oscillator_state(omega - h, zeta, sh.amplitudes, sh.times) * [omega, 1.0]
        return np.linalg.norm(sp - sm) / (2 * h) * omega  # relative frequency error -> residual per unit impulse

    assert slope(zvd(omega, zeta)) < 1e-6
    assert slope(zv(omega, zeta)) > 0.5  # ZV: about pi/2 per unit relative error


# -- (2) the shaped profile --------------------------------------------------------------------------
@pytest.mark.parametrize("shaper", [UNSHAPED, zv(13.3, 0.01), zvd(13.3, 0.01)], ids=["none", "zv", "zvd"])
def test_shaped_profile_is_rest_to_rest(shaper):
    psi0, T0 = 0.3, 1.5
    law = shaped_bangbang(psi0, T0, shaper)
    t = np.linspace(0.0, T0 + 0.3, 360_001)
    psi, rate, acc = (x[:, 0] for x in law.evaluate(t[:, None]))
    a = 4.0 * psi0 / (T0 - shaper.duration) ** 2
    assert np.abs(acc).max() <= a * (1 + 1e-12)
    assert np.all(acc[t > T0] == 0.0)
    rate_num = cumulative_trapezoid(acc, t, initial=0.0)  # integrate the acceleration twice
    psi_num = cumulative_trapezoid(rate_num, t, initial=0.0)
    end = np.searchsorted(t, T0)
    h = t[1] - t[0]
    assert abs(rate_num[end]) < 10 * a * h  # jumps of acc cost O(a h) to the trapezoidal rule
    assert psi_num[end] == pytest.approx(psi0, abs=10 * a * h * T0)
    assert psi_num[-1] == pytest.approx(psi0, abs=10 * a * h * T0)  # and it stays there
    np.testing.assert_allclose(psi_num, psi, atol=10 * a * h * T0)  # the closed form agrees
    np.testing.assert_allclose(rate_num, rate, atol=10 * a * h)
    # the shaped acceleration is the base bang-bang convolved with the impulses
    Tb = T0 - shaper.duration
    base = lambda s: a * ((s >= 0) * 1.0 - 2.0 * (s >= Tb / 2) + (s >= Tb))  # noqa: E731
    conv = sum(A * base(t - ti) for A, ti in zip(shaper.amplitudes, shaper.times))
    mismatch = np.abs(conv - acc) > 1e-9
    assert mismatch.mean() < 1e-4  # only at the switching instants themselves (one-sidedness)


# -- (3) rule policies through the environment = the simulator with the same law ---------------------
def rollout(env, policy, steps, params=None):
    obs, info = env.reset(seed=0, options={"params": params or {}})
    rows = []
    for _ in range(steps):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        rows.append((info["t"], info["tip_v"], info["psi"], info["psi_dot"]))
        if terminated or truncated:
            break
    return info, np.array(rows).T


def direct(env, law, info, t_end):
    cfg = env.unwrapped.config
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidityWarning)
        return simulate(
            cfg.plant,
            law,
            t_end,
            dt_out=cfg.control.dt,
            k_v=info["hub.k_v"],
            k_theta=info["hub.k_theta"],
            alpha=info["beam.clamp_angle"],
        )


def test_eq38_policy_reproduces_the_simulator():
    """Eq. 38 is piecewise constant on the control grid (switches at 2 s and 4 s), so the ZOH holds it
    exactly and the two integrations differ only by the end-of-step solve (rtol 1e-6, relative);
    measured 6.5e-9 of the peak tip deflection. Tolerance 1e-6 of the peak: the solve tolerance."""
    env = gym.make("rotbeam_env/Eq38-v0")
    policy = make_policy("eq38", env)
    info, (t, tip, psi, rate) = rollout(env, policy, 250)  # 2.5 s: through the switch at 2 s
    sim = direct(env, make_law("eq38", A=info["task.A"]), info, t[-1])
    np.testing.assert_allclose(sim.t[1:], t, atol=1e-12)
    peak = np.abs(sim.tip_v).max()
    assert peak > 0
    np.testing.assert_allclose(tip, sim.tip_v[1:, 0], rtol=0, atol=1e-6 * peak)
    np.testing.assert_allclose(rate, sim.psi_dot[1:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(psi, sim.psi[1:, 0], rtol=0, atol=1e-9)


def test_eq39_policy_reproduces_the_simulator():
    """Eq. 39 is smooth: the env holds its interval-mean acceleration, an O(dt^2) approximation of it.
    Measured on the nominal SlewFlexible plant (dt 20 ms): 4.5e-6 of the peak tip deflection. The
    rate is exact at the interval ends (up to the float32 observation); the angle is the trapezoidal
    rule of the rate, within T0 dt^2 max|psi'''| / 12. Tolerance on the tip 2e-5 of the peak: the
    hold's relative acceleration error (pi dt / T0)^2 / 24 = 7e-5 bounds it, measured 4x below."""
    env = gym.make("rotbeam_env/SlewFlexible-v0", config=OFF)
    policy = make_policy("eq39", env)
    info, (t, tip, psi, rate) = rollout(env, policy, 10_000)  # full episode, T0 + settle
    psi0, T0 = info["task.psi0"], info["task.T0"]
    sim = direct(env, make_law("eq39", psi0=psi0, T0=T0), info, t[-1])
    peak = np.abs(sim.tip_v).max()
    np.testing.assert_allclose(tip, sim.tip_v[1:, 0], rtol=0, atol=2e-5 * peak)
    np.testing.assert_allclose(rate, sim.psi_dot[1:, 0], rtol=0, atol=1e-6 * 2 * psi0 / T0)
    jerk = psi0 * np.pi**3 / (2 * T0**3) * 1.8  # max |-sin a + 2 sin 2a| = 1.76
    dt = env.unwrapped.config.control.dt
    np.testing.assert_allclose(psi, sim.psi[1:, 0], rtol=0, atol=T0 * dt**2 * jerk / 12)
    assert abs(info["psi"] - psi0) < T0 * dt**2 * jerk / 12 and abs(info["psi_dot"]) < 1e-6


# -- (4) the shaper works on the beam ----------------------------------------------------------------
def test_zvd_leaves_less_residual_vibration_than_bangbang():
    env = gym.make("rotbeam_env/SlewFlexible-v0", config=OFF)
    rms = {}
    for name in ("bangbang", "zvd"):
        info, _ = rollout(env, make_policy(name, env), 10_000)
        assert not info["diverged"]
        rms[name] = env.unwrapped.metrics()["residual_rms"]
        assert env.unwrapped.metrics()["final_rate_error"] < 1e-6
    assert rms["bangbang"] > 0
    assert rms["zvd"] < 0.5 * rms["bangbang"], rms  # measured: 9.5e-4 m against 1.9e-2 m


def test_shapers_tuned_on_the_envs_first_frequency():
    env = gym.make("rotbeam_env/SlewFlexible-v0", config=OFF)
    omega, zeta = nominal_first_mode(env.unwrapped.config)
    assert omega == pytest.approx(env.unwrapped.core.w1, rel=1e-12)
    assert zeta == env.unwrapped.config.plant.damping.zeta[0]
    p = make_policy("zvd", env)
    assert p.shaper.duration == pytest.approx(2 * np.pi / (omega * np.sqrt(1 - zeta**2)), rel=1e-12)


# -- the predict contract ----------------------------------------------------------------------------
def test_predict_single_and_batch():
    env = gym.make("rotbeam_env/SlewFlexible-v0")
    obs, _ = env.reset(seed=1)
    batch = np.stack([obs, obs * np.array([1, 1, 0.5, 1, 1, 1, 1, 1, 1], np.float32)])
    for name in POLICIES[1:]:
        p = make_policy(name, env)
        a, state = p.predict(obs, state=None, episode_start=np.array([True]), deterministic=True)
        assert a.shape == (1,) and a.dtype == np.float32 and (state is None or name == "lqr")  # lqr: its filter
        b, _ = p.predict(batch)
        assert b.shape == (2, 1) and b.dtype == np.float32 and np.all(np.abs(b) <= 1)
        assert b[0, 0] == a[0]
    # after the manoeuvre every rule policy holds the hub still
    late = obs.copy()
    late[2] = -0.5
    assert all(make_policy(n, env).predict(late)[0][0] == 0.0 for n in POLICIES[1:] if n != "lqr")  # lqr: feedback


# -- (5) bad input -----------------------------------------------------------------------------------
def test_bad_input():
    env = gym.make("rotbeam_env/SlewFlexible-v0")
    with pytest.raises(ValueError, match="unknown policy 'pid'.*eq38, eq39, cycloidal, bangbang, zv, zvd"):
        make_policy("pid", env)
    with pytest.raises(ValueError, match="policy 'eq38' is for the 'eq38' task.*'slew'"):
        make_policy("eq38", env)
    eq38 = gym.make("rotbeam_env/Eq38-v0")
    with pytest.raises(ValueError, match="policy 'zvd' is for the 'slew' task.*'eq38'"):
        make_policy("zvd", eq38)
    p = make_policy("zv", env)
    obs, _ = env.reset(seed=0)
    for bad in (obs[:5], np.stack([obs] * 2)[None], np.zeros((2, 10))):
        with pytest.raises(ValueError, match=r"observation has shape .*expected \(9,\) or \(N, 9\)"):
            p.predict(bad)
    nan = obs.copy()
    nan[7] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        p.predict(nan)
