"""The exact modal propagators (propagator.propagate): closed forms of the damped oscillator and scipy's expm.

Each mode obeys eta'' + c eta' + omega^2 eta = r(t); the step propagators (free response, response to constant
and ramp forcing) are checked against the closed-form solution and against the exponential of the augmented
4x4 matrix computed by scipy, over the modes the integrator meets (docs/integrator.md).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from rotbeam_env.solver.propagator import propagate

# propagator.propagate returns as P2 the response to the ramp forcing s, int exp(A(tau-s)) s e2 ds (= tau P0 - P2
# of its docstring), while Stepper uses the documented P2: the step weights w0 = P2/tau (of rho(t0)) and
# w1 = P0 - w0 (of rho(t1)) are swapped, and so is the dense-output weight g = (tau P0 - P2)/h of rho(t1) - rho(t0).
# The stiff modes then lag rho by one step (quasi-static response r(t0)/omega^2 instead of r(t1)/omega^2).

# omega [rad/s], zeta [-], tau [s]: the bending mode at 60 Hz, slow and critically/over-damped modes,
# an axial mode, and the hub-spring mode (omega ~ 4e6 rad/s) both lightly and heavily damped (Rayleigh
# stiffness-proportional damping makes the stiffest modes overdamped).
MODES = {
    "underdamped": (377.0, 0.02, 2e-3),
    "undamped": (50.0, 0.0, 0.02),
    "critical": (377.0, 1.0, 5e-3),
    "overdamped": (377.0, 4.0, 5e-3),
    "stiff_axial": (2 * np.pi * 2.5e3, 0.06, 5e-3),
    "stiff_underdamped": (4e6, 0.01, 1e-3),
    "stiff_overdamped": (4e6, 15.0, 1e-3),
}


def _free(w, c, t, x0, v0):
    """Closed-form (x, x') of x'' + c x' + w^2 x = 0 at t from (x0, v0)."""
    s = 0.5 * c
    if s < w:
        wd = np.sqrt(w * w - s * s)
        e, C, S = np.exp(-s * t), np.cos(wd * t), np.sin(wd * t)
        return e * (x0 * C + (v0 + s * x0) / wd * S), e * (v0 * C - (w * w * x0 + s * v0) / wd * S)
    if s == w:
        e = np.exp(-s * t)
        return e * (x0 + (v0 + s * x0) * t), e * (v0 - s * (v0 + s * x0) * t)
    r = np.sqrt(s * s - w * w)
    l1, l2 = -w * w / (s + r), -s - r  # l1 = -s + r without cancellation
    a, b = (v0 - l2 * x0) / (l1 - l2), (l1 * x0 - v0) / (l1 - l2)
    return a * np.exp(l1 * t) + b * np.exp(l2 * t), a * l1 * np.exp(l1 * t) + b * l2 * np.exp(l2 * t)


def closed_form(w, c, t):
    """E (2x2), the response P0 to unit constant forcing and R to the ramp forcing s, from rest; closed forms."""
    E = np.array([_free(w, c, t, 1.0, 0.0), _free(w, c, t, 0.0, 1.0)]).T
    x, v = _free(w, c, t, -1.0 / w**2, 0.0)  # particular 1/w^2
    P0 = np.array([x + 1.0 / w**2, v])
    x, v = _free(w, c, t, c / w**4, -1.0 / w**2)  # particular (s - c/w^2)/w^2
    R = np.array([x + t / w**2 - c / w**4, v + 1.0 / w**2])
    return E, P0, R


def van_loan(w, c, t):
    """E, P0 and R from scipy.linalg.expm of the augmented 4x4 matrix, in the state (w x, x')."""
    Z = np.zeros((4, 4))
    Z[0, 1], Z[1, 0], Z[1, 1], Z[1, 2], Z[2, 3] = w * t, -w * t, -c * t, t, 1.0
    F = scipy.linalg.expm(Z)
    S, Si = np.diag([w, 1.0]), np.diag([1.0 / w, 1.0])
    return Si @ F[:2, :2] @ S, Si @ F[:2, 2], t * (Si @ F[:2, 3])


def _package(w, c, t):
    p = propagate(np.array([w]), np.array([c]), t)
    E = np.array([[p.E00[0], p.E01[0]], [p.E10[0], p.E11[0]]])
    return E, p.P0[0], p.P2[0]


@pytest.mark.parametrize("case", MODES)
@pytest.mark.parametrize("against", [closed_form, van_loan], ids=["closed_form", "expm"])
def test_propagator_free_and_step_response(case, against):
    """E = exp(A tau) and P0 (unit constant forcing) agree in the scaled state (omega eta, eta')."""
    w, zeta, tau = MODES[case]
    c = 2.0 * zeta * w
    E, P0, _ = _package(w, c, tau)
    E_ref, P0_ref, _ = against(w, c, tau)
    S, Si, scale = np.diag([w, 1.0]), np.diag([1.0 / w, 1.0]), np.array([w * w, w])
    assert np.abs(S @ (E - E_ref) @ Si).max() < 1e-11
    assert np.abs(scale * (P0 - P0_ref)).max() < 1e-11


@pytest.mark.parametrize("case", MODES)
def test_propagator_ramp_weight_is_the_documented_P2(case):
    """P2 = int_0^tau exp(A(tau-s)) (tau-s) e2 ds = tau P0 - R (propagator docstring), closed form and expm."""
    w, zeta, tau = MODES[case]
    c = 2.0 * zeta * w
    _, P0, P2 = _package(w, c, tau)
    scale = np.array([w * w, w]) / tau
    for against in (closed_form, van_loan):
        _, P0_ref, R = against(w, c, tau)
        assert np.abs(scale * (P2 - (tau * P0_ref - R))).max() < 1e-11


def test_propagator_batches_and_identity():
    """Per-sample step lengths broadcast over the modes; tau = 0 is the identity with zero weights."""
    w = np.array([[50.0, 377.0, 4e6], [60.0, 400.0, 3e6]])
    c = np.array([[0.0, 15.0, 1e7], [1.0, 2.0, 3e6]])
    tau = np.array([2e-3, 5e-3])
    p = propagate(w, c, tau)
    for b in range(2):
        one = propagate(w[b], c[b], float(tau[b]))
        for got, ref in zip(p, one):
            np.testing.assert_allclose(got[b], ref, rtol=1e-14, atol=0.0)
    z = propagate(w, c, np.zeros(2))
    np.testing.assert_array_equal(z.E00, 1.0)
    np.testing.assert_array_equal(z.E11, 1.0)
    for a in (z.E01, z.E10, z.P0, z.P2):
        np.testing.assert_array_equal(a, 0.0)
