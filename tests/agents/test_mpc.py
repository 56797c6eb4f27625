"""Linear MPC (agents.mpc): the pre-stabilised QP against the LQR, constraints and target in closed loop, warm start, oracle."""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

pytest.importorskip("osqp")

from agents.lqr import reduced_model  # noqa: E402
from agents.mpc import MPCPolicy, OracleMPCPolicy  # noqa: E402
from rotbeam_env.envs.config import load_env_config  # noqa: E402
from rotbeam_env.envs.vector_env import RotbeamVectorEnv  # noqa: E402
from rotbeam_env.evaluate import evaluate  # noqa: E402

LIMIT = 3e-5  # root strain allowable [-]: the unconstrained MPC peaks at 3.5e-5 on average (SlewFlexible-v1)


@pytest.fixture(scope="module")
def cfg():
    return load_env_config("slew_flexible")


@pytest.fixture(scope="module")
def nominal(cfg):
    """The nominal plant (only the task is random), sensor noise as configured, no tip impulse."""
    c = load_env_config("slew_flexible", {"disturbance": {"impulse_probability": 0.0}})
    return dataclasses.replace(c, randomize=tuple(d for d in c.randomize if d.key.startswith("task.")))


def _qp(policy):
    return policy._new_qp(policy._models[0])


def test_prestabilised_hessian_is_diagonal_and_the_unconstrained_optimum_is_the_lqr(cfg):
    pol = MPCPolicy(cfg, tracking="regulation", strain_limit=None)
    qp = _qp(pol)
    lqr, rm = pol.lqr, pol.lqr.model
    # u = -K x + c with the Riccati cost-to-go as terminal weight: J = x0^T P x0 + (R + B^T P B) |c|^2
    h = lqr.R[0, 0] + rm.B[:, 0] @ lqr.P @ rm.B[:, 0]
    assert qp.h == pytest.approx(h, rel=1e-10)
    P = qp.P.toarray()
    assert np.abs(P - 2.0 * np.eye(qp.N)).max() < 1e-9
    assert np.abs(qp.Gq[:, : rm.nz]).max() < 1e-9 * np.abs(qp.Gq).max()  # no cross term in x0
    # so, with no active bound and a reference that is a model trajectory (w = 0), u = -K (z - r)
    rng = np.random.default_rng(3)
    r = np.zeros((qp.N + 1, rm.nz))
    r[:, 0] = 0.3
    for _ in range(5):
        z0 = r[0] + rng.standard_normal(rm.nz) * np.r_[1e-3, 1e-3, 1e-4, 1e-4, 1e-3, 1e-3]
        u = qp.solve(z0, r, np.zeros(qp.N))
        assert abs(u) < pol.max_accel
        assert u == pytest.approx(-lqr.K[0] @ (z0 - r[0]), rel=1e-8, abs=1e-12)


def test_strain_row_is_the_environments(cfg):
    """The constraint's strain prediction from rest under a held u equals the plant's root strain signal."""
    env = RotbeamVectorEnv(
        num_envs=1, config=load_env_config("slew_flexible", {"disturbance": {"noise": {}, "impulse_probability": 0.0}})
    )
    env.reset(seed=0, options={"params": {}})  # the means: the nominal plant
    pol = MPCPolicy(cfg)
    rm, D = pol.lqr.model, pol._models[0]["D"]
    z = np.zeros(rm.nz)
    e = np.zeros(rm.nz)
    e[2 : 2 + rm.k] = rm.strain
    err, peak = 0.0, 0.0
    for k in range(15):  # a small pulse: the linear regime
        u = 1e-2 if k < 5 else (-1e-2 if k < 10 else 0.0)
        _, _, _, _, info = env.step(np.array([[u / pol.max_accel]], np.float32))
        z = rm.A @ z + rm.B[:, 0] * u
        err, peak = max(err, abs(e @ z + D * u - info["root_strain"][0])), max(peak, abs(info["root_strain"][0]))
    assert err < 0.01 * peak  # the 2-mode model with the static correction D


def _run(config, policy, episodes, seed=2_000_000):
    """evaluate() with the QP inputs, iterations and slacks of every step recorded."""
    log = {"u": [], "it": []}
    predict = policy.predict

    def wrapped(*args, **kwargs):
        out = predict(*args, **kwargs)
        log["u"].append(policy.u.copy())
        log["it"].append(policy.iterations.copy())
        return out

    policy.predict = wrapped
    res = evaluate(config, policy, episodes, seed, batch=episodes, progress=False)
    return res, np.concatenate(log["u"]), np.concatenate(log["it"])


def test_mpc_respects_input_and_strain_limits_and_reaches_the_target(nominal):
    free, _, _ = _run(nominal, MPCPolicy(nominal, strain_limit=None), 6)
    assert free.metrics["peak_root_strain"].max() > 1.1 * LIMIT  # the limit binds for these manoeuvres
    res, u, _ = _run(nominal, MPCPolicy(nominal, strain_limit=LIMIT), 6)
    peak = res.metrics["peak_root_strain"]
    assert MPCPolicy(nominal).strain_limit == nominal.limits.strain_allowable  # the default: the environment's
    assert peak.max() <= LIMIT  # at every recording instant of the manoeuvre, noise included (the 2-sigma back-off)
    assert peak.max() > 0.95 * LIMIT  # and the MPC rides it
    assert np.abs(u).max() <= nominal.control.max_accel * (1 + 1e-6)  # the QP's own inputs, before any clipping
    assert res.success.all() and not res.diverged.any()
    assert res.metrics["final_angle_error"].max() < 1e-3


def test_warm_start_reduces_osqp_iterations(nominal):
    _, _, warm = _run(nominal, MPCPolicy(nominal, strain_limit=LIMIT, warm="previous"), 3)
    _, _, cold = _run(nominal, MPCPolicy(nominal, strain_limit=LIMIT, warm="cold"), 3)
    assert warm.mean() < 0.8 * cold.mean(), (warm.mean(), cold.mean())


def test_oracle_with_the_nominal_parameters_equals_the_nominal_mpc(nominal):
    env = RotbeamVectorEnv(num_envs=3, config=nominal)
    obs, info = env.reset(seed=7)
    params = MPCPolicy.plant_parameters(nominal, info)
    a, b = MPCPolicy(nominal, strain_limit=LIMIT), OracleMPCPolicy(nominal, plant=params, strain_limit=LIMIT)
    # the oracle's models come from the environment's Plant, the nominal one from agents.lqr.reduced_model
    rm = reduced_model(nominal, 2)
    for e in b._models[1:]:
        for key in ("A", "B", "C", "L", "K"):
            np.testing.assert_allclose(e[key], a._models[0][key], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(e["rm"].A, rm.A, rtol=1e-12, atol=1e-15)
    sa = sb = None
    start = np.ones(3, bool)
    for _ in range(env.max_episode_steps):
        ua, sa = a.predict(obs, sa, start)
        ub, sb = b.predict(obs, sb, start)
        np.testing.assert_array_equal(ua, ub)
        start[:] = False
        obs, *_ = env.step(ua)


def test_oracle_models_follow_each_episodes_plant(cfg):
    env = RotbeamVectorEnv(num_envs=3, config=cfg)
    obs, info = env.reset(seed=11)
    pol = OracleMPCPolicy(cfg)
    with pytest.raises(ValueError, match="set_plant"):
        pol.predict(obs)
    pol.set_plant(MPCPolicy.plant_parameters(cfg, info))
    w = np.array([e["rm"].omega[0] for e in pol._models[1:]])
    np.testing.assert_allclose(w, env.core.plant.omega1, rtol=1e-10)  # each episode's own first frequency
    assert np.ptp(w) > 1e-3 * w.mean()  # (the plants differ)
    with pytest.raises(ValueError, match="3 plants"):
        pol.predict(obs[:2])
    # one environment reset: only its row changes
    env.reset(seed=99, options={"reset_mask": np.array([False, True, False])})
    before = [pol._models[1 + i]["rm"].omega[0] for i in range(3)]
    pol.set_plant({k: v[1:2] for k, v in MPCPolicy.plant_parameters(cfg, env.core.info()).items()}, rows=[1])
    after = [pol._models[1 + i]["rm"].omega[0] for i in range(3)]
    assert after[0] == before[0] and after[2] == before[2]
    assert after[1] == pytest.approx(env.core.plant.omega1[1], rel=1e-10)


def test_bad_arguments_are_refused(cfg, monkeypatch):
    for kw, word in (
        ({"strain_limit": -1.0}, "strain_limit"),
        ({"horizon": 0}, "horizon"),
        ({"tracking": "x"}, "tracking"),
        ({"backoff": -1.0}, "backoff"),
        ({"strain_limit": 1e-7}, "back-off"),
    ):
        with pytest.raises(ValueError, match=word):
            MPCPolicy(cfg, **kw)._rows(1)
    monkeypatch.setitem(sys.modules, "osqp", None)  # osqp missing: the error names the extra
    with pytest.raises(ImportError, match=r"rotbeam-env\[mpc\]"):
        MPCPolicy(cfg)._rows(1)


def test_episode_results_do_not_depend_on_the_batch(nominal):
    a = evaluate(nominal, MPCPolicy(nominal, strain_limit=LIMIT), 2, 5, batch=2, progress=False)
    b = evaluate(nominal, MPCPolicy(nominal, strain_limit=LIMIT), 2, 5, batch=1, progress=False)
    # to rounding (the environment and the filter differ by 1e-14 between batch sizes, the LQR's too);
    # a solver that carried state across episodes or rows would differ by its tolerance, 1e-5
    for key in ("residual_rms", "peak_root_strain", "final_angle_error"):
        np.testing.assert_allclose(a.metrics[key], b.metrics[key], rtol=1e-9)
