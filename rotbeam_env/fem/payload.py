"""A rigid tip body (payload): its terms in M, G, f_A and f_T, as the point-body limit of the element integrals.

The body has mass m_p [kg] and rotary inertia J_p [kg m^2] about its own centre, which sits on the
tip node (x = L). Its kinetic energy is that of the beam's distributed terms with the densities
concentrated there, rhoA(x) -> m_p delta(x - L) and rhoI(x) -> J_p delta(x - L): the integrals of
Eqs. 22, 23, 26 and 27 (as corrected in docs/model.md) then reduce to the shape functions at x = L,
which interpolate the nodal values exactly (N_u(L) = e_u, N_v(L) = e_v, N_theta(L) = e_theta of the tip):

    M   += m_p (e_u e_u^T + e_v e_v^T) + J_p e_th e_th^T                       (Eq. 22)
    G   += 2 m_p (e_u e_v^T - e_v e_u^T)                                        (Eq. 23, skew)
    f_A += m_p (L + R0 cos alpha) e_u - m_p R0 sin alpha e_v                  (Eq. 26)
    f_T += m_p (L + R0 cos alpha) e_v + m_p R0 sin alpha e_u + J_p e_th       (Eq. 27)

The alpha dependence is carried by the load basis (element.LoadBasis), so the body adds m_p L and
m_p to the x-weighted and plain mass integrals on u and v, and J_p to the rotary one on theta.
These terms are all linear in q: the strain energy (every strain model) does not see the body.
Its rotation enters as the beam's sections do (moderate rotation): -psi'^2 M q softens theta_tip by
psi'^2 J_p, the linearised rigid rotation's term.
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.fem import assembly, element


def admissible(mass, inertia) -> tuple[np.ndarray, np.ndarray]:
    """The payload's mass [kg] and inertia [kg m^2] as arrays (P,) (P = 1, or one per sample), checked.

    Each is a number or an array (P,) of finite numbers >= 0; the two broadcast together."""
    out = []
    for key, value in (("payload.mass", mass), ("payload.inertia", inertia)):
        try:
            x = np.atleast_1d(np.asarray(value, dtype=float))
        except (TypeError, ValueError):
            raise ValueError(
                f"{key} = {value!r} is not admissible: must be a finite number >= 0 or an array (B,) of them"
            ) from None
        if x.ndim != 1 or isinstance(value, bool):
            raise ValueError(
                f"{key} = {value!r} is not admissible: must be a finite number >= 0 or an array (B,) of them"
            )
        bad = ~(np.isfinite(x) & (x >= 0.0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            where = f" (sample {i})" if x.size > 1 else ""
            raise ValueError(f"{key} = {x[i]}{where} is not admissible: must be a finite number >= 0")
        out.append(x)
    m, J = out
    if m.size != J.size and 1 not in (m.size, J.size):
        raise ValueError(f"payload.mass ({m.size},) and payload.inertia ({J.size},): the samples must agree")
    P = max(m.size, J.size)
    return np.broadcast_to(m, (P,)).copy(), np.broadcast_to(J, (P,)).copy()


def tip_dofs(n_elem: int) -> tuple[int, int, int]:
    """Global indices of the tip node's u, v, theta (the tip is never constrained)."""
    base = assembly.DOFS_PER_NODE * n_elem
    return base + assembly.U, base + assembly.V, base + assembly.THETA


def add_to_matrices(M: np.ndarray, G: np.ndarray, n_elem: int, mass: np.ndarray, inertia: np.ndarray):
    """M (S, N, N) [kg] and G (S, N, N) [kg] on the global dofs with the body's terms; (S, N, N) each.

    mass, inertia (S,) or (1,); the inputs are not modified."""
    iu, iv, it = tip_dofs(n_elem)
    M, G = M.copy(), G.copy()
    M[:, iu, iu] += mass
    M[:, iv, iv] += mass
    M[:, it, it] += inertia
    G[:, iu, iv] += 2.0 * mass
    G[:, iv, iu] -= 2.0 * mass
    return M, G


def add_to_loads(
    loads: element.LoadBasis, n_elem: int, length: float, mass: np.ndarray, inertia: np.ndarray
) -> element.LoadBasis:
    """The global load basis (each (S, N)) with the body's point terms (see the module docstring)."""
    iu, iv, it = tip_dofs(n_elem)
    mX, mU, mV, mVX, iT = (np.array(a, float) for a in loads)
    mX[:, iu] += mass * length
    mU[:, iu] += mass
    mV[:, iv] += mass
    mVX[:, iv] += mass * length
    iT[:, it] += inertia
    return element.LoadBasis(mX, mU, mV, mVX, iT)


def add_to_rotary(R: np.ndarray, n_elem: int, inertia: np.ndarray) -> np.ndarray:
    """The rotary-inertia part of M (S, N, N) [kg m^2] on the global dofs with the body's J_p on theta_tip.

    The co-rotational model turns sections and body by exactly psi' + theta' and so leaves this part
    out of its centrifugal softening (fem.model.spin_mass)."""
    it = tip_dofs(n_elem)[2]
    R = np.array(np.broadcast_to(R, (max(R.shape[0], inertia.size),) + R.shape[1:]))
    R[:, it, it] += inertia
    return R
