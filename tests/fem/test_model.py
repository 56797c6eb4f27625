"""Model layer (docs/model.md): static stiffness, non-linear force/energy/tangent, load vectors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import EB, PAPER, cantilever
from rotbeam_env.config import load_config, section_properties
from rotbeam_env.fem import assembly, element
from rotbeam_env.fem.assembly import THETA, U, V
from rotbeam_env.fem.model import (
    build_model,
    centrifugal_load,
    internal_force,
    nonlinear_energy,
    stiffness,
    tangent,
    tangential_load,
)


def free_dof_kind(model):
    """Per free dof: its node and its kind (U, V or THETA)."""
    return model.free // assembly.DOFS_PER_NODE, model.free % assembly.DOFS_PER_NODE


# ================================================================ static deflection (§6.5)
@pytest.mark.parametrize("sec", [EB, PAPER], ids=["euler-bernoulli", "timoshenko"])
@pytest.mark.parametrize("n_elem", [1, 3, 10])
def test_static_tip_deflection_uniform_load(sec, n_elem):
    """Cantilever under uniform lateral load p: nodally exact for the exact-interpolation element.
    v(L) = pL^4/(8EI) + pL^2/(2 GAs), theta(L) = pL^3/(6EI); uniform axial load: u(L) = pL^2/(2EA)."""
    L, p = 1.3, 250.0
    model = cantilever(sec, n_elem, L=L)
    K = stiffness(model, 0.0, 0.0)[0]
    f = p * model.loads.mV[0] / sec.rhoA  # int N_v^T p dx
    q = np.linalg.solve(K, f)
    shear = 0.0 if math.isinf(sec.GAs) else p * L**2 / (2 * sec.GAs)
    assert q[model.tip_v] == pytest.approx(p * L**4 / (8 * sec.EI) + shear, rel=1e-9)
    assert q[model.index(n_elem, THETA)] == pytest.approx(p * L**3 / (6 * sec.EI), rel=1e-9)
    # interior nodes too: v(x) = p/(24EI) (x^4 - 4Lx^3 + 6L^2x^2) + p/GAs (Lx - x^2/2)
    for node in range(1, n_elem + 1):
        x = node * L / n_elem
        v = p / (24 * sec.EI) * (x**4 - 4 * L * x**3 + 6 * L**2 * x**2)
        v += 0.0 if math.isinf(sec.GAs) else p / sec.GAs * (L * x - x**2 / 2)
        assert q[model.index(node, V)] == pytest.approx(v, rel=1e-9)
    fu = p * model.loads.mU[0] / sec.rhoA  # int N_u^T p dx
    qu = np.linalg.solve(K, fu)
    assert qu[model.tip_u] == pytest.approx(p * L**2 / (2 * sec.EA), rel=1e-9)


# ========================================================= 5. non-linear force and tangent (§5, §6.3)
def random_state(model, rng, slope=1e-2, strain=1e-3):
    """Free-dof vector of realistic magnitude: axial strains ~1e-3, slopes and rotations ~1e-2."""
    n = model.n_elem
    Le = model.Le
    u = np.r_[0.0, np.cumsum(strain * rng.standard_normal(n) * Le)]
    v = np.r_[0.0, np.cumsum(slope * rng.standard_normal(n) * Le)]
    th = slope * rng.standard_normal(n + 1)
    full = np.stack([u, v, th], axis=-1).reshape(-1)
    return full[model.free]


def dof_scales(model, slope=1e-2, strain=1e-3):
    _, kind = free_dof_kind(model)
    return np.where(kind == U, strain * model.Le, np.where(kind == V, slope * model.Le, slope))


NL_CASES = [
    pytest.param(PAPER, "full", id="timoshenko-full"),
    pytest.param(PAPER, "cubic", id="timoshenko-cubic"),
    pytest.param(EB, "full", id="eb-full"),
    pytest.param(EB, "cubic", id="eb-cubic"),
]


@pytest.mark.parametrize("sec, strain", NL_CASES)
def test_internal_force_is_energy_gradient_and_tangent_is_its_jacobian(sec, strain):
    model = build_model(sections=sec, length=1.0, hub_radius=0.2, n_elem=6, rigid_hub=False, strain=strain)
    rng = np.random.default_rng(7)
    q = random_state(model, rng)
    n = model.n
    h = 1e-4 * dof_scales(model)
    E = np.diag(h)
    Up = nonlinear_energy(model, q + E)
    Um = nonlinear_energy(model, q - E)
    grad_fd = (Up - Um) / (2 * h)
    f = internal_force(model, q[None])[0]
    assert np.abs(f).max() > 0
    np.testing.assert_allclose(f, grad_fd, rtol=0, atol=1e-7 * np.abs(f).max())
    Fp = internal_force(model, q + E)
    Fm = internal_force(model, q - E)
    J_fd = ((Fp - Fm) / (2 * h[:, None])).T  # J[i, j] = d f_i / d q_j
    KT = tangent(model, q[None])[0]
    assert KT.shape == (n, n)
    np.testing.assert_allclose(KT, J_fd, rtol=0, atol=1e-7 * np.abs(KT).max())
    np.testing.assert_allclose(KT, KT.T, rtol=0, atol=1e-12 * np.abs(KT).max())


@pytest.mark.parametrize("membrane", ["point", "average"])
def test_projected_tangent_equals_the_projection_of_the_tangent(membrane):
    """tangent(model, q, basis) = basis^T K_nl(q) basis, per sample, with a basis of its own per
    sample (the strain map projected first: an independent path to the same bilinear form)."""
    cfg = load_config(None, ["beam.elements=5", "model.strain=full", f"model.membrane={membrane}"])
    sections = section_properties(cfg, {"section.material.E1": np.array([1.0e11, 1.3e11, 1.6e11])})  # S = 3
    model = build_model(
        sections=sections, length=1.0, hub_radius=0.2, n_elem=5, rigid_hub=False, strain="full", membrane=membrane
    )
    assert model.S == 3
    rng = np.random.default_rng(11)
    q = np.stack([random_state(model, rng) for _ in range(3)])
    basis = rng.standard_normal((3, model.n, 4))
    full = tangent(model, q)
    want = np.swapaxes(basis, -1, -2) @ full @ basis
    got = tangent(model, q, basis)
    assert got.shape == (3, 4, 4)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())


def green_lagrange_energy(model, sec, q_free, n_gauss=8):
    """1/2 int (E* eps_xx^2 + kappa G* gamma_xy^2) dA dx from Eq. 8 (docs/model.md), integrated here.

    eps_xx = w + (w^2 + v'^2)/2 with w = u' - y theta' is a polynomial alpha0 + alpha1 y + alpha2 y^2,
    gamma_xy = (v' - theta) - theta w = gamma0 + gamma1 y; with int y = int y^3 = 0 the section moments are
    J11E, J22E (= J13E), J33E and J11G, J22G. Euler-Bernoulli: the shear energy is constrained away."""
    n = model.n_elem
    full = np.zeros(assembly.n_dofs(n))
    full[model.free] = q_free
    qe = full[assembly.element_dofs(n)]  # (n_e, 6)
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    xi, w = 0.5 * (xg + 1), 0.5 * wg
    sf = element.shape_functions(xi, np.atleast_1d(element.shear_parameter(sec.EI, sec.GAs, model.Le)), model.Le)
    a, c, b, t = (np.einsum("qi,ei->eq", N[0], qe) for N in (sf.dNu, sf.dNv, sf.dNt, sf.Nt))
    al0, al1, al2 = a + 0.5 * (a**2 + c**2), -b * (1 + a), 0.5 * b**2
    dens = sec.EA * al0**2 + sec.EI * (al1**2 + 2 * al0 * al2) + sec.EI4 * al2**2
    if not math.isinf(sec.GAs):
        g0, g1 = (c - t) - t * a, t * b
        dens = dens + sec.GAs * g0**2 + sec.GI * g1**2
    return 0.5 * model.Le * np.einsum("eq,q->", dens, w)


@pytest.mark.parametrize("sec", [PAPER, EB], ids=["timoshenko", "euler-bernoulli"])
def test_energy_is_the_green_lagrange_strain_energy(sec):
    """full: 1/2 q^T K q + U_nl(q) is the complete Green-Lagrange energy (corrected Eq. 14);
    cubic: U_nl is its cubic part, (E_GL(q) - E_GL(-q)) / 2 (the quadratic and quartic parts are even)."""
    kw = dict(sections=sec, length=1.0, hub_radius=0.2, n_elem=5, rigid_hub=False)
    full, cub = build_model(strain="full", **kw), build_model(strain="cubic", **kw)
    K = stiffness(full, 0.0, 0.0)[0]
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = random_state(full, rng, slope=0.2, strain=0.05)
        e_gl = green_lagrange_energy(full, sec, q)
        e_model = 0.5 * q @ K @ q + nonlinear_energy(full, q[None])[0]
        assert e_model == pytest.approx(e_gl, rel=1e-11)
        cubic_part = 0.5 * (e_gl - green_lagrange_energy(full, sec, -q))
        assert abs(cubic_part) > 1e-3 * e_gl  # the cubic terms matter at this amplitude
        assert nonlinear_energy(cub, q[None])[0] == pytest.approx(cubic_part, rel=1e-10)


@pytest.mark.parametrize("sec", [PAPER, EB], ids=["timoshenko", "euler-bernoulli"])
def test_cubic_force_homogeneous_degree_two(sec):
    rng = np.random.default_rng(3)
    cub = build_model(sections=sec, length=1.0, hub_radius=0.2, n_elem=6, strain="cubic")
    full = build_model(sections=sec, length=1.0, hub_radius=0.2, n_elem=6, strain="full")
    q = random_state(cub, rng, slope=0.1, strain=0.01)[None]
    f1, f2 = internal_force(cub, q), internal_force(cub, 2 * q)
    np.testing.assert_allclose(f2, 4 * f1, rtol=0, atol=1e-12 * np.abs(f2).max())
    np.testing.assert_allclose(nonlinear_energy(cub, 2 * q), 8 * nonlinear_energy(cub, q), rtol=1e-12)
    k1 = tangent(cub, q)
    np.testing.assert_allclose(tangent(cub, 2 * q), 2 * k1, rtol=0, atol=1e-12 * np.abs(k1).max())
    # the quartic terms break the homogeneity
    g1, g2 = internal_force(full, q), internal_force(full, 2 * q)
    assert np.abs(g2 - 4 * g1).max() > 1e-3 * np.abs(g2).max()


@pytest.mark.parametrize("strain", ["full", "cubic"])
def test_uniform_stretch_axial_force_is_green_lagrange(strain):
    """u = a x: epsilon = a + a^2/2, the work-conjugate force N = EA epsilon (1 + a) = EA (a + 3a^2/2 + a^3/2).
    K carries EA a; f_nl the rest (cubic: 3/2 EA a^2 only), all of it at the tip node."""
    a, n = 0.02, 5
    model = build_model(sections=PAPER, length=1.0, hub_radius=0.0, n_elem=n, rigid_hub=True, strain=strain)
    node, kind = free_dof_kind(model)
    q = np.where(kind == U, a * node * model.Le, 0.0)
    f = internal_force(model, q[None])[0]
    expected = np.zeros(model.n)
    expected[model.tip_u] = PAPER.EA * (1.5 * a**2 + (0.5 * a**3 if strain == "full" else 0.0))
    np.testing.assert_allclose(f, expected, rtol=0, atol=1e-10 * abs(expected).max())
    np.testing.assert_allclose((stiffness(model, 0, 0)[0] @ q)[model.tip_u], PAPER.EA * a, rtol=1e-12)


def test_linear_model_has_no_nonlinear_terms():
    model = build_model(sections=PAPER, length=1.0, hub_radius=0.2, n_elem=4, nonlinear=False)
    q = random_state(model, np.random.default_rng(0))[None].repeat(2, 0)
    assert np.all(internal_force(model, q) == 0.0)
    assert np.all(tangent(model, q) == 0.0)
    assert np.all(nonlinear_energy(model, q) == 0.0)
    assert tangent(model, q).shape == (2, model.n, model.n)


def total_energy(model, q):
    K = stiffness(model, 0.0, 0.0)[0]
    quad_ = 0.5 * np.einsum("bi,ij,bj->b", q, K, q)
    nl = nonlinear_energy(model, q)
    return quad_ + nl, np.abs(quad_) + np.abs(nl)


def compression_bending_direction(model):
    """u = -x (axial compression u' = -1), v = x^2/2, theta = x (bending with v' = theta)."""
    node, kind = free_dof_kind(model)
    x = node * model.Le
    return np.select([kind == U, kind == V], [-x, 0.5 * x**2], default=x)


def test_full_energy_bounded_below_cubic_is_not():
    """full: 0.5 q^T K q + U_nl = 1/2 int (E eps_xx^2 + kappa G gamma^2) dA dx >= 0 for every q (exact
    Green-Lagrange energy); cubic: U3 ~ s^3 along a compression + bending direction wins for large s
    (docs/model.md, u' = -v'^2/2 eats the bending stiffness)."""
    kw = dict(sections=PAPER, length=1.0, hub_radius=0.0, n_elem=8, rigid_hub=True)
    full, cub = build_model(strain="full", **kw), build_model(strain="cubic", **kw)
    # the box's J matrix of g = {1, y, y^2} must be positive: J11E J33E >= J22E^2
    assert PAPER.EA * PAPER.EI4 >= PAPER.EI**2
    s = np.logspace(-4, 1.5, 40)[:, None]
    qd = compression_bending_direction(full)[None]
    e_full, scale_full = total_energy(full, s * qd)
    assert np.all(e_full >= -1e-9 * scale_full)
    e_cub, _ = total_energy(cub, s * qd)
    assert e_cub[0] > 0 and e_cub.min() < 0
    # random large-deflection directions: full stays non-negative
    rng = np.random.default_rng(11)
    qr = np.array([random_state(full, rng, slope=1.0, strain=0.5) for _ in range(20)])
    e_r, scale_r = total_energy(full, qr)
    assert np.all(e_r >= -1e-9 * scale_r)
    # cubic energy minimised over u' at fixed v': -J11E v'^4 / 8 per unit length (docs/model.md);
    # a uniform slope c with u' = a = -c^2/2 in the cubic model: EA (a^2 + a^3 + a c^2) / 2 = -EA c^4/8 + O(c^6)
    c = 0.05
    free_root = build_model(strain="cubic", **{**kw, "rigid_hub": False})  # theta(0) = c must be free
    node, kind = free_dof_kind(free_root)
    x = node * free_root.Le
    q = np.select([kind == U, kind == V], [-0.5 * c**2 * x, c * x], default=c)[None]
    e, _ = total_energy(free_root, q)
    a = -0.5 * c**2
    assert e[0] == pytest.approx(0.5 * PAPER.EA * (a**2 + a**3 + a * c**2) * 1.0, rel=1e-9)
    assert e[0] < 0


# =================================================================== 6. load vectors (§6.5)
def axial_nodal_loads(p0, p1, n, L):
    """Consistent nodal loads of a linear axial line load p(x) = p0 + p1 x on n linear elements."""
    Le = L / n
    x = Le * np.arange(n + 1)
    f = Le * (p0 + p1 * x)  # interior: exact for linear p with hat functions
    f[0] = Le * (p0 / 2 + p1 * Le / 6)
    f[-1] = Le * (p0 / 2 + p1 * (L / 2 - Le / 6))
    return f


def test_centrifugal_load_no_hub_no_angle_is_rho_a_x():
    L, n = 1.0, 8
    sec = PAPER
    m = sec.rhoA
    model = build_model(sections=sec, length=L, hub_radius=0.0, n_elem=n, rigid_hub=False)
    fA = centrifugal_load(model, 0.0)[0]
    node, kind = free_dof_kind(model)
    exp = axial_nodal_loads(0.0, m, n, L)
    np.testing.assert_allclose(fA[kind == U], exp[node[kind == U]], rtol=1e-12)
    np.testing.assert_allclose(fA[kind != U], 0.0, atol=1e-16)
    # before BCs (element integrals assembled): total axial force int_0^L rhoA x dx = rhoA L^2 / 2
    xi, w = element.gauss_legendre()
    Le = L / n
    sf = element.shape_functions(xi, np.atleast_1d(element.shear_parameter(sec.EI, sec.GAs, Le)), Le)
    lb = element.element_loads(sf, xi, w, Le, n, sec.rhoA, sec.rhoI)
    mX = assembly.vector(lb.mX, n)[0]
    assert mX[U::3].sum() == pytest.approx(m * L**2 / 2, rel=1e-12)
    assert mX[U::3][0] == pytest.approx(m * Le**2 / 6, rel=1e-12)  # the share taken by u(0) = 0


@pytest.mark.parametrize("sec", [PAPER, EB], ids=["timoshenko", "euler-bernoulli"])
def test_load_vectors_with_hub_radius_and_clamping_angle(sec):
    """In the beam frame a point of the axis sits at r = (x + R0 cos(alpha), -R0 sin(alpha)) from the hub
    axis (docs/model.md, A17). Centrifugal body force per unit psi'^2: m r (f_A); Euler force per unit
    -psi'': m J r = m (R0 sin(alpha), x + R0 cos(alpha)) plus the rotary inertia I (f_T)."""
    L, R0, n = 1.0, 0.2, 10
    alpha = np.array([0.0, 0.1, -0.3, 0.7])
    m, I = sec.rhoA, sec.rhoI
    model = build_model(sections=sec, length=L, hub_radius=R0, n_elem=n, rigid_hub=False)
    fA, fT = centrifugal_load(model, alpha), tangential_load(model, alpha)
    assert fA.shape == fT.shape == (alpha.size, model.n)
    node, kind = free_dof_kind(model)
    isv = kind == V
    x = node * model.Le
    rot = np.where(kind == V, x, np.where(kind == THETA, 1.0, 0.0))  # rigid rotation about the root
    for b, al in enumerate(alpha):
        ca, sa = math.cos(al), math.sin(al)
        # axial components, node by node (u(0) removed): line loads m (x + R0 ca) and m R0 sa
        np.testing.assert_allclose(fA[b, kind == U], axial_nodal_loads(m * R0 * ca, m, n, L)[1:], rtol=1e-12)
        np.testing.assert_allclose(
            fT[b, kind == U], axial_nodal_loads(m * R0 * sa, 0.0, n, L)[1:], rtol=1e-12, atol=1e-18
        )
        # lateral resultants: int m r_y dx = -m R0 sa L, int m r_x dx = m (L^2/2 + R0 ca L)
        assert fA[b, isv].sum() == pytest.approx(-m * R0 * sa * L, rel=1e-12, abs=1e-18)
        assert fT[b, isv].sum() == pytest.approx(m * (L**2 / 2 + R0 * ca * L), rel=1e-12)
        # moments about the root (virtual work on the rigid rotation v = x, theta = 1)
        assert rot @ fA[b] == pytest.approx(-m * R0 * sa * L**2 / 2, rel=1e-12, abs=1e-18)
        assert rot @ fT[b] == pytest.approx(m * (L**3 / 3 + R0 * ca * L**2 / 2) + I * L, rel=1e-12)
