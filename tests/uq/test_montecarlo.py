"""Tests of the chunked, resumable Monte Carlo runner (rotbeam_env.uq.montecarlo)."""

import json
import warnings

import numpy as np
import pytest

from rotbeam_env.config import load_config
from rotbeam_env.laws import make_law
from rotbeam_env.simulate import ValidityWarning, model_from_config, simulate, springs
from rotbeam_env.uq.montecarlo import MonteCarloResult, chunk_path, run_monte_carlo
from rotbeam_env.uq.probability import ProbabilityModel, RandomVariable

T_END, DT_OUT, N = 0.3, 0.01, 12


@pytest.fixture(scope="module")
def config():
    return load_config(overrides=["beam.elements=6"])


@pytest.fixture(scope="module")
def kv_mean(config):
    return springs(config, model_from_config(config))[0]


@pytest.fixture(scope="module")
def prob(kv_mean):
    return ProbabilityModel.from_spec(
        {
            "V1": {"mean": kv_mean, "delta": 0.1},
            "V2": {"mean": kv_mean, "delta": 0.1},
            "V3": {"mean": 0.1, "delta": 0.2},
            "V4": {"mean": 2.0, "delta": 0.3},
        }
    )


def run(config, prob, **kw):
    args = dict(n_samples=N, seed=7, t_end=T_END, dt_out=DT_OUT, chunk_size=5)
    args.update(kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidityWarning)
        return run_monte_carlo(config, "eq38", {}, prob, **args)


@pytest.fixture(scope="module")
def ref(config, prob):
    return run(config, prob)


def assert_same(a: MonteCarloResult, b: MonteCarloResult, atol=0.0):
    for k in ("t", "tip_v", "params", "failed", "q_norm2_integral", "max_slope", "peak_tip_v"):
        x, y = getattr(a, k), getattr(b, k)
        if atol == 0.0:
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k
        else:
            assert np.allclose(x, y, rtol=0.0, atol=atol * max(1.0, np.nanmax(np.abs(x))), equal_nan=True), k


def test_shapes_and_types(ref):
    K = int(round(T_END / DT_OUT)) + 1
    assert ref.t.shape == (K,) and np.allclose(ref.t[[0, -1]], [0.0, T_END])
    assert ref.tip_v.shape == (N, K) and ref.tip_v.dtype == np.float64
    assert ref.params.shape == (N, 4) and ref.names == ("V1", "V2", "V3", "V4")
    for k in ("failed", "q_norm2_integral", "max_slope", "peak_tip_v"):
        assert getattr(ref, k).shape == (N,)
    assert ref.failed.dtype == bool and ref.n_failed == 0
    assert np.all(np.isfinite(ref.tip_v)) and np.all(ref.q_norm2_integral > 0)
    assert np.allclose(ref.peak_tip_v, np.abs(ref.tip_v).max(axis=1))
    assert ref.chunks_simulated == 3 and ref.chunks_loaded == 0


def test_samples_match_direct_simulation(config, ref):
    """Sample j of the run is simulate() at the j-th drawn parameters (mapping V1..V4 -> k_v, k_theta, alpha, A)."""
    p = ref.params[[3, 10]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidityWarning)
        sim = simulate(config, make_law("eq38", A=p[:, 3]), T_END, DT_OUT, k_v=p[:, 0], k_theta=p[:, 1], alpha=p[:, 2])
    assert np.allclose(sim.tip_v.T, ref.tip_v[[3, 10]], rtol=1e-10, atol=1e-16)


def test_same_seed_identical_other_seed_different(config, prob, ref):
    assert_same(ref, run(config, prob))
    other = run(config, prob, seed=8)
    assert not np.allclose(other.params, ref.params)
    assert not np.allclose(other.tip_v, ref.tip_v)


def test_params_drawn_up_front_from_seed(prob, ref):
    assert np.array_equal(ref.params, prob.sample(N, np.random.default_rng(7), "mc"))


def test_independent_of_chunk_size(config, prob, ref):
    for cs in (1, 12, 100):
        assert_same(ref, run(config, prob, chunk_size=cs), atol=1e-12)


def test_params_within_supports(ref, kv_mean):
    v1, v2, v3, v4 = ref.params.T
    assert np.all(v1 > 0) and np.all(v2 > 0)
    s3 = np.sqrt(3.0)
    assert np.all((v3 >= 0.1 * (1 - s3 * 0.2)) & (v3 <= 0.1 * (1 + s3 * 0.2)))
    assert np.all((v4 >= 2.0 * (1 - s3 * 0.3)) & (v4 <= 2.0 * (1 + s3 * 0.3)))


def test_mean_inside_band_and_std_positive(ref):
    low, high = ref.band(0.98)
    m = ref.mean()
    assert low.shape == high.shape == m.shape == ref.t.shape
    assert np.all(low <= m) and np.all(m <= high)
    assert np.all(ref.std()[1:] > 0)
    conv = ref.convergence()
    assert conv.shape == (N,) and np.all(np.isfinite(conv)) and np.all(conv > 0)
    assert np.isclose(conv[-1], np.sqrt(ref.q_norm2_integral.mean()))


def test_deterministic_ensemble_has_zero_std(config):
    """All variables fixed (or delta = 0): every sample is the mean model -> std 0, band collapses."""
    for spec in ({"V4": {"mean": 2.0}}, {"V3": {"mean": 0.1, "delta": 0.0}, "V4": {"mean": 2.0, "delta": 0.0}}):
        r = run(config, ProbabilityModel.from_spec(spec), n_samples=6, chunk_size=4)
        assert np.all(r.params == r.params[0])
        assert np.all(r.tip_v == r.tip_v[0])
        assert np.all(r.std() <= 1e-12 * np.abs(r.tip_v).max())  # 0 up to the rounding of the mean
        low, high = r.band(0.98)
        assert np.array_equal(low, high) and np.allclose(r.mean(), low)


def test_eq39_maps_T0_and_psi0(config):
    prob = ProbabilityModel.from_spec({"V5": {"mean": 0.2, "delta": 0.2}, "V6": {"mean": 0.5, "delta": 0.2}})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidityWarning)
        r = run_monte_carlo(
            config, "eq39", {"variant": "printed"}, prob, n_samples=4, seed=1, t_end=T_END, dt_out=DT_OUT, chunk_size=3
        )
        T0, psi0 = r.params[:, 0], r.params[:, 1]
        sim = simulate(config, make_law("eq39", psi0=psi0, T0=T0), T_END, DT_OUT)
    assert np.allclose(sim.tip_v.T, r.tip_v, rtol=1e-10, atol=1e-16)
    # law parameters not in the model come from law_fixed
    r2 = run_monte_carlo(
        config,
        "eq39",
        {"T0": 0.2},
        ProbabilityModel.from_spec({"V6": {"mean": 0.5, "delta": 0.2}}),
        n_samples=3,
        seed=1,
        t_end=0.1,
        dt_out=DT_OUT,
    )
    assert r2.params.shape == (3, 1)


# -- checkpointing -----------------------------------------------------------------------------------


def test_checkpoint_files_and_manifest(config, prob, ref, tmp_path):
    r = run(config, prob, out_dir=tmp_path)
    assert_same(ref, r)
    files = sorted(p.name for p in (tmp_path / "chunks").iterdir())
    assert files == ["chunk_00000.npz", "chunk_00001.npz", "chunk_00002.npz"]  # no temp files left
    m = json.loads((tmp_path / "manifest.json").read_text())
    assert m["spec"]["seed"] == 7 and m["spec"]["n_samples"] == N and m["spec"]["chunk_size"] == 5
    assert m["spec"]["config"]["beam"]["elements"] == 6 and m["spec"]["law"]["name"] == "eq38"
    assert set(m["spec"]["probability"]) == {"V1", "V2", "V3", "V4"} and len(m["hash"]) == 64
    # a complete rerun loads everything and simulates nothing
    again = run(config, prob, out_dir=tmp_path)
    assert again.chunks_loaded == 3 and again.chunks_simulated == 0
    assert_same(ref, again)


def test_resume_after_deleted_last_chunk(config, prob, ref, tmp_path):
    run(config, prob, out_dir=tmp_path)
    chunk_path(tmp_path, 2).unlink()
    r = run(config, prob, out_dir=tmp_path)
    assert r.chunks_loaded == 2 and r.chunks_simulated == 1
    assert_same(ref, r)


def test_resume_after_keyboard_interrupt(config, prob, ref, tmp_path):
    calls = []

    def interrupt(done, total):
        calls.append((done, total))
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(config, prob, out_dir=tmp_path, progress=interrupt)
    assert calls == [(5, N), (10, N)]
    assert sorted(p.name for p in (tmp_path / "chunks").iterdir()) == ["chunk_00000.npz", "chunk_00001.npz"]
    r = run(config, prob, out_dir=tmp_path)
    assert r.chunks_loaded == 2 and r.chunks_simulated == 1
    assert_same(ref, r)


@pytest.mark.parametrize(
    "change, word", [(dict(seed=8), "seed"), (dict(chunk_size=4), "chunk_size"), (dict(t_end=0.2), "t_end")]
)
def test_mismatched_manifest_raises(config, prob, tmp_path, change, word):
    run(config, prob, out_dir=tmp_path, n_samples=4, chunk_size=2, t_end=0.1)
    args = dict(n_samples=4, chunk_size=2, t_end=0.1) | change
    with pytest.raises(ValueError, match=word):
        run(config, prob, out_dir=tmp_path, **args)


def test_mismatched_manifest_config_and_probability(config, prob, tmp_path):
    run(config, prob, out_dir=tmp_path, n_samples=4, chunk_size=2, t_end=0.1)
    with pytest.raises(ValueError, match="beam.elements"):
        run(load_config(overrides=["beam.elements=5"]), prob, out_dir=tmp_path, n_samples=4, chunk_size=2, t_end=0.1)
    other = ProbabilityModel.from_spec({"V4": {"mean": 2.0, "delta": 0.3}})
    with pytest.raises(ValueError, match="probability"):
        run(config, other, out_dir=tmp_path, n_samples=4, chunk_size=2, t_end=0.1)


@pytest.mark.parametrize("damage", ["garbage", "truncate", "shape"])
def test_corrupted_chunk_raises_naming_file(config, prob, tmp_path, damage):
    run(config, prob, out_dir=tmp_path, n_samples=4, chunk_size=2, t_end=0.1)
    path = chunk_path(tmp_path, 1)
    if damage == "garbage":
        path.write_bytes(b"not an npz file")
    elif damage == "truncate":
        path.write_bytes(path.read_bytes()[:200])
    else:
        with np.load(path) as z:
            d = {k: z[k] for k in z.files}
        d["tip_v"] = d["tip_v"][:, :-1]
        np.savez(path, **d)
    with pytest.raises(ValueError, match="chunk_00001.npz"):
        run(config, prob, out_dir=tmp_path, n_samples=4, chunk_size=2, t_end=0.1)


# -- failures and bad input --------------------------------------------------------------------------


def test_failed_samples_counted():
    """A on [1.3e4, 1.9e5] rad/s^2 straddles where the 6-element paper beam's integration fails (~1.5e5,
    with the moderate-rotation energy; the co-rotational one fails over the whole range)."""
    config = load_config(overrides=["beam.elements=6", "model.strain=full"])
    prob = ProbabilityModel.from_spec({"V4": {"mean": 1.0e5, "delta": 0.5}})
    r = run(config, prob)
    assert 0 < r.n_failed < N - 1 and r.n_failed == int(r.failed.sum())
    assert np.all(np.isnan(r.tip_v[r.failed, -1])) and np.all(np.isfinite(r.tip_v[~r.failed]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidityWarning)
        sim = simulate(config, make_law("eq38", A=r.params[:, 0]), T_END, DT_OUT)
    assert np.array_equal(sim.failed, r.failed)
    m = r.mean()  # statistics over the non-failed samples
    assert np.all(np.isfinite(m)) and np.allclose(m, r.tip_v[~r.failed].mean(axis=0))
    assert r.convergence().shape == (N - r.n_failed,)


@pytest.mark.parametrize(
    "kw, word",
    [
        (dict(n_samples=1), "n_samples"),
        (dict(n_samples=2.5), "n_samples"),
        (dict(chunk_size=0), "chunk_size"),
        (dict(t_end=float("inf")), "t_end"),
        (dict(t_end=float("nan")), "t_end"),
        (dict(dt_out=-0.01), "dt_out"),
    ],
)
def test_bad_input(config, prob, kw, word):
    with pytest.raises(ValueError, match=word):
        run(config, prob, **kw)


def test_variable_not_in_law_raises(config, prob):
    with pytest.raises(ValueError, match="V4"):
        run_monte_carlo(config, "eq39", {"T0": 0.2, "psi0": 0.5}, prob, n_samples=3, seed=0, t_end=0.1, dt_out=DT_OUT)


def test_dask_cluster_gives_identical_results(tmp_path):
    """Chunks run on a local dask.distributed cluster of two worker processes equal a local run bit for bit."""
    distributed = pytest.importorskip("dask.distributed")
    config = load_config(overrides=["beam.elements=6"])
    prob = ProbabilityModel(
        random=(RandomVariable(name="V3", mean=0.1, delta=0.05), RandomVariable(name="V4", mean=5.0, delta=0.05))
    )
    kw = dict(n_samples=8, seed=11, t_end=0.2, dt_out=0.01, chunk_size=3)
    local = run_monte_carlo(config, "eq38", {}, prob, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run_monte_carlo(
            config, "eq38", {}, prob, scheduler=cluster.scheduler_address, out_dir=tmp_path / "d", **kw
        )
    assert remote.chunks_simulated == 3
    assert np.array_equal(local.tip_v, remote.tip_v) and np.array_equal(local.params, remote.params)
    assert np.array_equal(local.q_norm2_integral, remote.q_norm2_integral)
    # the checkpoints written from the cluster's results resume like local ones
    again = run_monte_carlo(config, "eq38", {}, prob, out_dir=tmp_path / "d", **kw)
    assert again.chunks_loaded == 3 and np.array_equal(again.tip_v, local.tip_v)
