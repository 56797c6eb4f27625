"""The modal right-hand side of Eq. 28 and its derivatives, batched over samples.

In the mass-normalised modes q = Phi eta (docs/integrator.md, "The scheme"),

    rho = psi'^2 (Phi^T f_A + eta - Ihat eta) - psi'' Phi^T f_T + Ghat (psi''/2 eta + psi' eta')
          - Phi^T f_nl(Phi eta) + shift eta_low

where the last term gives back the part psi'^2 (g - 1) eta of the k low modes that the step moved
into their propagators (`state.LowModes`). The centrifugal softening is -psi'^2 M_c q with M_c the
spin-softening mass (fem.model.spin_mass), so psi'^2 (I - Ihat) eta in the modes, Ihat = Phi^T R Phi
with R = M - M_c the rotary-inertia part of M that does not soften: none for the paper's energies
(Ihat = 0); for the co-rotational one, whose sections (and tip body) turn at exactly psi' + theta',
R holds J22rho and J_p (docs/large_motion.md). It is applied on the free dofs, as the load
psi'^2 R q beside f_nl (R is banded; Ihat would be dense). Shapes: B samples, n modes, nf free dofs.
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.fem.modal import ModalSystem
from rotbeam_env.fem.model import BeamModel, internal_force, tangent
from rotbeam_env.solver.arrays import matvec
from rotbeam_env.solver.state import LowModes, Stats


def stiffening(model: BeamModel, system: ModalSystem, k: int, geometric: bool = True) -> np.ndarray:
    """g (B, k): the k low modes' stiffness per unit psi'^2 beyond the -1 of the softening of M:
    diag(Phi^T K_nl(q_1) Phi), q_1 = K^-1 f_A the centrifugal deflection per unit psi'^2, plus
    diag(Ihat), the rotary part that does not soften (`rotary_mass`; 0 for the paper's energies).

    K_nl of the cubic energy is linear in q, so the geometric stiffness at hub speed Omega
    is Omega^2 K_nl(q_1) to first order. `geometric` False: the rotary part alone (for modes of
    the tangent at a deformed state, `rebase`, whose stiffness holds its pre-stress already)."""
    B = system.omega.shape[0]
    g = np.zeros((B, k))
    if model.nonlinear and geometric:
        q1 = matvec(system.Phi, system.fA / system.omega**2)
        # only the re-linearised modes use it: the tangent projected on them (the full tangent
        # took 5.4 of a 64-env reset's 15 ms)
        g = np.diagonal(tangent(model, q1, system.Phi[..., :k]), axis1=-2, axis2=-1).copy()
    if model.rotary_mass is not None:
        low = system.Phi[..., :k]
        g = g + np.einsum(
            "bik,bik->bk", low, np.broadcast_to(model.rotary_mass, (B,) + model.rotary_mass.shape[1:]) @ low
        )
    return g


def rotary_load(model: BeamModel, q: np.ndarray, w2: np.ndarray) -> np.ndarray:
    """psi'^2 R q [N] (B, nf) for q (B, nf), w2 = psi'^2 (B,): what the rotary-inertia part R of M
    (`model.rotary_mass`, not None) gives back of the softening -psi'^2 M q (`fem.model.spin_mass`)."""
    R = model.rotary_mass
    Rq = q @ R[0] if R.shape[0] == 1 else matvec(R, q)  # (R symmetric)
    return w2[:, None] * Rq


class ModalRHS:
    """rho of Eq. 28 for a model, its modal system and the low modes' split; counts its batched
    evaluations in `stats.evaluations`."""

    def __init__(self, model: BeamModel, system: ModalSystem, low: LowModes, stats: Stats):
        self.model, self.system, self.low, self.stats = model, system, low, stats
        self.rebasing = None  # a solver.rebase.Rebasing: the samples' modes of a deformed state

    def __call__(self, hub, eta, deta, idx=None):
        """rho for hub = (psi', psi'') and the state of all samples or the subset idx; (rho, q)."""
        s = self.system
        sl = slice(None) if idx is None else idx
        w, a = hub[0][:, None], hub[1][:, None]
        if np.any(w) or np.any(a):
            r = w**2 * (s.fA[sl] + eta) - a * s.fT[sl] + matvec(s.Ghat[sl], 0.5 * a * eta + w * deta)
        else:  # hub at rest (after a manoeuvre): no rotation-induced terms
            r = np.zeros_like(eta)
        q = matvec(s.Phi[sl], eta)
        nonlinear, rotary = self.model.nonlinear, self.model.rotary_mass is not None and np.any(w)
        if nonlinear or rotary:  # the forces on the free dofs: f_nl(q) + psi'^2 R q
            model = self.model if idx is None else self.model.take(idx)
            f = internal_force(model, q) if nonlinear else 0.0
            if rotary:
                f = f + rotary_load(model, q, w[:, 0] ** 2)
            r = r - matvec(s.PhiT[sl], f)
        k = self.low.k
        r[:, :k] += self.low.shift[sl] * eta[:, :k]  # moved into the propagator
        if self.rebasing is not None and self.rebasing.on.any():
            r += self.rebasing.linear(idx, eta, deta)
        self.stats.evaluations += 1
        return r, q

    def hub_jump(self, before, after, eta, deta) -> np.ndarray:
        """rho's change when (psi', psi'') jumps from `before` to `after` ((B,) each) at the state
        (eta, eta'): only the hub terms move (B, n)."""
        (w0, a0), (w1, a1) = before, after
        dw2, da, dw = (w1**2 - w0**2)[:, None], (a1 - a0)[:, None], (w1 - w0)[:, None]
        s = self.system
        jump = dw2 * (s.fA + eta) - da * s.fT + matvec(s.Ghat, 0.5 * da * eta + dw * deta)
        if self.model.rotary_mass is not None and np.any(dw2):  # the softening's jump: dw2 (I - Ihat) eta
            jump = jump - matvec(s.PhiT, rotary_load(self.model, matvec(s.Phi, eta), dw2[:, 0]))
        return jump

    def jacobian_inverse(self, idx, hub, w1, q1) -> np.ndarray:
        """(I - d rho/d r1)^-1 of the end-of-step equation r1 = rho(base + W r1) for the samples idx
        at the iterate q1, (len(idx), n, n); NaN where singular. W = w1 (len(idx), n, 2) holds the
        weights of r1 in eta and eta': J = I - (d rho/d eta) W_eta - (d rho/d eta') W_eta'."""
        s = self.system
        w, a = hub
        n = s.omega.shape[1]
        eye = np.eye(n)
        D_deta = w[:, None, None] * s.Ghat[idx]  # d rho / d eta'
        D_eta = (w**2)[:, None, None] * eye + 0.5 * a[:, None, None] * s.Ghat[idx]
        low = np.arange(self.low.k)
        D_eta[:, low, low] += self.low.shift[idx]  # the re-linearised part moved into the propagator
        if self.rebasing is not None:  # rho_b's N (xi + eta2 xi')
            N = self.rebasing.N[idx]
            D_eta = D_eta + N
            D_deta = D_deta + self.rebasing.base.rayleigh[idx, 1][:, None, None] * N
        nonlinear, rotary = self.model.nonlinear, self.model.rotary_mass is not None
        if nonlinear or rotary:  # d f / dq of f = f_nl(q) + psi'^2 R q
            model = self.model.take(idx)
            K = tangent(model, q1) if nonlinear else 0.0
            if rotary:
                K = K + (w**2)[:, None, None] * model.rotary_mass
            D_eta = D_eta - s.PhiT[idx] @ K @ s.Phi[idx]
        J = eye - D_eta * w1[:, None, :, 0] - D_deta * w1[:, None, :, 1]
        return _inverse(J)


def _inverse(J: np.ndarray) -> np.ndarray:
    """Inverses of a stack of matrices; NaN for the singular ones."""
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
