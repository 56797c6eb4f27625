"""The end-of-step solve by a chord Newton method, for samples whose fixed point does not contract.

R(r1) = r1 - rho(base + W r1) = 0 with the consistent tangent: J = I - (d rho/d eta) W_eta -
(d rho/d eta') W_eta'. A sample's last inverse Jacobian is reused while it contracts the residual
by 4 per iteration, and refreshed where it does not (strongly non-linear steps: the Kane spin-up,
slender beams). Mixed into `integrator.Stepper`, whose system, model and state it reads.
"""
from __future__ import annotations

import numpy as np

from rotbeam_env.solver.dense import _mv
from rotbeam_env.fem.model import tangent


class ChordNewton:
    def _jacobian_inverse(self, idx, hub, w1, q1):
        """(I - d rho/d r1)^-1 for the samples idx at the iterate q1, (len(idx), n, n); NaN where singular."""
        s = self.system
        w, a = hub
        eye = np.eye(self.n)
        D_deta = w[:, None, None] * s.Ghat[idx]  # d rho / d eta'
        D_eta = (w**2)[:, None, None] * eye + 0.5 * a[:, None, None] * s.Ghat[idx]
        low = np.arange(self.k)
        D_eta[:, low, low] += self._shift[idx]  # the re-linearised part moved into the propagator
        if self.model.nonlinear:
            D_eta = D_eta - s.PhiT[idx] @ tangent(self.model.take(idx), q1) @ s.Phi[idx]
        J = eye - D_eta * w1[:, None, :, 0] - D_deta * w1[:, None, :, 1]
        with np.errstate(all="ignore"):
            try:
                return np.linalg.inv(J)
            except np.linalg.LinAlgError:
                out = np.full_like(J, np.nan)
                for m in range(J.shape[0]):  # rare: find the singular ones
                    try:
                        out[m] = np.linalg.inv(J[m])
                    except np.linalg.LinAlgError:
                        pass
                return out

    def _newton(self, idx, hub, base_e, base_d, w1, r1):
        """Newton on R(r1) = r1 - rho(base + W r1) for the samples idx; returns (r1, converged).

        A chord method: the inverse Jacobian of a sample's last Newton step is reused while it
        contracts the residual by 4 per iteration, and refreshed (at the current iterate) where
        it does not; the converged r1 is the same, only the cost of the tangent is saved."""
        ok = np.zeros(idx.size, bool)

        def residual(r):
            eta1 = base_e + w1[..., 0] * r
            deta1 = base_d + w1[..., 1] * r
            r_new, q1 = self.rho(hub, eta1, deta1, idx)
            R = r - r_new
            return R, q1, self._norm(w1[..., 0] * R, w1[..., 1] * R, idx), self._norm(eta1, deta1, idx)

        R, q1, nR, scale = residual(r1)
        Jinv = self._Jinv[idx]
        # a sample's last Jacobian is reused while it contracts the residual by 4 per iteration
        # and refreshed at the current iterate where it does not (`stale`)
        stale = ~self._J_ok[idx]
        for it in range(self.max_newton + self.max_newton // 2):
            stale &= ~ok
            if stale.any():
                sub = np.flatnonzero(stale)
                self.stats.jacobians += sub.size
                Jinv[sub] = self._jacobian_inverse(idx[sub], (hub[0][sub], hub[1][sub]), w1[sub], q1[sub])
            dr = _mv(Jinv, R)
            # converged when the next correction is within the tolerance: it is then applied
            # without another evaluation. Converged samples stay where they are: a sample's
            # result must not depend on how many iterations the rest of its batch needs.
            err = self._norm(w1[..., 0] * dr, w1[..., 1] * dr, idx)
            small = ~ok & np.isfinite(err) & (err <= self.rtol * (scale + self._norm(w1[..., 0] * r1, w1[..., 1] * r1, idx)))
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
                worse = ~ok & ~((nR_t <= nR) | (nR_t <= 0.1 * self.rtol * scale_t)) & np.isfinite(nR)
                if not worse.any():
                    break
                lam = np.where(worse, 0.5 * lam, lam)
            slow = (lam < 1.0) | ~(nR_t <= 0.25 * nR)
            r1, R, q1, nR, scale = trial, R_t, q_t, nR_t, scale_t
            # a reused Jacobian that contracts by less than 4 (or needed backtracking) is refreshed;
            # after max_newton / 2 iterations so is a fresh one that did (plain Newton where the
            # chord stalls). A chord iteration that still contracts keeps its Jacobian however
            # long it runs: refreshing every sample after max_newton / 2 iterations, as before,
            # spent a Jacobian (the cost of 7 residuals) on the last correction of 40 % of the
            # slender arm's steps (0.89 -> 0.52 Jacobians a step, the same residual count)
            stale = ~ok & slow & (~stale | (it + 1 >= self.max_newton // 2))
        self._Jinv[idx] = Jinv
        self._J_ok[idx] = np.isfinite(Jinv).all((-1, -2))
        return r1, ok
