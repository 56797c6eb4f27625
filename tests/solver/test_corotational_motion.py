"""The co-rotational strain energy in motion: energy and Jacobi integral at large motion, Kane, Ryan &
Banerjee's spin-up (mesh convergence, the exponential integrator against Radau), batching, and the
paper's Eq. 38 case against the moderate-rotation energy.

Every expected value is an invariant of the motion, a convergence rate, or the equality of two
independent paths (the exponential modal integrator and scipy's Radau share only the assembled model).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from rotbeam_env import simulate
from rotbeam_env.config import load_config
from rotbeam_env.fem import corotational as cr
from rotbeam_env.fem.modal import modal_system
from rotbeam_env.fem.model import centrifugal_load, internal_force, stiffness, tangent
from rotbeam_env.laws import make_law
from rotbeam_env.reference import radau
from rotbeam_env.solver.stepper import Stepper

KANE = Path(__file__).resolve().parents[2] / "configs" / "kane.yaml"


# ------------------------------------------------------------------------------------ invariants of motion
def _stepper_at(config, omega_hub, tip, h=1e-2, rebase_angle=None):
    """Stepper (numpy path) at constant hub speed, started from mode 1 at tip deflection `tip` [m] with every
    other mode at its (non-linear) quasi-static equilibrium, found by Newton; zero velocities.

    (Starting the undamped stiff modes out of equilibrium would leave them ringing, unresolved by the step.)"""
    model = simulate.model_from_config(config)
    system = modal_system(model, *simulate.springs(config, model), config.beam.clamp_angle, (0.0, 0.0))
    st = Stepper(
        model=model,
        system=system,
        law=make_law("constant", omega=omega_hub),
        h=h,
        probes=simulate.probes(model),
        kernel="numpy",
        rebase_angle=rebase_angle,
    )
    Phi, omega = system.Phi[0], system.omega[0]
    eta = np.zeros((1, model.n))
    eta[0, 0] = tip / Phi[model.tip_v, 0]
    for _ in range(30):
        q = eta @ Phi.T
        R = omega**2 * eta - omega_hub**2 * (system.fA + eta) + internal_force(model, q) @ Phi
        J = np.diag(omega**2) - omega_hub**2 * np.eye(model.n) + Phi.T @ tangent(model, q)[0] @ Phi
        step = np.linalg.solve(J[1:, 1:], R[0, 1:])
        eta[0, 1:] -= step
        if np.abs(step).max() <= 1e-13 * np.abs(eta).max():
            break
    st.eta[:] = eta
    st.deta[:] = 0.0
    st.set_law(st.law)
    return model, system, st


def _jacobi_terms(model, config, q, v, omega_hub, Mc=None):
    """T, U (springs included), -Omega^2 q^T M_c q / 2, -Omega^2 f_A^T q [J] of states q, v (K, n): their sum
    H is the Jacobi integral at constant hub speed. M_c (n, n) is the spin-softening mass, M when
    J22rho = 0."""
    M = model.M[0]
    Mc = M if Mc is None else Mc
    k_v, k_t = simulate.springs(config, model)
    springs = 0.5 * np.einsum("ki,ij,kj->k", q, stiffness(model, k_v, k_t)[0] - model.K0[0], q)
    fA = centrifugal_load(model, config.beam.clamp_angle)[0]
    return np.stack(
        [
            0.5 * np.einsum("ki,ij,kj->k", v, M, v),
            cr.energy(model, q) + springs,
            -0.5 * omega_hub**2 * np.einsum("ki,ij,kj->k", q, Mc, q),
            -(omega_hub**2) * q @ fA,
        ],
        -1,
    )


@pytest.mark.parametrize("omega_hub", [0.0, 3.0], ids=["free_vibration", "constant_hub_speed"])
def test_stepper_conserves_energy_and_jacobi_integral_at_large_motion(omega_hub):
    """Kane's beam undamped (6 elements), tip vibrating at 3 % of L (three times the moderate model's
    validated range; chord slopes to 0.05 rad), 10 ms steps, 3 s: H constant to 3e-3 of its largest term.

    (Measured 1.4e-3 at 10 ms and 8.5e-4 at 5 ms. Beyond about 5 % of L, undamped, the step in the
    undeformed modes fails, with either energy; rebased modes carry it to 10 % of L, and Radau covers
    that range too: the two tests below.)"""
    config = load_config(KANE, ["beam.elements=6", "damping.zeta=[0, 0]", "model.strain=corotational"])
    model, system, st = _stepper_at(config, omega_hub, 0.3)
    Phi = system.Phi[0]
    terms = [_jacobi_terms(model, config, st.eta @ Phi.T, st.deta @ Phi.T, omega_hub)[0]]
    for t in 0.05 * np.arange(1, 61):
        st.advance(t)
        terms.append(_jacobi_terms(model, config, st.eta @ Phi.T, st.deta @ Phi.T, omega_hub)[0])
    terms = np.array(terms)
    H = terms.sum(-1)
    assert not st.failed.any()
    assert terms[:, 0].max() > 0.3 * np.abs(terms).max()  # a genuine exchange of kinetic and potential energy
    assert np.abs(H - H[0]).max() / np.abs(terms).max() < 3e-3


@pytest.mark.parametrize("omega_hub", [0.0, 3.0], ids=["free_vibration", "constant_hub_speed"])
def test_rebased_stepper_keeps_the_jacobi_integral_at_ten_percent_of_the_length(omega_hub):
    """As above with the tip at 10 % of L, 10 ms steps, 3 s: in the undeformed modes the step fails; with the
    modes rebased past 0.02 rad (solver.rebase) H stays constant to 2e-2 of its largest term (measured 6.5e-3
    and 1.2e-2; at 5 ms steps the stale bases between rebases let it drift to 3e-2: docs/integrator.md)."""
    config = load_config(KANE, ["beam.elements=6", "damping.zeta=[0, 0]", "model.strain=corotational"])
    drift = {}
    for angle in (None, 0.02):
        model, system, st = _stepper_at(config, omega_hub, 1.0, rebase_angle=angle)
        terms = [_jacobi_terms(model, config, st.eta @ system.Phi[0].T, st.deta @ system.Phi[0].T, omega_hub)[0]]
        for t in 0.05 * np.arange(1, 61):
            st.advance(t)
            Phi = st.system.Phi[0]
            terms.append(_jacobi_terms(model, config, st.eta @ Phi.T, st.deta @ Phi.T, omega_hub)[0])
        terms = np.array(terms)
        H = terms.sum(-1)
        drift[angle] = np.inf if st.failed.any() else np.abs(H - H[0]).max() / np.abs(terms).max()
        if angle is not None:
            assert st.rebasing.count > 10
            assert terms[:, 0].max() > 0.3 * np.abs(terms).max()
    assert drift[None] == np.inf
    assert drift[0.02] < 2e-2


def test_radau_conserves_jacobi_integral_at_ten_percent_of_the_length():
    """Constant hub speed 3 rad/s, rotary inertia J22rho = 0.01 kg m, tip swinging at 10 % of L from the
    relaxed start, one period: Radau (rtol 1e-6) keeps H = T + U - Omega^2 q^T M_c q / 2 - Omega^2 f_A^T q
    constant to 1e-6 of its largest term (measured 7e-9). The moderate model's psi'^2 J22rho theta^2 term,
    left out of M_c, varies by more than ten times that along the motion (2e-4). M_c is formed here
    independently, as the mass of the same beam without rotary inertia."""
    overrides = ["beam.elements=4", "damping.zeta=[0, 0]", "model.strain=corotational"]
    config = load_config(KANE, [*overrides, "section.rhoI=0.01"])
    Mc = simulate.model_from_config(load_config(KANE, [*overrides, "section.rhoI=0"])).M[0]
    model, system, st = _stepper_at(config, 3.0, 1.0)
    q0 = (st.eta @ system.Phi[0].T)[0]
    t = np.linspace(0.0, 1.6, 41)
    r = radau(config, make_law("constant", omega=3.0), 1.6, t, rtol=1e-6, atol_q=1e-8, atol_v=1e-6, q0=q0)
    terms = _jacobi_terms(model, config, r["q"], r["dq"], 3.0, Mc)
    H = terms.sum(-1)
    scale = np.abs(terms).max()
    assert np.abs(r["tip_v"]).min() < 0.2 * np.abs(r["tip_v"]).max()  # it does swing through
    assert terms[:, 0].max() > 0.3 * scale
    assert np.abs(H - H[0]).max() < 1e-6 * scale
    rotary = 0.5 * 3.0**2 * np.einsum("ki,ij,kj->k", r["q"], model.M[0] - Mc, r["q"])  # the term left out
    assert np.ptp(rotary) > 10 * np.abs(H - H[0]).max()


# ------------------------------------------------------------------------------------------ Kane spin-up
def test_kane_spinup_converges_at_second_order():
    """Kane, Ryan & Banerjee's undamped spin-up to 6 rad/s in 15 s (Radau, 7.5 s: the peak lag is at 6.8 s):
    the peak tip lag of 5, 10, 20 elements converges at observed order in (1.8, 2.2), the three within
    0.5 % of each other. (benchmarks/kane.py: 10, 20, 40 elements over 20 s.)"""
    peaks = []
    for n in (5, 10, 20):
        config = load_config(KANE, [f"beam.elements={n}", "damping.zeta=[0, 0]", "model.strain=corotational"])
        t = np.arange(0.0, 7.5 + 1e-9, 0.01)
        peaks.append(
            radau(config, make_law("spinup", omega_s=6.0, t_s=15.0), 7.5, t, rtol=1e-7, atol_q=1e-10, atol_v=1e-8)[
                "tip_v"
            ].min()
        )
    p = np.array(peaks)
    order = math.log2((p[0] - p[1]) / (p[1] - p[2]))
    assert np.all(p < -0.05 * 10.0)  # a lag of more than 5 % of the length: large motion
    assert np.ptp(p) < 5e-3 * abs(p[-1])
    assert 1.8 < order < 2.2, (p, order)


def test_stepper_equals_radau_on_the_kane_spinup():
    """The exponential integrator (numpy path, 10 ms) against Radau on configs/kane.yaml at 10 elements, 8 s."""
    config = load_config(KANE, ["beam.elements=10"])
    assert config.model.strain == "corotational"
    law = make_law("spinup", omega_s=6.0, t_s=15.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", simulate.ValidityWarning)
        sim = simulate.simulate(config, law, 8.0, 0.01)
    ref = radau(config, law, 8.0, sim.t, rtol=1e-8, atol_q=1e-11, atol_v=1e-9)["tip_v"]
    assert np.abs(sim.tip_v[:, 0] - ref).max() < 1e-3 * np.abs(ref).max()


def test_batched_stepper_equals_loop_of_singles():
    """Three samples (distinct laws and clamping angles) through the Stepper on the numpy path, batch against singles."""
    config = load_config(KANE, ["beam.elements=4", "model.strain=corotational", "beam.hub_radius=0.5"])
    omega_s, alpha = np.array([2.0, 1.5, 2.5]), np.array([0.0, 0.2, -0.3])
    law = make_law("spinup", omega_s=omega_s, t_s=np.array([3.0, 2.5, 3.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", simulate.ValidityWarning)
        batch = simulate.simulate(config, law, 3.5, 0.05, alpha=alpha)
        assert not batch.failed.any() and np.abs(batch.tip_v).max() > 0.01 * config.beam.length
        for i in range(3):
            one = simulate.simulate(config, law.take([i]), 3.5, 0.05, alpha=alpha[i : i + 1])
            np.testing.assert_allclose(batch.tip_v[:, i], one.tip_v[:, 0], rtol=0, atol=1e-10 * np.abs(one.tip_v).max())


def test_eq38_equals_the_moderate_model():
    """The paper's Eq. 38 case (8 elements, 6 s): tip slopes ~1e-4, where both energies hold; the histories
    agree to 1e-3 of the peak (measured 4e-5 at 20 elements)."""
    runs = {}
    for strain in ("full", "corotational"):
        config = load_config(None, ["beam.elements=8", f"model.strain={strain}"])
        runs[strain] = simulate.simulate(config, make_law("eq38", A=5.0), 6.0, 1e-3).tip_v[:, 0]
    assert np.abs(runs["corotational"] - runs["full"]).max() < 1e-3 * np.abs(runs["full"]).max()


# ------------------------------------------------------------------------------------ validity record
def test_validity_record_is_the_largest_chord_frame_strain_and_rotation_over_the_step_ends():
    """The Stepper's co-rotational record (stats.max_strain, max_local_rotation) equals the largest
    fem.corotational.validity of the states it stepped through, computed apart at every step end;
    simulate judges validity on it (Kane's spin-up at 5.7 % of L is inside the small-strain range,
    where the moderate slope limit would have flagged it) and warns past its limits."""
    config = load_config(KANE, ["beam.elements=6"])
    model = simulate.model_from_config(config)
    system = modal_system(model, *simulate.springs(config, model), 0.0, tuple(config.damping.zeta))
    law = make_law("spinup", omega_s=6.0, t_s=15.0)
    st = Stepper(model=model, system=system, law=law, h=1e-2, probes=simulate.probes(model), kernel="numpy")
    seen = []
    st.advance(8.0, callback=lambda s: seen.append(cr.validity(model, s.eta @ system.Phi[0].T)))
    strain, rotation = (np.max([v[k] for v in seen], axis=0) for k in (0, 1))
    assert st.stats.max_local_rotation[0] == rotation[0] > 0.01 and st.stats.max_strain[0] == strain[0] > 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", simulate.ValidityWarning)
        sim = simulate.simulate(config, make_law("spinup", omega_s=6.0, t_s=15.0), 8.0, 0.1)
    assert sim.valid.all() and sim.max_slope.max() > simulate.VALID_SLOPE  # (moderate-rotation range left)
    assert sim.max_local_rotation[0] == pytest.approx(rotation[0], rel=1e-6)


def test_past_the_small_strain_range_simulate_warns_and_flags(monkeypatch):
    config = load_config(KANE, ["beam.elements=6"])
    monkeypatch.setattr(simulate, "VALID_LOCAL_ROTATION", 1e-3)
    with pytest.warns(simulate.ValidityWarning, match="chord-relative rotation"):
        sim = simulate.simulate(config, make_law("spinup", omega_s=6.0, t_s=15.0), 4.0, 0.1)
    assert not sim.valid.any()
