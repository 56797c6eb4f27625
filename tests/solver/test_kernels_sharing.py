"""A batch of the compiled step shared out (solver.compiled.sharing): numba's OpenMP loop or helper
threads give the serial kernel's numbers bit for bit; the thread count and the OpenMP spin come from
the environment, checked; a forked child still steps a batch.

Neighbours: test_kernels_pieces.py (piece by piece), test_kernels.py (whole runs against numpy),
test_kernels_env.py (the environment's compiled parts).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from rotbeam_env.solver.compiled import sharing
from rotbeam_env.solver.compiled.jit import AVAILABLE, numba

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="numba is not importable")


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
