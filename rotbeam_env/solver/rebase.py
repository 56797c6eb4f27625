"""The modal basis re-linearised about the deformed beam, for large deflection (docs/integrator.md).

The step splits Eq. 28 into exact modal propagators and a right side rho in the modes Phi_0 of the
undeformed beam. At large deflection that split fails: the beam's stiff axial directions turn with
it, so in the undeformed modes the tangent stiffness is diag(omega_0^2) + J, J = Phi_0^T K_nl(q) Phi_0,
with entries hundreds of times the bending stiffness (EA sin^2 of the chord angle) that cancel
between bending and axial modes, and rho carries them.

Rebasing a sample replaces its modes by those of the tangent at its current state q_b,
diag(omega_0^2) + J(q_b) = V Lambda V^T (V orthogonal: the new modes Phi_0 V stay mass-normalised),
with modal coordinates xi = V^T eta_0. The left side takes Lambda and the Rayleigh damping
eta1 + eta2 Lambda; exactness needs back in rho

    rho_b = V^T rho_0 + N (xi + eta2 xi'),    N = V^T J(q_b) V = Lambda - V^T diag(omega_0^2) V,

where rho_0 is the right side in the undeformed modes (the model's damping stays
C = eta1 M + eta2 K0: eta2 N xi' is the part of eta2 K0 q' that the new diagonal does not hold).
N is formed as Lambda - V^T diag(omega_0^2) V, which keeps the model exact to rounding however
accurately V came out; only the modes that J couples turn (`COUPLED`), so that the rounding of the
stiff hub-spring modes' omega^2 stays out of the others. rho's past value (the predictor's and the
stiff modes' quadratic) is rewritten too, from the state at the last step's start.
A sample is rebased at a step's start when a section rotation has moved by more than `angle` [rad]
since its last basis; one that never does keeps the undeformed modes, and its numbers are those
of a run without rebasing. Shapes: B samples, n modes (= n free dofs).
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.fem import assembly
from rotbeam_env.fem.modal import ModalSystem
from rotbeam_env.fem.model import BeamModel, tangent
from rotbeam_env.solver.arrays import matvec

#: A mode turns with the tangent where some coupling |J_ij| reaches this share of omega_i omega_j [-]
COUPLED = 1e-2


class Rebasing:
    """The per-sample bases of a Stepper: V (B, n, n) against the undeformed modes, N (B, n, n) as
    above, the section rotations at the last rebase (B, n_theta) and the undeformed `base` system."""

    def __init__(self, model: BeamModel, system: ModalSystem, angle: float):
        if not (np.isfinite(angle) and angle > 0):
            raise ValueError(f"integrator.rebase_angle: {angle!r} is not a positive angle [rad]")
        self.angle = float(angle)
        self.base = ModalSystem(*(np.array(a, copy=True) for a in system))
        B, n = system.omega.shape
        self.V = np.broadcast_to(np.eye(n), (B, n, n)).copy()
        self.N = np.zeros((B, n, n))
        self.on = np.zeros(B, bool)  # N is nonzero
        self.rows = np.flatnonzero(model.free % assembly.DOFS_PER_NODE == assembly.THETA)
        self.theta_b = np.zeros((B, self.rows.size))
        self.Phi_theta = np.ascontiguousarray(system.Phi[:, self.rows])  # the rotations' rows of the modes
        self.count = 0  # rebases so far, all samples
        self.last_start = None  # (t, eta, eta') at the start of the last step (`Stepper.advance`)

    def reset(self, idx, system: ModalSystem) -> None:
        """Samples idx are new plants at rest (`system` of len(idx) samples) in their undeformed modes."""
        for mine, new in zip(self.base, system):
            mine[idx] = new
        self.V[idx] = np.eye(self.V.shape[-1])
        self.N[idx] = 0.0
        self.on[idx] = False
        self.theta_b[idx] = 0.0
        self.Phi_theta[idx] = system.Phi[:, self.rows]

    def due(self, eta: np.ndarray, active: np.ndarray) -> np.ndarray:
        """The active samples (B,) bool whose section rotations moved by more than `angle` since
        their last basis; their indices."""
        theta = matvec(self.Phi_theta, eta)
        return np.flatnonzero(active & (np.abs(theta - self.theta_b).max(-1, initial=0.0) > self.angle))

    def linear(self, idx, eta: np.ndarray, deta: np.ndarray) -> np.ndarray:
        """N (xi + eta2 xi') of samples idx (all: None), (len, n)."""
        sl = slice(None) if idx is None else idx
        e2 = self.base.rayleigh[sl, 1][:, None]
        return matvec(self.N[sl], eta + e2 * deta)

    def rebase(self, model: BeamModel, system: ModalSystem, idx, eta, deta, r0, past=None):
        """Rebase samples idx at their state (eta, eta') and rho r0 = rho(state) (len(idx), n) each,
        in their current bases and without the low modes' split: `system`'s rows, N and V in place.
        `past` = (r_prev, eta_prev, eta_prev'): rho at the last step's start and that state, rewritten
        too (rho's past value in the new split needs the state it was taken at: N couples it).
        Returns (xi, xi', rho, rho's past value or None) in the new bases and the samples rebased:
        those whose tangent is positive definite (a buckling one keeps its basis and its rows)."""
        b = self.base
        e1, e2 = b.rayleigh[idx, 0][:, None], b.rayleigh[idx, 1][:, None]
        V0, N0 = self.V[idx], self.N[idx]
        eta0, deta0 = matvec(V0, eta), matvec(V0, deta)  # the undeformed modes' coordinates
        rho0 = matvec(V0, r0 - matvec(N0, eta + e2 * deta))  # rho_0 at this state
        if past is not None:
            s_prev = past[1] + e2 * past[2]
            rho0_prev, s0_prev = matvec(V0, past[0] - matvec(N0, s_prev)), matvec(V0, s_prev)
        q = matvec(b.Phi[idx], eta0)
        part = model if model.S == 1 else model.take(idx)
        J = tangent(part, q, b.Phi[idx])  # Phi_0^T K_nl(q) Phi_0, (len(idx), n, n)
        J = 0.5 * (J + np.swapaxes(J, -1, -2))
        w02 = b.omega[idx] ** 2
        # only the modes the tangent couples turn: a mode whose couplings are all small against
        # its stiffness (|J_ij| < COUPLED omega_i omega_j: the stiff hub-spring modes) keeps its
        # column, so that eigh's rounding (eps ||A||, ||A|| their omega^2) stays out of the others
        w0 = b.omega[idx]
        coupled = (np.abs(J) >= COUPLED * w0[:, :, None] * w0[:, None, :]).any(-1)
        J = np.where(coupled[:, :, None] & coupled[:, None, :], J, 0.0)
        lam, V = np.linalg.eigh(J + w02[:, :, None] * np.eye(w02.shape[-1]))
        ok = lam[:, 0] > 0.0
        Vt = np.swapaxes(V, -1, -2)
        # N from Lambda and V as they came out (not V^T J V): the propagators take Lambda, so
        # Lambda - N = V^T diag(omega_0^2) V must hold to rounding for the left side plus N to be
        # the model's K0, however accurately eigh resolved V (the stiff hub-spring modes make
        # the matrix graded; its eigenvectors are exact only to eps ||A|| / gap)
        N = lam[:, :, None] * np.eye(lam.shape[-1]) - (Vt * w02[:, None, :]) @ V
        N = 0.5 * (N + np.swapaxes(N, -1, -2))
        xi, dxi = matvec(Vt, eta0), matvec(Vt, deta0)
        rho = matvec(Vt, rho0) + matvec(N, xi + e2 * dxi)
        rho_prev = None
        if past is not None:
            rho_prev = matvec(Vt, rho0_prev) + matvec(N, matvec(Vt, s0_prev))
            rho_prev = np.where(~ok[:, None], past[0], rho_prev)
        sel, V, Vt, N, lam = idx[ok], V[ok], Vt[ok], N[ok], lam[ok]
        system.omega[sel] = np.sqrt(lam)
        system.c[sel] = e1[ok] + e2[ok] * lam
        system.Phi[sel] = b.Phi[sel] @ V
        system.PhiT[sel] = Vt @ b.PhiT[sel]
        system.Ghat[sel] = Vt @ b.Ghat[sel] @ V
        system.fA[sel] = matvec(Vt, b.fA[sel])
        system.fT[sel] = matvec(Vt, b.fT[sel])
        self.V[sel], self.N[sel], self.on[sel] = V, N, True
        self.Phi_theta[sel] = system.Phi[sel][:, self.rows]
        self.theta_b[sel] = q[ok][:, self.rows]
        self.count += sel.size
        keep = ~ok[:, None]
        return np.where(keep, eta, xi), np.where(keep, deta, dxi), np.where(keep, r0, rho), rho_prev, sel
