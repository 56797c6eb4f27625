"""Time integration of Eq. 28 (docs/integrator.md): the Kane, Ryan & Banerjee (1987) spin-up. With
geometric stiffening the beam stays bounded (damped and undamped), and the run leaves the
moderate-rotation range that simulate's validity check guards.

Neighbours: test_integrator.py (accuracy), test_integrator_invariants.py (energy, Jacobi
integral), test_integrator_batching.py (batches, and the linear Kane beam's divergence).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from solver_helpers import ELEMENTS, SPINUP, kane

from rotbeam_env import simulate
from rotbeam_env.laws import make_law
from rotbeam_env.simulate import VALID_SLOPE, ValidityWarning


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


def test_validity_kane_spinup(kane_full):
    """The Kane spin-up leaves the moderate-rotation range: ValidityWarning and valid False."""
    sim, caught = kane_full
    assert [w for w in caught if issubclass(w.category, ValidityWarning)]
    assert not sim.valid.any() and sim.max_slope.max() > VALID_SLOPE
    with pytest.warns(ValidityWarning, match="validated range"):
        early = simulate.simulate(
            kane(f"beam.elements={ELEMENTS}", "damping.zeta=[0.01,0.01]"), make_law("spinup", **SPINUP), 3.0, 0.01
        )
    assert not early.valid.any()
