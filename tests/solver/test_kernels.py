"""The compiled step (solver.compiled) against the numpy path it replaces, over whole runs.

Two independent implementations of the same arithmetic: each comparison fails if either drifts.
Runs cover the branches of the step: fixed point (paper beam), Newton with backtracking (the
slender SlewFlexible arm), breakpoints inside a batch, failure flags (the linear Kane spin-up),
per-sample sections (a vector env with a random ply modulus) and the model variants the kernels
specialise on. Neighbours: test_kernels_pieces.py (piece by piece), test_kernels_sharing.py (a
batch shared out on threads), test_kernels_env.py (the environment's compiled parts).
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from solver_helpers import KANE, rel_nanmax

from conftest import both
from rotbeam_env import simulate
from rotbeam_env.config import load_config
from rotbeam_env.envs.config import load_env_config
from rotbeam_env.laws import make_law
from rotbeam_env.solver.compiled.jit import AVAILABLE

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="numba is not importable")


def test_paper_case_with_breakpoints_equals_numpy(monkeypatch):
    """Fixed-point steps; Eq. 39 with T0 off the step grid (a restart inside a step); B = 1."""
    config = load_config(overrides=["beam.elements=6"])
    law = make_law("eq39", psi0=0.9, T0=0.2683)
    ref, new = both(monkeypatch, lambda: simulate.simulate(config, law, 0.4, 1e-3))
    assert rel_nanmax(new.tip_v, ref.tip_v) < 1e-10 and rel_nanmax(new.tip_u, ref.tip_u) < 1e-10
    assert new.max_slope[0] == pytest.approx(ref.max_slope[0], rel=1e-10)
    assert new.q_norm2_integral[0] == pytest.approx(ref.q_norm2_integral[0], rel=1e-10)
    assert new.meta["evaluations"] == ref.meta["evaluations"]


def test_short_last_step_equals_numpy(monkeypatch):
    """t_end off the step grid: the last step is shorter (its own propagators, outputs by _dense)."""
    config = load_config(overrides=["beam.elements=6"])
    law = make_law("eq38", A=5.0)
    ref, new = both(monkeypatch, lambda: simulate.simulate(config, law, 0.2555, 1e-3))
    assert ref.t[-1] == pytest.approx(0.255) and ref.steps == 26
    assert rel_nanmax(new.tip_v, ref.tip_v) < 1e-10 and rel_nanmax(new.tip_v_dot, ref.tip_v_dot) < 1e-10


def test_newton_steps_on_the_slender_arm_equal_numpy(monkeypatch):
    """The SlewFlexible arm needs Newton nearly every step (chord reuse, backtracking)."""
    config = load_env_config("slew_flexible").plant
    law = make_law("eq39", psi0=0.3, T0=1.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref, new = both(monkeypatch, lambda: simulate.simulate(config, law, 1.0, 0.01))
    assert ref.meta["newton_sample_steps"] > 0.5 * ref.steps  # the branch is exercised
    assert new.meta["newton_sample_steps"] == ref.meta["newton_sample_steps"]
    assert rel_nanmax(new.tip_v, ref.tip_v) < 1e-9


def test_batch_with_per_sample_breakpoints_equals_numpy(monkeypatch):
    """Nine samples (stepped in shards): compiled uniform steps and numpy substeps at the
    breakpoints alternate within one run; each sample must still equal the numpy run."""
    config = load_config(overrides=["beam.elements=6"])
    rng = np.random.default_rng(3)
    psi0, T0 = rng.uniform(0.3, 0.9, 9), rng.uniform(0.12, 0.27, 9)
    k_v = simulate.springs(config, simulate.model_from_config(config))[0] * rng.uniform(0.5, 2.0, 9)
    law = make_law("eq39", psi0=psi0, T0=T0)
    ref, new = both(monkeypatch, lambda: simulate.simulate(config, law, 0.35, 1e-3, k_v=k_v))
    assert rel_nanmax(new.tip_v, ref.tip_v) < 1e-10
    np.testing.assert_allclose(new.max_slope, ref.max_slope, rtol=1e-10)


def test_failure_flags_equal_numpy(monkeypatch):
    """The linear Kane beam spun up above its first frequency diverges: same flag, same instant."""
    config = load_config(
        KANE, ["model.strain=full", "beam.elements=4", "damping.zeta=[0.01,0.01]", "model.nonlinear=false"]
    )
    law = make_law("spinup", omega_s=[6.0, 0.5], t_s=[15.0, 15.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref, new = both(monkeypatch, lambda: simulate.simulate(config, law, 20.0, 0.01))
    assert ref.failed[0] and not ref.failed[1]
    np.testing.assert_array_equal(new.failed, ref.failed)
    np.testing.assert_array_equal(new.diverged, ref.diverged)
    np.testing.assert_array_equal(new.t_fail, ref.t_fail)
    assert rel_nanmax(new.tip_v[:, 1], ref.tip_v[:, 1]) < 1e-10


def test_vector_env_with_per_sample_sections_equals_numpy(monkeypatch):
    """SlewFlexible draws E1 per episode (one section per sample); 8 envs, stepped in two shards."""

    def run():
        envs = gym.make_vec("rotbeam_env/SlewFlexible-v0", num_envs=8, vectorization_mode="vector_entry_point")
        obs, _ = envs.reset(seed=11)
        actions = np.random.default_rng(4).uniform(-0.5, 0.5, (25, 8, 1)).astype(np.float32)
        out = [obs]
        for a in actions:
            out.append(envs.step(a)[0])
        tip = envs.unwrapped.core.plant.q()
        envs.close()
        return np.array(out), tip

    (o_ref, q_ref), (o_new, q_new) = both(monkeypatch, run)
    assert rel_nanmax(q_new, q_ref) < 1e-9
    np.testing.assert_allclose(o_new, o_ref, rtol=1e-5, atol=1e-6)


def test_a_deferred_hub_jump_survives_resets_and_a_second_switch(monkeypatch):
    """On the compiled path set_law(continuous) leaves its jump of the hub terms to the next step's
    call. Resetting some samples, and switching the law twice, before that step must give the
    numpy path's numbers, which add the jump at once (8 slender arms, per-sample sections)."""
    from rotbeam_env.envs import randomize
    from rotbeam_env.envs.plant import Plant

    cfg = load_env_config("slew_flexible")

    def run():
        k_auto = simulate.model_from_config(cfg.plant).k_auto
        rngs = [np.random.default_rng(s) for s in range(8)]
        params = randomize.draw_each(cfg, k_auto, rngs, randomize.laws(cfg, k_auto))
        plant = Plant(cfg, 8, params)
        st = plant.stepper
        accel = np.random.default_rng(2).uniform(-1.0, 1.0, (12, 8))
        out = [plant.advance(a) for a in accel[:10]]
        st.t = 0.0
        st.set_law(plant.hold(np.zeros(8), plant.omega.copy(), accel[10]), continuous=True)
        st.set_law(plant.hold(np.zeros(8), plant.omega.copy(), accel[11]), continuous=True)  # a second switch
        idx = np.array([2, 5])
        plant.reset(idx, randomize.draw_each(cfg, k_auto, [rngs[i] for i in idx], randomize.laws(cfg, k_auto)))
        plant.omega[idx] = 0.0
        out.append(st.advance(cfg.control.dt, plant.offsets))
        out.append(plant.advance(accel[0]))
        return np.array(out), plant.q()

    (o_ref, q_ref), (o_new, q_new) = both(monkeypatch, run)
    assert np.abs(q_ref).max() > 0
    assert rel_nanmax(q_new, q_ref) < 1e-9
    assert rel_nanmax(o_new, o_ref) < 1e-9


VARIANTS = {
    # id: (config file, overrides, law, t_end [s]): the model branches the kernels specialise on
    "cubic_strain": (None, ["beam.elements=5", "model.strain=cubic"], ("eq39", {"psi0": 1.5, "T0": 0.15}), 0.2),
    "linear_undamped": (
        None,
        ["beam.elements=5", "model.nonlinear=false", "damping.zeta=[0,0]"],
        ("eq38", {"A": 5.0}),
        0.1,
    ),
    # Euler-Bernoulli direct section, rigid hub, undamped, spin-up: EI4 = GI = 0, shear terms off
    "kane_euler_bernoulli_rigid_hub": (
        KANE,
        ["model.strain=full", "damping.zeta=[0, 0]", "beam.elements=6"],
        ("spinup", {"omega_s": 1.5, "t_s": 4.0}),
        4.0,
    ),
    "kane_with_EI4_GI": (
        KANE,
        ["model.strain=full", "damping.zeta=[0, 0]", "beam.elements=6", "section.EI4=5e3", "section.GI=2e2"],
        ("spinup", {"omega_s": 1.5, "t_s": 4.0}),
        4.0,
    ),
    # the element-mean membrane strain (membrane.py) on a slender arm, where Newton runs every step
    "slender_arm_averaged_membrane": (
        None,
        [
            "beam.length=3.5",
            "beam.hub_radius=0.35",
            "beam.elements=4",
            "section.width=0.01",
            "section.height=0.03",
            "section.wall=0.001",
            "section.layup=[0, 0]",
            "model.strain=full",
            "model.membrane=average",
            "integrator.dt=0.02",
        ],
        ("eq39", {"psi0": 0.3, "T0": 1.5}),
        2.0,
    ),
    "kane_averaged_membrane": (
        KANE,
        ["model.strain=full", "damping.zeta=[0, 0]", "beam.elements=6", "model.membrane=average"],
        ("spinup", {"omega_s": 0.5, "t_s": 4.0}),
        4.0,
    ),
}


@pytest.mark.parametrize("path, overrides, law, t_end", VARIANTS.values(), ids=VARIANTS.keys())
def test_model_variants_equal_numpy(monkeypatch, path, overrides, law, t_end):
    config = load_config(path, overrides)
    name, params = law
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref, new = both(monkeypatch, lambda: simulate.simulate(config, make_law(name, **params), t_end, 0.01))
    assert not ref.failed.any()
    for probe in ("tip_v", "tip_u", "tip_v_dot"):
        assert rel_nanmax(getattr(new, probe), getattr(ref, probe)) < 1e-9, probe
    assert new.meta["evaluations"] == ref.meta["evaluations"]
