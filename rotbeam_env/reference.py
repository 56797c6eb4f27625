"""Independent reference solution of Eq. 28 by scipy's implicit Radau IIA, one sample (docs/model.md, docs/integrator.md).

First-order form with W = (q, q') (free dofs, SI: q in m and rad, q' in m/s and rad/s):

    q'' = M^-1 [ psi'^2 f_A - psi'' f_T - (C - psi' G) q' - (K - psi'^2 M_c - psi''/2 G) q - f_nl(q) ]

with C = eta1 M + eta2 K (Rayleigh on the first two non-rotating modes, `modal.rayleigh_coefficients`)
and the analytic Jacobian

    dW'/dW = [[0, I], [-M^-1 K_T, -M^-1 (C - psi' G)]],   K_T = K + K_nl(q) - psi'^2 M_c - psi''/2 G.

M_c is the spin-softening mass (`fem.model.spin_mass`): M for the paper's energies, M without its
rotary-inertia part for the co-rotational one.

It shares only the assembled model (M, K, G, f_A, f_T, f_nl, K_nl) with the exponential modal
integrator, not its modal basis, step or iteration, so it checks the time integration. The law
is integrated piecewise between its breakpoints, with a restart at each one (psi'' jumps there),
and evaluated from the left at the end of each piece. It is slow (dense Jacobians, tight
tolerances): use short windows and coarse meshes.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg
from scipy.integrate import solve_ivp

from rotbeam_env.fem.modal import rayleigh_coefficients
from rotbeam_env.fem.model import centrifugal_load, internal_force, spin_mass, stiffness, tangent, tangential_load
from rotbeam_env.simulate import model_from_config, springs


def radau(
    config,
    law,
    t_end: float,
    t_eval,
    *,
    k_v=None,
    k_theta=None,
    alpha=None,
    rtol: float = 1e-8,
    atol_q: float = 1e-12,
    atol_v: float = 1e-9,
    q0=None,
    dq0=None,
) -> dict:
    """Integrate Eq. 28 from rest (W0 = 0), or from q0, dq0, over [0, t_end] [s] for one sample, by Radau.

    config: a `Config`; law: a hub law of batch size 1; t_eval: output instants [s] (K,), sorted,
    within [0, t_end]. k_v [N/m], k_theta [N m/rad], alpha [rad] default to the config's means
    (`simulate.springs`, `beam.clamp_angle`). rtol, atol_q [m, rad], atol_v [m/s, rad/s]: solve_ivp
    tolerances. q0, dq0: the initial free dofs (n,) [m, rad] and rates (n,) [m/s, rad/s], zero if None.
    Returns dict: t (K,) [s], tip_v (K,) [m], tip_u (K,) [m], q (K, n) free dofs, dq (K, n) their rates,
    nfev (int, right-hand side evaluations), wall_s (float) [s].
    """
    if law.batch_size != 1:
        raise ValueError(f"reference.radau integrates one sample: the law has batch size {law.batch_size}")
    model = model_from_config(config)
    kv0, kt0 = springs(config, model)
    k_v = kv0 if k_v is None else float(k_v)
    k_theta = kt0 if k_theta is None else float(k_theta)
    alpha = config.beam.clamp_angle if alpha is None else float(alpha)
    n = model.n
    M, G, Mc = model.M[0], model.G[0], spin_mass(model)[0]
    K = stiffness(model, k_v, k_theta)[0]
    fA = centrifugal_load(model, alpha)[0]
    fT = tangential_load(model, alpha)[0]
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True, subset_by_index=[0, 1])
    eta1, eta2 = rayleigh_coefficients(np.sqrt(w2[0]), np.sqrt(w2[1]), *config.damping.zeta)
    C = eta1 * M + eta2 * K
    Minv = np.linalg.inv(M)
    MiK, MiG, MiC = Minv @ K, Minv @ G, Minv @ C
    MifA, MifT = Minv @ fA, Minv @ fT
    # M^-1 M_c q: q itself unless M_c differs from M (the co-rotational energy with rotary inertia)
    soft = (lambda q: q) if model.rotary_mass is None else (lambda q, A=Minv @ Mc: A @ q)  # noqa: E731
    eye, zero = np.eye(n), np.zeros((n, n))

    def hub(t, t_b, t_a):
        side = "left" if t > 0.5 * (t_a + t_b) else "right"
        _, w, a = law.evaluate(t, side=side)
        return float(np.ravel(w)[0]), float(np.ravel(a)[0])

    def piece(t_a, t_b):
        def rhs(t, W):
            q, v = W[:n], W[n:]
            w, a = hub(t, t_b, t_a)
            acc = w**2 * MifA - a * MifT - (MiC - w * MiG) @ v - (MiK - 0.5 * a * MiG) @ q + w**2 * soft(q)
            if model.nonlinear:
                acc = acc - Minv @ internal_force(model, q[None])[0]
            return np.concatenate([v, acc])

        def jac(t, W):
            w, a = hub(t, t_b, t_a)
            KT = K - w**2 * Mc - 0.5 * a * G
            if model.nonlinear:
                KT = KT + tangent(model, W[None, :n])[0]
            return np.block([[zero, eye], [-Minv @ KT, -(MiC - w * MiG)]])

        return rhs, jac

    t_eval = np.asarray(t_eval, float)
    bps = np.asarray(law.breakpoints(), float).ravel()
    nodes = np.concatenate([[0.0], np.sort(bps[(bps > 0.0) & (bps < t_end)]), [t_end]])
    atol = np.concatenate([np.full(n, atol_q), np.full(n, atol_v)])
    W = np.zeros(2 * n)
    for part, x in ((slice(0, n), q0), (slice(n, 2 * n), dq0)):
        if x is not None:
            W[part] = np.asarray(x, float).reshape(n)
    Q = np.full((t_eval.size, n), np.nan)
    dQ = np.full((t_eval.size, n), np.nan)
    nfev = 0
    start = time.perf_counter()
    for t_a, t_b in zip(nodes[:-1], nodes[1:]):
        rhs, jac = piece(t_a, t_b)
        first = t_a == 0.0
        inside = (t_eval >= t_a) & (t_eval <= t_b) if first else (t_eval > t_a) & (t_eval <= t_b)
        te = t_eval[inside]
        extra = not (te.size and te[-1] == t_b)  # the end state is needed for the restart
        sol = solve_ivp(
            rhs,
            (t_a, t_b),
            W,
            method="Radau",
            t_eval=np.append(te, t_b) if extra else te,
            jac=jac,
            rtol=rtol,
            atol=atol,
        )
        if not sol.success:
            raise RuntimeError(f"reference.radau failed on [{t_a}, {t_b}] s: {sol.message}")
        Q[inside] = sol.y[:n, : te.size].T
        dQ[inside] = sol.y[n:, : te.size].T
        W = sol.y[:, -1]
        nfev += sol.nfev
    wall = time.perf_counter() - start
    return {
        "t": t_eval,
        "tip_v": Q[:, model.tip_v],
        "tip_u": Q[:, model.tip_u],
        "q": Q,
        "dq": dQ,
        "nfev": nfev,
        "wall_s": wall,
    }


def static_tip_deflection(config, model, tip: float) -> np.ndarray:
    """Free dofs (n,) [m, rad] of the cantilever (hub at rest) under the dead transverse tip load that deflects its tip by `tip` [m]:
    Newton on (q, P) with the tip displacement prescribed (displacement control passes no limit point)."""
    K = stiffness(model, *springs(config, model))[0]
    n, i = model.n, model.tip_v
    e = np.zeros(n)
    e[i] = 1.0
    q, P = np.zeros((1, n)), tip / np.linalg.solve(K, e)[i]
    A = np.zeros((n + 1, n + 1))
    A[:-1, -1], A[-1, i] = -e, 1.0
    for _ in range(100):
        A[:-1, :-1] = K + tangent(model, q)[0]
        r = np.concatenate([P * e - q[0] @ K - internal_force(model, q)[0], [tip - q[0, i]]])
        x = np.linalg.solve(A, r)
        q[0] += x[:-1]
        P += x[-1]
        if np.abs(x[:-1]).max() <= 1e-14 * max(abs(tip), 1e-300):
            return q[0]
    raise RuntimeError(f"static_tip_deflection: Newton did not converge at tip = {tip} m")
