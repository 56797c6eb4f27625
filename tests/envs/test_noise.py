"""Sensor noise in blocks (noise.NoiseBlocks) gives exactly the numbers of one draw per observation."""

from __future__ import annotations

import numpy as np

from rotbeam_env.envs.config import load_env_config
from rotbeam_env.envs.core import Core
from rotbeam_env.envs.noise import NoiseBlocks
from rotbeam_env.envs.vector_env import RotbeamVectorEnv


def test_blocks_reproduce_one_by_one_draws_with_other_draws_between():
    """Two generators, blocks of 3 rows (so blocks run out and refill), and between 'episodes'
    other draws from the same generators (as a reset's): every number equals the one-by-one
    sequence, and so does every later draw."""
    k, B = 5, 2
    blocks = NoiseBlocks(B, k, rows=3)
    mine = [np.random.default_rng(s) for s in (1, 2)]
    ref = [np.random.default_rng(s) for s in (1, 2)]
    pattern = [(7, [0, 1]), (2, [1]), (4, [0, 1]), (1, [0])]  # (observations, which generators)
    for n_obs, which in pattern:
        idx = np.array(which)
        for i in idx:  # a "reset": other draws, after a sync
            blocks.sync(i)
            np.testing.assert_array_equal(mine[i].uniform(size=3), ref[i].uniform(size=3))
        for _ in range(n_obs):
            got = blocks.draw(mine, idx)
            want = np.array([ref[i].standard_normal(k) for i in idx])
            np.testing.assert_array_equal(got, want)
    for i in range(B):
        blocks.sync(i)
        np.testing.assert_array_equal(mine[i].standard_normal(4), ref[i].standard_normal(4))


def test_vector_env_with_blocks_equals_one_by_one_noise_over_resets():
    """A vector env (blocks) against the same env whose core draws one by one: identical
    observations over 400 steps, through autoresets (175-step episodes) and new parameters."""
    cfg = load_env_config("slew_flexible")
    a = RotbeamVectorEnv(3, config=cfg)
    b = RotbeamVectorEnv(3, config=cfg)
    b.core = Core(cfg, 3, noise_blocks=False)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    np.testing.assert_array_equal(oa, ob)
    rng = np.random.default_rng(0)
    for _ in range(400):
        act = rng.uniform(-0.3, 0.3, (3, 1)).astype(np.float32)
        oa, ra, ta, ua, _ = a.step(act)
        ob, rb, tb, ub, _ = b.step(act)
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
    assert a.core._noise is not None and b.core._noise is None
