"""Sensor noise drawn in blocks from per-episode generators, with the streams of one-by-one draws.

A vector env draws a few normals per step from each of its N generators; N small calls cost
more than the rest of the observation. Here each generator fills a block of rows at once, and
the env takes one row per observation. Generator.standard_normal fills C order from the same
stream, so row j of a block is exactly the j-th draw that one-by-one calls would have made.
Before anything else draws from a generator (a reset's parameters and impulse), `sync` puts it
where one-by-one draws would have left it: back to the state the block started from, then
forward by the rows used. So every number, the noise and every later draw, is the same as with
one draw per observation (tests/envs/test_env.py).
"""

from __future__ import annotations

import numpy as np


class NoiseBlocks:
    """Rows of k standard normals from B generators, `rows` per block."""

    def __init__(self, B: int, k: int, rows: int):
        self.k, self.rows = int(k), int(rows)
        self.buf = np.empty((B, self.rows, self.k))
        self.pos = np.zeros(B, np.int64)  # rows of the block used
        self.gen: list = [None] * B  # the generator each block came from (None: no block)
        self.state: list = [None] * B  # its bit generator's state before the block
        self.ok = np.zeros(B, bool)  # a block to draw from (a new generator comes with a reset: sync)

    def sync(self, i: int) -> None:
        """Generator i as one-by-one draws would have left it; its block is dropped."""
        g = self.gen[i]
        if g is None:
            return
        g.bit_generator.state = self.state[i]
        if self.pos[i]:
            g.standard_normal((int(self.pos[i]), self.k))
        self.gen[i] = None
        self.ok[i] = False

    def draw(self, rngs, idx: np.ndarray) -> np.ndarray:
        """The next row of each of the generators rngs[i], i in idx: (len(idx), k). A generator is
        replaced only by a reset, which syncs it first, so a block is valid until synced or used up."""
        if not (self.ok[idx].all() and (self.pos[idx] < self.rows).all()):
            self._refill(rngs, idx)
        out = self.buf[idx, self.pos[idx]]
        self.pos[idx] += 1
        return out

    def _refill(self, rngs, idx: np.ndarray) -> None:
        for i in idx:
            g = rngs[i]
            if self.gen[i] is not g or self.pos[i] >= self.rows:
                if self.gen[i] is g:
                    self.sync(i)  # block used up: on from exactly where it ended
                self.state[i] = g.bit_generator.state
                self.buf[i] = g.standard_normal((self.rows, self.k))
                self.pos[i] = 0
                self.gen[i] = g
                self.ok[i] = True
