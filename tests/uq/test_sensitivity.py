"""Global sensitivity: SALib wrapper on analytic functions, study sensitivity on a tiny study, reproducibility."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotbeam_env.uq.sensitivity import QOIS, one_at_a_time, sobol_indices, study_sensitivity
from rotbeam_env.uq.study import load_study

ISHIGAMI_S1 = (0.3139, 0.4424, 0.0)
ISHIGAMI_ST = (0.5576, 0.4424, 0.2437)


def ishigami(X, a=7.0, b=0.1):
    return np.sin(X[:, 0]) + a * np.sin(X[:, 1]) ** 2 + b * X[:, 2] ** 4 * np.sin(X[:, 0])


def test_ishigami_indices_match_the_analytic_values():
    calls = []

    def func(X):
        calls.append(X.shape)
        return ishigami(X)

    names = ("x1", "x2", "x3")
    res = sobol_indices(func, names, [(-math.pi, math.pi)] * 3, 2048, 1)
    assert calls == [(2048 * 5, 3)]  # one batched call on the whole design
    r = res["Y0"]
    for j, v in enumerate(names):
        assert abs(r[v]["S1"] - ISHIGAMI_S1[j]) < 0.05
        assert abs(r[v]["ST"] - ISHIGAMI_ST[j]) < 0.05
        assert abs(r[v]["S1"] - ISHIGAMI_S1[j]) <= r[v]["S1_conf"] + 0.03
        assert abs(r[v]["ST"] - ISHIGAMI_ST[j]) <= r[v]["ST_conf"] + 0.03
        assert all(type(x) is float for x in r[v].values())


def test_ppf_transform_and_several_outputs():
    # Same Ishigami through a unit -> input callable; a second output independent of x3.
    def ppf(u):
        return -math.pi + 2.0 * math.pi * u

    res = sobol_indices(
        lambda X: np.column_stack([ishigami(X), X[:, 0] + 2.0 * X[:, 1]]),
        ["a", "b", "c"],
        ppf,
        1024,
        5,
        qoi_names=["ishigami", "linear"],
    )
    assert set(res) == {"ishigami", "linear"}
    assert abs(res["ishigami"]["b"]["S1"] - ISHIGAMI_S1[1]) < 0.05
    assert abs(res["linear"]["a"]["S1"] - 0.2) < 0.05 and abs(res["linear"]["b"]["S1"] - 0.8) < 0.05


def test_variable_without_effect_has_zero_indices():
    res = sobol_indices(lambda X: X[:, 0] + X[:, 1] ** 2, ["x", "y", "dummy"], [(0, 1), (0, 1), (-5, 5)], 512, 0)["Y0"]
    assert abs(res["dummy"]["S1"]) < 0.02 and abs(res["dummy"]["ST"]) < 1e-12
    assert res["x"]["ST"] > 0.3 and res["y"]["ST"] > 0.3


def test_same_seed_same_indices_other_seed_other_design():
    f = lambda X: ishigami(X)  # noqa: E731
    b = [(-math.pi, math.pi)] * 3
    r0 = sobol_indices(f, ["x1", "x2", "x3"], b, 256, 0)
    assert r0 == sobol_indices(f, ["x1", "x2", "x3"], b, 256, 0)  # seed 0 is seeded too (conf intervals)
    assert r0 != sobol_indices(f, ["x1", "x2", "x3"], b, 256, 1)


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="bounds"):
        sobol_indices(lambda X: X[:, 0], ["x", "y"], [(0, 1)], 64, 0)
    with pytest.raises(ValueError, match="n_base"):
        sobol_indices(lambda X: X[:, 0], ["x"], [(0, 1)], 1, 0)
    with pytest.raises(ValueError, match="func returned"):
        sobol_indices(lambda X: X[:3, 0], ["x"], [(0, 1)], 64, 0)


def test_linear_model_through_a_probability_model_has_its_variance_shares():
    """Y = sum c_i X_i with X from the study laws (gamma V1, uniform V3, V5): S1_i = ST_i = c_i^2 var X_i / var Y,
    var X_i = (delta_i mean_i)^2 for both laws (Eqs. 33-34)."""
    from rotbeam_env.uq.probability import ProbabilityModel

    prob = ProbabilityModel.from_spec(
        {"V1": {"mean": 1e6, "delta": 0.2}, "V3": {"mean": 0.1, "delta": 0.3}, "V5": {"mean": 2.0, "delta": 0.1}}
    )
    c = np.array([1e-6, 4.0, 0.5])
    var = (c * np.array([0.2 * 1e6, 0.3 * 0.1, 0.1 * 2.0])) ** 2
    share = var / var.sum()  # 0.04, 0.0144, 0.01 over 0.0644: 0.62, 0.22, 0.16
    res = sobol_indices(lambda X: X @ c, prob.names, prob.from_unit, 4096, 3)["Y0"]
    for j, v in enumerate(prob.names):
        assert abs(res[v]["S1"] - share[j]) < 0.03, (v, res[v]["S1"], share[j])
        assert abs(res[v]["ST"] - share[j]) < 0.03, (v, res[v]["ST"], share[j])


def test_study_sensitivity_on_a_tiny_study_is_finite_and_reproducible(tiny_study):
    path = tiny_study()
    res = study_sensitivity(path, n_base=8, seed=2)
    assert res["n_evaluations"] == 8 * 5 and res["n_failed"] == 0 and res["wall_s"] > 0
    assert res["variables"] == ["V3", "V5", "V6"]
    assert set(res["indices"]) == set(QOIS)
    for q in QOIS:
        assert set(res["indices"][q]) == {"V3", "V5", "V6"}
        for v in ("V3", "V5", "V6"):
            assert all(math.isfinite(x) for x in res["indices"][q][v].values())
    again = study_sensitivity(load_study(path), n_base=8, seed=2)
    assert again["indices"] == res["indices"]


def test_tiny_study_peak_is_driven_by_the_kinematic_variables_in_the_quasi_static_ratio(tiny_study):
    """Eq. 39 with T0 = 0.3 s, 18 periods of the first mode (59 Hz): the beam follows the hub quasi-statically,
    so the peak tip deflection is proportional to the peak hub acceleration psi0 pi^2 / T0^2 (times a constant).
    To first order in delta, ln peak = ln psi0 - 2 ln T0 + const: with equal dispersions of V6 = psi0 and
    V5 = T0 the variance splits 1 : 4, S(V6) = 0.2, S(V5) = 0.8, additively (S1 = ST); the clamping angle V3
    enters only through the centrifugal load's small tangential part. The paper's finding (kinematic
    parameters dominate the geometric ones, Figs. 8-9) in numbers."""
    res = study_sensitivity(tiny_study(), n_base=256, seed=0)["indices"]["peak_abs_tip_v"]
    for k in ("S1", "ST"):
        assert abs(res["V5"][k] - 0.8) < 0.05, (k, res["V5"])
        assert abs(res["V6"][k] - 0.2) < 0.03, (k, res["V6"])
        assert abs(res["V3"][k]) < 0.005, (k, res["V3"])


def test_one_at_a_time_on_a_tiny_study(tiny_study):
    """Alone, the clamping angle barely moves the tip history; psi0 scales it (linear response); T0 also
    shifts the phase of the residual vibration, the largest pointwise spread."""
    res = one_at_a_time(tiny_study(), samples=16, seed=1)
    assert set(res) == {"V3", "V5", "V6"}
    for v in res.values():
        assert v["std_mean"] > 0 and math.isfinite(v["band_width_mean"]) and v["band_width_mean"] > v["std_mean"]
    assert res["V3"]["std_mean"] < 0.05 * res["V6"]["std_mean"] < 0.05 * res["V5"]["std_mean"]
