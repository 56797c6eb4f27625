"""The assembled finite-element model: M, K, G, load vectors, non-linear force and tangent (Eq. 28).

    M q'' + (C_RD - psi' G) q' + (K - psi'^2 M - psi''/2 G) q + f_nl(q) = psi'^2 f_A - psi'' f_T

(docs/model.md). Matrices live on the free dofs (u(0) = 0 removed; v(0), theta(0) too for a
rigid hub). Shapes: S is 1 or the batch size when the section itself varies per sample; B is
the batch of samples; n the number of free dofs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rotbeam_env.fem import assembly, corotational, element, membrane
from rotbeam_env.fem import payload as tip_body
from rotbeam_env.fem.strain_energy import Constants, energy, gradient, hessian

#: model.strain: the paper's moderate-rotation energies (Eq. 14, all terms or its cubic part) or the
#: geometrically exact co-rotational one (corotational.py)
STRAINS = ("full", "cubic", "corotational")


@dataclass(frozen=True, eq=False)
class BeamModel:
    """Deterministic part of the model; per-sample springs and clamping angle are arguments."""

    n_elem: int
    length: float  # L [m]
    hub_radius: float  # R0 [m]
    rigid_hub: bool
    nonlinear: bool  # False: the paper's "linear formulation"
    quartic: bool  # True for model.strain = full
    euler_bernoulli: bool
    free: np.ndarray  # (n,) global indices of the free dofs
    M: np.ndarray  # (S, n, n) mass [kg]
    K0: np.ndarray  # (S, n, n) elastic stiffness without hub springs [N/m]
    G: np.ndarray  # (S, n, n) gyroscopic, skew [kg]
    loads: element.LoadBasis  # each (S, n)
    constants: Constants  # each (S, 1)
    k_auto: float  # 10^2 max_i K_ii of the assembled elastic K (docs/model.md)
    rhoA: np.ndarray  # (S,)
    point_weights: np.ndarray  # (P,) quadrature weights L_e w_q of the P points [m]
    strain_map: np.ndarray  # (S, n, 4*P): free dofs -> strains (component-major) at the P = n_e*n_q points
    membrane_average: bool = False  # model.membrane = "average": the element-mean membrane strain (membrane.py)
    strain: str = "full"  # model.strain: "full", "cubic" (strain_energy.py) or "corotational" (corotational.py)
    rotary_mass: np.ndarray | None = None  # (S, n, n) the J22rho part of M [kg m^2], for strain = "corotational"

    @property
    def Le(self) -> float:
        return self.length / self.n_elem

    @property
    def n(self) -> int:
        return self.free.size

    @property
    def S(self) -> int:
        """Number of sections: 1, or the batch size when the section varies per sample."""
        return self.M.shape[0]

    def take(self, idx) -> BeamModel:
        """The model of the samples idx (a model with S = 1 serves every subset unchanged)."""
        if self.S == 1:
            return self
        idx = np.asarray(idx)
        k = self.constants
        return dataclasses.replace(
            self,
            M=self.M[idx],
            K0=self.K0[idx],
            G=self.G[idx],
            rhoA=self.rhoA[idx],
            strain_map=self.strain_map[idx],
            loads=type(self.loads)(*(a[idx] for a in self.loads)),
            constants=Constants(k.EA[idx], k.EI[idx], k.EI4[idx], k.GA[idx], k.GI[idx]),
            rotary_mass=None if self.rotary_mass is None else self.rotary_mass[idx],
        )

    def index(self, node: int, dof: int) -> int:
        """Free-vector index of a nodal dof (raises if that dof is constrained)."""
        g = assembly.DOFS_PER_NODE * node + dof
        hit = np.flatnonzero(self.free == g)
        if hit.size == 0:
            raise ValueError(f"dof {dof} of node {node} is constrained")
        return int(hit[0])

    @property
    def tip_v(self) -> int:
        return self.index(self.n_elem, assembly.V)

    @property
    def tip_u(self) -> int:
        return self.index(self.n_elem, assembly.U)


def _stack(sections) -> dict[str, np.ndarray]:
    seq = list(sections) if isinstance(sections, Sequence) else [sections]
    names = ("EA", "EI", "EI4", "GAs", "GI", "rhoA", "rhoI")
    # (a SectionProperties of arrays (S,), from batched inputs, holds S sections)
    out = {k: np.concatenate([np.atleast_1d(np.asarray(getattr(s, k), float)) for s in seq]) for k in names}
    eb = np.isinf(out["GAs"])
    if eb.any() and not eb.all():
        raise ValueError("section.GAs: a batch must be all Euler-Bernoulli (inf) or all finite")
    return out


def build_model(
    *,
    sections,
    length: float,
    hub_radius: float,
    n_elem: int,
    rigid_hub: bool = False,
    nonlinear: bool = True,
    strain: str = "corotational",
    membrane: str = "point",
    payload_mass=0.0,
    payload_inertia=0.0,
) -> BeamModel:
    """Assemble the model for one section (SectionProperties) or a sequence of S sections.

    `payload_mass` [kg], `payload_inertia` [kg m^2]: a rigid body centred on the tip node (payload.py),
    each a number or (B,): per-sample payloads on one section make the model per sample (S = B).

    `membrane`: "point" (the membrane strain at every quadrature point, as the paper) or "average"
    (its element mean, a cure of membrane locking: membrane.py; needs strain = "full")."""
    if strain not in STRAINS:
        raise ValueError(f"model.strain = {strain!r} is not admissible: must be one of {', '.join(map(repr, STRAINS))}")
    if membrane not in ("point", "average"):
        raise ValueError(f"model.membrane = {membrane!r} is not admissible: must be 'point' or 'average'")
    if membrane == "average" and strain != "full":
        raise ValueError(
            "model.membrane = 'average' needs model.strain = 'full' (the averaged term is the full "
            "membrane energy (EA/2) eps^2)"
        )
    sec = _stack(sections)
    m_p, J_p = tip_body.admissible(payload_mass, payload_inertia)
    S = sec["EA"].size
    if m_p.size > 1 and S not in (1, m_p.size):
        raise ValueError(f"payload: {m_p.size} per-sample payloads for {S} sections (must be 1 or {m_p.size})")
    if m_p.size > S:  # one section, per-sample payloads: the model is per sample
        sec = {k: np.repeat(v, m_p.size) for k, v in sec.items()}
    Le = length / n_elem
    xi, w = element.gauss_legendre()
    beta = element.shear_parameter(sec["EI"], sec["GAs"], Le)
    sf = element.shape_functions(xi, beta, Le)
    Me = element.element_mass(sf, w, Le, sec["rhoA"], sec["rhoI"])
    Ke = element.element_stiffness(sf, w, Le, sec["EA"], sec["EI"], sec["GAs"])
    Ge = element.element_gyroscopic(sf, w, Le, sec["rhoA"])
    K_full = assembly.matrix(Ke, n_elem)
    M_full, G_full = tip_body.add_to_matrices(
        assembly.matrix(Me, n_elem), assembly.matrix(Ge, n_elem), n_elem, m_p, J_p
    )
    k_auto = 100.0 * float(np.max(np.diagonal(K_full, axis1=-2, axis2=-1)))
    free = assembly.free_dofs(n_elem, rigid_hub)
    sub = np.ix_(free, free)
    loads_e = element.element_loads(sf, xi, w, Le, n_elem, sec["rhoA"], sec["rhoI"])
    loads_full = tip_body.add_to_loads(
        element.LoadBasis(*(assembly.vector(f, n_elem) for f in loads_e)), n_elem, length, m_p, J_p
    )
    loads = element.LoadBasis(*(f[:, free] for f in loads_full))
    eb = bool(np.isinf(sec["GAs"]).all())
    shear = np.where(np.isinf(sec["GAs"]), 0.0, sec["GAs"])
    gi = np.where(np.isinf(sec["GAs"]), 0.0, sec["GI"])
    col = lambda a: np.asarray(a, float).reshape(-1, 1)  # noqa: E731  (S,) -> (S, 1), against (B, P)
    return BeamModel(
        n_elem=n_elem,
        length=float(length),
        hub_radius=float(hub_radius),
        rigid_hub=bool(rigid_hub),
        nonlinear=bool(nonlinear),
        quartic=(strain == "full"),
        euler_bernoulli=eb,
        free=free,
        M=M_full[(slice(None),) + sub],
        K0=K_full[(slice(None),) + sub],
        G=G_full[(slice(None),) + sub],
        loads=loads,
        constants=Constants(col(sec["EA"]), col(sec["EI"]), col(sec["EI4"]), col(shear), col(gi)),
        k_auto=k_auto,
        rhoA=sec["rhoA"],
        point_weights=np.tile(Le * w, n_elem),
        strain_map=_strain_map(element.strain_operator(sf), n_elem, free),
        membrane_average=membrane == "average" and bool(nonlinear),
        strain=strain,
        # the co-rotational section (and the tip body) turns at exactly psi' + theta': no centrifugal
        # psi'^2 J22rho theta (J_p theta) term, so its spin softening omits the rotary part of M (spin_mass)
        rotary_mass=tip_body.add_to_rotary(
            assembly.matrix(element.element_mass(sf, w, Le, 0.0 * sec["rhoA"], sec["rhoI"]), n_elem), n_elem, J_p
        )[(slice(None),) + sub]
        if strain == "corotational"
        else None,
    )


def spin_mass(model: BeamModel) -> np.ndarray:
    """The matrix M_c of the centrifugal softening term -psi'^2 M_c q of Eq. 28 [kg], (S, n, n).

    M itself for the paper's energies (docs/model.md: the psi'^2 part of U_K is psi'^2 (m (u^2 + v^2)
    + I theta^2) / 2, the I theta^2 from the moderate-rotation kinematics u_x = u - y theta). The
    co-rotational model's section turns at exactly psi' + theta', whose kinetic energy
    I (psi' + theta')^2 / 2 has no psi'^2 theta^2 term: M without its rotary-inertia part."""
    return model.M if model.rotary_mass is None else model.M - model.rotary_mass


def _strain_map(Bop: np.ndarray, n_elem: int, free: np.ndarray) -> np.ndarray:
    """Dense map from free dofs to the strains of every quadrature point, (S, n, n_e*n_q*4).

    The strains are linear in q, so one matrix product gives them all (and its transpose
    assembles the internal force): the beam has only some 60 dofs, so dense beats scatter.
    """
    S, nq = Bop.shape[:2]
    nd = assembly.n_dofs(n_elem)
    T = np.zeros((S, nd, n_elem, nq, 4))
    dofs = assembly.element_dofs(n_elem)
    for j in range(6):  # loop over the six local dofs only
        T[:, dofs[:, j], np.arange(n_elem)] += Bop[:, None, :, :, j]
    # component-major layout (n, 4, P): each strain component is contiguous over the points
    return np.moveaxis(T[:, free].reshape(S, free.size, n_elem * nq, 4), -1, -2).reshape(S, free.size, -1).copy()


def stiffness(model: BeamModel, k_v, k_theta) -> np.ndarray:
    """Elastic stiffness with hub springs k_v [N/m] on v(0) and k_theta [N m/rad] on theta(0), (B, n, n)."""
    k_v = np.atleast_1d(np.asarray(k_v, float))
    k_t = np.atleast_1d(np.asarray(k_theta, float))
    B = max(k_v.size, k_t.size, model.K0.shape[0])
    K = np.array(np.broadcast_to(model.K0, (B,) + model.K0.shape[1:]))
    if not model.rigid_hub:
        iv, it = model.index(0, assembly.V), model.index(0, assembly.THETA)
        K[:, iv, iv] += k_v
        K[:, it, it] += k_t
    return K


def centrifugal_load(model: BeamModel, alpha) -> np.ndarray:
    """f_A of Eq. 26 (corrected: shape functions without primes, global abscissa) [kg m], (B, n)."""
    a = np.atleast_1d(np.asarray(alpha, float))[:, None]
    L, R0 = model.loads, model.hub_radius
    return L.mX + R0 * (np.cos(a) * L.mU - np.sin(a) * L.mV)


def tangential_load(model: BeamModel, alpha) -> np.ndarray:
    """f_T of Eq. 27 (corrected) [kg m], (B, n)."""
    a = np.atleast_1d(np.asarray(alpha, float))[:, None]
    L, R0 = model.loads, model.hub_radius
    return L.mVX + R0 * (np.cos(a) * L.mV + np.sin(a) * L.mU) + L.iT


def strains(model: BeamModel, q: np.ndarray) -> np.ndarray:
    """Generalised strains (a, c, b, t) at the P = n_e n_q quadrature points, (B, 4, P), from q (B, n)."""
    T = model.strain_map
    flat = q @ T[0] if T.shape[0] == 1 else np.matmul(q[:, None, :], T)[:, 0]
    return flat.reshape(q.shape[:-1] + (4, -1))


def nonlinear_energy(model: BeamModel, q: np.ndarray) -> np.ndarray:
    """Non-linear strain energy U3 (+ U4) [J] of free dofs q (B, n); (B,)."""
    if not model.nonlinear:
        return np.zeros(q.shape[:-1])
    if model.strain == "corotational":  # the part beyond the linear q^T K0 q / 2
        return corotational.energy(model, q) - 0.5 * np.einsum("bi,bi->b", q, corotational.linear_force(model, q))
    s = strains(model, q)
    U = energy(s, model.constants, model.quartic) @ model.point_weights
    if model.membrane_average:
        U = U + membrane.energy(s, model.point_weights, model.n_elem, model.constants.EA)
    return U


def internal_force(model: BeamModel, q: np.ndarray) -> np.ndarray:
    """f_nl(q) = dU_nl/dq [N], (B, n) (docs/model.md)."""
    if not model.nonlinear:
        return np.zeros_like(q)
    if model.strain == "corotational":
        return corotational.internal_force(model, q)
    s = strains(model, q)
    g = gradient(s, model.constants, model.quartic)
    if model.membrane_average:
        g = g + membrane.gradient(s, model.point_weights, model.n_elem, model.constants.EA)
    g = g * model.point_weights  # (B, 4, P)
    g = g.reshape(q.shape[:-1] + (-1,))
    T = model.strain_map
    return g @ T[0].T if T.shape[0] == 1 else np.matmul(T, g[..., None])[..., 0]


def tangent(model: BeamModel, q: np.ndarray, basis: np.ndarray | None = None) -> np.ndarray:
    """K_nl(q) = d f_nl / dq [N/m], symmetric, (B, n, n) (the consistent tangent, not Eq. 25's secant).

    `basis` (B, n, k): the projection basis^T K_nl basis (B, k, k) instead, formed by projecting
    the strain map first (K is T H T^T, linear in T on each side), which is exact and costs k / n
    of the full tangent's products (the resets' stiffening needs 4 diagonal entries of 20 modes)."""
    B = q.shape[0]
    if not model.nonlinear:
        k = model.n if basis is None else basis.shape[-1]
        return np.zeros((B, k, k))
    if model.strain == "corotational":
        return corotational.tangent(model, q, basis)
    s = strains(model, q)
    H = hessian(s, model.constants, model.quartic) * model.point_weights  # (B, 4, 4, P)
    S, n = model.strain_map.shape[:2]
    T = model.strain_map.reshape(S, n, 4, -1)  # (S, n, 4, P)
    if basis is not None:
        k = basis.shape[-1]
        T = np.matmul(np.swapaxes(basis, -1, -2), T.reshape(S, n, -1)).reshape(B, k, 4, -1)  # (B, k, 4, P)
        S, n = B, k
    # T H T^T: the 4x4 blocks first, one small matmul per point (Y = T H, (B, P, n, 4)), then
    # points and components together in one GEMM (einsum over both is three times slower)
    Tp = np.moveaxis(T, -1, 1)  # (S, P, n, 4)
    Y = np.matmul(Tp, np.moveaxis(H, -1, 1))  # (B, P, n, 4)
    Y = np.swapaxes(Y, 1, 2).reshape(B, n, -1)  # (B, n, P*4)
    Tt = np.swapaxes(Tp, 1, 2).reshape(S, n, -1)  # (S, n, P*4), the same ordering
    K = Y @ np.swapaxes(Tt[0] if S == 1 else Tt, -1, -2)
    if model.membrane_average:
        K = K + membrane.tangent(s, model.point_weights, model.n_elem, model.constants.EA, T)
    return K
