"""Simulating a planned Monte Carlo run chunk by chunk, locally or on dask workers, and collecting the samples.

simulate_chunk is one chunk's simulation, a pure function of its arguments (shipped to dask workers
as is, so any worker gives the same numbers). Samples holds the run's per-sample outputs and fills
them from the chunk files already in out_dir (rotbeam_env.uq.checkpoint) or from simulated chunks,
each written to its checkpoint file first. The plan comes from rotbeam_env.uq.plan;
rotbeam_env.uq.montecarlo drives both.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rotbeam_env.config import Config
from rotbeam_env.laws import law_from_spec
from rotbeam_env.simulate import model_from_config, simulate
from rotbeam_env.uq.checkpoint import SCALARS, chunk_path, load_chunk, write_chunk
from rotbeam_env.uq.plan import Plan

__all__ = ["Samples", "simulate_chunk", "simulate_dask", "simulate_local"]

Progress = Callable[[int, int], None] | None  # progress(done, total), sample counts


def simulate_chunk(
    config_dict: dict,
    law_name: str,
    law_args: dict,
    sim_args: dict,
    t_end: float,
    dt_out: float,
    params: np.ndarray,
    model=None,
) -> dict:
    """Simulate one chunk of samples; a pure function of its arguments (shipped to dask workers as is).

    Returns the chunk record: t (K,), tip_v (n, K), params, and the per-sample scalars.
    """
    config = Config.from_dict(config_dict)
    model = model if model is not None else model_from_config(config)
    n = params.shape[0]
    law = law_from_spec(law_name, law_args, batch_size=n)
    sim = simulate(
        config,
        law,
        t_end,
        dt_out,
        k_v=sim_args["k_v"],
        k_theta=sim_args["k_theta"],
        alpha=sim_args["alpha"],
        model=model,
        progress=False,
    )
    tv = np.ascontiguousarray(sim.tip_v.T, dtype=np.float64)  # (n, K)
    return {
        "t": np.asarray(sim.t, float),
        "tip_v": tv,
        "params": params,
        "failed": np.asarray(sim.failed, bool),
        "max_slope": np.asarray(sim.max_slope, float),
        "q_norm2_integral": np.asarray(sim.q_norm2_integral, float),
        "peak_tip_v": np.fmax.reduce(np.abs(tv), axis=1),
    }


class Samples:
    """The run's per-sample outputs, tip_v (N, K) and the scalars of SCALARS (N,), filled chunk by chunk.

    `out`: the checkpoint folder (chunk files read and written there), or None.
    """

    def __init__(self, plan: Plan, out: Path | None):
        n = plan.n_samples
        self.plan, self.out = plan, out
        self.tip_v = np.full((n, plan.t.size), np.nan)
        self.scalars = {k: np.zeros(n, dt) for k, dt in SCALARS.items()}

    def put(self, i: int, data: dict) -> None:
        a, b = self.plan.bounds[i]
        self.tip_v[a:b] = data["tip_v"]
        for k in SCALARS:
            self.scalars[k][a:b] = data[k]

    def load_finished(self, progress: Progress) -> list[int]:
        """Load the chunks already in out_dir; returns the indices of the chunks still to simulate."""
        todo = []
        for i, (a, b) in enumerate(self.plan.bounds):
            path = chunk_path(self.out, i) if self.out is not None else None
            if path is None or not path.exists():
                todo.append(i)
                continue
            self.put(i, load_chunk(path, b - a, self.plan.t.size, self.plan.t, self.plan.params[a:b]))
            if progress is not None:
                progress(b, self.plan.n_samples)
        return todo

    def store(self, i: int, data: dict) -> None:
        """A simulated chunk: its checkpoint file (if out_dir), then its samples."""
        if self.out is not None:
            write_chunk(self.out, i, data)
        self.put(i, data)


def simulate_local(samples: Samples, todo: list[int], progress: Progress) -> None:
    """The chunks `todo` in this process, in order (the plan's assembled model reused)."""
    n = samples.plan.n_samples
    for i in todo:
        samples.store(i, simulate_chunk(*samples.plan.chunk_args(i), model=samples.plan.model))
        if progress is not None:
            progress(samples.plan.bounds[i][1], n)


def simulate_dask(samples: Samples, todo: list[int], progress: Progress, scheduler: Any, done: int) -> None:
    """The chunks on dask workers: pure functions of their arguments, so any worker gives the same numbers.

    `scheduler`: a dask.distributed Client or a scheduler's address; `done`: samples already loaded.
    """
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ImportError("--scheduler needs dask.distributed: pip install 'rotbeam-env[dask]'") from None
    plan, n = samples.plan, samples.plan.n_samples
    client = scheduler if hasattr(scheduler, "submit") else Client(scheduler)
    futures = {client.submit(simulate_chunk, *plan.chunk_args(i), pure=False): i for i in todo}
    for fut in as_completed(futures):
        i = futures[fut]
        samples.store(i, fut.result())
        done = min(done + plan.bounds[i][1] - plan.bounds[i][0], n)
        if progress is not None:
            progress(done, n)
    if client is not scheduler:
        client.close()
