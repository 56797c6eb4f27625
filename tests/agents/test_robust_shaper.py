"""Robust input shapers (agents.shaping: ZVDD, EI, SI) against an independent residual-vibration computation, and their policies."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.robust import EIPolicy, SIPolicy, ZVDDPolicy
from agents.shaping import ei, ei_band, ei_vtol, residual_vibration, si, zv, zvd, zvdd
from rotbeam_env.envs.config import load_env_config

W = 13.35  # [rad/s], SlewFlexible's first mode
ZETAS = (0.0, 0.01, 0.05)


def residual(shaper, omega, zeta):
    """Complex residual of x'' + 2 zeta omega x' + omega^2 x = sum_i A_i delta(t - t_i), from the state just
    after the last impulse by superposing impulse responses h(s) = exp(-zeta omega s) sin(omega_d s) / omega_d:
    the free vibration from (x, x') is exp(-zeta omega s) [x cos(omega_d s) + (x' + zeta omega x) / omega_d sin(omega_d s)],
    so (x' + zeta omega x) + i omega_d x is omega_d times its complex amplitude, 1 for a unit impulse at t_N."""
    a, t = np.asarray(shaper.amplitudes), np.asarray(shaper.times)
    w = np.asarray(omega, float)[..., None]
    wd = w * math.sqrt(1.0 - zeta**2)
    s = t[-1] - t
    decay = np.exp(-zeta * w * s)
    x = (a * decay * np.sin(wd * s) / wd).sum(-1)
    v = (a * decay * (np.cos(wd * s) - zeta * w / wd * np.sin(wd * s))).sum(-1)
    return (v + zeta * w[..., 0] * x) + 1j * wd[..., 0] * x


def V(shaper, omega, zeta):
    return np.abs(residual(shaper, omega, zeta))


@pytest.mark.parametrize("zeta", ZETAS)
def test_residual_vibration_formula_matches_superposition(zeta):
    g = np.linspace(0.5 * W, 1.5 * W, 101)
    for s in (zv(W, zeta), zvd(W, zeta), zvdd(W, zeta), ei(W, zeta, 0.05)):
        np.testing.assert_allclose(residual_vibration(s, g, zeta), V(s, g, zeta), rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("zeta", ZETAS)
def test_zvdd_has_a_triple_zero_at_the_design_frequency(zeta):
    s = zvdd(W, zeta)
    a = np.asarray(s.amplitudes)
    assert np.all(a > 0) and a.sum() == pytest.approx(1.0, abs=1e-14)
    assert abs(residual(s, W, zeta)) < 1e-12
    # V grows as d^p over a frequency error d: p = 1 (ZV), 2 (ZVD), 3 (ZVDD)
    for shaper, p in ((zv(W, zeta), 1), (zvd(W, zeta), 2), (s, 3)):
        for sign in (-1.0, 1.0):
            d = 1e-3
            rate = math.log2(V(shaper, W * (1 + sign * 2 * d), zeta) / V(shaper, W * (1 + sign * d), zeta))
            assert rate == pytest.approx(p, abs=0.01), (shaper.name, sign, rate)
    # so its first two derivatives vanish: the central differences of the complex residual are O(h^2) of the scale
    h = 1e-3 * W
    Z = [residual(s, W + k * h, zeta) for k in (-2, -1, 0, 1, 2)]
    d1, d2 = (Z[3] - Z[1]) / (2 * h), (Z[3] - 2 * Z[2] + Z[1]) / h**2
    d3 = (Z[4] - 2 * Z[3] + 2 * Z[1] - Z[0]) / (2 * h**3)
    assert abs(d1) < 1e-5 * abs(d3) * W**2 and abs(d2) < 1e-2 * abs(d3) * W
    assert abs(d3) > 0


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("vtol", (0.03, 0.05, 0.1))
def test_ei_leaves_vtol_at_the_design_frequency_and_stays_below_over_its_band(zeta, vtol):
    s = ei(W, zeta, vtol)
    a = np.asarray(s.amplitudes)
    assert np.all(a > 0) and a.sum() == pytest.approx(1.0, abs=1e-14)
    delta = ei_band(vtol)
    band = W * np.linspace(1 - 0.97 * delta, 1 + 0.97 * delta, 4001)
    assert V(s, band, zeta).max() == pytest.approx(vtol, rel=1e-7)  # the hump's top
    assert V(s, band, zeta).max() <= vtol * (1 + 1e-9)
    assert V(s, W, zeta) == pytest.approx(vtol, rel=1e-3)  # at (damped: a little below) the design frequency
    if zeta == 0.0:  # the closed form of the undamped band is exact: V exceeds vtol just outside it
        assert V(s, W * (1 - 1.02 * delta), zeta) > vtol and V(s, W * (1 + 1.02 * delta), zeta) > vtol
        assert a[0] == pytest.approx((1 + vtol) / 4) and a[1] == pytest.approx((1 - vtol) / 2)
    assert ei_vtol(ei_band(vtol)) == pytest.approx(vtol, rel=1e-12)


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("ratio,vtol", [(1.6, 0.05), (2.0, 0.05), (1.6, 0.02)])
def test_si_keeps_vtol_over_the_whole_range(zeta, ratio, vtol):
    lo, hi = W / math.sqrt(ratio), W * math.sqrt(ratio)
    s = si(lo, hi, zeta, vtol)
    a = np.asarray(s.amplitudes)
    assert np.all(a > 0) and a.sum() == pytest.approx(1.0, abs=1e-12)
    assert V(s, np.linspace(lo, hi, 20001), zeta).max() <= vtol
    # a single-frequency shaper of comparable length does not
    assert V(zvd(W, zeta), np.linspace(lo, hi, 2001), zeta).max() > vtol


def test_si_is_no_longer_than_the_ei_where_the_ei_is_one_of_its_candidates():
    """EI(v) covers [0.75, 1.25] W at v = ei_vtol(0.25); its times (0, T/2, T) lie on the SI grid
    (tau = T(1.25 W) / 8 = T / 10), so the shortest SI train at a slightly larger vtol is at most T."""
    v = ei_vtol(0.25)
    e = ei(W, 0.0, v)
    assert V(e, W * np.linspace(0.75, 1.25, 2001), 0.0).max() <= v * (1 + 1e-9)
    s = si(0.75 * W, 1.25 * W, 0.0, v / (0.98 * math.cos(math.pi / 16)) * (1 + 1e-6), steps_per_period=8)
    assert s.duration <= e.duration * (1 + 1e-12)


def test_bad_shaper_arguments_are_refused():
    with pytest.raises(ValueError, match="vtol"):
        ei(W, 0.0, 1.5)
    with pytest.raises(ValueError, match="zeta"):
        zvdd(W, 1.0)
    with pytest.raises(ValueError, match="omega_lo"):
        si(2 * W, W)


@pytest.fixture(scope="module")
def cfg():
    return load_env_config("slew_flexible")


def test_policies_cover_their_range_and_end_at_rest_on_target(cfg):
    from agents.shaping import nominal_first_mode

    w1, zeta = nominal_first_mode(cfg)
    for cls in (ZVDDPolicy, EIPolicy, SIPolicy):
        p = cls(cfg, ratio=1.6)
        lo, hi = p.omega_range
        assert hi / lo == pytest.approx(1.6) and math.sqrt(lo * hi) == pytest.approx(w1)
        assert V(p.shaper, np.linspace(lo, hi, 4001), zeta).max() <= p.vtol * (1 + 1e-3)
        psi, rate, acc = p.reference(np.array([0.3]), np.array([1.5])).evaluate(np.array([1.5]))
        assert psi[0] == pytest.approx(0.3) and rate[0] == 0.0 and acc[0] == 0.0
    assert SIPolicy(cfg, ratio=1.6).vtol <= 0.05
    e = EIPolicy(cfg, omega_range=(10.0, 16.0))
    assert e.omega_range == (10.0, 16.0)
    ends = V(e.shaper, np.array([10.0, 16.0]), zeta)
    assert ends.max() == pytest.approx(e.vtol, rel=1e-6)  # its band edges on the range's ends
    with pytest.raises(ValueError, match="ratio"):
        ZVDDPolicy(cfg, ratio=0.5)
    with pytest.raises(ValueError, match="T0"):
        ZVDDPolicy(cfg, omega_range=(5.0, 6.0))  # 1.71 s: longer than the shortest manoeuvre (1.24 s)
    with pytest.raises(ValueError, match="T0"):
        SIPolicy(cfg, omega_range=(3.0, 4.0))


def test_robust_shapers_beat_zvd_on_a_detuned_plant(cfg):
    """A stiffer ply (E1 x 1.5: the first frequency x 1.22) leaves ZVD's residual vibration; the range-covering shapers less."""
    from agents.policies import make_policy
    from rotbeam_env.envs.vector_env import RotbeamVectorEnv

    quiet = load_env_config("slew_flexible", {"disturbance": {"noise": {}, "impulse_probability": 0.0}})
    E1 = quiet.mean("section.material.E1")
    out = {}
    for name, pol in (("zvd", make_policy("zvd", quiet)), ("ei", EIPolicy(quiet)), ("si", SIPolicy(quiet))):
        env = RotbeamVectorEnv(num_envs=1, config=quiet)
        obs, _ = env.reset(
            seed=0, options={"params": {"section.material.E1": 1.5 * E1, "task.T0": 1.5, "task.psi0": 0.3}}
        )
        for _ in range(env.max_episode_steps):
            a, _ = pol.predict(obs)
            obs, *_ = env.step(a)
        out[name] = env.core.metrics()["residual_rms"][0]
    assert out["ei"] < 0.7 * out["zvd"] and out["si"] < 0.7 * out["zvd"], out
