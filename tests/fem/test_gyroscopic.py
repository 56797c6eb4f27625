"""Rotating frequencies with the Coriolis coupling (`rotbeam modes --gyroscopic`): M x'' + G_eff x' + K_T x = 0.

About the relative equilibrium q_s at hub speed Omega: K_T = K(k_v, k_theta) + K_nl(q_s) - Omega^2 M (geometric
stiffening and centrifugal softening), G_eff = -Omega G with G the skew gyroscopic matrix (2 rho A on the (u, v)
pairs). Every expected value below is computed here from the model's matrices (an independent first-order
solve, modal perturbation theory, a theorem on gyroscopic systems), never copied from the program's output.
The sign of G_eff cannot be tested through frequencies: the spectra of G and -G are the same (complex conjugate).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from rotbeam_env.config import load_config
from rotbeam_env.fem.modal import rotating_frequencies, steady_state
from rotbeam_env.fem.model import spin_mass, stiffness, tangent
from rotbeam_env.simulate import model_from_config, springs


@pytest.fixture(scope="module")
def beam():
    """The paper's beam (first frequency 59 Hz = 371 rad/s) on 4 elements: 14 free dofs, with the paper's
    energy (the eigensolver does not depend on it; the rounding budget of the backward-error check below was
    set on this tangent)."""
    cfg = load_config(None, ["beam.elements=4", "model.strain=full"])
    model = model_from_config(cfg)
    k_v, k_theta = springs(cfg, model)
    return model, k_v, k_theta, cfg.beam.clamp_angle


def matrices(beam, omega_hub: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, G_eff, K_T) (n, n) of the linearised motion about the steady state at omega_hub [rad/s]; the
    softening -omega_hub^2 M_c with the spin-softening mass (M less the rotary inertia of the co-rotational
    energy's sections, which turn at exactly psi' + theta')."""
    model, k_v, k_theta, alpha = beam
    q = steady_state(model, omega_hub, k_v, k_theta, alpha)
    K_T = stiffness(model, k_v, k_theta) - omega_hub**2 * spin_mass(model) + tangent(model, q)
    return model.M[0], -omega_hub * model.G[0], K_T[0]


def frequencies(beam, omega_hub: float, gyroscopic: bool) -> np.ndarray:
    """All n frequencies [Hz] of rotating_frequencies, ascending."""
    model, k_v, k_theta, alpha = beam
    spec = rotating_frequencies(model, omega_hub, k_v, k_theta, alpha, count=model.n, gyroscopic=gyroscopic)
    return spec.frequencies_hz[0]


@pytest.mark.parametrize("omega_hub", [50.0, 150.0])
def test_matches_an_independent_first_order_eigenproblem(beam, omega_hub):
    """State z = (x, x'): the pencil [[0, I], [-K_T, -G_eff]] z = lambda [[I, 0], [0, M]] z (no inverse of M).

    Undamped and gyroscopic with K_T positive definite: every lambda is +-i omega (stable, purely imaginary), and
    each eigenvector's x satisfies the quadratic problem (lambda^2 M + lambda G_eff + K_T) x = 0 (to a backward
    error, relative to (|lambda|^2 |M| + |lambda| |G_eff| + |K_T|) |x|, of rounding: the stiff hub springs,
    10^2 max K_ii, make |K_T| / lambda_1 ~ 1e8)."""
    M, G, K = matrices(beam, omega_hub)
    n = M.shape[0]
    Z, I = np.zeros((n, n)), np.eye(n)
    lam, Zv = scipy.linalg.eig(np.block([[Z, I], [-K, -G]]), np.block([[I, Z], [Z, M]]))
    assert np.all(np.abs(lam.real) <= 1e-7 * np.abs(lam))
    norm_M, norm_G, norm_K = (np.linalg.norm(a, 2) for a in (M, G, K))
    for k in range(2 * n):
        x, a = Zv[:n, k], abs(lam[k])
        residual = np.linalg.norm((lam[k] ** 2 * M + lam[k] * G + K) @ x)
        assert residual <= 1e-8 * (a**2 * norm_M + a * norm_G + norm_K) * np.linalg.norm(x)
    expected = np.sort(lam.imag[lam.imag > 0]) / (2 * np.pi)
    assert expected.size == n
    # the package inverts M explicitly: rounding ~ eps |K_T| / lambda differs by up to ~2e-7 on the upper modes,
    # far below the Coriolis shifts (1e-4 of the first frequency at 150 rad/s)
    np.testing.assert_allclose(frequencies(beam, omega_hub, True), expected, rtol=1e-6)


def test_coriolis_shift_is_the_second_order_modal_perturbation(beam):
    """In mass-normalised modes of (K_T, M), eta'' + Ghat eta' + Lambda eta = 0 with Ghat = Phi^T G_eff Phi skew.
    A real mode has eta_i Ghat_ii eta_i' = 0, so the shift is second order: eliminating the other modes from
    (Lambda - w^2 + i w Ghat) eta = 0 gives w_i^2 = lambda_i - w_i^2 sum_j Ghat_ij^2 / (lambda_j - w_i^2)
    (+ O(Ghat^4)). At 150 rad/s the first three shifts (1e-4 .. 1e-5 of the frequency) must match it to 1 %."""
    omega_hub = 150.0
    M, G, K = matrices(beam, omega_hub)
    lam, Phi = scipy.linalg.eigh(K, M)
    Gh = Phi.T @ G @ Phi
    plain = np.sqrt(lam) / (2 * np.pi)
    np.testing.assert_allclose(frequencies(beam, omega_hub, False), plain, rtol=1e-7)
    gyro = frequencies(beam, omega_hub, True)
    for i in range(3):
        others = np.arange(lam.size) != i
        w2 = lam[i] * (1.0 - np.sum(Gh[i, others] ** 2 / (lam[others] - lam[i])))  # w_i^2 -> lambda_i inside the sum
        predicted = np.sqrt(w2) / (2 * np.pi) - plain[i]
        assert predicted < 0
        assert gyro[i] - plain[i] == pytest.approx(predicted, rel=1e-2), i


def test_coriolis_shift_grows_as_the_square_of_the_hub_speed(beam):
    """Second order in Ghat = O(Omega): doubling the speed multiplies the relative shift of the first frequency
    by 4 (up to the change of the modes and gaps with Omega^2 through K_T, here 0.2 %; the frequency itself
    rises by 3 % with the centrifugal stiffening)."""
    shift = {}
    for w in (75.0, 150.0):
        plain = frequencies(beam, w, False)[0]
        shift[w] = (frequencies(beam, w, True)[0] - plain) / plain
    assert shift[75.0] < 0
    assert shift[150.0] / shift[75.0] == pytest.approx(4.0, rel=0.01)


@pytest.mark.parametrize("omega_hub", [50.0, 150.0, 300.0])
def test_coriolis_coupling_lowers_the_first_frequency_and_raises_none_at_the_top(beam, omega_hub):
    """Theorem (gyroscopic systems, M and K_T positive definite): w_1(G) <= w_1(0) and w_n(G) >= w_n(0).

    H(w) = K_T - w^2 M + i w G_eff is Hermitian (i G_eff is). With phi_1 the real first mode of (K_T, M),
    phi_1^H H(w_1(0)) phi_1 = 0 (phi^T G phi = 0 for skew G), so H(w_1(0)) is not positive definite while H(0) = K_T
    is: det H vanishes in (0, w_1(0)]. Likewise phi_n shows H(w_n(0)) not negative definite while H(w) is for
    large w. For the in-plane beam the first mode is the first chordwise bending, coupled to the axial motion."""
    plain, gyro = frequencies(beam, omega_hub, False), frequencies(beam, omega_hub, True)
    assert gyro[0] < plain[0] * (1 - 1e-6)  # strictly: the coupling to the axial modes is not zero
    assert gyro[-1] >= plain[-1] * (1 - 1e-12)  # (the top mode, the hub spring, is barely coupled: rounding)
