"""The compiled step's pieces (solver.compiled) against the numpy code they replace: the LU solve,
the energy density's gradient and Hessian at a point, the sparse strain map and the modal propagator.

Two independent implementations of the same arithmetic: each comparison fails if either drifts.
Neighbours: test_kernels.py (whole runs), test_kernels_sharing.py (a batch shared out on threads),
test_kernels_env.py (the environment's compiled bookkeeping and observations).
"""

from __future__ import annotations

import numpy as np
import pytest

from rotbeam_env import simulate
from rotbeam_env.config import load_config
from rotbeam_env.fem.strain_energy import Constants, gradient, hessian
from rotbeam_env.solver.compiled.jit import AVAILABLE
from rotbeam_env.solver.compiled.lu import lu_factor, lu_solve
from rotbeam_env.solver.compiled.propagator import propagate_mode
from rotbeam_env.solver.compiled.strain import point_gradient, point_hessian, sparse_strain_map
from rotbeam_env.solver.propagator import propagate_stiffness

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="numba is not importable")


@pytest.mark.parametrize("n", [2, 3, 5, 8, 26])
def test_lu_solve_equals_numpy_solve(n):
    """The four-row elimination (and its remainder rows) with partial pivoting: a matrix whose
    leading pivot is zero needs the row swaps."""
    rng = np.random.default_rng(n)
    J = rng.normal(size=(n, n)) + 0.1 * np.eye(n)
    J[0, 0] = 0.0
    b = rng.normal(size=n)
    LU, piv, x = np.empty((n, n)), np.empty(n, np.int64), np.empty(n)
    lu_factor(J, LU, piv)
    lu_solve(LU, piv, b, x)
    assert np.allclose(x, np.linalg.solve(J, b), rtol=1e-10, atol=1e-12 * np.abs(x).max())


def test_lu_of_a_singular_matrix_gives_nan():
    J = np.ones((4, 4))
    LU, piv, x = np.empty((4, 4)), np.empty(4, np.int64), np.empty(4)
    lu_factor(J, LU, piv)
    lu_solve(LU, piv, np.ones(4), x)
    assert np.isnan(x).all()


@pytest.mark.parametrize("quartic", [True, False])
def test_point_gradient_and_hessian_equal_strain_energy(quartic):
    rng = np.random.default_rng(1)
    s = rng.normal(0.0, 0.02, (4, 7))
    k = dict(EA=3.1e6, EI=27.0, EI4=4.0, GA=1.2e6, GI=0.8)
    ref_g = gradient(s, Constants(*(np.array(k[n]) for n in ("EA", "EI", "EI4", "GA", "GI"))), quartic)
    ref_H = hessian(s, Constants(*(np.array(k[n]) for n in ("EA", "EI", "EI4", "GA", "GI"))), quartic)
    g, H = np.empty(4), np.empty((4, 4))
    for p in range(s.shape[1]):
        point_gradient(*s[:, p], k["EA"], k["EI"], k["EI4"], k["GA"], k["GI"], quartic, g)
        point_hessian(*s[:, p], k["EA"], k["EI"], k["EI4"], k["GA"], k["GI"], quartic, H)
        np.testing.assert_allclose(g, ref_g[:, p], rtol=1e-12, atol=1e-12 * np.abs(ref_g).max())
        np.testing.assert_allclose(H, ref_H[:, :, p], rtol=1e-12, atol=1e-12 * np.abs(ref_H).max())


def test_sparse_strain_map_reproduces_the_dense_map():
    model = simulate.model_from_config(load_config(overrides=["beam.elements=5"]))
    idx, C = sparse_strain_map(model.strain_map)
    assert idx.shape[1] == 6  # an element's six dofs
    q = np.random.default_rng(2).normal(size=model.n)
    dense = (q @ model.strain_map[0]).reshape(4, -1)
    sparse = np.einsum("paj,pj->ap", C[0], q[idx])
    np.testing.assert_allclose(sparse, dense, rtol=1e-13, atol=1e-15 * np.abs(dense).max())


# stiffness k [1/s^2] (any sign), damping c [1/s], step t [s]: the branches of the closed form and the series
MODES = [
    (377.0**2, 0.5, 0.01),
    (377.0**2, 754.0, 0.005),
    (377.0**2, 3000.0, 0.005),
    (16e12, 1.2e5, 1e-3),
    (-0.3, 0.02, 0.02),
    (1e-3, 1e-4, 0.02),
    (0.0, 0.0, 0.02),
    (25.0, 0.0, 0.5),
]


@pytest.mark.parametrize("k, c, t", MODES)
def test_mode_propagator_equals_numpy(k, c, t):
    ref = propagate_stiffness(np.array([k]), np.array([c]), t)
    out = np.empty(8)
    propagate_mode(k, c, t, out)
    want = np.array([ref.E00[0], ref.E01[0], ref.E10[0], ref.E11[0], *ref.P0[0], *ref.P2[0]])
    # P2 = t P0 - (ramp response) cancels on the stiff modes: both are exact to rounding of t P0
    cancel = np.concatenate([np.zeros(6), t * np.abs(ref.P0[0])])
    assert np.all(np.abs(out - want) <= 1e-12 * (np.abs(want) + cancel) + 1e-300), (out, want)
