"""Time integration of Eq. 28 (docs/integrator.md): accuracy. Order, default settings, scipy Radau,
the reference's breakpoints and dense output (the propagators themselves: test_propagator.py).

Expected values are closed forms, scipy (Radau in `rotbeam_env.reference`) or the integrator itself
at a much finer step. Meshes are coarse (6-8 elements) and windows short. Neighbours:
test_integrator_invariants.py (energy, Jacobi integral), test_integrator_batching.py (batches and
failure), test_integrator_kane.py (the Kane spin-up).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from solver_helpers import paper, rel_max

from rotbeam_env import reference, simulate
from rotbeam_env.config import load_config
from rotbeam_env.laws import make_law
from rotbeam_env.simulate import VALID_SLOPE, ValidityWarning


def _eq38(config, t_end, dt_out=1e-3):
    return simulate.simulate(config, make_law("eq38", A=5.0), t_end, dt_out)


@pytest.mark.parametrize(
    "nonlinear, t_end",
    [
        pytest.param(True, 1.0),
        pytest.param(False, 0.5),
    ],
    ids=["nonlinear", "linear"],
)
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
    err = np.array(
        [
            rel_max(
                _eq38(paper("beam.elements=8", f"model.nonlinear={nl}", f"integrator.dt={dt}", tight), t_end).tip_v[
                    :, 0
                ],
                fine,
            )
            for dt in dts
        ]
    )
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


RADAU = {
    # id: (law, t_end [s], model.nonlinear, elements)
    "eq38_nonlinear": pytest.param(("eq38", {"A": 5.0}), 0.2, True, 6),
    "eq38_linear": pytest.param(("eq38", {"A": 5.0}), 0.2, False, 6),
    # Eq. 39 fast: psi' up to 20 rad/s, psi'' jumps by 660 rad/s^2 at T0 = 0.15 s, free ringing after
    "eq39_fast_nonlinear": pytest.param(("eq39", {"psi0": 1.5, "T0": 0.15}), 0.18, True, 6),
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


def test_validity_paper_case(eq38_default):
    """Eq. 38 stays far inside the validated range: no ValidityWarning."""
    sim, caught = eq38_default
    assert sim.max_slope.max() < VALID_SLOPE and sim.valid.all()
    assert not [w for w in caught if issubclass(w.category, ValidityWarning)]
