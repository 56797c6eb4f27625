"""The end-of-step solve by a chord Newton method, for samples whose fixed point does not contract.

R(r1) = r1 - rho(base + W r1) = 0 with the consistent tangent: J = I - (d rho/d eta) W_eta -
(d rho/d eta') W_eta' (`rho.ModalRHS.jacobian_inverse`). A sample's last inverse Jacobian is
reused while it contracts the residual by 4 per iteration, and refreshed where it does not
(strongly non-linear steps: the Kane spin-up, slender beams); the converged r1 is the same,
only the cost of the tangent is saved.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rotbeam_env.solver.arrays import energy_norm, matvec
from rotbeam_env.solver.rho import ModalRHS
from rotbeam_env.solver.state import ChordState


class EndOfStep(NamedTuple):
    """The end-of-step equation of samples idx (m,): the end state is (base_e + W_eta r1, base_d +
    W_eta' r1), W = w1 (m, n, 2), under the hub rates hub = (psi', psi'') (m,) each; omega (m, n)
    weighs the modal energy norm."""

    idx: np.ndarray
    hub: tuple
    base_e: np.ndarray
    base_d: np.ndarray
    w1: np.ndarray
    omega: np.ndarray

    def norm_w(self, x) -> np.ndarray:
        """The energy norm of the end-state change W x, (m,)."""
        return energy_norm(self.omega, self.w1[..., 0] * x, self.w1[..., 1] * x)


class Tolerance(NamedTuple):
    rtol: float  # of the solve, relative, in the modal energy norm
    max_newton: int  # iterations: Newton for max_newton / 2, then as long as the chord contracts


def chord_newton(rhs: ModalRHS, eq: EndOfStep, r1: np.ndarray, chord: ChordState, tol: Tolerance):
    """Newton on R(r1) = r1 - rho(base + W r1) from r1 (m, n); returns (r1, converged (m,), Jacobians formed).

    Converged samples stay where they are: a sample's result must not depend on how many
    iterations the rest of its batch needs."""
    idx, hub, w1 = eq.idx, eq.hub, eq.w1
    ok = np.zeros(idx.size, bool)
    jacobians = 0

    def residual(r):
        eta1 = eq.base_e + w1[..., 0] * r
        deta1 = eq.base_d + w1[..., 1] * r
        r_new, q1 = rhs(hub, eta1, deta1, idx)
        R = r - r_new
        return R, q1, eq.norm_w(R), energy_norm(eq.omega, eta1, deta1)

    R, q1, nR, scale = residual(r1)
    Jinv = chord.Jinv[idx]
    # a sample's last Jacobian is reused while it contracts the residual by 4 per iteration
    # and refreshed at the current iterate where it does not (`stale`)
    stale = ~chord.J_ok[idx]
    for it in range(tol.max_newton + tol.max_newton // 2):
        stale &= ~ok
        if stale.any():
            sub = np.flatnonzero(stale)
            jacobians += sub.size
            Jinv[sub] = rhs.jacobian_inverse(idx[sub], (hub[0][sub], hub[1][sub]), w1[sub], q1[sub])
        dr = matvec(Jinv, R)
        # converged when the next correction is within the tolerance: it is then applied
        # without another evaluation
        err = eq.norm_w(dr)
        small = ~ok & np.isfinite(err) & (err <= tol.rtol * (scale + eq.norm_w(r1)))
        r1 = np.where(small[:, None], r1 - dr, r1)
        ok |= small
        if ok.all():
            break
        dr = np.where(ok[:, None], 0.0, dr)
        # backtracking: halve a sample's update until its residual does not grow (a poor
        # predictor in a strongly non-linear step otherwise sends plain Newton astray)
        lam = np.ones(idx.size)
        for _ in range(6):
            trial = r1 - lam[:, None] * dr
            R_t, q_t, nR_t, scale_t = residual(trial)
            # (a residual already below the tolerance is not "worse": rounding, not divergence)
            worse = ~ok & ~((nR_t <= nR) | (nR_t <= 0.1 * tol.rtol * scale_t)) & np.isfinite(nR)
            if not worse.any():
                break
            lam = np.where(worse, 0.5 * lam, lam)
        slow = (lam < 1.0) | ~(nR_t <= 0.25 * nR)
        r1, R, q1, nR, scale = trial, R_t, q_t, nR_t, scale_t
        # a reused Jacobian that contracts by less than 4 (or needed backtracking) is refreshed;
        # after max_newton / 2 iterations so is a fresh one that did (plain Newton where the
        # chord stalls). A chord iteration that still contracts keeps its Jacobian however
        # long it runs: refreshing every sample after max_newton / 2 iterations spent a
        # Jacobian (the cost of 7 residuals) on the last correction of 40 % of the slender
        # arm's steps (0.89 -> 0.52 Jacobians a step, the same residual count)
        stale = ~ok & slow & (~stale | (it + 1 >= tol.max_newton // 2))
    chord.Jinv[idx] = Jinv
    chord.J_ok[idx] = np.isfinite(Jinv).all((-1, -2))
    return r1, ok, jacobians
