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

    res = sobol_indices(lambda X: np.column_stack([ishigami(X), X[:, 0] + 2.0 * X[:, 1]]), ["a", "b", "c"], ppf,
                        1024, 5, qoi_names=["ishigami", "linear"])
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


def test_one_at_a_time_on_a_tiny_study(tiny_study):
    res = one_at_a_time(tiny_study(), samples=4, seed=1)
    assert set(res) == {"V3", "V5", "V6"}
    for v in res.values():
        assert v["std_mean"] > 0 and v["band_width_mean"] > 0 and math.isfinite(v["band_width_mean"])
