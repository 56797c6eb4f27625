"""The element-averaged membrane strain (membrane.py, model.membrane = "average")."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from test_model import dof_scales, random_state

from conftest import EB, PAPER
from rotbeam_env import simulate
from rotbeam_env.config import ConfigError, load_config
from rotbeam_env.fem.model import build_model, internal_force, nonlinear_energy, stiffness, tangent
from rotbeam_env.laws import make_law

#: The slender arm of SlewFlexible-v0 as a plant config (paper.yaml with its overrides; the membrane averaging
#: belongs to the moderate-rotation energy, `full`, which the tests below select)
ARM = [
    "beam.length=3.5",
    "beam.hub_radius=0.35",
    "section.width=0.01",
    "section.height=0.03",
    "section.wall=0.001",
    "section.layup=[0, 0]",
    "integrator.dt=0.02",
]


@pytest.mark.parametrize("sec", [PAPER, EB], ids=["timoshenko", "euler-bernoulli"])
def test_averaged_force_is_energy_gradient_and_tangent_is_its_jacobian(sec):
    """The averaged energy's gradient and the rank-one element terms of its tangent, by central
    differences (the same check as the pointwise energy's in test_model)."""
    model = build_model(
        sections=sec, length=1.0, hub_radius=0.2, n_elem=5, rigid_hub=False, strain="full", membrane="average"
    )
    q = random_state(model, np.random.default_rng(3))
    h = 1e-4 * dof_scales(model)
    E = np.diag(h)
    grad_fd = (nonlinear_energy(model, q + E) - nonlinear_energy(model, q - E)) / (2 * h)
    f = internal_force(model, q[None])[0]
    np.testing.assert_allclose(f, grad_fd, rtol=0, atol=1e-7 * np.abs(f).max())
    J_fd = ((internal_force(model, q + E) - internal_force(model, q - E)) / (2 * h[:, None])).T
    KT = tangent(model, q[None])[0]
    np.testing.assert_allclose(KT, J_fd, rtol=0, atol=1e-7 * np.abs(KT).max())
    np.testing.assert_allclose(KT, KT.T, rtol=0, atol=1e-12 * np.abs(KT).max())


def test_averaging_only_lowers_the_energy_and_leaves_the_linear_model():
    """dU = (EA/2) sum_p w_p (eps_bar^2 - eps_p^2) <= 0 (the mean of squares exceeds the square of
    the mean), and the quadratic part (K, hence the modes) is the pointwise model's."""
    kw = dict(sections=PAPER, length=1.0, hub_radius=0.2, n_elem=4, strain="full")
    point, avg = build_model(**kw), build_model(membrane="average", **kw)
    np.testing.assert_array_equal(stiffness(avg, 1e6, 1e6), stiffness(point, 1e6, 1e6))
    q = np.stack([random_state(point, np.random.default_rng(s)) for s in range(5)])
    assert np.all(nonlinear_energy(avg, q) < nonlinear_energy(point, q))


def test_averaged_membrane_needs_the_full_strain():
    with pytest.raises(ConfigError, match="model.membrane"):
        load_config(None, ["model.strain=cubic", "model.membrane=average"])
    with pytest.raises(ValueError, match="model.membrane"):
        build_model(sections=PAPER, length=1.0, hub_radius=0.2, n_elem=4, membrane="mean")


def test_averaging_removes_the_membrane_locking_of_a_coarse_mesh():
    """On the slender arm at about 1 % tip deflection (Eq. 39, 0.3 rad in 1.5 s) the pointwise
    energy locks: 4 and 12 elements differ by about 15 % of the peak (benchmarks/mesh.py). The
    averaged one converges at 4 elements: the same pair differs by under a twentieth of that."""
    law = make_law("eq39", psi0=0.3, T0=1.5)

    def tip(ne, membrane):
        cfg = load_config(None, ARM + [f"beam.elements={ne}", "model.strain=full", f"model.membrane={membrane}"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # (validity warnings at the peak)
            return np.asarray(simulate.simulate(cfg, law, 2.0, 0.01).tip_v).ravel()

    point = {ne: tip(ne, "point") for ne in (4, 12)}
    avg = {ne: tip(ne, "average") for ne in (4, 12)}
    peak = np.abs(avg[12]).max()
    gap_point = np.abs(point[4] - point[12]).max() / peak
    gap_avg = np.abs(avg[4] - avg[12]).max() / peak
    assert gap_point > 0.05
    assert gap_avg < gap_point / 20
