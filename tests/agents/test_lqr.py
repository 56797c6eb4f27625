"""LQR baseline (agents.lqr): reduced model, regulator, filter, and closed loop on SlewFlexible-v0."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

import rotbeam_env  # noqa: F401  (registers the environments)
from agents.lqr import dlqr, make_lqr, reduced_model
from agents.policies import make_policy
from rotbeam_env.envs import randomize
from rotbeam_env.envs.config import load_env_config
from rotbeam_env.laws import make_law

ENV = "rotbeam_env/SlewFlexible-v0"
OFF = {"disturbance": {"noise": {}, "impulse_probability": 0.0}}
IMPULSE = {"disturbance": {"noise": {}, "impulse_probability": 1.0, "impulse": 0.005}}


@pytest.fixture(scope="module")
def cfg():
    return load_env_config("slew_flexible")


@pytest.fixture(scope="module")
def lqr(cfg):
    return make_lqr(cfg)


def test_zoh_matches_direct_integration(cfg):
    rm = reduced_model(cfg, 2)
    rng = np.random.default_rng(0)
    z0 = rng.standard_normal(rm.nz) * np.r_[0.1, 0.1, 1e-2, 1e-4, 0.1, 1e-2]
    u = 1.7
    sol = solve_ivp(lambda t, z: rm.F @ z + rm.G[:, 0] * u, (0.0, rm.dt), z0, method="DOP853", rtol=1e-12, atol=1e-15)
    direct = sol.y[:, -1]
    disc = rm.A @ z0 + rm.B[:, 0] * u
    scale = np.abs(direct) + 1e-12
    assert np.all(np.abs(disc - direct) <= 1e-8 * scale + 1e-13), (disc, direct)
    # the hub part is the plant's exact update psi += psi' dt + u dt^2 / 2, psi' += u dt
    assert disc[0] == pytest.approx(z0[0] + z0[1] * rm.dt + 0.5 * u * rm.dt**2, rel=1e-12)
    assert disc[1] == pytest.approx(z0[1] + u * rm.dt, rel=1e-12)
    # the modes are those of the environment's nominal plant: K phi = omega^2 M phi with the mean hub springs,
    # solved here by scipy's generalised symmetric eigensolver (the package uses a Cholesky reduction)
    from rotbeam_env.fem import assembly
    from rotbeam_env.simulate import model_from_config

    model = model_from_config(cfg.plant)
    mean = randomize.means(cfg, model.k_auto)
    K = np.array(model.K0[0])
    K[model.index(0, assembly.V), model.index(0, assembly.V)] += mean["hub.k_v"]
    K[model.index(0, assembly.THETA), model.index(0, assembly.THETA)] += mean["hub.k_theta"]
    w2 = scipy.linalg.eigh(K, model.M[0], eigvals_only=True)
    # (the stiff hub springs, 10^2 max K_ii, leave the low eigenvalues ~1e-8 of rounding: eps * omega_max^2 / omega_1^2)
    np.testing.assert_allclose(rm.omega, np.sqrt(w2[: rm.k]), rtol=1e-6)
    # and near the Euler-Bernoulli cantilever's 1.8751^2 sqrt(EI / (rhoA L^4)) (shear, rotary inertia, springs)
    EI, rhoA, L = float(model.constants.EI[0, 0]), float(model.rhoA[0]), cfg.plant.beam.length
    assert rm.omega[0] == pytest.approx(1.875104**2 * np.sqrt(EI / (rhoA * L**4)), rel=5e-3)
    # the continuous model's poles: the hub's double integrator and each mode's -c/2 +- i sqrt(omega^2 - c^2/4)
    poles = np.sort_complex(np.linalg.eigvals(rm.F))
    expected = np.concatenate(
        [
            [0.0, 0.0],
            -rm.c / 2 + 1j * np.sqrt(rm.omega**2 - rm.c**2 / 4),
            -rm.c / 2 - 1j * np.sqrt(rm.omega**2 - rm.c**2 / 4),
        ]
    )
    np.testing.assert_allclose(poles, np.sort_complex(expected), atol=1e-6 * rm.omega.max())


def test_dlqr_scalar_closed_form_and_riccati_residual(lqr):
    """Scalar x+ = a x + b u: P solves b^2 P^2 + (r (1 - a^2) - q b^2) P - q r = 0, K = a b P / (r + b^2 P)."""
    a, b, q, r = 1.2, 0.5, 2.0, 0.3
    K, P = dlqr(np.array([[a]]), np.array([[b]]), np.array([[q]]), np.array([[r]]))
    beta = r * (1 - a**2) - q * b**2
    P_exact = (-beta + np.sqrt(beta**2 + 4 * b**2 * q * r)) / (2 * b**2)
    assert P[0, 0] == pytest.approx(P_exact, rel=1e-10)
    assert K[0, 0] == pytest.approx(a * b * P_exact / (r + b**2 * P_exact), rel=1e-10)
    assert abs(a - b * K[0, 0]) < 1.0  # the unstable open loop (a > 1) is stabilised
    # the policy's gain on the reduced model: P solves the discrete algebraic Riccati equation
    A, B, Q, R, P = lqr.model.A, lqr.model.B, lqr.Q, lqr.R, lqr.P
    residual = A.T @ P @ A - A.T @ P @ B @ np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A) + Q - P
    assert np.abs(residual).max() <= 1e-8 * np.abs(P).max()
    np.testing.assert_allclose(lqr.K, np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A), rtol=1e-10)


def test_closed_loop_is_stable_and_beats_feedforward_on_the_reduced_model(lqr):
    rm = lqr.model
    A, B, K = rm.A, rm.B, lqr.K
    assert np.abs(np.linalg.eigvals(A - B @ K)).max() < 1.0
    assert np.abs(np.linalg.eigvals(A - lqr.L @ lqr.C @ A)).max() < 1.0  # the filter's error dynamics
    # cycloidal manoeuvre on the reduced model, full state known: feedforward alone vs with LQR
    target, T0 = np.array([0.3]), np.array([1.5])
    law = make_law("cycloidal", psi0=target, T0=T0)
    n = int(round((1.5 + 2.0) / rm.dt))

    def cost(feedback: bool) -> float:
        z, J = np.zeros(rm.nz), 0.0
        for k in range(n):
            t = np.array([k * rm.dt])
            x = z - lqr.reference_state(law, t)[0]
            u_ff = float((law.evaluate(t + rm.dt)[1] - law.evaluate(t)[1])[0] / rm.dt)
            du = -float(K[0] @ x) if feedback else 0.0
            J += x @ lqr.Q @ x + lqr.R[0, 0] * du**2
            z = A @ z + B[:, 0] * (u_ff + du)
        return J

    J_ff, J_lqr = cost(False), cost(True)
    assert J_lqr < 0.5 * J_ff, (J_lqr, J_ff)


def test_batched_predict_keeps_per_row_filters(cfg, lqr):
    env = gym.make(ENV, config=OFF)
    obs, _ = env.reset(seed=0, options={"params": {}})
    state, start = None, np.array([True])
    history = []
    for _ in range(30):
        a, state = lqr.predict(obs, state, start)
        start = np.array([False])
        history.append((obs, a))
        obs, *_ = env.step(a)
    # a batch of two: row 0 continues, row 1 is the same stream from its start; episode_start resets row 1
    z = None
    for k, (o, a) in enumerate(history):
        batch = np.stack([o, history[0][0] if k == 0 else o])
        acts, z = lqr.predict(batch, z, np.array([k == 0, k == 0]))
        assert acts.shape == (2, 1) and z.shape == (2, lqr.model.nz)
        np.testing.assert_allclose(acts[:, 0], a[0], atol=1e-6)
    acts, z2 = lqr.predict(np.stack([history[0][0]] * 2), z, np.array([False, True]))
    assert acts[1, 0] == pytest.approx(history[0][1][0], abs=1e-6)  # row 1 restarted from rest
    assert not np.allclose(z2[0], z2[1])


def episode(policy, config, seed):
    env = gym.make(ENV, config=config)
    cfg = env.unwrapped.config
    obs, _ = env.reset(seed=seed, options={"params": randomize.means(cfg, env.unwrapped.core.k_auto)})
    state, start, done = None, np.array([True]), False
    while not done:
        a, state = policy.predict(obs, state, start)
        start = np.array([False])
        obs, _, term, trunc, _ = env.step(a)
        done = term or trunc
    return {k: float(np.ravel(v)[0]) for k, v in env.unwrapped.metrics().items()}


def test_lqr_reaches_the_target_with_less_residual_vibration(cfg, lqr):
    m_lqr = episode(lqr, OFF, 0)
    m_cyc = episode(make_policy("cycloidal", cfg), OFF, 0)
    assert m_lqr["final_angle_error"] < 1e-3 and m_lqr["final_rate_error"] < 1e-3, m_lqr
    # measured: 1.3e-4 m against 6.0e-3 m
    assert m_lqr["residual_rms"] < 0.1 * m_cyc["residual_rms"], (m_lqr["residual_rms"], m_cyc["residual_rms"])


@pytest.mark.parametrize("seed", [0, 1])
def test_lqr_damps_a_tip_impulse(cfg, lqr, seed):
    m_lqr = episode(lqr, IMPULSE, seed)
    m_cyc = episode(make_policy("cycloidal", cfg), IMPULSE, seed)
    assert m_lqr["final_angle_error"] < 1e-3 and m_lqr["final_rate_error"] < 1e-3, m_lqr
    assert m_lqr["residual_rms"] < 0.5 * m_cyc["residual_rms"], (m_lqr["residual_rms"], m_cyc["residual_rms"])
