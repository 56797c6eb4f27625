"""Tests of the Monte Carlo statistics: mean/std, pointwise bands and the convergence function of Eq. 37."""

import numpy as np
import pytest
from scipy import stats

from rotbeam_env.uq.statistics import convergence, mean_std, norm2_integral, quantile_band


def test_mean_std():
    rng = np.random.default_rng(0)
    x = 3.0 + 2.0 * rng.standard_normal((50000, 4))
    m, s = mean_std(x)
    assert m.shape == s.shape == (4,)
    assert np.all(np.abs(m - 3.0) < 5 * 2.0 / np.sqrt(50000))
    assert np.all(np.abs(s - 2.0) < 5 * 2.0 / np.sqrt(2 * 50000))
    assert np.allclose(mean_std(x[:10])[1], np.std(x[:10], axis=0, ddof=1))


@pytest.mark.parametrize("level", [0.5, 0.95, 0.98])
def test_band_contains_mean_for_symmetric_data(level):
    rng = np.random.default_rng(1)
    half = rng.standard_normal((500, 30)) * np.linspace(0.1, 3, 30)
    x = np.concatenate([half, -half]) + 7.0  # exactly symmetric about 7
    low, high = quantile_band(x, level)
    m, _ = mean_std(x)
    assert low.shape == high.shape == (30,)
    assert np.all(low <= m) and np.all(m <= high) and np.all(low <= high)
    assert np.allclose((low + high) / 2, 7.0)


def test_band_ordered_for_skewed_data():
    x = np.random.default_rng(2).gamma(2.0, 1.0, size=(301, 5, 3))
    low, high = quantile_band(x, 0.9)
    assert low.shape == (5, 3) and np.all(low <= high)
    lo2, hi2 = quantile_band(x, 0.5)
    assert np.all(low <= lo2) and np.all(hi2 <= high)  # nested bands


@pytest.mark.parametrize("level", [0.5, 0.95, 0.98])
def test_band_matches_normal_quantiles(level):
    n, k = 20000, 40
    x = np.random.default_rng(3).standard_normal((n, k))
    low, high = quantile_band(x, level)
    for p, est in (((1 - level) / 2, low), ((1 + level) / 2, high)):
        zq = stats.norm.ppf(p)
        se = np.sqrt(p * (1 - p) / n) / stats.norm.pdf(zq)  # asymptotic std error of a sample quantile
        assert np.all(np.abs(est - zq) < 5 * se)


@pytest.mark.parametrize("level", [0.0, 1.0, -0.1, 1.5, float("nan"), "high", None])
def test_bad_levels(level):
    with pytest.raises(ValueError, match=f"level = {level!r}"):
        quantile_band(np.zeros((10, 2)), level)


def test_bad_samples():
    with pytest.raises(ValueError, match=r"shape = \(1, 3\).*at least 2"):
        quantile_band(np.zeros((1, 3)), 0.9)
    with pytest.raises(ValueError, match="finite"):
        mean_std(np.array([[1.0], [np.nan]]))


def test_eq37_known_answer():
    a = np.array([1.0, -2.0, 0.5, 3.0, 0.0, 1.5])
    t = np.linspace(0.0, 1.0, 201)
    q = a[:, None] * np.sin(2 * np.pi * t)[None, :]  # Q_j(t) = a_j sin(2 pi t), tip-only variant (N, K)
    e = norm2_integral(t, q)
    assert np.allclose(e, a**2 / 2, rtol=0, atol=1e-13)
    conv = convergence(e)
    expected = np.sqrt(np.cumsum(a**2 / 2) / np.arange(1, a.size + 1))
    assert conv.shape == (a.size,)
    assert np.allclose(conv, expected, rtol=1e-13, atol=1e-14)
    assert conv[0] == pytest.approx(np.sqrt(0.5)) and conv[1] == pytest.approx(np.sqrt((0.5 + 2.0) / 2))
    # full-vector variant: Q_j(t) = a_j (sin 2 pi t, cos 2 pi t) -> int ||Q_j||^2 = a_j^2
    qv = a[:, None, None] * np.stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)], axis=-1)[None]
    assert np.allclose(norm2_integral(t, qv), a**2, rtol=0, atol=1e-13)


def test_eq37_converges_to_limit():
    n, sigma = 100000, 0.7
    a = sigma * np.random.default_rng(4).standard_normal(n)
    conv = convergence(a**2 / 2)  # E[a^2 / 2] = sigma^2 / 2, Var[a^2 / 2] = sigma^4 / 2
    limit2 = sigma**2 / 2
    for m in (1000, 10000, n):
        assert abs(conv[m - 1] ** 2 - limit2) < 5 * sigma**2 / np.sqrt(2 * m)
    # the error shrinks: the last tenth of the curve stays much closer to the limit than the first samples
    assert np.max(np.abs(conv[-n // 10 :] ** 2 - limit2)) < 5 * sigma**2 / np.sqrt(2 * 0.9 * n)


def test_norm2_integral_exact_for_linear_integrands():
    # the trapezoid rule is exact when ||Q||^2 is piecewise linear in t; use a non-uniform grid on [0, 2]
    t = np.sort(np.concatenate([[0.0, 2.0], np.random.default_rng(5).uniform(0, 2, 37)]))
    c0, c1 = np.array([1.0, 4.0, 0.25]), np.array([2.0, 0.5, 3.0])
    q = np.sqrt(c0[:, None] + c1[:, None] * t[None, :])  # q^2 = c0 + c1 t
    assert np.allclose(norm2_integral(t, q), 2 * c0 + 2 * c1, rtol=1e-13)
    # full vector (N, K, 3): ||Q||^2 = t + 3 + 0 t -> int_0^2 = 2 + 6 = 8
    qv = np.stack([np.sqrt(t), np.full_like(t, np.sqrt(3.0)), np.zeros_like(t)], axis=-1)[None].repeat(2, axis=0)
    assert np.allclose(norm2_integral(t, qv), 8.0, rtol=1e-13)
    # constant q: exact for any grid
    assert norm2_integral(t, np.full((1, t.size), 3.0))[0] == pytest.approx(18.0, rel=1e-14)


def test_bad_convergence_inputs():
    t = np.linspace(0, 1, 5)
    with pytest.raises(ValueError, match=r"q shape = \(2, 4\).*K = 5"):
        norm2_integral(t, np.zeros((2, 4)))
    with pytest.raises(ValueError, match="strictly increasing"):
        norm2_integral(t[::-1], np.zeros((2, 5)))
    with pytest.raises(ValueError, match=r"q_norm2_integral shape = \(2, 2\)"):
        convergence(np.ones((2, 2)))
    with pytest.raises(ValueError, match="q_norm2_integral min = -1.0"):
        convergence(np.array([1.0, -1.0]))
