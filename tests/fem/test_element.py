"""Element layer (docs/model.md): shape functions, element M/K/G matrices, free-free assembly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import EB, PAPER
from rotbeam_env.fem import assembly, element
from rotbeam_env.fem.assembly import THETA, U, V

# ==================================================================== shape functions (§6.1)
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
    return np.array([[1, 0, 0, 1, 0, 0], [0, 1, 0, 0, 1, 0], [0, 0, 1, 0, Le, 1]], float)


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
