"""Tests of the maximum-entropy probability model (Eqs. 33-34) and its samplers."""

import math

import numpy as np
import pytest
from scipy import special, stats

from rotbeam_env.uq.probability import DELTA_MAX, ProbabilityModel, RandomVariable

SPEC = {
    "V1": {"mean": 9.216e10, "delta": 0.05},
    "V2": {"mean": 4.0e5, "delta": 0.1},
    "V3": {"mean": -0.3, "delta": 0.1},  # negative V3 mean is admissible
    "V4": {"mean": 2.0, "delta": 0.05},
    "V5": {"mean": 15.0, "delta": 0.2},
    "V6": {"mean": 1.5, "delta": 0.5},
}
N = 20000


def _theory(model):
    mean = np.array([rv.mean for rv in model.random])
    var = np.array([rv.std**2 for rv in model.random])
    return mean, var


@pytest.mark.parametrize("method", ["mc", "lhs", "sobol"])
def test_moments_match_theory(method):
    model = ProbabilityModel.from_spec(SPEC)
    n = 2**14 if method == "sobol" else N
    x = model.sample(n, np.random.default_rng(1), method=method)
    assert x.shape == (n, 6) and model.names == ("V1", "V2", "V3", "V4", "V5", "V6")
    mean, var = _theory(model)
    # mean: 5 standard errors; variance: 5 standard errors using the 4th central moment of each law
    assert np.all(np.abs(x.mean(0) - mean) < 5 * np.sqrt(var / n))
    m4 = np.array(
        [3 * (1 + 2 * rv.delta**2) * rv.std**4 if rv.law == "gamma" else 1.8 * rv.std**4 for rv in model.random]
    )
    assert np.all(np.abs(x.var(0, ddof=1) - var) < 5 * np.sqrt((m4 - var**2) / n))


def test_supports():
    model = ProbabilityModel.from_spec(SPEC)
    x = model.sample(N, np.random.default_rng(2))
    for j, rv in enumerate(model.random):
        if rv.law == "gamma":
            assert np.all(x[:, j] > 0)
        else:
            low, high = rv.bounds
            assert low < high
            assert np.all((x[:, j] >= low) & (x[:, j] <= high))
            # the samples fill the support (not a narrower interval)
            assert x[:, j].min() < low + 1e-3 * (high - low) and x[:, j].max() > high - 1e-3 * (high - low)
    rv3 = model.random[2]
    assert rv3.bounds == pytest.approx((-0.3 * (1 + math.sqrt(3) * 0.1), -0.3 * (1 - math.sqrt(3) * 0.1)))


def _eq33(v, mean, delta):
    """Eq. 33 as printed: 1_{v>0} (1/m) (1/d^2)^(1/d^2) / Gamma(1/d^2) (v/m)^(1/d^2 - 1) exp(-v / (d^2 m))."""
    k = 1.0 / delta**2
    v = np.asarray(v, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        logp = -np.log(mean) + k * np.log(k) - special.gammaln(k) + (k - 1) * np.log(v / mean) - v / (delta**2 * mean)
    return np.where(v > 0, np.exp(logp), 0.0)


@pytest.mark.parametrize("delta", [0.02, 0.05, 0.1, 0.3, DELTA_MAX])
def test_gamma_density_is_eq33(delta):
    rv = RandomVariable(name="V2", mean=4.0e5, delta=delta)
    k, s = rv.gamma_shape_scale
    v = np.linspace(-1e4, 4.0e5 * (1 + 8 * delta), 401)
    ref = _eq33(v, 4.0e5, delta)
    assert np.allclose(stats.gamma.pdf(v, k, scale=s), ref, rtol=1e-9, atol=1e-14 * ref.max())
    assert np.allclose(rv.pdf(v), ref, rtol=1e-9, atol=1e-14 * ref.max())


def test_uniform_density_eq34():
    rv = RandomVariable(name="V4", mean=2.0, delta=0.1)
    low, high = rv.bounds
    assert rv.pdf([low + 1e-9, 2.0, high - 1e-9]) == pytest.approx(1 / (2 * math.sqrt(3) * 0.1 * 2.0))
    assert np.all(rv.pdf([low - 1e-6, high + 1e-6]) == 0)


@pytest.mark.parametrize("method", ["mc", "lhs", "sobol"])
def test_reproducible(method):
    model = ProbabilityModel.from_spec(SPEC)
    a = model.sample(64, np.random.default_rng(7), method=method)
    b = model.sample(64, np.random.default_rng(7), method=method)
    c = model.sample(64, np.random.default_rng(8), method=method)
    assert np.array_equal(a, b)
    assert np.all(np.any(a != c, axis=0))


def test_lhs_stratification():
    model = ProbabilityModel.from_spec(SPEC)
    n = 200
    x = model.sample(n, np.random.default_rng(3), method="lhs")
    for j, rv in enumerate(model.random):
        u = rv._frozen().cdf(x[:, j])  # back to probabilities
        strata = np.floor(u * n).astype(int)
        assert np.array_equal(np.sort(strata), np.arange(n))


def test_sobol_power_of_two():
    model = ProbabilityModel.from_spec(SPEC)
    n = 256
    x = model.sample(n, np.random.default_rng(4), method="sobol")
    assert x.shape == (n, 6)
    # a scrambled Sobol net of 2^m points is also stratified in each coordinate
    for j, rv in enumerate(model.random):
        strata = np.floor(rv._frozen().cdf(x[:, j]) * n).astype(int)
        assert np.array_equal(np.sort(strata), np.arange(n))
    with pytest.raises(ValueError, match="n = 200.*power of two"):
        model.sample(200, np.random.default_rng(4), method="sobol")


def test_from_unit_matches_ppf():
    model = ProbabilityModel.from_spec(SPEC)
    u = np.random.default_rng(5).random((50, 6))
    x = model.from_unit(u)
    for j, rv in enumerate(model.random):
        assert np.allclose(x[:, j], rv._frozen().ppf(u[:, j]), rtol=1e-12)


@pytest.mark.parametrize("method", ["mc", "lhs", "sobol"])
def test_deterministic_variables_at_mean(method):
    spec = {
        "V1": {"mean": 9.216e10, "delta": 0.05},
        "V3": {"mean": 0.2},
        "V5": {"mean": 15.0, "delta": 0.05},
        "V6": {"mean": 1.5},
    }
    model = ProbabilityModel.from_spec(spec)
    assert model.names == ("V1", "V3", "V5", "V6")
    assert np.array_equal(model.means(), [9.216e10, 0.2, 15.0, 1.5])
    x = model.sample(128, np.random.default_rng(6), method=method)
    assert x.shape == (128, 4)
    assert np.all(x[:, 1] == 0.2) and np.all(x[:, 3] == 1.5)
    assert np.ptp(x[:, 0]) > 0 and np.ptp(x[:, 2]) > 0
    # an all-deterministic model is constant
    fixed = ProbabilityModel(fixed={"V4": 2.0})
    assert np.all(fixed.sample(4, np.random.default_rng(0), method=method) == 2.0)


def test_uniform_zero_delta_is_degenerate():
    rv = RandomVariable(name="V4", mean=2.0, delta=0.0)
    model = ProbabilityModel(random=(rv,))
    assert np.all(model.sample(10, np.random.default_rng(0)) == 2.0)


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(name="V1", mean=1.0, delta=0.7), r"V1 dispersion = 0\.7 .*0 < delta <= 1/sqrt\(3\) = 0\.5774"),
        (dict(name="V2", mean=1.0, delta=0.0), r"V2 dispersion = 0\.0 .*0 < delta <= 1/sqrt\(3\)"),
        (dict(name="V2", mean=1.0, delta=float("nan")), r"V2 dispersion = nan"),
        (dict(name="V4", mean=1.0, delta=DELTA_MAX), r"V4 dispersion = 0\.577.*0 <= delta < 1/sqrt\(3\)"),
        (dict(name="V5", mean=1.0, delta=-0.1), r"V5 dispersion = -0\.1 .*0 <= delta < 1/sqrt\(3\)"),
        (dict(name="V1", mean=-2.0, delta=0.1), r"V1 mean = -2\.0 .*> 0"),
        (dict(name="V6", mean=0.0, delta=0.1), r"V6 mean = 0\.0 .*> 0"),
        (dict(name="V3", mean=0.0, delta=0.1), r"V3 mean = 0\.0 .*nonzero"),
        (dict(name="V3", mean=float("inf"), delta=0.1), r"V3 mean = inf .*finite"),
        (dict(name="V1", mean="abc", delta=0.1), r"V1 mean = 'abc'"),
        (dict(name="V7", mean=1.0, delta=0.1), r"'V7'.*V1, V2, V3, V4, V5, V6"),
        (dict(name="V1", mean=1.0, delta=0.1, law="uniform"), r"V1 law = 'uniform'.*'gamma'"),
        (dict(name="V3", mean=1.0, delta=0.1, law="normal"), r"V3 law = 'normal'.*gamma, uniform"),
    ],
)
def test_bad_variable(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        RandomVariable(**kwargs)


def test_gamma_bound_is_closed():
    assert RandomVariable(name="V1", mean=1.0, delta=math.sqrt(3) / 3).delta == pytest.approx(DELTA_MAX)


def test_bad_model_inputs():
    model = ProbabilityModel.from_spec(SPEC)
    rng = np.random.default_rng(0)
    for n in (1, 0, -3, 2.5, True):
        with pytest.raises(ValueError, match=f"n = {n!r}.*>= 2"):
            model.sample(n, rng)
    for bad in (None, 42, np.random.RandomState(0)):
        with pytest.raises(TypeError, match="rng = .* not a numpy Generator"):
            model.sample(10, bad)
    with pytest.raises(ValueError, match="method = 'qmc'.*mc, lhs, sobol"):
        model.sample(10, rng, method="qmc")
    with pytest.raises(ValueError, match=r"u shape = \(5, 3\).*\(n, 6\)"):
        model.from_unit(np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        model.from_unit(np.full((5, 6), 1.5))
    with pytest.raises(ValueError, match="'V0'.*V1, V2, V3, V4, V5, V6"):
        ProbabilityModel.from_spec({"V0": {"mean": 1.0, "delta": 0.1}})
    with pytest.raises(ValueError, match="'k_v'.*V1, V2"):
        ProbabilityModel(fixed={"k_v": 1.0})
    with pytest.raises(ValueError, match="V2 spec.*'mean'"):
        ProbabilityModel.from_spec({"V2": {"delta": 0.1}})
    with pytest.raises(ValueError, match="V2 spec has unknown keys.*'sigma'"):
        ProbabilityModel.from_spec({"V2": {"mean": 1.0, "sigma": 0.1}})
    with pytest.raises(ValueError, match="V4 given more than once"):
        ProbabilityModel(random=(RandomVariable(name="V4", mean=1.0, delta=0.1),), fixed={"V4": 1.0})
    with pytest.raises(ValueError, match="V6 mean = -1"):
        ProbabilityModel(fixed={"V6": -1.0})
    with pytest.raises(ValueError, match="no variable"):
        ProbabilityModel()
