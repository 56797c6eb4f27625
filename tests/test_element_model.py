"""Physics tests of the finite-element core (physics.md §5-§8, §13.1): element, assembly, model, modal.

Every expected value is a closed form or an independent computation done here (exact cantilever
frequency equations, static beam formulas, Green-Lagrange strain energy, Southwell coefficients),
never a number produced by the package itself.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from rotbeam_env import assembly, element, modal
from rotbeam_env.assembly import THETA, U, V
from rotbeam_env.config import load_config, section_properties
from rotbeam_env.model import (
    build_model,
    centrifugal_load,
    internal_force,
    nonlinear_energy,
    stiffness,
    tangent,
    tangential_load,
)
from rotbeam_env.section import direct_section
from rotbeam_env.simulate import model_from_config, springs

TWO_PI = 2.0 * math.pi

# The paper's beam (physics.md §3.2, {0/0/0/0}): the box section of load_config() defaults.
PAPER = section_properties(load_config())
# Its Euler-Bernoulli counterpart: same EA, EI, rhoA; no shear flexibility, no rotary inertia.
EB = direct_section(EA=PAPER.EA, EI=PAPER.EI, GAs=math.inf, rhoA=PAPER.rhoA, rhoI=0.0, EI4=PAPER.EI4)


def cantilever(section, n_elem, *, L=1.0, R0=0.0, **kw):
    """Beam clamped at the root (rigid hub: u = v = theta = 0 at x = 0)."""
    return build_model(sections=section, length=L, hub_radius=R0, n_elem=n_elem, rigid_hub=True, **kw)


def free_dof_kind(model):
    """Per free dof: its node and its kind (U, V or THETA)."""
    return model.free // assembly.DOFS_PER_NODE, model.free % assembly.DOFS_PER_NODE


def bending_frequencies(model, k_v=0.0, k_theta=0.0):
    """Non-rotating frequencies [Hz] of the modes whose kinetic energy is mostly lateral."""
    md = modal.modes(model.M, stiffness(model, k_v, k_theta))
    axial = modal.kinetic_axial_fraction(model, md.Phi)[0] > 0.5
    f = md.omega[0] / TWO_PI
    return f[~axial], f[axial]


# ------------------------------------------------------------------------------- exact references
def eb_cantilever_roots(count):
    """First roots (beta L) of the Euler-Bernoulli clamped-free equation cos(bL) cosh(bL) = -1."""
    g = lambda x: math.cos(x) + 1.0 / math.cosh(x)  # noqa: E731  (same roots, bounded)
    grid = np.linspace(0.5, (count + 1) * math.pi, 4000)
    vals = np.array([g(x) for x in grid])
    idx = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
    return np.array([brentq(g, grid[i], grid[i + 1], xtol=1e-15) for i in idx[:count]])


def eb_cantilever_hz(sec, L, count):
    bl = eb_cantilever_roots(count)
    return bl**2 / L**2 * math.sqrt(sec.EI / sec.rhoA) / TWO_PI


def timoshenko_determinant(w, EI, GA, m, I, L):
    """Clamped-free frequency determinant of the Timoshenko beam at circular frequency w.

        GA (v'' - theta') + m w^2 v = 0,   EI theta'' + GA (v' - theta) + I w^2 theta = 0
        v(0) = theta(0) = 0,   GA (v' - theta)(L) = 0,   EI theta'(L) = 0

    v, theta ~ e^{lambda x}: GA EI mu^2 + w^2 (GA I + m EI) mu + m w^2 (I w^2 - GA) = 0 with mu = lambda^2;
    below the cut-off w^2 < GA/I the roots are mu1 = p^2 > 0 and mu2 = -q^2 < 0. General solution
    v = C1 ch(px) + C2 sh(px) + C3 cos(qx) + C4 sin(qx),
    theta = r (C1 sh + C2 ch) + s (C3 sin - C4 cos),  r = (GA p^2 + m w^2)/(GA p), s = (m w^2 - GA q^2)/(GA q)
    (r, s from the first equation). Columns 1-2 are scaled by 1/ch(pL) to keep the determinant bounded.
    """
    a, b, c = GA * EI, w**2 * (GA * I + m * EI), m * w**2 * (I * w**2 - GA)
    disc = math.sqrt(b * b - 4 * a * c)
    p = math.sqrt((-b + disc) / (2 * a))
    q = math.sqrt((b + disc) / (2 * a))
    r = (GA * p**2 + m * w**2) / (GA * p)
    s = (m * w**2 - GA * q**2) / (GA * q)
    ch, sh = math.cosh(p * L), math.sinh(p * L)
    co, si = math.cos(q * L), math.sin(q * L)
    sc = 1.0 / ch
    D = np.array(
        [
            [1.0 * sc, 0.0, 1.0, 0.0],  # v(0)
            [0.0, r * sc, 0.0, -s],  # theta(0)
            [(p - r) * sh * sc, (p - r) * ch * sc, -(q + s) * si, (q + s) * co],  # v' - theta at L
            [r * p * ch * sc, r * p * sh * sc, s * q * co, s * q * si],  # theta' at L
        ]
    )
    return np.linalg.det(D)


def timoshenko_cantilever_hz(EI, GA, m, I, L, count):
    """First `count` roots of timoshenko_determinant, in Hz (scan for sign changes, then brentq)."""
    w_eb = eb_cantilever_roots(count + 1)[-1] ** 2 / L**2 * math.sqrt(EI / m)  # upper bound of the scan
    grid = np.linspace(1e-3 * w_eb, 1.05 * w_eb, 6000)
    det = lambda w: timoshenko_determinant(w, EI, GA, m, I, L)  # noqa: E731
    vals = np.array([det(w) for w in grid])
    idx = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
    roots = [brentq(det, grid[i], grid[i + 1], xtol=1e-12, rtol=1e-15) for i in idx]
    assert len(roots) >= count
    return np.array(roots[:count]) / TWO_PI


def eb_mode(x, bl, L):
    """First-kind clamped-free Euler-Bernoulli mode shape and its slope."""
    k = bl / L
    sg = (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))
    phi = math.cosh(k * x) - math.cos(k * x) - sg * (math.sinh(k * x) - math.sin(k * x))
    dphi = k * (math.sinh(k * x) + math.sin(k * x) - sg * (math.cosh(k * x) - math.cos(k * x)))
    return phi, dphi


# ==================================================================== 1. shape functions (§6.1)
BETAS = np.array([0.0, 0.05, 0.7, 3.0])
LE = 0.05


@pytest.fixture(scope="module")
def nodal_sf():
    return element.shape_functions(np.array([0.0, 1.0]), BETAS, LE)


def test_shape_functions_nodal_interpolation(nodal_sf):
    sf = nodal_sf
    eye = np.eye(6)
    for s in range(BETAS.size):
        # u1, v1, theta1 at xi = 0; u2, v2, theta2 at xi = 1
        np.testing.assert_allclose(sf.Nu[s, 0], eye[0], atol=1e-14)
        np.testing.assert_allclose(sf.Nu[s, 1], eye[3], atol=1e-14)
        np.testing.assert_allclose(sf.Nv[s, 0], eye[1], atol=1e-14)
        np.testing.assert_allclose(sf.Nv[s, 1], eye[4], atol=1e-14)
        np.testing.assert_allclose(sf.Nt[s, 0], eye[2], atol=1e-12)
        np.testing.assert_allclose(sf.Nt[s, 1], eye[5], atol=1e-12)


def test_shape_function_derivatives_are_finite_differences():
    xi = np.linspace(0.03, 0.97, 11)
    h = 1e-6
    sf = element.shape_functions(xi, BETAS, LE)
    sp = element.shape_functions(xi + h, BETAS, LE)
    sm = element.shape_functions(xi - h, BETAS, LE)
    for f, df in (("Nu", "dNu"), ("Nv", "dNv"), ("Nt", "dNt")):
        fd = (getattr(sp, f) - getattr(sm, f)) / (2 * h * LE)  # d/dx = (1/L_e) d/dxi
        scale = np.abs(getattr(sf, df)).max()
        np.testing.assert_allclose(getattr(sf, df), fd, atol=1e-8 * scale, err_msg=df)


def test_shear_strain_constant_and_homogeneous_timoshenko_equations():
    """v' - theta is constant per element, and each column solves the unloaded Timoshenko equations:
    GA (v'' - theta') = 0 and EI theta'' + GA (v' - theta) = 0, i.e. (beta L_e^2 / 12) theta'' + gamma = 0."""
    xi = np.linspace(0.0, 1.0, 9)
    sf = element.shape_functions(xi, BETAS, LE)
    gamma = sf.dNv - sf.Nt  # (S, n_q, 6)
    np.testing.assert_allclose(gamma, np.broadcast_to(gamma[:, :1], gamma.shape), atol=1e-11)
    # theta' is linear in xi: theta'' = (theta'(1) - theta'(0)) / L_e
    d2t = (sf.dNt[:, -1] - sf.dNt[:, 0]) / LE  # (S, 6)
    resid = (BETAS[:, None] * LE**2 / 12.0) * d2t + gamma[:, 0]
    np.testing.assert_allclose(resid, 0.0, atol=1e-11)
    # v'' = theta' (first equation), v'' by finite differences of dNv
    h = 1e-6
    xm = np.linspace(0.05, 0.95, 7)
    dvp = element.shape_functions(xm + h, BETAS, LE).dNv
    dvm = element.shape_functions(xm - h, BETAS, LE).dNv
    d2v = (dvp - dvm) / (2 * h * LE)
    np.testing.assert_allclose(d2v, element.shape_functions(xm, BETAS, LE).dNt, atol=1e-5 * np.abs(d2v).max())


def test_beta_zero_is_hermite_cubic():
    xi = np.linspace(0.0, 1.0, 13)
    sf = element.shape_functions(xi, np.array([0.0]), LE)
    x = xi
    hermite = np.stack(
        [0 * x, 1 - 3 * x**2 + 2 * x**3, LE * (x - 2 * x**2 + x**3), 0 * x, 3 * x**2 - 2 * x**3, LE * (x**3 - x**2)],
        axis=-1,
    )
    np.testing.assert_allclose(sf.Nv[0], hermite, atol=1e-14)
    np.testing.assert_allclose(sf.Nt[0], sf.dNv[0], atol=1e-12)  # Euler-Bernoulli: theta = v'
    np.testing.assert_allclose(sf.Nu[0][:, [0, 3]], np.stack([1 - x, x], -1), atol=1e-14)


def test_shear_parameter_closed_form():
    assert element.shear_parameter(PAPER.EI, PAPER.GAs, LE) == pytest.approx(12 * PAPER.EI / (LE**2 * PAPER.GAs))
    assert element.shear_parameter(PAPER.EI, math.inf, LE) == 0.0


# ================================================================== 2. element matrices (§6.2)
def element_arrays(sec, Le=LE):
    xi, w = element.gauss_legendre()
    beta = element.shear_parameter(sec.EI, sec.GAs, Le)
    sf = element.shape_functions(xi, np.atleast_1d(beta), Le)
    Me = element.element_mass(sf, w, Le, sec.rhoA, sec.rhoI)[0]
    Ke = element.element_stiffness(sf, w, Le, sec.EA, sec.EI, sec.GAs)[0]
    Ge = element.element_gyroscopic(sf, w, Le, sec.rhoA)[0]
    return Me, Ke, Ge


def rigid_element_modes(Le):
    """Axial translation, lateral translation and the rigid rotation v = x theta0, theta = theta0."""
    return np.array(
        [
            [1, 0, 0, 1, 0, 0],
            [0, 1, 0, 0, 1, 0],
            [0, 0, 1, 0, Le, 1],
        ],
        float,
    )


@pytest.mark.parametrize("sec", [PAPER, EB], ids=["timoshenko", "euler-bernoulli"])
def test_element_matrix_structure(sec):
    Me, Ke, Ge = element_arrays(sec)
    np.testing.assert_allclose(Me, Me.T, rtol=0, atol=1e-15 * np.abs(Me).max())
    np.testing.assert_allclose(Ke, Ke.T, rtol=0, atol=1e-12 * np.abs(Ke).max())
    np.testing.assert_allclose(Ge, -Ge.T, rtol=0, atol=1e-15 * np.abs(Ge).max())
    assert np.linalg.eigvalsh(Me).min() > 0.0
    ev = np.linalg.eigvalsh(Ke)
    scale = np.abs(ev).max()
    assert ev.min() > -1e-10 * scale  # positive semi-definite
    assert np.sum(np.abs(ev) < 1e-10 * scale) == 3  # exactly three rigid-body modes
    assert np.sort(np.abs(ev))[3] > 1e-7 * scale
    R = rigid_element_modes(LE)
    np.testing.assert_allclose(Ke @ R.T, 0.0, atol=1e-9 * scale)


def test_element_gyroscopic_couples_axial_and_lateral_rigid_translations():
    """G_e = 2 int m (N_u^T N_v - N_v^T N_u): for rigid translations r_u, r_v, r_u^T G r_v = 2 m L_e."""
    _, _, Ge = element_arrays(PAPER)
    ru, rv, _ = rigid_element_modes(LE)
    assert ru @ Ge @ rv == pytest.approx(2 * PAPER.rhoA * LE, rel=1e-12)
    # G only couples u with (v, theta): no u-u and no lateral-lateral blocks
    iu, il = [0, 3], [1, 2, 4, 5]
    np.testing.assert_allclose(Ge[np.ix_(iu, iu)], 0.0, atol=0)
    np.testing.assert_allclose(Ge[np.ix_(il, il)], 0.0, atol=0)


@pytest.mark.parametrize("sec", [PAPER, EB], ids=["timoshenko", "euler-bernoulli"])
def test_assembled_free_free_mesh_rigid_body_inertia(sec):
    """Free-free mesh before BCs: translational mass m L, rotational inertia m L^3/3 + I L about the root,
    and the three rigid motions in the null space of the assembled K."""
    n, L = 10, 1.0
    Le = L / n
    Me, Ke, _ = element_arrays(sec, Le)
    M = assembly.matrix(Me[None], n)[0]
    K = assembly.matrix(Ke[None], n)[0]
    x = Le * np.arange(n + 1)
    nd = assembly.n_dofs(n)
    ru, rv, rt = np.zeros(nd), np.zeros(nd), np.zeros(nd)
    ru[U::3] = 1.0
    rv[V::3] = 1.0
    rt[V::3], rt[THETA::3] = x, 1.0
    m, I = sec.rhoA, sec.rhoI
    assert ru @ M @ ru == pytest.approx(m * L, rel=1e-12)
    assert rv @ M @ rv == pytest.approx(m * L, rel=1e-12)
    assert rt @ M @ rt == pytest.approx(m * L**3 / 3 + I * L, rel=1e-12)
    assert ru @ M @ rv == pytest.approx(0.0, abs=1e-15)
    for r in (ru, rv, rt):
        np.testing.assert_allclose(K @ r, 0.0, atol=1e-9 * np.abs(K).max())
    ev = np.linalg.eigvalsh(K)
    assert np.sum(np.abs(ev) < 1e-10 * ev.max()) == 3


# ============================================================= 3. frequencies (§6, §7, §13.1)
def test_euler_bernoulli_cantilever_frequencies_and_convergence_rate():
    """Hermite cubics with consistent mass: Rayleigh-Ritz upper bounds, error ~ (beta_k L_e)^4 / 1440."""
    L = 1.0
    bl = eb_cantilever_roots(4)
    f_exact = eb_cantilever_hz(EB, L, 4)
    err3 = []
    for n in (4, 8, 16, 32):
        fb, _ = bending_frequencies(cantilever(EB, n, L=L))
        rel = fb[:4] / f_exact - 1.0
        assert np.all(rel > -1e-10), (n, rel)  # conforming Ritz: never below the exact value
        bound = 1.25 * (bl * (L / n) / L) ** 4 / 1440.0  # leading error term of the Hermite cubic
        assert np.all(rel < bound), (n, rel, bound)
        err3.append(rel[2])
    order = np.log2(np.array(err3[:-1]) / np.array(err3[1:]))
    assert np.all((order > 3.5) & (order < 4.5)), order


def test_timoshenko_exact_solver_reduces_to_euler_bernoulli():
    """Independent check of the 4x4 determinant solver: GA -> inf, I -> 0 gives cos(bL) cosh(bL) = -1."""
    f_t = timoshenko_cantilever_hz(PAPER.EI, 1e6 * PAPER.GAs, PAPER.rhoA, 1e-12 * PAPER.rhoI, 1.0, 3)
    np.testing.assert_allclose(f_t, eb_cantilever_hz(PAPER, 1.0, 3), rtol=1e-5)


def test_timoshenko_cantilever_frequencies():
    L = 1.0
    f_exact = timoshenko_cantilever_hz(PAPER.EI, PAPER.GAs, PAPER.rhoA, PAPER.rhoI, L, 3)
    # shear and rotary inertia lower f1 by about 1.3 % for {0/0/0/0} (physics.md §13.1)
    assert f_exact[0] / eb_cantilever_hz(PAPER, L, 1)[0] - 1 == pytest.approx(-0.013, abs=0.002)
    prev = np.inf
    for n in (10, 20, 40):  # Ritz upper bounds, decreasing with the mesh (observed order ~2: beta ~ 1/L_e^2)
        fb, fa = bending_frequencies(cantilever(PAPER, n, L=L))
        rel = fb[:3] / f_exact - 1.0
        assert np.all(rel > -1e-9) and np.all(rel < prev), (n, rel)
        prev = rel
    assert np.all(rel < 1e-3), rel  # 40 elements: within 0.1 % for the first three modes
    # first axial (clamped-free rod) frequency (1/4L) sqrt(EA / rhoA)
    assert fa[0] == pytest.approx(math.sqrt(PAPER.EA / PAPER.rhoA) / (4 * L), rel=1e-3)


@pytest.mark.parametrize(
    "n_elem, table",
    [
        (10, [59.666, 348.142, 889.671, 1576.385, 2371.945, 2548.100]),
        (20, [59.665, 347.888, 885.557, 1554.632, 2303.360, 2546.137]),
        (40, [59.664, 347.825, 884.533, 1549.163, 2285.891, 2545.646]),
    ],
)
def test_paper_beam_reproduces_reference_table(n_elem, table):
    """physics.md §13.1 {0/0/0/0} (independent reference implementation): mean springs, u(0) = 0."""
    cfg = load_config(overrides=[f"beam.elements={n_elem}"])
    model = model_from_config(cfg)
    k_v, k_t = springs(cfg, model)
    if n_elem == 20:
        assert k_v == pytest.approx(9.216e10, rel=1e-12) and k_t == pytest.approx(9.216e10, rel=1e-12)
    spec = modal.rotating_frequencies(model, 0.0, k_v, k_t, cfg.beam.clamp_angle, count=6)
    np.testing.assert_allclose(spec.frequencies_hz[0], table, rtol=0, atol=0.01)
    assert list(spec.kinds[0]) == ["bending"] * 5 + ["axial"]


# ================================================================ 4. static deflection (§6.5)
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


def green_lagrange_energy(model, sec, q_free, n_gauss=8):
    """1/2 int (E* eps_xx^2 + kappa G* gamma_xy^2) dA dx from Eq. 8 (physics.md §5), integrated here.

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
    (physics.md §5, u' = -v'^2/2 eats the bending stiffness)."""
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
    # cubic energy minimised over u' at fixed v': -J11E v'^4 / 8 per unit length (physics.md §5);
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
    axis (physics.md §4, A17). Centrifugal body force per unit psi'^2: m r (f_A); Euler force per unit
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
        np.testing.assert_allclose(fT[b, kind == U], axial_nodal_loads(m * R0 * sa, 0.0, n, L)[1:], rtol=1e-12,
                                   atol=1e-18)
        # lateral resultants: int m r_y dx = -m R0 sa L, int m r_x dx = m (L^2/2 + R0 ca L)
        assert fA[b, isv].sum() == pytest.approx(-m * R0 * sa * L, rel=1e-12, abs=1e-18)
        assert fT[b, isv].sum() == pytest.approx(m * (L**2 / 2 + R0 * ca * L), rel=1e-12)
        # moments about the root (virtual work on the rigid rotation v = x, theta = 1)
        assert rot @ fA[b] == pytest.approx(-m * R0 * sa * L**2 / 2, rel=1e-12, abs=1e-18)
        assert rot @ fT[b] == pytest.approx(m * (L**3 / 3 + R0 * ca * L**2 / 2) + I * L, rel=1e-12)


# ============================================================== 7. geometric stiffening (§6.4-§6.6)
def test_paper_beam_rotating_first_frequency():
    """Omega = 100 rad/s: the linear model only sees the in-plane softening -Omega^2 M, so every
    eigenvalue drops by exactly Omega^2; the non-linear model's centrifugal stiffening wins."""
    cfg = load_config()
    W = 100.0
    out = {}
    for nl in (True, False):
        c = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, nonlinear=nl))
        model = model_from_config(c)
        k_v, k_t = springs(c, model)
        f0 = modal.rotating_frequencies(model, 0.0, k_v, k_t, c.beam.clamp_angle).frequencies_hz[0]
        fw = modal.rotating_frequencies(model, W, k_v, k_t, c.beam.clamp_angle).frequencies_hz[0]
        out[nl] = f0, fw
    f0, fw = out[False]
    assert fw[0] < f0[0]
    # (the 9.2e10 hub springs make K ill-conditioned: eigenvalues are good to ~1e-8 relative)
    np.testing.assert_allclose(fw**2, f0**2 - (W / TWO_PI) ** 2, rtol=1e-7)
    f0, fw = out[True]
    assert fw[0] > f0[0]


def southwell_coefficients():
    """K_S = int (L^2 - x^2)/2 phi'^2 / int phi^2 and K_R = int (L - x) phi'^2 / int phi^2 (L = 1, first
    Euler-Bernoulli cantilever mode): first-order Rayleigh quotient of the centrifugal axial force."""
    bl = eb_cantilever_roots(1)[0]
    den = quad(lambda x: eb_mode(x, bl, 1.0)[0] ** 2, 0, 1)[0]
    ks = quad(lambda x: 0.5 * (1 - x * x) * eb_mode(x, bl, 1.0)[1] ** 2, 0, 1)[0] / den
    kr = quad(lambda x: (1 - x) * eb_mode(x, bl, 1.0)[1] ** 2, 0, 1)[0] / den
    return ks, kr


@pytest.mark.parametrize("R0", [0.0, 0.2])
def test_southwell_coefficient_in_plane(R0):
    """In-plane (lead-lag) bending: f1(W)^2 = f1(0)^2 + (K_S + (R0/L) K_R - 1) (W/2pi)^2 at small W/omega1,
    with K_S = 1.1933 (flapwise Southwell coefficient of the uniform cantilever) and the -W^2 in-plane
    softening. EA is raised 100x: the model's Green-Lagrange term 3/2 EI u' theta'^2 stiffens bending by
    3u' (O(m omega1^2 L^2 / EA), about 1 % of the Southwell rise for the paper's EA), which the classical
    inextensible coefficient does not contain."""
    ks, kr = southwell_coefficients()
    assert ks == pytest.approx(1.1933, abs=1e-4)
    sec = dataclasses.replace(EB, EA=100 * EB.EA)
    L = 1.0
    model = cantilever(sec, 20, L=L, R0=R0)
    f0 = modal.rotating_frequencies(model, 0.0, 0.0, 0.0, 0.0).frequencies_hz[0, 0]
    W = 0.1 * TWO_PI * f0
    fw = modal.rotating_frequencies(model, W, 0.0, 0.0, 0.0).frequencies_hz[0, 0]
    coeff = (fw**2 - f0**2) / (W / TWO_PI) ** 2
    assert coeff == pytest.approx(ks + R0 / L * kr - 1.0, rel=0.01)
    lin = cantilever(sec, 20, L=L, R0=R0, nonlinear=False)
    fl = modal.rotating_frequencies(lin, W, 0.0, 0.0, 0.0).frequencies_hz[0, 0]
    assert (fl**2 - f0**2) / (W / TWO_PI) ** 2 == pytest.approx(-1.0, rel=1e-6)
