"""rotbeam_env/SlewPayload-v1 and what it added to every environment: the manoeuvre time tied to the
slew (task.T0_ratio), the payload drawn per reset and not observed, the selectable sensors, the
co-rotational validity flag, and the settling-time and strain-violation metrics.

Expected values are closed forms (the Euler-Bernoulli tip-mass frequency equation, the bang-bang
minimum time), hand counts on constructed records, or the equality of two paths (vector and single
environments, the compiled bookkeeping and the numpy one). The co-rotational plant runs on the numpy
path; the tests that would compile the step set ROTBEAM_KERNEL=numpy.
"""

from __future__ import annotations

import copy
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import SyncVectorEnv
from scipy.optimize import brentq

import rotbeam_env  # noqa: F401  (registers the ids)
from rotbeam_env.config import ConfigError, apply_overrides
from rotbeam_env.envs import kernels as kernels_env
from rotbeam_env.envs.config import load_env_config
from rotbeam_env.envs.core import METRICS, Core
from rotbeam_env.fem.modal import modal_system
from rotbeam_env.simulate import model_from_config, springs

ID = "rotbeam_env/SlewPayload-v1"


@pytest.fixture(autouse=True)
def _numpy_path(monkeypatch):
    monkeypatch.setenv("ROTBEAM_KERNEL", "numpy")  # (the co-rotational model runs there; nothing compiles)


# ------------------------------------------------------------------------------------ API conformance
def test_check_env_gymnasium_and_sb3():
    env = gym.make(ID)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == env.unwrapped.config.max_episode_steps
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3.check_env(gym.make(ID).unwrapped, warn=True)


def test_observation_is_the_selected_sensors_only():
    env = gym.make(ID)
    cfg = env.unwrapped.config
    assert "tip_v" not in cfg.signals and "tip_v_dot" not in cfg.signals and "root_strain" in cfg.signals
    assert env.observation_space.shape == (len(cfg.signals),)


# ---------------------------------------------------------------------------------- the drawn payload
def test_payload_drawn_per_reset_inside_its_range_and_echoed():
    env = gym.make(ID)
    cfg = env.unwrapped.config
    lo, hi = cfg.support("payload.mass")
    assert (lo, hi) == (0.0, pytest.approx(0.4))
    infos = [env.reset(seed=s)[1] for s in range(30)]
    m = np.array([i["payload.mass"] for i in infos])
    J = np.array([i["payload.inertia"] for i in infos])
    assert np.all((m >= lo) & (m <= hi)) and np.unique(m).size == m.size
    np.testing.assert_allclose(J, m * cfg.payload_gyration**2, rtol=1e-15)  # a body of fixed size
    # the uniform law's mean and spread (std (hi - lo) / sqrt(12)): within 4 standard errors
    assert abs(m.mean() - 0.2) < 4 * 0.4 / math.sqrt(12 * m.size)


def test_payload_set_exactly_and_it_changes_the_plant():
    env = gym.make(ID)
    _, info = env.reset(seed=0, options={"params": {"payload.mass": 0.31}})
    assert info["payload.mass"] == 0.31 and info["payload.inertia"] == pytest.approx(0.31 * 0.035**2, rel=1e-15)
    w_heavy = env.unwrapped.core.plant.omega1[0]
    env.reset(seed=0, options={"params": {"payload.mass": 0.0}})
    assert env.unwrapped.core.plant.omega1[0] > 1.5 * w_heavy
    with pytest.raises(ValueError, match="payload.inertia"):  # it follows the mass
        env.reset(seed=0, options={"params": {"payload.inertia": 1e-3}})
    with pytest.raises(ValueError, match=">= 0"):
        env.reset(seed=0, options={"params": {"payload.mass": -0.1}})


def test_payload_is_not_observed():
    """Same seed, two payloads: the first observation is the same (noise included), later ones differ
    (through the root strain gauge only)."""

    def run(mass):
        env = gym.make(ID)
        obs, _ = env.reset(seed=4, options={"params": {"payload.mass": mass, "task.psi0": 1.0, "task.T0_ratio": 1.4}})
        out = [obs]
        for _ in range(5):
            out.append(env.step(np.array([0.8], np.float32))[0])
        return np.array(out)

    light, heavy = run(0.02), run(0.38)
    np.testing.assert_array_equal(light[0], heavy[0])
    assert not np.allclose(light[1:], heavy[1:])


def test_first_frequency_ratio_over_the_payload_range():
    """fem.modal's first frequency at the two ends of the payload range, against the clamped
    Euler-Bernoulli beam with a tip body (mass ratio mu, inertia ratio j):
    1 + cos l cosh l + mu l (cos l sinh l - sin l cosh l) - j l^3 (cosh l sin l + sinh l cos l)
    + mu j l^4 (1 - cos l cosh l) = 0, omega = l^2 sqrt(EI / (rhoA L^4)): the ratio omega(0)/omega(m_max)
    = (l_0 / l_max)^2. The arm is slender (L/h = 350) and its hub springs stiff, so the two agree closely."""
    cfg = load_env_config("slew_payload")
    k, L = cfg.payload_gyration, cfg.plant.beam.length
    omega, lam = [], []
    for m in cfg.support("payload.mass"):
        plant = apply_overrides(cfg.plant, [f"payload.mass={m!r}", f"payload.inertia={m * k * k!r}"])
        model = model_from_config(plant)
        kv, kt = springs(plant, model)
        omega.append(modal_system(model, kv, kt, plant.beam.clamp_angle, (0.01, 0.01)).omega[0, 0])
        rhoA = float(model_from_config(apply_overrides(plant, ["payload.mass=0.0"])).rhoA[0])
        mu, j = m / (rhoA * L), m * k * k / (rhoA * L**3)

        def f(x, mu=mu, j=j):
            c, s, ch, sh = math.cos(x), math.sin(x), math.cosh(x), math.sinh(x)
            return 1 + c * ch + mu * x * (c * sh - s * ch) - j * x**3 * (ch * s + sh * c) + mu * j * x**4 * (1 - c * ch)

        grid = np.linspace(0.3, 2.5, 221)
        i = next(i for i in range(grid.size - 1) if f(grid[i]) * f(grid[i + 1]) < 0)
        lam.append(brentq(f, grid[i], grid[i + 1], xtol=1e-14))
    ratio = omega[0] / omega[1]
    assert ratio >= 1.6
    assert ratio == pytest.approx((lam[0] / lam[1]) ** 2, rel=2e-3)


# ------------------------------------------------------------------------------ the manoeuvre time
def test_T0_is_tied_to_the_bang_bang_minimum_time_on_every_draw():
    env = gym.make(ID)
    cfg = env.unwrapped.config
    a = cfg.control.max_accel
    for s in range(40):
        _, info = env.reset(seed=s)
        t_min = 2.0 * math.sqrt(info["task.psi0"] / a)
        assert info["T0"] == info["task.T0"] == pytest.approx(info["task.T0_ratio"] * t_min, rel=1e-14)
        assert 1.2 * t_min * (1 - 1e-12) <= info["T0"] <= 1.8 * t_min * (1 + 1e-12)
        assert 0.5 * (1 - 1e-12) <= info["task.psi0"] <= 2.0 * (1 + 1e-12)
    assert cfg.manoeuvre_time_max == pytest.approx(1.8 * 2.0 * math.sqrt(2.0 / a))
    assert cfg.episode_time == pytest.approx(cfg.manoeuvre_time_max + cfg.settle)


@pytest.mark.parametrize(
    "change, word",
    [
        ({"task": {"T0_ratio": 0.9}}, "task.T0_ratio = 0.9"),
        ({"randomize": {"task.T0_ratio": {"law": "uniform", "delta": 0.3}}}, "must stay >= 1"),
        ({"randomize": {"task.T0": {"law": "uniform", "delta": 0.1}}}, "follows task.T0_ratio"),
        ({"task": {"kind": "eq38", "T0_ratio": 1.5}, "randomize": {}}, "only the slew task"),
        ({"observation": {"signals": ["angle_error", "pixels"]}}, "observation.signals"),
        (
            {"observation": {"signals": ["rate"], "mode": "measured"}, "disturbance": {"noise": {"tip_accel": 0.1}}},
            "tip_accel",
        ),
        ({"payload_gyration": -0.1}, "payload_gyration"),
    ],
)
def test_bad_configs_are_refused_by_name(change, word):
    with pytest.raises(ConfigError, match=word.replace(".", r"\.")):
        load_env_config("slew_payload", change)


def test_reset_params_validate_the_ratio():
    env = gym.make(ID)
    with pytest.raises(ValueError, match=">= 1"):
        env.reset(seed=0, options={"params": {"task.T0_ratio": 0.95}})
    with pytest.raises(ValueError, match="T0 must be"):  # longer than the episode allows
        env.reset(seed=0, options={"params": {"task.T0_ratio": 1.8, "task.psi0": 3.0}})
    with pytest.raises(ValueError, match="cannot be set"):
        env.reset(seed=0, options={"params": {"task.T0": 2.0}})


def test_config_round_trip():
    from rotbeam_env.envs.config import EnvConfig

    cfg = load_env_config("slew_payload")
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg


# -------------------------------------------------------------------------------------- batching
def test_vector_env_equals_single_envs_through_resets():
    n, steps = 3, 9
    native = gym.make_vec(ID, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=4)
    sync = SyncVectorEnv([lambda: gym.make(ID, max_episode_steps=4) for _ in range(n)])
    o1, i1 = native.reset(seed=11)
    o2, i2 = sync.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(i1["payload.mass"], i2["payload.mass"])
    rng = np.random.default_rng(1)
    for _ in range(steps):
        a = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        r1, r2 = native.step(a), sync.step(a)
        np.testing.assert_allclose(r1[0], r2[0], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(r1[1], r2[1], rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(r1[3], r2[3])
        np.testing.assert_array_equal(r1[4]["payload.mass"], r2[4]["payload.mass"])
        np.testing.assert_allclose(r1[4]["root_strain"], r2[4]["root_strain"], rtol=1e-9, atol=1e-15)


# ------------------------------------------------------------------------------ the tip accelerometer
def test_tip_accelerometer_is_the_difference_of_the_tip_rate():
    """With record_dt = dt the accelerometer is (tip_v_dot(t) - tip_v_dot(t - dt)) / dt, scaled by
    1 % of L times omega_1^2; selected after the measured signals, in the order given."""
    env = gym.make(
        ID,
        config={
            "control": {"dt": 0.02, "max_accel": 2.0, "record_dt": 0.02},
            "observation": {"signals": ["tip_accel", "angle_error"]},
            "disturbance": {"noise": {}},
        },
    )
    core = env.unwrapped.core
    obs, info = env.reset(seed=0, options={"params": {"payload.mass": 0.1}})
    assert obs.shape == (2,) and obs[0] == 0.0
    prev = info["tip_v_dot"]
    for a in (1.0, 1.0, -0.5, 0.3):
        obs, *_, info = env.step(np.array([a], np.float32))
        acc = (info["tip_v_dot"] - prev) / 0.02
        assert info["tip_accel"] == pytest.approx(acc, rel=1e-12, abs=1e-15)
        assert obs[0] == pytest.approx(np.float32(acc / core.adot_s), rel=1e-6)
        assert obs[1] == pytest.approx((info["target"] - info["psi"]) / core.psi_s, rel=1e-6)
        prev = info["tip_v_dot"]
    assert abs(info["tip_accel"]) > 0


def test_observe_kernel_equals_numpy_with_the_accelerometer_and_a_selection():
    """kernels_env.observe (called directly: only it compiles) against Core.observe's numpy branch,
    with noise on the accelerometer's extra column and a column selection."""
    cfg = load_env_config(
        "slew_flexible",
        {
            "observation": {"signals": ["root_strain", "tip_accel", "rate"]},
            "disturbance": {"noise": {"tip_accel": 0.05, "rate": 0.01}},
        },
    )
    core = Core(cfg, 4)
    rngs = [np.random.default_rng(30 + i) for i in range(4)]
    core.reset(np.arange(4), rngs)
    for a in np.random.default_rng(2).uniform(-1, 1, (6, 4)):
        core.step(a)
    idx = np.array([0, 2, 3])
    ref = core.observe(copy.deepcopy(rngs), idx)
    noise = np.array([copy.deepcopy(rngs)[i].standard_normal(core._noise_cols.size) for i in idx])
    full = np.empty((idx.size, core._row_size), np.float32)
    kernels_env.observe(
        idx,
        core.target,
        core.plant.psi,
        core.plant.omega,
        core.T0,
        core.t,
        core.signals,
        core._signal_scales,
        core._obs_task,
        core.last_action,
        core.psi_s,
        core.rate_s,
        core.T_s,
        core._noise_cols,
        core._noise_std,
        noise,
        core._extra_entries(),
        float(cfg.limits.observation_bound),
        full,
    )
    assert ref.shape == (3, 3)
    np.testing.assert_array_equal(full[:, core._cols], ref)


# ------------------------------------------------------------------------------------- the metrics
def _constructed(core):
    """Four control intervals of 20 ms, two recorded instants each (10, 20 ms), for three episodes
    with tolerances 3.5 mm (0.001 L) and 1 mrad and a strain allowable of 2.5e-4. Returns the hand
    counts (settling time [s], violations) after each interval."""
    B = 3
    core.t[:] = 0.0
    core.T0[:] = 0.01
    core.target[:] = 1.0
    core.diverged[:] = False
    core._zero_metrics(np.arange(B))
    v = np.zeros((4, 2, B))  # tip_v [m] per interval and instant
    e = np.zeros((4, 2, B))  # root strain [-]
    # episode 0: hub at the target, tip outside at 10 ms and 50 ms: settled from 20 ms, then from 60 ms
    v[:, :, 0] = [[0.01, 0.002], [0.002, 0.002], [0.005, 0.0], [0.0, 0.0]]
    e[:, :, 0] = [[1e-4, 3e-4], [2e-4, 2e-4], [3e-4, 1e-4], [np.nan, 0.0]]  # violations in intervals 0 and 2
    # episode 1: tip at rest; the hub 1.5 mrad short at 0.04 rad/s in interval 0 (1.1 mrad at 10 ms,
    # 0.7 mrad at 20 ms), then at the target at rest: settled from 20 ms
    # episode 2: tip outside at the end of every interval: never settled; the strain over the allowable
    v[:, :, 2] = [[0.0, 0.004], [0.0, 0.004], [0.0, 0.004], [0.0, 0.004]]
    e[:, :, 2] = 3e-4
    hub = [(np.array([1.0, 1.0 - 0.0015, 1.0]), np.array([0.0, 0.04, 0.0]))] + [
        (np.array([1.0, 1.0, 1.0]), np.zeros(3))
    ] * 3
    expected = [
        ((0.02, 0.02, np.inf), (1, 0, 1)),
        ((0.02, 0.02, np.inf), (1, 0, 2)),
        ((0.06, 0.02, np.inf), (2, 0, 3)),
        ((0.06, 0.02, np.inf), (2, 0, 4)),
    ]
    recs = []
    for k in range(4):
        rec = np.zeros((2, B, 3))
        rec[..., 0], rec[..., 2] = v[k], e[k]
        recs.append(rec)
    return recs, hub, expected


@pytest.mark.parametrize("path", ["numpy", "compiled"])
def test_settling_time_and_violations_on_a_constructed_record(path):
    cfg = load_env_config(
        "slew_flexible", {"limits": {"settle_tip": 0.001, "settle_angle": 0.001, "strain_allowable": 2.5e-4}}
    )
    core = Core(cfg, 3)
    recs, hub, expected = _constructed(core)
    core.plant.stepper.compiled = path == "compiled"  # (the kernel alone compiles)
    for rec, (psi0, w0), (settle, count) in zip(recs, hub, expected):
        core.plant.accel = np.zeros(3)
        newly = core._interval_end(rec, np.zeros(3, bool), (psi0, w0))
        core.t = core.t + 0.02
        assert not newly.any()
        m = core.metrics()
        np.testing.assert_allclose(m["settling_time"], np.array(settle), rtol=1e-12)
        np.testing.assert_array_equal(m["constraint_violations"], np.array(count, float))
    assert set(METRICS) <= set(core.info())


def test_settling_counts_the_angle_under_acceleration():
    """The hub angle at the recorded instants is psi0 + w0 tau + a tau^2 / 2. From psi0 = 0.999 at
    w0 = 0.1 rad/s, target 0.9998, tolerance 1 mrad: with a = -2 rad/s^2 the errors at 10 and 20 ms
    are 0.1 and 0.8 mrad (settled from 10 ms); with a = 0 the second is 1.2 mrad and with a = +2
    1.6 mrad (outside at the end: not settled)."""
    cfg = load_env_config("slew_flexible", {"limits": {"settle_tip": 0.001, "settle_angle": 0.001}})
    core = Core(cfg, 3)
    core.target[:] = 0.9998
    core._zero_metrics(np.arange(3))
    core.plant.accel = np.array([-2.0, 0.0, 2.0])
    core._interval_end(np.zeros((2, 3, 3)), np.zeros(3, bool), (np.full(3, 0.999), np.full(3, 0.1)))
    np.testing.assert_allclose(core.metrics()["settling_time"], [0.01, np.inf, np.inf], rtol=1e-12)


def test_a_diverged_episode_never_settles():
    env = gym.make(ID, config={"limits": {"max_deflection": 0.001, "valid_deflection": 0.0005}})
    env.reset(seed=0)
    for _ in range(30):
        *_, term, _, info = env.step(np.array([1.0], np.float32))
        if term:
            break
    assert info["diverged"] and info["settling_time"] == math.inf and not info["valid"]


@pytest.mark.parametrize("allowable", [1e-6, 1.0])
def test_full_acceleration_violates_a_small_allowable_only(allowable):
    env = gym.make(ID, config={"limits": {"strain_allowable": allowable}, "disturbance": {"noise": {}}})
    env.reset(seed=0, options={"params": {"payload.mass": 0.1, "task.psi0": 1.0, "task.T0_ratio": 1.3}})
    steps = 25
    peak = 0.0
    for _ in range(steps):
        *_, info = env.step(np.array([1.0], np.float32))
        peak = max(peak, abs(info["root_strain"]))
    n = info["constraint_violations"]
    if allowable < peak:
        assert 1 <= n <= steps
    else:
        assert n == 0
    assert (allowable < peak) == (allowable == 1e-6)


# ------------------------------------------------------------------------------------------ validity
def test_validity_follows_the_corotational_strains_not_the_deflection():
    """A nominal slew goes past 1 % of L at the tip (the moderate-rotation limit) and stays valid on
    the co-rotational measures; a tiny chord-rotation limit makes the same run invalid."""

    def run(limits):
        env = gym.make(ID, config={"limits": limits, "disturbance": {"noise": {}}})
        _, info = env.reset(seed=0, options={"params": {"payload.mass": 0.3, "task.psi0": 1.5, "task.T0_ratio": 1.3}})
        T0, peak = info["T0"], 0.0
        u = 4 * 1.5 / T0**2 / env.unwrapped.config.control.max_accel
        while info["t"] < T0 + 0.3:
            a = u if info["t"] + 1e-9 < T0 / 2 else -u if info["t"] + 1e-9 < T0 else 0.0
            *_, info = env.step(np.array([a], np.float32))
            peak = max(peak, abs(info["tip_v"]))
        return info, peak / env.unwrapped.config.plant.beam.length

    info, peak = run({})
    assert peak > 0.01 and info["valid"] and not info["diverged"]
    core_limits = {"valid_rotation": 1e-4}
    assert not run(core_limits)[0]["valid"]
