"""Time integration of Eq. 28 (docs/integrator.md): batches. A batch equals a loop of single samples,
and a failing sample is flagged and frozen while the others go on (the linear Kane beam, which
diverges above its first frequency).

Neighbours: test_integrator.py (accuracy), test_integrator_invariants.py (energy, Jacobi
integral), test_integrator_kane.py (the non-linear Kane spin-up).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from solver_helpers import ELEMENTS, kane, paper, rel_max

from rotbeam_env import simulate
from rotbeam_env.laws import make_law
from rotbeam_env.simulate import ValidityWarning


def test_batched_equals_loop_of_single_samples():
    """Four samples, distinct springs, clamping angles and Eq. 39 laws (breakpoints T0 differ, off the step grid)."""
    config = paper("beam.elements=8", "integrator.dt=2e-3")
    model = simulate.model_from_config(config)
    kv, kt = simulate.springs(config, model)
    k_v, k_theta = kv * np.array([1.0, 0.5, 2.0, 0.8]), kt * np.array([1.0, 1.7, 0.6, 1.2])
    alpha = np.array([0.1, 0.05, 0.15, 0.0])
    psi0, T0 = np.array([0.6, 0.3, 0.9, 0.45]), np.array([0.1537, 0.2, 0.2683, 0.1111])
    batch = simulate.simulate(
        config, make_law("eq39", psi0=psi0, T0=T0), 0.3, 1e-3, k_v=k_v, k_theta=k_theta, alpha=alpha, model=model
    )
    assert batch.tip_v.shape == (301, 4)
    for i in range(4):
        one = simulate.simulate(
            config,
            make_law("eq39", psi0=psi0[i], T0=T0[i]),
            0.3,
            1e-3,
            k_v=k_v[i],
            k_theta=k_theta[i],
            alpha=alpha[i],
            model=model,
        )
        assert rel_max(batch.tip_v[:, i], one.tip_v[:, 0]) < 1e-10
        assert rel_max(batch.tip_u[:, i], one.tip_u[:, 0]) < 1e-10
        assert batch.max_slope[i] == pytest.approx(one.max_slope[0], rel=1e-10)
    assert np.unique(np.round(np.abs(batch.tip_v).max(0), 8)).size == 4  # the samples do differ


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
