"""Modal layer (docs/model.md): cantilever frequencies against exact solutions, rotating stiffening."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from conftest import EB, PAPER, cantilever
from rotbeam_env.config import load_config
from rotbeam_env.fem import modal
from rotbeam_env.fem.model import stiffness
from rotbeam_env.simulate import model_from_config, springs

TWO_PI = 2.0 * math.pi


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


# ============================================================= frequencies (§6, §7, §13.1)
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
    # shear and rotary inertia lower f1 by about 1.3 % for {0/0/0/0} (docs/model.md)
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
    """docs/model.md {0/0/0/0} (independent reference implementation): mean springs, u(0) = 0."""
    cfg = load_config(overrides=[f"beam.elements={n_elem}"])
    model = model_from_config(cfg)
    k_v, k_t = springs(cfg, model)
    if n_elem == 20:
        assert k_v == pytest.approx(9.216e10, rel=1e-12) and k_t == pytest.approx(9.216e10, rel=1e-12)
    spec = modal.rotating_frequencies(model, 0.0, k_v, k_t, cfg.beam.clamp_angle, count=6)
    np.testing.assert_allclose(spec.frequencies_hz[0], table, rtol=0, atol=0.01)
    assert list(spec.kinds[0]) == ["bending"] * 5 + ["axial"]


# ============================================================== geometric stiffening (§6.4-§6.6)
def test_paper_beam_rotating_first_frequency():
    """Omega = 100 rad/s: the linear model only sees the in-plane softening -Omega^2 M, so every
    eigenvalue drops by exactly Omega^2; the non-linear model's centrifugal stiffening wins. (The paper's
    moderate-rotation energy: the co-rotational one does not soften its sections' rotary inertia.)"""
    cfg = load_config(overrides=["model.strain=full"])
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
