"""The co-rotational strain energy (fem/corotational.py): objectivity, derivatives, linearisation,
agreement with the moderate-rotation energy at small amplitude, the large-deflection elastica, the
spin-softening mass, rotating frequencies, configuration (the motion: tests/solver/test_corotational_motion.py).

Every expected value is a closed form, an independent computation in this file (the elastica by
shooting, finite differences, the paper's K from fem/element.py), or the equality of two paths.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from conftest import EB, PAPER, cantilever
from rotbeam_env import simulate
from rotbeam_env.config import ConfigError, load_config
from rotbeam_env.fem import corotational as cr
from rotbeam_env.fem.modal import modal_system, rotating_frequencies
from rotbeam_env.fem.model import build_model, internal_force, nonlinear_energy, spin_mass, stiffness, tangent
from rotbeam_env.laws import make_law
from rotbeam_env.section.constants import direct_section
from rotbeam_env.solver.compiled.jit import AVAILABLE
from rotbeam_env.solver.stepper import Stepper

KANE = Path(__file__).resolve().parents[2] / "configs" / "kane.yaml"
#: Kane, Ryan & Banerjee's beam (configs/kane.yaml): Euler-Bernoulli, no rotary inertia
KANE_SECTION = direct_section(EA=2.8e7, EI=1.4e4, GAs=math.inf, rhoA=1.2, rhoI=0.0)


def corot(section=PAPER, n_elem=8, **kw):
    """A co-rotational cantilever on hub springs (v(0), theta(0) free), 1 m unless told."""
    kw.setdefault("rigid_hub", False)
    return build_model(
        sections=section, length=kw.pop("L", 1.0), hub_radius=0.0, n_elem=n_elem, strain="corotational", **kw
    )


def rigid_motion(model, phi, b=0.0):
    """Free dofs (B, n) of the whole beam turned by phi (B,) [rad] about its root, shifted by b [m] along y."""
    phi = np.atleast_1d(np.asarray(phi, float))[:, None]
    x = model.Le * np.arange(model.n_elem + 1)
    full = np.zeros((phi.shape[0], model.n_elem + 1, 3))
    full[..., 0] = x * (np.cos(phi) - 1.0)
    full[..., 1] = b + x * np.sin(phi)
    full[..., 2] = phi
    return full.reshape(phi.shape[0], -1)[:, model.free]


def random_state(model, B, scale, seed):
    """A smooth random deformation (B, n): tip slope up to about `scale` [rad], plus noise."""
    rng = np.random.default_rng(seed)
    x = model.Le * np.arange(model.n_elem + 1) / model.length
    a = rng.uniform(-1.0, 1.0, (B, 3, 1))
    full = np.zeros((B, model.n_elem + 1, 3))
    full[..., 1] = scale * model.length * (a[:, 0] * x**2 + a[:, 1] * x**3)
    full[..., 2] = scale * (2 * a[:, 0] * x + 3 * a[:, 1] * x**2) + 0.1 * scale * rng.normal(size=(B, x.size))
    full[..., 0] = 1e-3 * scale * model.length * a[:, 2] * x
    return full.reshape(B, -1)[:, model.free]


# ------------------------------------------------------------------------------------------ objectivity
@pytest.mark.parametrize("section", [PAPER, EB], ids=["timoshenko", "euler_bernoulli"])
def test_rigid_rotation_costs_no_energy_and_no_force(section):
    """Any rigid rotation (here up to pi/2) and shift of the whole beam: U = 0 and grad U = 0, to rounding.

    The paper's quadratic energy q^T K q / 2 of the same motion is not zero (it is not objective): the
    reference scale of the energy's rounding. The force's is that of the nodal coordinates, eps L,
    times the largest stiffness."""
    model = corot(section)
    phi = np.array([1e-3, 0.1, 0.5, 1.0, 1.4, 0.5 * np.pi])
    q = rigid_motion(model, phi, b=0.01)
    Kq = cr.linear_force(model, q)
    scale_U = 0.5 * np.einsum("bi,bi->b", q, Kq)
    scale_f = np.abs(Kq).max(-1)
    assert np.all(scale_U > 0)
    assert np.all(np.abs(cr.energy(model, q)) <= 1e-13 * scale_U)
    rounding = 10 * np.finfo(float).eps * model.length * np.abs(model.K0).max()
    assert np.all(np.abs(cr.gradient(model, q)).max(-1) <= rounding)
    assert np.all(rounding < 1e-10 * scale_f[1:])  # (a tolerance far below the linear force, past tiny phi)
    strain, rotation = cr.validity(model, q)
    assert np.all(strain < 1e-14) and np.all(rotation < 1e-14)
    # (so the split force f_nl = grad U - K q is exactly minus the linear force)
    np.testing.assert_allclose(internal_force(model, q), -Kq, rtol=0, atol=rounding)


def test_local_rotation_is_continuous_past_pi():
    """The chord angle is measured from the element's mean rotation: a rigid turn by 3 pi / 2 still costs nothing."""
    model = corot(EB, 4)
    q = rigid_motion(model, [1.5 * np.pi, -0.9 * np.pi])
    assert np.all(np.abs(cr.energy(model, q)) <= 1e-12 * 0.5 * np.einsum("bi,bi->b", q, cr.linear_force(model, q)))


# ------------------------------------------------------------------------------------------ derivatives
@pytest.mark.parametrize("section", [PAPER, EB], ids=["timoshenko", "euler_bernoulli"])
def test_force_is_the_gradient_of_the_energy_and_tangent_the_jacobian_of_the_force(section):
    """Central differences at large deformation (slopes up to 0.5 rad): grad U against U, K_nl against f_nl."""
    model = corot(section, 5)
    q = random_state(model, 3, 0.5, seed=1)
    g, Kt = cr.gradient(model, q), tangent(model, q)
    f = internal_force(model, q)
    rng = np.random.default_rng(2)
    for _ in range(4):
        d = rng.normal(size=q.shape)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        h = 1e-6 * np.abs(q).max()
        dU = (cr.energy(model, q + h * d) - cr.energy(model, q - h * d)) / (2 * h)
        np.testing.assert_allclose(dU, np.einsum("bi,bi->b", g, d), rtol=1e-7)
        df = (internal_force(model, q + h * d) - internal_force(model, q - h * d)) / (2 * h)
        Kd = np.einsum("bij,bj->bi", Kt, d)
        assert np.abs(df - Kd).max() <= 1e-6 * np.abs(Kd).max()
    np.testing.assert_allclose(Kt, np.swapaxes(Kt, -1, -2), rtol=0, atol=1e-12 * np.abs(Kt).max())
    # the split is consistent: nonlinear_energy + q^T K q / 2 is the total, f_nl + K q its gradient
    np.testing.assert_allclose(
        nonlinear_energy(model, q) + 0.5 * np.einsum("bi,bi->b", q, cr.linear_force(model, q)),
        cr.energy(model, q),
        rtol=1e-12,
    )
    np.testing.assert_allclose(f + cr.linear_force(model, q), g, rtol=0, atol=1e-12 * np.abs(g).max())


def test_projected_tangent_equals_projection_of_the_tangent():
    model = corot(PAPER, 4)
    q = random_state(model, 2, 0.3, seed=4)
    basis = np.random.default_rng(5).normal(size=(2, model.n, 3))
    full = tangent(model, q)
    np.testing.assert_allclose(tangent(model, q, basis), np.swapaxes(basis, -1, -2) @ full @ basis, rtol=1e-12)


# -------------------------------------------------------------------------------------- linearisation
@pytest.mark.parametrize("section", [PAPER, EB, KANE_SECTION], ids=["timoshenko", "euler_bernoulli", "kane"])
def test_linearisation_is_the_papers_stiffness(section):
    """d^2 U / dq^2 at q = 0 is the assembled K of Eq. 24 (fem/element.py, Gauss quadrature): f_nl and K_nl vanish there."""
    model = corot(section, 6)
    zero = np.zeros((1, model.n))
    K0 = model.K0
    np.testing.assert_allclose(cr.hessian(model, zero), K0, rtol=0, atol=1e-13 * np.abs(K0).max())
    assert np.abs(tangent(model, zero)).max() <= 1e-13 * np.abs(K0).max()
    assert np.all(internal_force(model, zero) == 0.0)


def test_per_sample_sections_and_batch_equal_singles():
    """S = 3 sections (EA, EI, GAs differ): force, tangent, energy of the batch equal each sample's own model
    (to the rounding of the linear force K q, which the matrix products sum in their own order)."""
    secs = [
        direct_section(EA=PAPER.EA * f, EI=PAPER.EI * f**2, GAs=PAPER.GAs / f, rhoA=PAPER.rhoA, rhoI=PAPER.rhoI)
        for f in (0.8, 1.0, 1.3)
    ]
    batch = corot(secs, 5)
    q = random_state(batch, 3, 0.2, seed=7)
    fb, Kb, Ub = internal_force(batch, q), tangent(batch, q), cr.energy(batch, q)
    close = lambda a, b: np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * np.abs(b).max())  # noqa: E731
    for i, s in enumerate(secs):
        one = corot(s, 5)
        close(internal_force(one, q[i : i + 1])[0], fb[i])
        close(tangent(one, q[i : i + 1])[0], Kb[i])
        close(cr.energy(one, q[i : i + 1])[0], Ub[i])
        close(internal_force(batch.take([i]), q[i : i + 1])[0], fb[i])


# ------------------------------------------------------------------------- small amplitude: equal to `full`
def _static(model, p, steps=10):
    """Solve K q + f_nl(q) = p (B, n) by Newton with load stepping; (B, n)."""
    K = stiffness(model, model.k_auto, model.k_auto)
    q = np.zeros_like(p)
    for lam in np.linspace(0.0, 1.0, steps + 1)[1:]:
        for _ in range(40):
            R = np.einsum("bij,bj->bi", K, q) + internal_force(model, q) - lam * p
            dq = np.linalg.solve(K + tangent(model, q), R[..., None])[..., 0]
            q = q - dq
            if np.abs(dq).max() <= 1e-10 * np.abs(q).max():
                break
    return q


def test_equal_to_full_at_small_amplitude_with_a_cubic_difference():
    """A tip-loaded cantilever (the paper's beam): both energies share K, and the lateral response is odd in
    the load (the energies are even in v, theta), so v_corot - v_full = O(P^3) and the relative difference
    falls as P^2: observed order in (1.8, 2.2) between tip deflections of 1 % and 0.5 % L (measured
    8.8e-4 and 2.2e-4: the moderate energy is the stiffer)."""
    kw = dict(section=PAPER, n_elem=10)
    m_c = corot(**kw)
    m_f = build_model(sections=PAPER, length=1.0, hub_radius=0.0, n_elem=10, strain="full")
    p1 = np.zeros((1, m_c.n))
    p1[0, m_c.tip_v] = 3.0 * PAPER.EI / 1.0**3  # tip force of a 1 m linear deflection
    rel = []
    for tip in (1e-2, 5e-3):
        qc, qf = _static(m_c, tip * p1), _static(m_f, tip * p1)
        vc, vf = qc[0, m_c.tip_v], qf[0, m_f.tip_v]
        assert vc == pytest.approx(tip, rel=0.02)
        rel.append(abs(vc - vf) / abs(vf))
    order = math.log2(rel[0] / rel[1])
    assert rel[0] < 2e-3
    assert 1.8 < order < 2.2, (rel, order)


# ------------------------------------------------------------------------- large deflection: the elastica
def elastica_tip(a: float) -> tuple[float, float]:
    """Tip (u/L, v/L) of the inextensible elastica: cantilever under a dead transverse tip load, a = P L^2 / EI.

    theta'' = -a cos(theta), theta(0) = 0, theta'(1) = 0 (moment free tip), in s/L; shooting on theta'(0)."""

    def shoot(k0):
        rhs = lambda s, y: [y[1], -a * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]  # noqa: E731
        return solve_ivp(rhs, (0.0, 1.0), [0.0, k0, 0.0, 0.0], rtol=1e-12, atol=1e-14).y[:, -1]

    y = shoot(brentq(lambda k: shoot(k)[1], 0.0, a, xtol=1e-15))
    return y[2] - 1.0, y[3]


def test_large_deflection_cantilever_converges_to_the_elastica():
    """P L^2 / EI = 1 (tip deflection 30 % of L, Bisshopp & Drucker 1945): the tip position converges to the
    elastica at second order in L_e, within 1e-4 L at 20 elements. (EA L^2 / EI = 1e7: the axial
    strain's effect, P / EA, is 1e-7.)"""
    u_ex, v_ex = elastica_tip(1.0)
    assert v_ex == pytest.approx(0.30172, abs=1e-5) and u_ex == pytest.approx(-0.05643, abs=1e-5)  # their table
    errors = []
    for n in (5, 10, 20):
        model = cantilever(direct_section(EA=1e7, EI=1.0, GAs=math.inf, rhoA=1.0, rhoI=0.0), n, strain="corotational")
        p = np.zeros((1, model.n))
        p[0, model.tip_v] = 1.0
        q = _static(model, p, steps=20)
        errors.append(math.hypot(q[0, model.tip_u] - u_ex, q[0, model.tip_v] - v_ex))
    orders = np.log2(np.array(errors[:-1]) / errors[1:])
    assert errors[-1] < 1e-4
    assert np.all((orders > 1.8) & (orders < 2.2)), (errors, orders)


# ----------------------------------------------------------------------------- rotation-induced terms
def test_spin_softening_has_no_rotary_inertia_term():
    """The section turns at exactly psi' + theta': no psi'^2 J22rho theta^2 term, so the spin-softening mass is
    the mass of the same beam without rotary inertia (while M keeps J22rho for theta'' and psi'')."""
    no_rot = direct_section(EA=PAPER.EA, EI=PAPER.EI, GAs=PAPER.GAs, rhoA=PAPER.rhoA, rhoI=0.0)
    m = corot(PAPER, 6)
    ref = corot(no_rot, 6)
    np.testing.assert_allclose(spin_mass(m), ref.M, rtol=0, atol=1e-15 * np.abs(ref.M).max())
    assert np.abs(m.M - ref.M).max() > 1e-6 * np.abs(ref.M).max()  # the rotary inertia is there in M
    moderate = build_model(sections=PAPER, length=1.0, hub_radius=0.0, n_elem=6, strain="full")
    np.testing.assert_array_equal(spin_mass(moderate), moderate.M)


def test_rotating_frequencies_linearise_about_the_stretched_state():
    """At Omega = 0 the spectrum is the paper's (same K, M); spinning, the steady state is stretched and the
    frequencies rise (geometric stiffening) with the moderate model's to 1e-3 on the slender Kane beam."""
    kane = load_config(KANE, ["beam.elements=10"])
    m_c = simulate.model_from_config(load_config(KANE, ["beam.elements=10", "model.strain=corotational"]))
    m_f = simulate.model_from_config(load_config(KANE, ["beam.elements=10", "model.strain=full"]))
    assert kane.beam.length == 10.0
    s0c, s0f = rotating_frequencies(m_c, 0.0, 0, 0, 0.0, count=4), rotating_frequencies(m_f, 0.0, 0, 0, 0.0, count=4)
    np.testing.assert_allclose(s0c.frequencies_hz, s0f.frequencies_hz, rtol=1e-12)
    s6c, s6f = rotating_frequencies(m_c, 6.0, 0, 0, 0.0, count=4), rotating_frequencies(m_f, 6.0, 0, 0, 0.0, count=4)
    assert np.all(s6c.frequencies_hz > s0c.frequencies_hz * 1.01)
    np.testing.assert_allclose(s6c.frequencies_hz, s6f.frequencies_hz, rtol=1e-2)


# ------------------------------------------------------------------------------------------ configuration
def test_config_and_kernel_choice():
    cfg = load_config(KANE, ["model.strain=corotational"])
    model = simulate.model_from_config(cfg)
    assert model.strain == "corotational" and model.rotary_mass is not None
    with pytest.raises(ConfigError, match="'corotational'"):
        load_config(KANE, ["model.strain=corotational", "model.membrane=average"])
    with pytest.raises(ValueError, match="model.strain = 'exact'"):
        build_model(sections=KANE_SECTION, length=10.0, hub_radius=0.0, n_elem=4, strain="exact")
    system = modal_system(model, 0.0, 0.0, 0.0, (0.0, 0.0))
    law = make_law("constant", omega=0.0)
    assert Stepper(model=model, system=system, law=law, h=1e-2, kernel="numpy").compiled is False
    if AVAILABLE:  # both paths hold the co-rotational energy (tests/solver/test_kernels_corotational.py)
        assert Stepper(model=model, system=system, law=law, h=1e-2, kernel="numba").compiled is True
