"""Time integration of Eq. 28 (docs/integrator.md): invariants, order, batching, dense output, failure (the
propagators themselves: test_propagator.py).

Expected values are closed forms (damped oscillator), scipy (expm, Radau in `rotbeam_env.reference`),
invariants of the exact dynamics (energy, Jacobi integral) or the integrator itself at a much finer
step. Meshes are coarse (6-8 elements) and windows short so that the file runs in about a minute.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from rotbeam_env import reference, simulate
from rotbeam_env.config import load_config
from rotbeam_env.fem.model import centrifugal_load, internal_force, nonlinear_energy, stiffness
from rotbeam_env.laws import make_law
from rotbeam_env.simulate import VALID_SLOPE, ValidityWarning
from rotbeam_env.solver.stepper import Stepper, modal_system

KANE = Path(__file__).resolve().parents[2] / "configs" / "kane.yaml"


def rel_max(x, ref) -> float:
    """max |x - ref| / max |ref| over a history."""
    return float(np.max(np.abs(np.asarray(x) - ref)) / np.max(np.abs(ref)))


def paper(*overrides):
    return load_config(overrides=list(overrides))


#: configs/kane.yaml as these tests use it: the moderate-rotation `full` energy, undamped (the file itself runs
#: the co-rotational energy with a trace of damping: tests/fem/test_corotational.py covers that)
KANE_FULL = ["model.strain=full", "damping.zeta=[0, 0]"]


def kane(*overrides):
    return load_config(KANE, [*KANE_FULL, *overrides])


# --------------------------------------------------------------------------------------------- (b) invariants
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
    return np.array([
        0.5 * v[0] @ M @ v[0],
        0.5 * q[0] @ K @ q[0],
        -0.5 * omega_hub**2 * q[0] @ M @ q[0],
        nonlinear_energy(model, q)[0],
        -(omega_hub**2) * fA @ q[0],
    ])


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
    "nonlinear_relative_equilibrium": pytest.param(
        True, "relaxed", 30.0, 1e-3, 1e-3),
    "linear_relative_equilibrium_2ms": pytest.param(
        False, "relaxed", 10.0, 2e-3, 1e-3),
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


# ----------------------------------------------------------------------------------- (c) order, default accuracy
def _eq38(config, t_end, dt_out=1e-3):
    return simulate.simulate(config, make_law("eq38", A=5.0), t_end, dt_out)


@pytest.mark.parametrize("nonlinear, t_end", [
    pytest.param(True, 1.0),
    pytest.param(False, 0.5),
], ids=["nonlinear", "linear"])
def test_order_of_accuracy_eq38(nonlinear, t_end):
    """Eq. 38 (A = 5, alpha = 0.1): errors against a 0.125 ms run fall as 2^p per halving, p in [1.6, 2.7],
    in the asymptotic range dt 2, 1, 0.5 ms (omega_1 h < 1).

    The end-of-step solve is tightened (rtol 1e-10) so that its tolerance does not set the error
    floor. At larger steps (omega_1 h ~ 3) the remainder of the re-linearised centrifugal term,
    O(h) in size and interpolated across an unresolved oscillation, makes the observed order
    about 1 (measured 1.1, 1.1 from 8 to 2 ms) while the error itself is already ~1e-5.
    """
    nl = str(nonlinear).lower()
    dts = (2e-3, 1e-3, 5e-4)
    tight = "integrator.rtol=1e-10"
    fine = _eq38(paper("beam.elements=8", f"model.nonlinear={nl}", "integrator.dt=1.25e-4", tight), t_end).tip_v[:, 0]
    err = np.array([rel_max(_eq38(paper("beam.elements=8", f"model.nonlinear={nl}", f"integrator.dt={dt}", tight),
                                  t_end).tip_v[:, 0], fine) for dt in dts])
    order = np.log2(err[:-1] / err[1:])
    assert err[0] < 1e-3
    assert np.all((order > 1.6) & (order < 2.7)), (err, order)


@pytest.fixture(scope="module")
def eq38_default():
    """The paper's Eq. 38 case with every default (20 elements, dt auto), 6 s, and the warnings it raised."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim = _eq38(load_config(), 6.0)
    return sim, caught


def test_default_settings_accuracy_eq38(eq38_default):
    """Every default (20 elements, integrator.dt auto) against scipy Radau on the same model over
    the whole Eq. 38 history (6 s): max |tip_v - ref| / max |ref| measured 2.44e-5 (against Radau
    rtol 1e-8, and 2.44e-5 against the rtol 1e-6 used here: the reference's own error, 1e-7 of the
    peak, does not show). Asserted below 5e-5: an error that doubles fails."""
    sim, _ = eq38_default
    ref = reference.radau(load_config(), make_law("eq38", A=5.0), 6.0, sim.t, rtol=1e-6)
    assert rel_max(sim.tip_v[:, 0], ref["tip_v"]) < 5e-5


# --------------------------------------------------------------------------------------- (d) batch = singles
def test_batched_equals_loop_of_single_samples():
    """Four samples, distinct springs, clamping angles and Eq. 39 laws (breakpoints T0 differ, off the step grid)."""
    config = paper("beam.elements=8", "integrator.dt=2e-3")
    model = simulate.model_from_config(config)
    kv, kt = simulate.springs(config, model)
    k_v, k_theta = kv * np.array([1.0, 0.5, 2.0, 0.8]), kt * np.array([1.0, 1.7, 0.6, 1.2])
    alpha = np.array([0.1, 0.05, 0.15, 0.0])
    psi0, T0 = np.array([0.6, 0.3, 0.9, 0.45]), np.array([0.1537, 0.2, 0.2683, 0.1111])
    batch = simulate.simulate(config, make_law("eq39", psi0=psi0, T0=T0), 0.3, 1e-3, k_v=k_v, k_theta=k_theta,
                              alpha=alpha, model=model)
    assert batch.tip_v.shape == (301, 4)
    for i in range(4):
        one = simulate.simulate(config, make_law("eq39", psi0=psi0[i], T0=T0[i]), 0.3, 1e-3, k_v=k_v[i],
                                k_theta=k_theta[i], alpha=alpha[i], model=model)
        assert rel_max(batch.tip_v[:, i], one.tip_v[:, 0]) < 1e-10
        assert rel_max(batch.tip_u[:, i], one.tip_u[:, 0]) < 1e-10
        assert batch.max_slope[i] == pytest.approx(one.max_slope[0], rel=1e-10)
    assert np.unique(np.round(np.abs(batch.tip_v).max(0), 8)).size == 4  # the samples do differ


# ----------------------------------------------------------------------------------------- (e) against Radau
RADAU = {
    # id: (law, t_end [s], model.nonlinear, elements)
    "eq38_nonlinear": pytest.param(("eq38", {"A": 5.0}), 0.2, True, 6),
    "eq38_linear": pytest.param(("eq38", {"A": 5.0}), 0.2, False, 6),
    # Eq. 39 fast: psi' up to 20 rad/s, psi'' jumps by 660 rad/s^2 at T0 = 0.15 s, free ringing after
    "eq39_fast_nonlinear": pytest.param(
        ("eq39", {"psi0": 1.5, "T0": 0.15}), 0.18, True, 6),
    "eq39_fast_linear": pytest.param(("eq39", {"psi0": 1.5, "T0": 0.15}), 0.18, False, 6),
}


@pytest.mark.parametrize("law, t_end, nonlinear, elements", RADAU.values(), ids=RADAU.keys())
def test_against_radau_reference(law, t_end, nonlinear, elements):
    """1 ms steps against scipy Radau (rtol 1e-9): max |tip_v - ref| / max |ref| < 1e-3."""
    config = paper(f"beam.elements={elements}", f"model.nonlinear={str(nonlinear).lower()}", "integrator.dt=1e-3")
    hub = make_law(law[0], **law[1])
    sim = simulate.simulate(config, hub, t_end, 1e-3)
    ref = reference.radau(config, hub, t_end, sim.t, rtol=1e-9)
    assert ref["q"].shape == (sim.t.size, simulate.model_from_config(config).n)
    assert rel_max(sim.tip_v[:, 0], ref["tip_v"]) < 1e-3


def test_reference_restarts_at_breakpoints():
    """The reference integrates piecewise: outputs at and around a breakpoint are continuous and finite."""
    config = paper("beam.elements=4", "model.nonlinear=false", "hub.k_v=rigid", "hub.k_theta=rigid")
    hub = make_law("eq39", psi0=0.2, T0=0.05)
    t = np.array([0.0, 0.02, 0.05, 0.06])
    ref = reference.radau(config, hub, 0.06, t, rtol=1e-6)
    assert set(ref) >= {"t", "tip_v", "tip_u", "q", "nfev", "wall_s"}
    assert np.all(np.isfinite(ref["q"])) and ref["tip_v"][0] == 0.0 and ref["nfev"] > 0
    with pytest.raises(ValueError, match="batch size"):
        reference.radau(config, make_law("eq38", A=[1.0, 2.0]), 0.01, [0.01])


# -------------------------------------------------------------------------------------------- (f) dense output
def test_outputs_are_dense_output_not_interpolation():
    """1 ms outputs of 5 ms steps: as accurate as a 1 ms-step run, equal to the step ends there, and far better
    than linear interpolation of the step-end values (the 60 Hz mode has 3.3 steps per period)."""
    law = make_law("eq38", A=5.0)

    def run(dt, dt_out):
        return simulate.simulate(paper("beam.elements=8", f"integrator.dt={dt}"), law, 0.3, dt_out)

    dense, ends, step1 = run(5e-3, 1e-3), run(5e-3, 5e-3), run(1e-3, 1e-3)
    assert dense.dt == ends.dt == 5e-3 and step1.dt == 1e-3
    v, v1 = dense.tip_v[:, 0], step1.tip_v[:, 0]
    np.testing.assert_allclose(v[::5], ends.tip_v[:, 0], rtol=0, atol=1e-12 * np.abs(v1).max())
    e_dense = rel_max(v, v1)
    linear = np.interp(dense.t, ends.t, ends.tip_v[:, 0])
    assert e_dense < 2e-4
    assert rel_max(linear, v1) > 100 * e_dense
    interior = np.arange(v.size) % 5 != 0
    assert np.abs(v - v1)[interior].max() < 3 * np.abs(v - v1)[~interior].max() + 1e-12
    assert rel_max(dense.tip_v_dot[:, 0], step1.tip_v_dot[:, 0]) < 1e-3


# ------------------------------------------------------------------------------------ (g, h, i) Kane spin-up
SPINUP = {"omega_s": 6.0, "t_s": 15.0}
ELEMENTS = 6  # coarse but enough for bounded / diverging; mesh study in test_kane_full_model_stays_bounded


@pytest.fixture(scope="module")
def kane_linear_batch():
    """Linear Kane beam, light damping; sample 0 spins up to 6 rad/s (above f1 = 0.56 Hz), sample 1 to 0.5 rad/s."""
    config = kane(f"beam.elements={ELEMENTS}", "damping.zeta=[0.01,0.01]", "model.nonlinear=false")
    law = make_law("spinup", omega_s=[6.0, 0.5], t_s=[15.0, 15.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidityWarning)
        batch = simulate.simulate(config, law, 20.0, 0.01)
        single = simulate.simulate(config, make_law("spinup", omega_s=0.5, t_s=15.0), 20.0, 0.01)
    return batch, single


def test_failing_sample_is_flagged_and_frozen(kane_linear_batch):
    """The diverging sample is flagged with a finite t_fail and has no output after it; the other goes on."""
    batch, single = kane_linear_batch
    assert batch.failed[0] and batch.diverged[0] and np.isfinite(batch.t_fail[0])
    assert 5.0 < batch.t_fail[0] < 20.0
    after = batch.t > batch.t_fail[0]
    assert np.all(np.isnan(batch.tip_v[after, 0])) and np.all(np.isfinite(batch.tip_v[~after, 0]))
    assert not batch.failed[1] and not batch.diverged[1] and batch.t_fail[1] == np.inf
    assert np.all(np.isfinite(batch.tip_v[:, 1]))
    assert rel_max(batch.tip_v[:, 1], single.tip_v[:, 0]) < 1e-10


def test_kane_linear_model_diverges(kane_linear_batch):
    """Kane, Ryan & Banerjee: without geometric stiffening the tip deflection grows without bound above f1."""
    batch, _ = kane_linear_batch
    L = 10.0
    v = batch.tip_v[:, 0]
    assert batch.diverged[0]
    assert np.nanmax(np.abs(v)) > L
    # it was bounded while psi' < omega_1 (~3.5 rad/s, reached at t ~ 9 s)
    assert np.nanmax(np.abs(v[batch.t < 6.0])) < 0.1 * L


@pytest.fixture(scope="module")
def kane_full():
    """Kane spin-up (omega_s = 6 rad/s, t_s = 15 s), default `full` model, zeta = 0.01, 20 s, with its warnings."""
    config = kane(f"beam.elements={ELEMENTS}", "damping.zeta=[0.01,0.01]")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim = simulate.simulate(config, make_law("spinup", **SPINUP), 20.0, 0.01)
    return sim, caught


def test_kane_full_model_stays_bounded(kane_full):
    """With geometric stiffening the deflection stays bounded and returns near zero at constant speed.

    Light damping zeta = 0.01, not Kane's undamped beam (see test_kane_undamped_stays_bounded), so that the
    ringing left at constant speed decays. Tip peak (t ~ 7.2 s) measured: -0.391 m (6 elements), -0.431 (8),
    -0.461 (10), -0.529 (20), -0.560 (40): converging only about linearly in the element length, a property of
    the element, not of the time integration (the step and the P2 correction change it by < 1e-3 m).
    """
    sim, _ = kane_full
    L = 10.0
    v = sim.tip_v[:, 0]
    assert not sim.failed.any() and np.all(np.isfinite(v))
    peak = np.abs(v).max()
    assert 0.02 * L < peak < 0.1 * L
    assert v[np.abs(v).argmax()] < 0  # the beam lags the accelerating hub
    assert np.abs(v[sim.t >= 17.0]).max() < 0.02 * peak


def test_kane_undamped_stays_bounded():
    """Kane's own undamped beam (zeta = 0) through the first 5 s: bounded, no failure.

    The known limitation this guards: undamped axial oscillations, sampled at step ends by the
    non-linear coupling, alias into bending. Before the per-sample step refinement (commit 32547ec)
    this run failed at t = 4.2 s (6 elements; 3.8 s with 20); it is now bounded (tip -0.33 m at 5 s).
    """
    config = kane(f"beam.elements={ELEMENTS}")
    assert tuple(config.damping.zeta) == (0.0, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidityWarning)
        sim = simulate.simulate(config, make_law("spinup", **SPINUP), 5.0, 0.01)
    assert not sim.failed.any() and np.all(np.isfinite(sim.tip_v))
    assert 0.02 * config.beam.length < np.abs(sim.tip_v).max() < 0.1 * config.beam.length


def test_validity_paper_case(eq38_default):
    """Eq. 38 stays far inside the validated range: no ValidityWarning."""
    sim, caught = eq38_default
    assert sim.max_slope.max() < VALID_SLOPE and sim.valid.all()
    assert not [w for w in caught if issubclass(w.category, ValidityWarning)]


def test_validity_kane_spinup(kane_full):
    """The Kane spin-up leaves the moderate-rotation range: ValidityWarning and valid False."""
    sim, caught = kane_full
    assert [w for w in caught if issubclass(w.category, ValidityWarning)]
    assert not sim.valid.any() and sim.max_slope.max() > VALID_SLOPE
    with pytest.warns(ValidityWarning, match="validated range"):
        early = simulate.simulate(kane(f"beam.elements={ELEMENTS}", "damping.zeta=[0.01,0.01]"),
                                  make_law("spinup", **SPINUP), 3.0, 0.01)
    assert not early.valid.any()
