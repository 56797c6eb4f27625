"""The compiled step (solver.compiled) against the numpy path it replaces, piece by piece and whole runs.

Two independent implementations of the same arithmetic: each comparison fails if either drifts.
Runs cover the branches of the step: fixed point (paper beam), Newton with backtracking (the
slender SlewFlexible arm), breakpoints inside a batch, failure flags (the linear Kane spin-up),
per-sample sections and a batch stepped in shards on threads (a vector env with a random ply modulus).
"""
from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from rotbeam_env import simulate
from rotbeam_env.config import load_config
from rotbeam_env.envs.config import load_env_config
from rotbeam_env.fem.strain_energy import Constants, gradient, hessian
from rotbeam_env.laws import make_law
from rotbeam_env.solver.compiled import sharing
from rotbeam_env.solver.compiled.jit import AVAILABLE, numba
from rotbeam_env.solver.compiled.lu import lu_factor, lu_solve
from rotbeam_env.solver.compiled.propagator import propagate_mode
from rotbeam_env.solver.compiled.strain import point_gradient, point_hessian, sparse_strain_map
from rotbeam_env.solver.propagator import propagate_stiffness

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="numba is not importable")
KANE = Path(__file__).resolve().parents[2] / "configs" / "kane.yaml"


def rel_max(x, ref) -> float:
    return float(np.nanmax(np.abs(np.asarray(x) - ref)) / np.nanmax(np.abs(ref)))


# ------------------------------------------------------------------------------------------ pieces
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
MODES = [(377.0**2, 0.5, 0.01), (377.0**2, 754.0, 0.005), (377.0**2, 3000.0, 0.005), (16e12, 1.2e5, 1e-3),
         (-0.3, 0.02, 0.02), (1e-3, 1e-4, 0.02), (0.0, 0.0, 0.02), (25.0, 0.0, 0.5)]


@pytest.mark.parametrize("k, c, t", MODES)
def test_mode_propagator_equals_numpy(k, c, t):
    ref = propagate_stiffness(np.array([k]), np.array([c]), t)
    out = np.empty(8)
    propagate_mode(k, c, t, out)
    want = np.array([ref.E00[0], ref.E01[0], ref.E10[0], ref.E11[0], *ref.P0[0], *ref.P2[0]])
    # P2 = t P0 - (ramp response) cancels on the stiff modes: both are exact to rounding of t P0
    cancel = np.concatenate([np.zeros(6), t * np.abs(ref.P0[0])])
    assert np.all(np.abs(out - want) <= 1e-12 * (np.abs(want) + cancel) + 1e-300), (out, want)


# -------------------------------------------------------------------------------------------- runs
def _both(monkeypatch, run):
    monkeypatch.setenv("ROTBEAM_KERNEL", "numpy")
    ref = run()
    monkeypatch.setenv("ROTBEAM_KERNEL", "numba")
    return ref, run()


def test_paper_case_with_breakpoints_equals_numpy(monkeypatch):
    """Fixed-point steps; Eq. 39 with T0 off the step grid (a restart inside a step); B = 1."""
    config = load_config(overrides=["beam.elements=6"])
    law = make_law("eq39", psi0=0.9, T0=0.2683)
    ref, new = _both(monkeypatch, lambda: simulate.simulate(config, law, 0.4, 1e-3))
    assert rel_max(new.tip_v, ref.tip_v) < 1e-10 and rel_max(new.tip_u, ref.tip_u) < 1e-10
    assert new.max_slope[0] == pytest.approx(ref.max_slope[0], rel=1e-10)
    assert new.q_norm2_integral[0] == pytest.approx(ref.q_norm2_integral[0], rel=1e-10)
    assert new.meta["evaluations"] == ref.meta["evaluations"]


def test_short_last_step_equals_numpy(monkeypatch):
    """t_end off the step grid: the last step is shorter (its own propagators, outputs by _dense)."""
    config = load_config(overrides=["beam.elements=6"])
    law = make_law("eq38", A=5.0)
    ref, new = _both(monkeypatch, lambda: simulate.simulate(config, law, 0.2555, 1e-3))
    assert ref.t[-1] == pytest.approx(0.255) and ref.steps == 26
    assert rel_max(new.tip_v, ref.tip_v) < 1e-10 and rel_max(new.tip_v_dot, ref.tip_v_dot) < 1e-10


def test_newton_steps_on_the_slender_arm_equal_numpy(monkeypatch):
    """The SlewFlexible arm needs Newton nearly every step (chord reuse, backtracking)."""
    config = load_env_config("slew_flexible").plant
    law = make_law("eq39", psi0=0.3, T0=1.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref, new = _both(monkeypatch, lambda: simulate.simulate(config, law, 1.0, 0.01))
    assert ref.meta["newton_sample_steps"] > 0.5 * ref.steps  # the branch is exercised
    assert new.meta["newton_sample_steps"] == ref.meta["newton_sample_steps"]
    assert rel_max(new.tip_v, ref.tip_v) < 1e-9


def test_batch_with_per_sample_breakpoints_equals_numpy(monkeypatch):
    """Nine samples (stepped in shards): compiled uniform steps and numpy substeps at the
    breakpoints alternate within one run; each sample must still equal the numpy run."""
    config = load_config(overrides=["beam.elements=6"])
    rng = np.random.default_rng(3)
    psi0, T0 = rng.uniform(0.3, 0.9, 9), rng.uniform(0.12, 0.27, 9)
    k_v = simulate.springs(config, simulate.model_from_config(config))[0] * rng.uniform(0.5, 2.0, 9)
    law = make_law("eq39", psi0=psi0, T0=T0)
    ref, new = _both(monkeypatch, lambda: simulate.simulate(config, law, 0.35, 1e-3, k_v=k_v))
    assert rel_max(new.tip_v, ref.tip_v) < 1e-10
    np.testing.assert_allclose(new.max_slope, ref.max_slope, rtol=1e-10)


def test_failure_flags_equal_numpy(monkeypatch):
    """The linear Kane beam spun up above its first frequency diverges: same flag, same instant."""
    config = load_config(KANE, ["model.strain=full", "beam.elements=4", "damping.zeta=[0.01,0.01]", "model.nonlinear=false"])
    law = make_law("spinup", omega_s=[6.0, 0.5], t_s=[15.0, 15.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref, new = _both(monkeypatch, lambda: simulate.simulate(config, law, 20.0, 0.01))
    assert ref.failed[0] and not ref.failed[1]
    np.testing.assert_array_equal(new.failed, ref.failed)
    np.testing.assert_array_equal(new.diverged, ref.diverged)
    np.testing.assert_array_equal(new.t_fail, ref.t_fail)
    assert rel_max(new.tip_v[:, 1], ref.tip_v[:, 1]) < 1e-10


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

    (o_ref, q_ref), (o_new, q_new) = _both(monkeypatch, run)
    assert rel_max(q_new, q_ref) < 1e-9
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

    (o_ref, q_ref), (o_new, q_new) = _both(monkeypatch, run)
    assert np.abs(q_ref).max() > 0
    assert rel_max(q_new, q_ref) < 1e-9
    assert rel_max(o_new, o_ref) < 1e-9


VARIANTS = {
    # id: (config file, overrides, law, t_end [s]): the model branches the kernels specialise on
    "cubic_strain": (None, ["beam.elements=5", "model.strain=cubic"], ("eq39", {"psi0": 1.5, "T0": 0.15}), 0.2),
    "linear_undamped": (None, ["beam.elements=5", "model.nonlinear=false", "damping.zeta=[0,0]"],
                        ("eq38", {"A": 5.0}), 0.1),
    # Euler-Bernoulli direct section, rigid hub, undamped, spin-up: EI4 = GI = 0, shear terms off
    "kane_euler_bernoulli_rigid_hub": (KANE, ["model.strain=full", "damping.zeta=[0, 0]", "beam.elements=6"], ("spinup", {"omega_s": 1.5, "t_s": 4.0}), 4.0),
    "kane_with_EI4_GI": (KANE, ["model.strain=full", "damping.zeta=[0, 0]", "beam.elements=6", "section.EI4=5e3", "section.GI=2e2"],
                         ("spinup", {"omega_s": 1.5, "t_s": 4.0}), 4.0),
    # the element-mean membrane strain (membrane.py) on a slender arm, where Newton runs every step
    "slender_arm_averaged_membrane": (None, ["beam.length=3.5", "beam.hub_radius=0.35", "beam.elements=4",
                                             "section.width=0.01", "section.height=0.03", "section.wall=0.001",
                                             "section.layup=[0, 0]", "model.membrane=average", "integrator.dt=0.02"],
                                      ("eq39", {"psi0": 0.3, "T0": 1.5}), 2.0),
    "kane_averaged_membrane": (KANE, ["model.strain=full", "damping.zeta=[0, 0]", "beam.elements=6", "model.membrane=average"],
                               ("spinup", {"omega_s": 0.5, "t_s": 4.0}), 4.0),
}


@pytest.mark.parametrize("path, overrides, law, t_end", VARIANTS.values(), ids=VARIANTS.keys())
def test_model_variants_equal_numpy(monkeypatch, path, overrides, law, t_end):
    config = load_config(path, overrides)
    name, params = law
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref, new = _both(monkeypatch, lambda: simulate.simulate(config, make_law(name, **params), t_end, 0.01))
    assert not ref.failed.any()
    for probe in ("tip_v", "tip_u", "tip_v_dot"):
        assert rel_max(getattr(new, probe), getattr(ref, probe)) < 1e-9, probe
    assert new.meta["evaluations"] == ref.meta["evaluations"]


@pytest.mark.parametrize("mode, threads", [("auto", None), ("pool", None), ("pool", 3)])
def test_shared_out_batch_equals_serial_bit_for_bit(monkeypatch, mode, threads):
    """However a batch is shared out (numba's OpenMP loop, helper threads, over any number of
    threads), each sample's arithmetic is its own: 16 envs over 30 steps give exactly the serial
    kernel's numbers."""
    def run(how, n):
        monkeypatch.setattr(sharing, "MODE", how)
        sharing.set_threads(n)
        try:
            envs = gym.make_vec("rotbeam_env/SlewFlexible-v0", num_envs=16, vectorization_mode="vector_entry_point")
            out = [envs.reset(seed=3)[0]]
            for a in np.random.default_rng(5).uniform(-1.0, 1.0, (30, 16, 1)).astype(np.float32):
                out.append(envs.step(a)[0])
            q = envs.unwrapped.core.plant.q()
            envs.close()
        finally:
            sharing.set_threads(None)
        return np.array(out), q

    o_ref, q_ref = run("serial", None)
    o_new, q_new = run(mode, threads)
    np.testing.assert_array_equal(q_new, q_ref)
    np.testing.assert_array_equal(o_new, o_ref)


def test_thread_count_from_the_environment(monkeypatch):
    """ROTBEAM_THREADS overrides the available cores; anything but a positive integer is refused
    with the variable and its value named."""
    assert sharing.threads_from_environment({}) == sharing.available_cores()
    assert sharing.threads_from_environment({"ROTBEAM_THREADS": "16"}) == 16
    for bad in ("0", "-2", "two", "1.5", ""):
        with pytest.raises(ValueError, match=f"ROTBEAM_THREADS = '{bad}' is not admissible"):
            sharing.threads_from_environment({"ROTBEAM_THREADS": bad})
    with pytest.raises(ValueError, match="threads = 0 is not admissible"):
        sharing.set_threads(0)
    monkeypatch.setenv("ROTBEAM_THREADS", "5")
    sharing.set_threads(None)  # back to the environment's value
    try:
        assert sharing.threads() == 5
        assert sharing.openmp_threads() == min(5, numba.config.NUMBA_NUM_THREADS)
    finally:
        monkeypatch.delenv("ROTBEAM_THREADS")
        sharing.set_threads(None)
    assert sharing.threads() == sharing.available_cores()


def test_openmp_loads_with_a_bounded_spin_unless_the_user_chose(monkeypatch):
    """The OpenMP runtime reads its wait settings when it loads: GOMP_SPINCOUNT = SPIN_COUNT then
    (a worker that spins through the env's work between steps, then sleeps), or ROTBEAM_SPIN_COUNT,
    removed afterwards; a policy or spin count the user set is left alone."""
    import os

    for name in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT", "ROTBEAM_SPIN_COUNT"):
        monkeypatch.delenv(name, raising=False)
    with sharing.bounded_spin():
        assert os.environ["GOMP_SPINCOUNT"] == str(sharing.SPIN_COUNT)
        assert "OMP_WAIT_POLICY" not in os.environ
    assert "GOMP_SPINCOUNT" not in os.environ
    monkeypatch.setenv("ROTBEAM_SPIN_COUNT", "5000")
    with sharing.bounded_spin():
        assert os.environ["GOMP_SPINCOUNT"] == "5000"
    monkeypatch.setenv("ROTBEAM_SPIN_COUNT", "-1")
    with pytest.raises(ValueError, match="ROTBEAM_SPIN_COUNT = '-1' is not admissible"):
        with sharing.bounded_spin():
            pass
    monkeypatch.delenv("ROTBEAM_SPIN_COUNT")
    monkeypatch.setenv("OMP_WAIT_POLICY", "PASSIVE")
    with sharing.bounded_spin():
        assert "GOMP_SPINCOUNT" not in os.environ
    monkeypatch.delenv("OMP_WAIT_POLICY")
    monkeypatch.setenv("GOMP_SPINCOUNT", "300000")
    monkeypatch.setenv("ROTBEAM_SPIN_COUNT", "5000")
    with sharing.bounded_spin():
        assert os.environ["GOMP_SPINCOUNT"] == "300000"
    assert os.environ["GOMP_SPINCOUNT"] == "300000"


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs fork")
def test_sharded_batch_works_in_a_forked_child():
    """A child forked after its parent has shared out a batch (by OpenMP, which does not survive a
    fork, or by helper threads, which a child does not inherit) steps a batch too."""
    import multiprocessing as mp

    def run(q):
        envs = gym.make_vec("rotbeam_env/SlewFlexible-v0", num_envs=8, vectorization_mode="vector_entry_point")
        envs.reset(seed=1)
        q.put(envs.step(np.zeros((8, 1), np.float32))[0])

    run(parent := mp.get_context("fork").SimpleQueue())  # the parent has shared out a batch
    here = parent.get()
    q = mp.get_context("fork").SimpleQueue()
    p = mp.get_context("fork").Process(target=run, args=(q,))
    p.start()
    p.join(120)
    if p.is_alive():  # hung: on threads it did not inherit
        p.terminate()
    assert p.exitcode == 0
    np.testing.assert_array_equal(q.get(), here)


def test_episode_metrics_equal_numpy(monkeypatch):
    """A whole SlewFlexible episode (impulse, settling window) on both paths: the running metrics
    (kernels_env.interval_end against Core's numpy bookkeeping) and the rewards agree."""
    def run():
        env = gym.make("rotbeam_env/SlewFlexible-v0")
        env.reset(seed=5, options={"params": {"task.T0": 1.4}})
        actions = np.random.default_rng(6).uniform(-0.4, 0.4, (env.unwrapped.config.max_episode_steps, 1))
        rewards = [env.step(a.astype(np.float32))[1] for a in actions]
        return env.unwrapped.metrics(), np.array(rewards)

    (m_ref, r_ref), (m_new, r_new) = _both(monkeypatch, run)
    assert m_ref["residual_rms"] > 0 and m_ref["peak_tip_deflection"] > 0
    for k in m_ref:
        assert m_new[k] == pytest.approx(m_ref[k], rel=1e-8, abs=1e-15), k
    np.testing.assert_allclose(r_new, r_ref, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("mode", ["measured", "full"])
def test_observations_equal_numpy_bit_for_bit(mode):
    """kernels_env.observe against Core.observe's numpy branch on the same state and noise: all
    episodes and a subset (as an autoreset asks), with sensor noise, in both observation modes."""
    import copy

    from rotbeam_env.envs.core import Core

    cfg = load_env_config("slew_flexible", {"observation": mode})
    core = Core(cfg, 5)
    rngs = [np.random.default_rng(70 + i) for i in range(5)]
    core.reset(np.arange(5), rngs)
    for a in np.random.default_rng(7).uniform(-1.0, 1.0, (12, 5)):
        core.step(a)
    assert core.plant.stepper.compiled
    for idx in (np.arange(5), np.array([1, 3])):
        new = core.observe(copy.deepcopy(rngs), idx)
        core.plant.stepper.compiled = False  # the numpy reference from here
        ref = core.observe(copy.deepcopy(rngs), idx)
        core.plant.stepper.compiled = True
        assert new.dtype == np.float32 and new.shape == (idx.size, core.obs_size)
        np.testing.assert_array_equal(new, ref)
