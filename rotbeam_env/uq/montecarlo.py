"""Chunked, resumable Monte Carlo runs of the simulator over the random parameters V1..V6.

All N samples are drawn up front from np.random.default_rng(seed), so the numbers never depend
on the chunking; the samples are then simulated chunk by chunk (one chunk's full histories in
memory at a time). With `out_dir`, every finished chunk is written atomically to
out_dir/chunks/chunk_{i:05d}.npz next to a manifest.json describing the run; a rerun with the
same manifest loads the finished chunks and simulates only the missing ones (the file layout:
rotbeam_env.uq.checkpoint).

run_monte_carlo reads as its stages: the settings (RunSettings, RunOptions), the plan
(rotbeam_env.uq.plan: draw, map onto the simulator, split into chunks, describe the run), resume
(the manifest check and the finished chunks), simulate_missing (rotbeam_env.uq.chunks: locally or
on dask workers), and the MonteCarloResult (rotbeam_env.uq.result). The variables' mapping lives in
rotbeam_env.uq.variables; its names are re-exported here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rotbeam_env.config import Config
from rotbeam_env.uq.checkpoint import FORMAT_VERSION, check_manifest, chunk_path
from rotbeam_env.uq.chunks import Samples, simulate_chunk, simulate_dask, simulate_local
from rotbeam_env.uq.plan import Plan, RunSettings, make_plan
from rotbeam_env.uq.probability import ProbabilityModel
from rotbeam_env.uq.result import MonteCarloResult
from rotbeam_env.uq.variables import TARGETS, check_targets, probability_spec, simulator_arguments

__all__ = [
    "MonteCarloResult",
    "RunOptions",
    "RunSettings",
    "TARGETS",
    "FORMAT_VERSION",
    "chunk_path",
    "check_targets",
    "probability_spec",
    "resume",
    "run_monte_carlo",
    "simulate_chunk",
    "simulate_missing",
    "simulator_arguments",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class RunOptions:
    """How a run is carried out. None of these changes the numbers (chunk_size is recorded in the manifest).

    chunk_size: samples per simulate call and per checkpoint file (one chunk's histories in memory at a time).
    out_dir: checkpoint folder (manifest.json + chunks/chunk_{i:05d}.npz, each written atomically), or None.
    progress: progress(done, total), sample counts, called after every chunk (loaded or simulated).
    scheduler: address of an existing dask.distributed scheduler (or a Client): the missing chunks run on
    its workers (the model code is unchanged; results are identical to a local run).
    """

    chunk_size: int = 100
    out_dir: Path | str | None = None
    progress: Callable[[int, int], None] | None = None
    scheduler: Any = None

    def __post_init__(self) -> None:
        c = self.chunk_size
        if isinstance(c, bool) or not isinstance(c, int | np.integer) or c < 1:
            raise ValueError(f"chunk_size = {c!r} is not admissible: must be an integer >= 1")
        object.__setattr__(self, "chunk_size", int(c))
        object.__setattr__(self, "out_dir", None if self.out_dir is None else Path(self.out_dir))


def resume(plan: Plan, opts: RunOptions) -> tuple[Samples, list[int]]:
    """The checkpoint handling: an existing manifest in out_dir must match the plan (else ValueError naming
    the differences; a new one is written), its finished chunks are loaded. Returns the samples so far and
    the indices of the chunks still to simulate."""
    if opts.out_dir is not None:
        check_manifest(opts.out_dir, plan.spec, plan.digest)
    samples = Samples(plan, opts.out_dir)
    return samples, samples.load_finished(opts.progress)


def simulate_missing(samples: Samples, todo: list[int], opts: RunOptions) -> None:
    """The chunk loop: the chunks `todo` in this process, or on the workers of opts.scheduler."""
    if opts.scheduler is None:
        simulate_local(samples, todo, opts.progress)
    else:
        loaded = len(samples.plan.bounds) - len(todo)
        simulate_dask(samples, todo, opts.progress, opts.scheduler, done=loaded * opts.chunk_size)


def _result(plan: Plan, samples: Samples, loaded: int, simulated: int, opts: RunOptions) -> MonteCarloResult:
    """Assemble the MonteCarloResult of a finished run."""
    s = samples.scalars
    return MonteCarloResult(
        t=plan.t,
        tip_v=samples.tip_v,
        params=plan.params,
        names=plan.names,
        failed=s["failed"],
        q_norm2_integral=s["q_norm2_integral"],
        max_slope=s["max_slope"],
        peak_tip_v=s["peak_tip_v"],
        seed=plan.spec["seed"],
        chunk_size=opts.chunk_size,
        chunks_loaded=loaded,
        chunks_simulated=simulated,
        meta={
            "hash": plan.digest,
            "n_chunks": len(plan.bounds),
            "law": plan.spec["law"]["name"],
            "method": plan.spec["method"],
            "out_dir": None if opts.out_dir is None else str(opts.out_dir),
        },
    )


def run_monte_carlo(
    config: Config,
    law_name: str,
    law_fixed: Mapping,
    probability: ProbabilityModel,
    *,
    n_samples: int,
    seed: int,
    t_end: float,
    dt_out: float,
    method: str = "mc",
    options: RunOptions | None = None,
    **execution,
) -> MonteCarloResult:
    """Simulate n_samples draws of `probability` (seeded by `seed`) over [0, t_end] [s], output every dt_out [s].

    Variables map to the simulator as V1 -> k_v, V2 -> k_theta, V3 -> alpha (simulate keywords) and
    V4 -> A, V5 -> T0, V6 -> psi0 (parameters of the law `law_name`); a variable of the model
    overrides the same law parameter in `law_fixed`. Variables absent from the model take the
    config's means (springs(config, model), beam.clamp_angle) and `law_fixed` (law parameters and
    options such as eq39 `variant`). A variable whose target the law does not have -> ValueError.
    `method`: sampler of ProbabilityModel.sample ("mc", "lhs", "sobol").

    `options` (RunOptions: chunk_size, out_dir, progress, scheduler), or its fields as keywords
    (`execution`, which override those of `options`). An existing manifest in out_dir must match
    this run (else ValueError naming the differences); its complete chunks are loaded and only the
    missing ones simulated, with bit-identical results.
    """
    opts = dataclasses.replace(options or RunOptions(), **execution)
    settings = RunSettings(law_name=law_name, n_samples=n_samples, seed=seed, t_end=t_end, dt_out=dt_out, method=method)
    if not isinstance(probability, ProbabilityModel):
        raise ValueError(f"probability = {probability!r} is not a ProbabilityModel")
    check_targets(law_name, probability.names)
    plan = make_plan(config, dict(law_fixed or {}), probability, settings, opts.chunk_size)
    samples, todo = resume(plan, opts)
    simulate_missing(samples, todo, opts)
    return _result(plan, samples, len(plan.bounds) - len(todo), len(todo), opts)
