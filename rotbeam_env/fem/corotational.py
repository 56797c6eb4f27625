"""Co-rotational strain energy: the paper's linear element in each element's chord frame.

Geometrically exact in the plane (any rigid rotation of an element costs no energy), small
strain. For element e with nodal dofs (u1, v1, theta1, u2, v2, theta2), in the rotating
(alpha-inclined) beam frame:

    d = (L_e + u2 - u1, v2 - v1),   l = |d|,   ell = l - L_e = (l^2 - L_e^2) / (l + L_e)
    beta = atan2(d_y, d_x),         t_i = theta_i - beta      (end rotations relative to the chord)
    U_e = EA ell^2 / (2 L_e) + EI / (2 L_e (1 + P)) [(4 + P) t1^2 + 2 (2 - P) t1 t2 + (4 + P) t2^2]

with P = 12 EI / (kappa G A L_e^2) the shear parameter of Eq. 20 (P = 0: Euler-Bernoulli).
U_e = q_l^T K_e q_l / 2 for the local dofs q_l = (0, 0, t1, ell, 0, t2): the interdependent
Timoshenko element of Eq. 24 seen from its chord (Crisfield 1991, ch. 7; Simo & Vu-Quoc 1986),
so that its second variation at q = 0 is the paper's K exactly and f_nl = grad U - K q.

Only J11E, J22E and J11G enter. The section is doubly symmetric, so Eq. 24 has no stretching-
bending coupling; J33E and J22G belong to the quartic terms of the moderate-rotation Green-Lagrange
expansion (Eq. 14), which this formulation replaces, and are of relative order strain here.

Shapes: q (B, n) free dofs; per-element arrays (B, n_e); section constants (S, 1) with S = 1
or B (`BeamModel.constants`). Units SI (m, rad, N, J).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rotbeam_env.fem import assembly


class Chord(NamedTuple):
    """Element chord geometry and local deformations, each (B, n_e)."""

    c: np.ndarray  # cos of the chord angle beta [-]
    s: np.ndarray  # sin of the chord angle beta [-]
    l: np.ndarray  # chord length [m]  # noqa: E741
    ell: np.ndarray  # stretch l - L_e [m]
    t1: np.ndarray  # end rotations relative to the chord [rad]
    t2: np.ndarray


class LocalStiffness(NamedTuple):
    """The element's local stiffness: axial k_a = EA/L_e [N/m], bending k_d, k_o [N m/rad], each (S, 1)."""

    k_a: np.ndarray
    k_d: np.ndarray  # EI (4 + P) / (L_e (1 + P))
    k_o: np.ndarray  # EI (2 - P) / (L_e (1 + P))


def local_stiffness(model) -> LocalStiffness:
    """The chord-frame stiffness of one element from the model's section constants (S, 1) each.

    `Constants.GA = 0` encodes the Euler-Bernoulli limit, where P = 0."""
    k, Le = model.constants, model.Le
    EA, EI, GA = (np.asarray(a, float) for a in (k.EA, k.EI, k.GA))
    with np.errstate(divide="ignore"):
        P = np.where(GA > 0.0, 12.0 * EI / (np.where(GA > 0.0, GA, 1.0) * Le**2), 0.0)
    return LocalStiffness(EA / Le, EI * (4.0 + P) / (Le * (1.0 + P)), EI * (2.0 - P) / (Le * (1.0 + P)))


def element_dofs(model, q: np.ndarray) -> np.ndarray:
    """Element dof vectors (B, n_e, 6) from free dofs q (B, n); constrained dofs are 0."""
    full = np.zeros(q.shape[:-1] + (assembly.n_dofs(model.n_elem),))
    full[..., model.free] = q
    return assembly.gather(full, model.n_elem)


def chord(model, q: np.ndarray) -> Chord:
    """Chord geometry of every element, (B, n_e) arrays, from free dofs q (B, n)."""
    qe = element_dofs(model, q)
    Le = model.Le
    du, dv = qe[..., 3] - qe[..., 0], qe[..., 4] - qe[..., 1]
    dx = Le + du
    l = np.hypot(dx, dv)  # noqa: E741
    ell = (du * (2.0 * Le + du) + dv**2) / (l + Le)  # (l^2 - L_e^2)/(l + L_e): no cancellation at small strain
    # the chord angle measured from the element's mean nodal rotation, so that t_i stays continuous
    # (no 2 pi jump of atan2) however far the element turns as a whole; only |t_i| < pi is needed
    th1, th2 = qe[..., 2], qe[..., 5]
    mean = 0.5 * (th1 + th2)
    cm, sm = np.cos(mean), np.sin(mean)
    gamma = np.arctan2(cm * dv - sm * dx, cm * dx + sm * dv)  # beta - mean
    half = 0.5 * (th1 - th2)
    return Chord(dx / l, dv / l, l, ell, half - gamma, -half - gamma)


def _forces(k: LocalStiffness, g: Chord):
    """Local axial force N [N] and end moments m1, m2 [N m] (the gradient of U_e in (ell, t1, t2))."""
    return k.k_a * g.ell, k.k_d * g.t1 + k.k_o * g.t2, k.k_o * g.t1 + k.k_d * g.t2


def element_energy(model, q: np.ndarray) -> np.ndarray:
    """U_e [J] of every element, (B, n_e)."""
    k, g = local_stiffness(model), chord(model, q)
    return 0.5 * k.k_a * g.ell**2 + 0.5 * k.k_d * (g.t1**2 + g.t2**2) + k.k_o * g.t1 * g.t2


def energy(model, q: np.ndarray) -> np.ndarray:
    """Total strain energy U = sum_e U_e [J] (hub springs excluded), (B,)."""
    return element_energy(model, q).sum(-1)


def _hat(ax: np.ndarray, ay: np.ndarray) -> np.ndarray:
    """The element dof vector (-a_x, -a_y, 0, a_x, a_y, 0) of a chord-space vector a, (..., 6):
    d(d) = D dq_e, and this is D^T a."""
    z = np.zeros_like(ax)
    return np.stack([-ax, -ay, z, ax, ay, z], axis=-1)


def _to_free(model, full: np.ndarray) -> np.ndarray:
    return full[..., model.free]


def linear_force(model, q: np.ndarray) -> np.ndarray:
    """K0 q [N], (B, n)."""
    K0 = model.K0
    return q @ K0[0] if K0.shape[0] == 1 else np.matmul(K0, q[..., None])[..., 0]  # (K0 symmetric)


def gradient(model, q: np.ndarray) -> np.ndarray:
    """grad U [N] on the free dofs, (B, n).

    With the chord unit vector n = (c, s) and its normal z = (-s, c): d ell = n . d(d),
    d beta = z . d(d) / l, d t_i = d theta_i - d beta."""
    k, g = local_stiffness(model), chord(model, q)
    N, m1, m2 = _forces(k, g)
    ge = N[..., None] * _hat(g.c, g.s) - ((m1 + m2) / g.l)[..., None] * _hat(-g.s, g.c)
    ge[..., 2] += m1
    ge[..., 5] += m2
    return _to_free(model, assembly.vector(ge, model.n_elem))


def internal_force(model, q: np.ndarray) -> np.ndarray:
    """f_nl(q) = grad U - K q [N], (B, n): what the integrator's split (Eq. 28) adds to the linear K q."""
    return gradient(model, q) - linear_force(model, q)


def element_hessian(model, q: np.ndarray) -> np.ndarray:
    """d^2 U_e / dq_e^2 [N/m], (B, n_e, 6, 6), symmetric.

    Material part J^T k J (J the Jacobian of (ell, t1, t2)) plus the geometric part from the
    curvature of ell and beta in d: d^2 ell = z z^T / l, d^2 beta = -(n z^T + z n^T) / l^2."""
    k, g = local_stiffness(model), chord(model, q)
    N, m1, m2 = _forces(k, g)
    rn = _hat(g.c, g.s)  # d ell / dq_e
    rz = _hat(-g.s, g.c)  # l d beta / dq_e
    rb = rz / g.l[..., None]
    r1, r2 = -rb, -rb.copy()
    r1[..., 2] += 1.0
    r2[..., 5] += 1.0
    out = lambda a, b: a[..., :, None] * b[..., None, :]  # noqa: E731
    ka, kd, ko = (x[..., None, None] for x in k)
    H = ka * out(rn, rn) + kd * (out(r1, r1) + out(r2, r2)) + ko * (out(r1, r2) + out(r2, r1))
    msum = ((m1 + m2) / g.l**2)[..., None, None]
    return H + (N / g.l)[..., None, None] * out(rz, rz) + msum * (out(rn, rz) + out(rz, rn))


def hessian(model, q: np.ndarray) -> np.ndarray:
    """d^2 U / dq^2 [N/m] on the free dofs, (B, n, n)."""
    full = assembly.matrix(element_hessian(model, q), model.n_elem)
    return full[(Ellipsis,) + np.ix_(model.free, model.free)]


def tangent(model, q: np.ndarray, basis: np.ndarray | None = None) -> np.ndarray:
    """K_nl(q) = d f_nl / dq = d^2 U / dq^2 - K [N/m], (B, n, n); with `basis` (B, n, k) the
    projection basis^T K_nl basis (B, k, k)."""
    Kt = hessian(model, q) - model.K0
    if basis is None:
        return Kt
    return np.swapaxes(basis, -1, -2) @ Kt @ basis


def validity(model, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The small-strain record of states q (B, n): (largest |ell| / L_e [-], largest |t_i| [rad]), each (B,).

    The formulation is exact for any rigid motion; what it assumes small is the element's own
    deformation: its axial strain and its end rotations relative to the chord."""
    g = chord(model, q)
    strain = np.abs(g.ell).max(-1) / model.Le
    rotation = np.maximum(np.abs(g.t1), np.abs(g.t2)).max(-1)
    return strain, rotation
