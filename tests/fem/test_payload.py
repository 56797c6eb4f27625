"""A rigid tip body (payload): closed forms of beam theory, exact point-body sums, steady states.

Every expected value is a closed form, a quadrature of an analytic mode shape, an independent ODE
solution (scipy); none is copied from the program's output. Runs, configs and environments with a
payload: test_payload_runs.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_bvp
from scipy.optimize import brentq

from conftest import EB, PAPER, cantilever
from rotbeam_env.fem.modal import kinetic_axial_fraction, modes, rotating_frequencies, steady_state
from rotbeam_env.fem.model import build_model, centrifugal_load, stiffness, tangential_load
from rotbeam_env.section.constants import direct_section


def rel_max(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


# ------------------------------------------------------------------------ Euler-Bernoulli with a tip body
def characteristic(lam: float, mu: float, j: float) -> float:
    """Frequency function of a clamped beam with a tip body (mass ratio mu, inertia ratio j).

    EI w'''' = rhoA omega^2 w on 0 < x < L, w(0) = w'(0) = 0. The body's kinetic energy
    (omega^2/2)(m_p w(L)^2 + J_p w'(L)^2) gives the natural conditions at the tip,
    EI w''(L) = omega^2 J_p w'(L) and EI w'''(L) = -omega^2 m_p w(L); in xi = x/L with
    lam^4 = rhoA omega^2 L^4/EI they read w'' = lam^4 j w' and w''' = -lam^4 mu w at xi = 1.
    With w = A cos + B sin + C cosh + D sinh (lam xi), the 4 x 4 determinant of the four
    conditions (expanded with sympy) is 2 lam^6 times this function, so its roots are the
    frequencies omega = lam^2 sqrt(EI / (rhoA L^4)). mu = j = 0: 1 + cos cosh = 0.
    """
    c, s, ch, sh = math.cos(lam), math.sin(lam), math.cosh(lam), math.sinh(lam)
    return 1 + c * ch + mu * lam * (c * sh - s * ch) - j * lam**3 * (ch * s + sh * c) + mu * j * lam**4 * (1 - c * ch)


def roots(mu: float, j: float, count: int, top: float = 15.0) -> np.ndarray:
    """The first `count` roots lam > 0 of `characteristic` (sign changes on a fine grid, then brentq)."""
    grid = np.linspace(1e-3, top, 15001)
    f = np.array([characteristic(x, mu, j) for x in grid])
    hits = np.flatnonzero(np.sign(f[:-1]) != np.sign(f[1:]))[:count]
    assert hits.size == count
    return np.array([brentq(characteristic, grid[i], grid[i + 1], args=(mu, j), xtol=1e-15) for i in hits])


def mode_shape(lam: float, mu: float, j: float):
    """Derivatives d^k/dxi^k of the mode of root lam, as a function (k, xi) -> value (any normalisation)."""
    c, s, ch, sh = math.cos(lam), math.sin(lam), math.cosh(lam), math.sinh(lam)
    l2, l3, l4 = lam**2, lam**3, lam**4
    rows = np.array(
        [  # w(0), w'(0), (w'' - l4 j w')(1), (w''' + l4 mu w)(1) for A, B, C, D
            [1.0, 0.0, 1.0, 0.0],
            [0.0, lam, 0.0, lam],
            [
                -l2 * c + l4 * j * lam * s,
                -l2 * s - l4 * j * lam * c,
                l2 * ch - l4 * j * lam * sh,
                l2 * sh - l4 * j * lam * ch,
            ],
            [l3 * s + l4 * mu * c, -l3 * c + l4 * mu * s, l3 * sh + l4 * mu * ch, l3 * ch + l4 * mu * sh],
        ]
    )
    A, B, C, D = np.linalg.svd(rows)[2][-1]  # the null vector
    trig = [
        (math.cos, math.sin),
        (lambda t: -math.sin(t), math.cos),
        (lambda t: -math.cos(t), lambda t: -math.sin(t)),
        (math.sin, lambda t: -math.cos(t)),
    ]
    hyp = [(math.cosh, math.sinh), (math.sinh, math.cosh)]

    def d(k: int, xi: float) -> float:
        (fc, fs), (gc, gs) = trig[k % 4], hyp[k % 2]
        return lam**k * (A * fc(lam * xi) + B * fs(lam * xi) + C * gc(lam * xi) + D * gs(lam * xi))

    return d


def bending_frequencies(model, count: int) -> np.ndarray:
    """The first `count` non-rotating bending frequencies [rad/s] (axial modes left out by their kinetic energy)."""
    md = modes(model.M, stiffness(model, 0.0, 0.0))
    bending = kinetic_axial_fraction(model, md.Phi)[0] < 0.5
    return md.omega[0][bending][:count]


@pytest.mark.parametrize("mu, j", [(0.0, 0.2), (0.5, 0.0), (1.0, 0.1), (3.0, 0.02)])
def test_cantilever_with_tip_body_converges_to_its_frequency_equation(mu, j):
    """First three frequencies against the closed form; Hermite elements converge as h^4."""
    L = 1.3
    m_p, J_p = mu * EB.rhoA * L, j * EB.rhoA * L**3
    exact = roots(mu, j, 3) ** 2 * math.sqrt(EB.EI / (EB.rhoA * L**4))
    err = np.array(
        [
            bending_frequencies(cantilever(EB, n, L=L, payload_mass=m_p, payload_inertia=J_p), 3) / exact - 1
            for n in (4, 8, 16)
        ]
    )
    assert np.all(err > 0)  # the consistent-mass Rayleigh-Ritz bound
    assert np.all(err[2] < np.array([1e-7, 5e-6, 5e-5]))
    order = np.log2(err[1] / err[2])
    assert np.all((order > 3.7) & (order < 4.3)), order


def test_frequencies_fall_with_the_body_and_match_the_bare_beam_at_zero():
    """No body: 1 + cos cosh = 0 (lam_1 = 1.8751...); a heavier body or larger inertia lowers every frequency."""
    assert roots(0.0, 0.0, 1)[0] == pytest.approx(1.87510407, rel=1e-8)
    base = bending_frequencies(cantilever(EB, 8), 3)
    bare = bending_frequencies(cantilever(EB, 8, payload_mass=0.0, payload_inertia=0.0), 3)
    np.testing.assert_array_equal(base, bare)
    heavier = bending_frequencies(cantilever(EB, 8, payload_mass=0.3 * EB.rhoA), 3)
    turning = bending_frequencies(cantilever(EB, 8, payload_inertia=0.05 * EB.rhoA), 3)
    assert np.all(heavier < base) and np.all(turning < base)


# ------------------------------------------------------------------------------- exact point-body sums
@pytest.mark.parametrize("n_elem", [3, 7])
def test_mass_gyroscopic_and_load_sums_are_the_point_body_limits(n_elem):
    """Rigid fields on the free dofs (u(0) removed only) give the body's mass, moments and load sums.

    t_v: v = 1, theta = 0 (translation); r: v = x, theta = 1 (rotation about the root); b: u = x.
    The interdependent element interpolates these fields exactly, and 5 Gauss points integrate the
    products exactly, so the sums are the integrals over the beam plus the body's point values."""
    L, R0, alpha = 1.3, 0.2, 0.3
    m_p, J_p = 0.7, 0.04
    model = build_model(sections=PAPER, length=L, hub_radius=R0, n_elem=n_elem, payload_mass=m_p, payload_inertia=J_p)
    mA, mI = PAPER.rhoA, PAPER.rhoI
    X = np.arange(n_elem + 1) * L / n_elem

    def field(u, v, th):
        full = np.stack([u, v, th], -1).reshape(-1)
        return full[model.free]

    one, zero = np.ones_like(X), np.zeros_like(X)
    tv, r, b = field(zero, one, zero), field(zero, X, one), field(X, zero, zero)
    M, G = model.M[0], model.G[0]
    fA, fT = centrifugal_load(model, alpha)[0], tangential_load(model, alpha)[0]
    C, S = R0 * math.cos(alpha), R0 * math.sin(alpha)
    cases = {
        "mass": (tv @ M @ tv, mA * L + m_p),
        "inertia about the root": (r @ M @ r, mA * L**3 / 3 + mI * L + m_p * L**2 + J_p),
        "axial second moment": (b @ M @ b, mA * L**3 / 3 + m_p * L**2),
        "coriolis pair": (b @ G @ tv, 2 * (mA * L**2 / 2 + m_p * L)),
        "f_T, translation": (tv @ fT, mA * (L**2 / 2 + C * L) + m_p * (L + C)),
        "f_T, rotation": (r @ fT, mA * (L**3 / 3 + C * L**2 / 2) + mI * L + m_p * (L + C) * L + J_p),
        "f_T, axial": (b @ fT, S * (mA * L**2 / 2 + m_p * L)),
        "f_A, translation": (tv @ fA, -S * (mA * L + m_p)),
        "f_A, axial": (b @ fA, mA * (L**3 / 3 + C * L**2 / 2) + m_p * (L + C) * L),
    }
    for name, (got, want) in cases.items():
        assert got == pytest.approx(want, rel=1e-12), name
    np.testing.assert_allclose(G, -G.T, rtol=0, atol=1e-15)  # still skew


def test_static_response_to_the_load_vectors_is_beam_theory():
    """K q = f_T and K q = f_A (unit hub acceleration, unit Omega^2 without softening) for the clamped
    Euler-Bernoulli beam: Hermite and linear elements with consistent loads are nodally exact, so the
    tip values equal the cantilever formulas under the distributed load plus the body's tip force and
    moment: v(L) = int w(s) s^2 (3L - s)/(6EI) ds + P L^3/(3EI) + M0 L^2/(2EI),
    theta(L) = int w(s) s^2/(2EI) ds + P L^2/(2EI) + M0 L/EI, u(L) = int_0^L int_x^L p ds dx / EA + P_u L / EA."""
    L, R0, alpha, m_p, J_p = 1.3, 0.2, 0.3, 0.7, 0.04
    model = build_model(
        sections=EB, length=L, hub_radius=R0, n_elem=5, rigid_hub=True, payload_mass=m_p, payload_inertia=J_p
    )
    K = stiffness(model, 0.0, 0.0)[0]
    C, S = R0 * math.cos(alpha), R0 * math.sin(alpha)
    EI, EA, mA = EB.EI, EB.EA, EB.rhoA
    iu, iv, it = model.tip_u, model.tip_v, model.index(model.n_elem, 2)

    def bending(w, P, M0):
        v = quad(lambda s: w(s) * s**2 * (3 * L - s), 0, L, epsabs=0, epsrel=1e-13)[0] / (6 * EI)
        th = quad(lambda s: w(s) * s**2, 0, L, epsabs=0, epsrel=1e-13)[0] / (2 * EI)
        return v + P * L**3 / (3 * EI) + M0 * L**2 / (2 * EI), th + P * L**2 / (2 * EI) + M0 * L / EI

    def axial(p, P):  # u(L) = int_0^L N(x) dx / EA, N(x) = int_x^L p + P
        return quad(lambda x: quad(p, x, L, epsabs=0, epsrel=1e-13)[0] + P, 0, L, epsabs=0, epsrel=1e-13)[0] / EA

    qT = np.linalg.solve(K, tangential_load(model, alpha)[0])
    vT, thT = bending(lambda s: mA * (s + C), m_p * (L + C), J_p)  # (J_p: the body's moment; rhoI = 0)
    assert qT[iv] == pytest.approx(vT, rel=1e-11) and qT[it] == pytest.approx(thT, rel=1e-11)
    assert qT[iu] == pytest.approx(axial(lambda s: mA * S, m_p * S), rel=1e-11)
    qA = np.linalg.solve(K, centrifugal_load(model, alpha)[0])
    vA, thA = bending(lambda s: -mA * S, -m_p * S, 0.0)
    assert qA[iv] == pytest.approx(vA, rel=1e-11) and qA[it] == pytest.approx(thA, rel=1e-11)
    assert qA[iu] == pytest.approx(axial(lambda s: mA * (s + C), m_p * (L + C)), rel=1e-11)


# ---------------------------------------------------------------------------------------- rotating beam
# Axially soft direct section (stretch ~ 1e-2 at Omega = 10 rad/s), Euler-Bernoulli, no rotary inertia.
SOFT = direct_section(EA=1.0e4, EI=1.0, GAs=math.inf, rhoA=1.0, rhoI=0.0)


def axial_tip_displacement(N, dN, L, R0, m_p, Om) -> float:
    """u(L) of the spinning bar with a tip mass: (N(u'))' + rhoA Omega^2 (x + R0 + u) = 0, u(0) = 0,
    N(u'(L)) = m_p Omega^2 (L + R0 + u(L)); scipy's collocation BVP solver (tolerance 1e-10)."""
    rA = SOFT.rhoA * Om**2

    def f(x, y):
        return np.vstack([y[1], -rA * (x + R0 + y[0]) / dN(y[1])])

    def bc(ya, yb):
        return np.array([ya[0], N(yb[1]) - m_p * Om**2 * (L + R0 + yb[0])])

    x = np.linspace(0, L, 41)
    sol = solve_bvp(f, bc, x, np.zeros((2, x.size)), tol=1e-10, max_nodes=100000)
    assert sol.success
    return float(sol.sol(L)[0])


def _axial_law(strain: str | None):
    """Axial force N(a) [N] of u' = a in each energy (v = theta = 0): linear EA a, as the co-rotational
    EA (l - L_e)^2 / (2 L_e) with l - L_e = L_e a; cubic 2 e3 = EA a^3 adds 3/2 EA a^2; full adds
    EA a^4 / 8, N = EA (a + a^2/2)(1 + a) (Green strain times stretch)."""
    EA = SOFT.EA
    if strain in (None, "corotational"):
        return (lambda a: EA * a), (lambda a: EA + 0 * a)
    if strain == "cubic":
        return (lambda a: EA * (a + 1.5 * a**2)), (lambda a: EA * (1 + 3 * a))
    return (lambda a: EA * (a + 1.5 * a**2 + 0.5 * a**3)), (lambda a: EA * (1 + 3 * a + 1.5 * a**2))


@pytest.mark.parametrize("strain", [None, "cubic", "full", "corotational"])
def test_spinning_bar_with_tip_mass_converges_to_the_axial_steady_state(strain):
    """Relative equilibrium at Omega = 10 rad/s (alpha = 0: no bending; stretch 2e-2) against the BVP solution, for the
    linear formulation and every non-linear energy; the linear one also against its closed form
    w = x + R0 + u = R0 cos kx + B sin kx, k^2 = rhoA Omega^2/EA, B from EA(w'(L) - 1) = m_p Omega^2 w(L)."""
    L, R0, m_p, Om = 1.0, 0.2, 1.0, 10.0
    N, dN = _axial_law(strain)
    want = axial_tip_displacement(N, dN, L, R0, m_p, Om)
    if strain is None:
        k, c = math.sqrt(SOFT.rhoA * Om**2 / SOFT.EA), m_p * Om**2 / SOFT.EA
        B = (1 + c * R0 * math.cos(k * L) + R0 * k * math.sin(k * L)) / (k * math.cos(k * L) - c * math.sin(k * L))
        assert R0 * math.cos(k * L) + B * math.sin(k * L) - L - R0 == pytest.approx(want, rel=1e-8)
    err = []
    for n in (4, 8, 16):
        model = cantilever(SOFT, n, L=L, R0=R0, nonlinear=strain is not None, strain=strain or "full", payload_mass=m_p)
        q = steady_state(model, Om, 0.0, 0.0, 0.0)[0]
        assert np.abs(q[model.tip_v]) == 0.0
        err.append(abs(q[model.tip_u] / want - 1))
    assert err[2] < 2e-6 and 1.8 < math.log2(err[1] / err[2]) < 2.2, err  # linear u: h^2 through -Omega^2 M


def southwell_slope(mu: float, j: float, L: float, R0: float, section, exact_rotation: bool = False) -> float:
    """d omega_1^2 / d Omega^2 at Omega = 0 for the clamped beam with a tip body, hub radius R0.

    First-order perturbation of omega^2 about the non-rotating mode phi (exact for the derivative):
    (int N phi'^2 dx - mbar) / mbar with mbar = int rhoA phi^2 + m_p phi(L)^2 + J_p phi'(L)^2, where
    N(x) = rhoA ((L^2 - x^2)/2 + R0 (L - x)) + m_p (L + R0) is the centrifugal tension per unit
    Omega^2 and -mbar the softening -Omega^2 M of the rotating frame, with the body's rotation
    linearised as the moderate-rotation sections are (u_x = u - y theta gives psi'^2 J_p theta^2 / 2).
    `exact_rotation` (the co-rotational model): the body turns by exactly psi' + theta', whose
    J_p (psi' + theta')^2 / 2 has no such term, so the softening omits J_p phi'(L)^2. The moderate
    energies' term 3/2 EI u' theta'^2 adds 3 (EI/EA) int N phi''^2 dx (3e-6 of the first term for the
    section used; the co-rotational coupling is as small and left out)."""
    lam = roots(mu, j, 1)[0]
    d = mode_shape(lam, mu, j)
    mA = section.rhoA
    m_p, J_p = mu * mA * L, j * mA * L**3
    N = lambda x: mA * ((L**2 - x**2) / 2 + R0 * (L - x)) + m_p * (L + R0)  # noqa: E731
    mbar = mA * L * quad(lambda s: d(0, s) ** 2, 0, 1, epsrel=1e-13)[0] + m_p * d(0, 1) ** 2 + J_p * (d(1, 1) / L) ** 2
    kg = L * quad(lambda s: N(L * s) * (d(1, s) / L) ** 2, 0, 1, epsrel=1e-13)[0]
    kc = 3 * section.EI / section.EA * L * quad(lambda s: N(L * s) * (d(2, s) / L**2) ** 2, 0, 1, epsrel=1e-13)[0]
    spin = mbar - J_p * (d(1, 1) / L) ** 2 if exact_rotation else mbar
    return (kg + (0.0 if exact_rotation else kc) - spin) / mbar


# stiff in tension (EI / (EA L^2) = 1e-6), so the rotating frequencies are well conditioned and the
# strain-curvature coupling of the energies is negligible
TAUT = direct_section(EA=1.0e6 * EB.EI, EI=EB.EI, GAs=math.inf, rhoA=EB.rhoA, rhoI=0.0)


@pytest.mark.parametrize("strain", ["full", "cubic", "corotational"])
@pytest.mark.parametrize("mu, j", [(0.0, 0.0), (0.5, 0.0), (1.0, 0.1)])
def test_rotating_first_frequency_stiffens_as_the_southwell_slope(mu, j, strain):
    """omega_1(Omega)^2 - omega_1(0)^2 over Omega^2 (Richardson in Omega at 5 % and 10 % of omega_1)
    converges as h^2 (the axial force is constant per element) to `southwell_slope`; at mu = 1,
    j = 0.1 the body's linearised rotation takes 0.228 of the exact rotation's 0.393."""
    L, R0 = 1.0, 0.2
    want = southwell_slope(mu, j, L, R0, TAUT, exact_rotation=strain == "corotational")
    w0 = roots(mu, j, 1)[0] ** 2 * math.sqrt(TAUT.EI / (TAUT.rhoA * L**4))
    err = []
    for n in (5, 10, 20):
        model = cantilever(
            TAUT, n, L=L, R0=R0, strain=strain, payload_mass=mu * TAUT.rhoA * L, payload_inertia=j * TAUT.rhoA * L**3
        )
        f0 = 2 * math.pi * rotating_frequencies(model, 0.0, 0.0, 0.0, 0.0, count=1).frequencies_hz[0, 0]
        slope = []
        for Om in (0.1 * w0, 0.05 * w0):
            f = 2 * math.pi * rotating_frequencies(model, Om, 0.0, 0.0, 0.0, count=1).frequencies_hz[0, 0]
            slope.append((f**2 - f0**2) / Om**2)
        err.append((4 * slope[1] - slope[0]) / 3 / want - 1)
    err = np.array(err)
    assert np.all(np.sign(err) == np.sign(err[0])) and abs(err[2]) < 3e-3, err
    order = np.log2(err[:-1] / err[1:])
    assert np.all((order > 1.8) & (order < 2.2)), order
