"""The MPC's quadratic program, condensed on the perturbations of the LQR law, one OSQP problem per plant.

Error state and its prediction
------------------------------
With the reduced model z_{k+1} = A z_k + B u_k (agents.lqr), the reference states r_k and the
reference inputs u_ff,k (agents.mpc), the error x_k = z_k - r_k obeys

    x_{k+1} = A x_k + B (u_k - u_ff,k) - w_k,      w_k = r_{k+1} - A r_k - B u_ff,k,

w_k being how far the reference is from a trajectory of the model (0 for a constant target).

Cost and the pre-stabilised parametrisation
-------------------------------------------
Over N intervals, with the LQR's Q, R (Bryson weights) and its Riccati cost-to-go P as the
terminal weight,

    J = sum_{k=1}^{N-1} x_k^T Q x_k + x_N^T P x_N + sum_{k=0}^{N-1} R (u_k - u_ff,k)^2.

The inputs are perturbations c_k of the LQR law, u_k = u_ff,k - K x_k + c_k (the closed-loop
paradigm of Rossiter, Kouvaritakis & Rice 1998), x_{k+1} = (A - B K) x_k + B c_k - w_k. Because
P solves the Riccati equation and K is its gain, for w = 0

    J + x_0^T Q x_0 = x_0^T P x_0 + (R + B^T P B) sum_k c_k^2

(completing the square at each step: x^T Q x + R u^2 + (A x + B u)^T P (A x + B u) = x^T P x +
(R + B^T P B) (u + K x)^2), so the condensed Hessian in c is (R + B^T P B) times the identity, x_0
enters only through the constraints, and with no active constraint and w = 0 the optimum is c = 0:
the LQR itself (both tested). w only adds a linear term (the preview of the reference). Condensed
on u directly, the Hessian was dominated by the hub-angle weight (1/s_psi^2 = 4e6), and OSQP
stopped at its tolerance with inputs up to 0.11 rad/s^2 from the exact optimum (0.01 here; the
same settings and 1500 problems of 8 closed-loop episodes). The cost is divided by R + B^T P B.

Constraints
-----------
Inputs: u_k = u_ff,k - K x_k + c_k is affine in c: rows -max_accel <= u_k <= max_accel.
Root strain: the environment's signal is c_f theta'(0) = row . q (rotbeam_env.envs.plant.
root_strain_row), q = Phi eta; in the reduced model eps = e . z with e = (0, 0, strain_i, 0) and the
static correction D u of the modes left out (agents.plant_models). At tau into interval k (ZOH over
tau: A_tau, B_tau), eps = e (A_tau z_k + B_tau u_k) + D u_k, z_k = x_k + r_k: affine in c, at the
instants `offsets` of every interval k = 0..N-1, in units of the allowable eps_max:

    -(1 + s_k) <= eps / eps_max <= 1 + s_k,     s_k >= 0,    cost + penalty (s_k + s_k^2 / 2).

The constraint is soft so that the QP is always feasible (a tip impulse can leave a free vibration
whose strain alone exceeds the limit); the L1 part is an exact penalty (s = 0 whenever the hard
problem is feasible and the penalty exceeds its multipliers: 1e4 in the scaled cost against
multipliers of order 1-10), the quadratic part keeps the problem strictly convex.

Solver
------
OSQP (Stellato et al. 2020), set up once: P and A fixed, each step updates q, l, u. Tolerances
`tol` (absolute and relative) on the scaled problem, termination checked every 5 iterations, rho
adapted every 25 (a fixed interval: OSQP's default adapts by the measured setup time, so its
iterates would depend on the machine). A solve stopped by max_iter still gives its iterate (the
action is clipped to [-1, 1]). Warm start "previous": OSQP starts from the last solution and rho;
"cold": from zero every step. The previous solution shifted one interval (the textbook tail warm
start) measured worse than unshifted (126 against 104 iterations per solve on the same replay) and
is not offered. `reset` starts an episode cold, with the initial rho, so that an episode's actions
do not depend on the episode the environment ran before.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .lqr import ReducedModel, zoh

WARM = ("previous", "cold")


def _osqp():
    """The osqp module, or an ImportError naming the extra that installs it."""
    try:
        import osqp
    except ImportError:
        raise ImportError(
            "agents.mpc needs the OSQP solver: pip install 'rotbeam-env[mpc]' (or pip install 'osqp>=1.0')"
        ) from None
    return osqp


class CondensedQP:
    """The QP of one plant over a horizon of N intervals (module docstring), set up once in OSQP.

    Variables x = (c_0..c_{N-1} [rad/s^2], s_0..s_{N-1} [-]) (no s without a strain limit): the
    perturbations of the LQR law u_k = u_ff,k - K x_k + c_k and the strain slacks. `solve` changes
    only the linear term and the bounds; the matrices stay those of the setup."""

    def __init__(
        self,
        rm: ReducedModel,
        D: float,
        Q,
        R: float,
        P_N,
        K,
        horizon: int,
        offsets,
        max_accel: float,
        strain_limit: float | None,
        penalty: float,
        settings: dict,
        warm: str,
    ):
        osqp = _osqp()
        N, nz = int(horizon), rm.nz
        self.N, self.nz, self.umax, self.limit, self.penalty, self.warm = (
            N,
            nz,
            float(max_accel),
            strain_limit,
            penalty,
            warm,
        )
        self.A, self.b = rm.A, rm.B[:, 0]
        K = np.asarray(K, float).reshape(nz)
        Phi = rm.A - np.outer(self.b, K)  # the LQR closed loop
        # x_k = Phi^k x_0 + sum_{j<k} Phi^(k-1-j) (B c_j - w_j), k = 0..N, as L_k v, v = (c, x_0, w_0..w_{N-1})
        nv = N + nz + N * nz
        Pk = np.empty((N + 1, nz, nz))
        Pk[0] = np.eye(nz)
        for k in range(N):
            Pk[k + 1] = Phi @ Pk[k]
        L = np.zeros((N + 1, nz, nv))
        for k in range(N + 1):
            L[k, :, N : N + nz] = Pk[k]
            for j in range(k):
                L[k, :, j] = Pk[k - 1 - j] @ self.b
                L[k, :, N + nz + j * nz : N + nz + (j + 1) * nz] = -Pk[k - 1 - j]
        a = -np.einsum("i,kiv->kv", K, L[:N])  # u_k - u_ff,k = a_k . v
        a[np.arange(N), np.arange(N)] += 1.0
        W = np.broadcast_to(Q, (N + 1, nz, nz)).copy()
        W[0], W[N] = 0.0, P_N  # x_0 is given; the terminal weight is the LQR cost-to-go
        J = np.einsum("kiv,kij,kjw->vw", L, W, L) + float(R) * a.T @ a  # the cost v^T J v
        self.h = float(np.mean(np.diag(J)[:N]))  # = R + B^T P B (module docstring); the cost in its units
        Jcc, self.Gq = J[:N, :N] / self.h, 2.0 * J[:N, N:] / self.h  # OSQP: x^T P x / 2 + q^T x
        self.Gu = a[:, N:]  # u_k = u_ff,k + Gu (x_0, w) + Mu c
        rows, lo, hi = [a[:, :N]], [-self.umax * np.ones(N)], [self.umax * np.ones(N)]
        P = [2.0 * Jcc]
        if strain_limit:
            # root strain at the recording instants tau_j of interval k: e A_tau z_k + (e B_tau + D) u_k,
            # z_k = x_k + r_k, in units of the allowable
            e = np.zeros(nz)
            e[2 : 2 + rm.k] = rm.strain
            At = [zoh(rm.F, rm.G, tau) for tau in offsets]
            self.cA = np.stack([e @ A for A, _ in At]) / strain_limit  # (m, nz)
            self.cb = np.array([e @ B[:, 0] + D for _, B in At]) / strain_limit  # (m,)
            m = self.m = self.cb.size
            E = (np.einsum("ja,kav->kjv", self.cA, L[:N]) + self.cb[None, :, None] * a[:, None, :]).reshape(N * m, nv)
            self.Ge = E[:, N:]
            S = sp.kron(sp.eye(N), np.ones((m, 1)))
            rows = [
                sp.hstack([sp.csc_matrix(rows[0]), sp.csc_matrix((N, N))]),
                sp.hstack([E[:, :N], -S]),
                sp.hstack([E[:, :N], S]),
                sp.hstack([sp.csc_matrix((N, N)), sp.eye(N)]),
            ]
            lo += [-np.inf * np.ones(N * m), -np.ones(N * m), np.zeros(N)]
            hi += [np.ones(N * m), np.inf * np.ones(N * m), np.inf * np.ones(N)]
            P.append(penalty * np.eye(N))
        self.Ac = sp.vstack([sp.csc_matrix(r) for r in rows], format="csc")
        self.P = sp.triu(sp.block_diag(P), format="csc")
        self.l, self.u = np.concatenate(lo), np.concatenate(hi)
        self.nx, self.nc = self.P.shape[0], self.Ac.shape[0]
        self.settings = dict(settings)
        self.prob = osqp.OSQP()
        self.prob.setup(self.P, np.zeros(self.nx), self.Ac, self.l, self.u, **self.settings)
        st = osqp.SolverStatus  # an unfinished solve still gives a usable iterate (the action is clipped)
        self._ok = {st.OSQP_SOLVED, st.OSQP_SOLVED_INACCURATE, st.OSQP_MAX_ITER_REACHED}
        self.reset()

    def reset(self) -> None:
        """A new episode: cold start (x = y = 0) and the initial step size rho, so that an episode's
        actions do not depend on what the environment's previous episode left in the solver."""
        self.x, self.y = np.zeros(self.nx), np.zeros(self.nc)
        self.prob.update_settings(rho=self.settings["rho"])
        self.prob.warm_start(x=self.x, y=self.y)
        self.iterations, self.slack = 0, 0.0

    def solve(self, z0: np.ndarray, r: np.ndarray, u_ff: np.ndarray) -> float:
        """u_0 [rad/s^2] from the state estimate z0 (nz,), the reference states r (N+1, nz) at
        k = 0..N and the reference inputs u_ff (N,) [rad/s^2]."""
        N = self.N
        w = r[1:] - r[:-1] @ self.A.T - np.outer(u_ff, self.b)  # how far the reference is from a model trajectory
        xw = np.concatenate([z0 - r[0], w.ravel()])
        q = np.zeros(self.nx)
        q[:N] = self.Gq @ xw
        u_free = u_ff + self.Gu @ xw  # the inputs of the LQR law (c = 0)
        l, u = self.l.copy(), self.u.copy()
        l[:N] -= u_free
        u[:N] -= u_free
        if self.limit:
            q[N:] = self.penalty  # the L1 part of the slack penalty
            M = N * self.m
            eps_free = self.Ge @ xw + (r[:N] @ self.cA.T).ravel() + np.outer(u_ff, self.cb).ravel()
            u[N : N + M] -= eps_free
            l[N + M : N + 2 * M] -= eps_free
        self.prob.update(q=q, l=l, u=u)
        if self.warm == "cold":
            self.prob.warm_start(x=np.zeros(self.nx), y=np.zeros(self.nc))
        res = self.prob.solve(raise_error=False)
        if res.info.status_val not in self._ok:
            raise RuntimeError(f"OSQP failed on the MPC problem: {res.info.status}")
        self.x, self.y, self.iterations = res.x.copy(), res.y.copy(), int(res.info.iter)
        self.slack = float(res.x[N:].max()) if self.limit else 0.0
        return float(u_free[0] + res.x[0])
