"""Time integration of Eq. 28 (docs/integrator.md): invariants of the exact dynamics, kept by the
integrator. The energy of undamped free vibration and the Jacobi integral at constant hub speed.

Neighbours: test_integrator.py (accuracy against closed forms, scipy Radau and finer steps),
test_integrator_batching.py (batches and failure), test_integrator_kane.py (the Kane spin-up).
"""

from __future__ import annotations

import numpy as np
import pytest
from solver_helpers import paper

from rotbeam_env import simulate
from rotbeam_env.fem.model import centrifugal_load, internal_force, nonlinear_energy, stiffness
from rotbeam_env.laws import make_law
from rotbeam_env.solver.stepper import Stepper, modal_system


def _stepper(config, law, h):
    model = simulate.model_from_config(config)
    k_v, k_theta = simulate.springs(config, model)
    system = modal_system(model, k_v, k_theta, config.beam.clamp_angle, tuple(config.damping.zeta))
    st = Stepper(model=model, system=system, law=law, h=h, probes=simulate.probes(model))
    return model, system, st


def _relaxed_start(model, system, tip, omega_hub=0.0, iterations=40):
    """Modal state (1, n): mode 1 at tip deflection `tip` [m], every other mode at rest at its quasi-static
    equilibrium under the moved terms (omega_hub^2 (f_A + eta) - f_nl), zero velocities.

    Starting the undamped stiff modes (hub springs ~4e6 rad/s, axial kHz) out of equilibrium would
    leave them ringing, unresolved by any practical step; their non-linear feedback, sampled at step
    ends, then aliases into the slow modes (docs/integrator.md), which is not what these tests measure.
    """
    Phi, omega = system.Phi[0], system.omega[0]
    eta = np.zeros((1, model.n))
    eta[0, 0] = tip / Phi[model.tip_v, 0]
    for _ in range(iterations):
        r = omega_hub**2 * (system.fA + eta) - internal_force(model, eta @ Phi.T) @ Phi
        eta[0, 1:] = r[0, 1:] / omega[1:] ** 2
    return eta


def _set_state(st, eta):
    st.eta[:] = eta
    st.deta[:] = 0.0
    st.set_law(st.law)  # refresh the cached rho(t0) and step-end q for the new state


def _energies(model, system, config, st, omega_hub):
    """Terms of H = T + V_K - Omega^2/2 q'Mq + U_nl - Omega^2 f_A'q [J], physical coordinates q = Phi eta."""
    Phi = system.Phi[0]
    q, v = st.eta @ Phi.T, st.deta @ Phi.T
    M = model.M[0]
    K = stiffness(model, *simulate.springs(config, model))[0]
    fA = centrifugal_load(model, config.beam.clamp_angle)[0]
    return np.array(
        [
            0.5 * v[0] @ M @ v[0],
            0.5 * q[0] @ K @ q[0],
            -0.5 * omega_hub**2 * q[0] @ M @ q[0],
            nonlinear_energy(model, q)[0],
            -(omega_hub**2) * fA @ q[0],
        ]
    )


def test_undamped_free_vibration_conserves_energy():
    """Non-rotating, undamped, non-linear: E = T + q'Kq/2 + U_nl constant over 30 periods of mode 1.

    3 mm tip amplitude (U_nl about 1e-3 E, tip slope 4e-3, inside the valid range); 1 ms step.
    """
    config = paper("beam.elements=8", "damping.zeta=[0,0]", "model.nonlinear=true")
    model, system, st = _stepper(config, make_law("constant", omega=0.0), 1e-3)
    _set_state(st, _relaxed_start(model, system, 3e-3))
    E0 = _energies(model, system, config, st, 0.0).sum()
    times = np.linspace(0.0125, 0.5, 40)
    tip = []
    E = []
    for t in times:
        tip.append(st.advance(t, [t])[0, 0, 0])
        E.append(_energies(model, system, config, st, 0.0).sum())
    assert not st.failed.any()
    assert np.ptp(tip) > 4e-3  # it does oscillate (+-3 mm, sampled)
    assert np.abs(np.array(E) - E0).max() / E0 < 1e-3


JACOBI = {
    # id: (nonlinear, start, Omega [rad/s], step [s], tolerance on |H - H(t1)| / max |terms|)
    "nonlinear_relative_equilibrium": pytest.param(True, "relaxed", 30.0, 1e-3, 1e-3),
    "linear_relative_equilibrium_2ms": pytest.param(False, "relaxed", 10.0, 2e-3, 1e-3),
    "nonlinear_from_rest": pytest.param(True, "rest", 10.0, 1e-3, 5e-3),
}


@pytest.mark.parametrize("nonlinear, start, omega_hub, h, tol", JACOBI.values(), ids=JACOBI.keys())
def test_constant_speed_conserves_jacobi_integral(nonlinear, start, omega_hub, h, tol):
    """Constant hub speed, undamped: H = T + q'(K - Omega^2 M)q/2 + U_nl - Omega^2 f_A'q is constant for t > 0.

    "rest": the beam at rest is started at full speed (a shock); H is compared between t = 0.02 s and
    later times. The shock sets the stiff modes ringing, and their aliased feedback limits the tolerance
    to ~1e-3 whatever the step, hence 5e-3. "relaxed": a mode-1 perturbation (3 mm) of the relative
    equilibrium, with the other modes relaxed (`_relaxed_start`); then H is constant to the scheme's accuracy.
    """
    config = paper("beam.elements=8", "damping.zeta=[0,0]", f"model.nonlinear={str(nonlinear).lower()}")
    model, system, st = _stepper(config, make_law("constant", omega=omega_hub), h)
    t1 = 0.0
    if start == "rest":
        t1 = 0.02
        st.advance(t1)
    else:
        _set_state(st, _relaxed_start(model, system, 3e-3, omega_hub))
    terms = [_energies(model, system, config, st, omega_hub)]
    for t in t1 + 0.025 * np.arange(1, 21):
        st.advance(t)
        terms.append(_energies(model, system, config, st, omega_hub))
    terms = np.array(terms)
    H = terms.sum(-1)
    assert not st.failed.any()
    assert terms[:, 0].max() > 0.1 * np.abs(terms).max()  # a genuine exchange of kinetic and potential energy
    assert np.abs(H - H[0]).max() / np.abs(terms).max() < tol
