"""A Monte Carlo run fixed before any chunk is simulated: its validated settings, its samples, its chunks.

RunSettings holds what determines the numbers (law, sample count, seed, time window, sampler) and
checks it; make_plan draws every sample up front from np.random.default_rng(seed) (so the numbers
depend neither on the chunking nor on resuming), maps them onto the simulator
(rotbeam_env.uq.variables), splits them into chunks and writes the run's description, the spec
that rotbeam_env.uq.checkpoint stores in manifest.json. rotbeam_env.uq.chunks simulates the plan.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rotbeam_env.config import Config
from rotbeam_env.laws import LAWS, law_from_spec
from rotbeam_env.simulate import model_from_config
from rotbeam_env.uq.checkpoint import FORMAT_VERSION, plain, spec_hash
from rotbeam_env.uq.probability import ProbabilityModel
from rotbeam_env.uq.variables import probability_spec, simulator_arguments

__all__ = ["Plan", "RunSettings", "make_plan"]


@dataclass(frozen=True, slots=True, kw_only=True)
class RunSettings:
    """What fixes a run's numbers, checked on construction (a ValueError names the parameter).

    law_name: a key of rotbeam_env.laws.LAWS; n_samples >= 2; seed: an integer (the run must be
    reproducible); t_end [s] and dt_out [s]: finite, > 0, dt_out <= t_end; method: the sampler of
    ProbabilityModel.sample ("mc", "lhs", "sobol").
    """

    law_name: str
    n_samples: int
    seed: int
    t_end: float
    dt_out: float
    method: str = "mc"

    def __post_init__(self) -> None:
        n, seed = self.n_samples, self.seed
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise ValueError(f"n_samples = {n!r} is not admissible: must be an integer >= 2")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
            raise ValueError(f"seed = {seed!r} is not admissible: must be an integer (the run must be reproducible)")
        for name, v in (("t_end", self.t_end), ("dt_out", self.dt_out)):
            try:
                ok = math.isfinite(float(v)) and float(v) > 0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ValueError(f"{name} = {v!r} is not admissible: must be a finite number > 0")
        if not float(self.dt_out) <= float(self.t_end):
            raise ValueError(f"dt_out = {self.dt_out!r} is not admissible: must not exceed t_end = {self.t_end!r}")
        if self.law_name not in LAWS:
            raise ValueError(f"law_name = {self.law_name!r} is not admissible: known laws are {sorted(LAWS)}")
        for name, kind in (("n_samples", int), ("seed", int), ("t_end", float), ("dt_out", float)):
            object.__setattr__(self, name, kind(getattr(self, name)))

    @property
    def times(self) -> np.ndarray:
        """Output times (K,) [s]: 0, dt_out, ... up to t_end."""
        return self.dt_out * np.arange(int(np.floor(self.t_end / self.dt_out + 1e-9)) + 1)


@dataclass(frozen=True, slots=True)
class Plan:
    """A run fixed before any chunk is simulated: its manifest spec, output times, drawn samples, chunks."""

    spec: dict  # the run's description, as read back from manifest.json
    digest: str  # its hash
    t: np.ndarray  # (K,) output times [s]
    names: tuple[str, ...]  # the variables, probability.names
    params: np.ndarray  # (N, n_vars) drawn samples, columns `names`
    bounds: list[tuple[int, int]]  # samples [a, b) of each chunk
    sim_args: dict  # simulate keywords k_v, k_theta, alpha, each (N,)
    law_args: dict  # law parameters ((N,) arrays for random ones) and options
    model: Any  # the assembled BeamModel of the config

    @property
    def n_samples(self) -> int:
        return self.params.shape[0]

    def chunk_args(self, i: int) -> tuple:
        """Positional arguments of rotbeam_env.uq.chunks.simulate_chunk for chunk i."""
        a, b = self.bounds[i]
        law = {k: (v[a:b] if isinstance(v, np.ndarray) else v) for k, v in self.law_args.items()}
        sim = {k: v[a:b] for k, v in self.sim_args.items()}
        spec = self.spec
        return spec["config"], spec["law"]["name"], law, sim, spec["t_end"], spec["dt_out"], self.params[a:b]


def make_plan(
    config: Config, law_fixed: dict, probability: ProbabilityModel, settings: RunSettings, chunk_size: int
) -> Plan:
    """Draw every sample first (so the numbers depend neither on chunk_size nor on resuming) and split the run."""
    s = settings
    params = probability.sample(s.n_samples, np.random.default_rng(s.seed), s.method)
    model = model_from_config(config)
    sim_args, law_args = simulator_arguments(config, model, s.law_name, law_fixed, probability.names, params)
    law_from_spec(s.law_name, law_args, batch_size=s.n_samples)  # validates every sample's parameters up front
    spec = {
        "format": FORMAT_VERSION,
        "config": config.to_dict(),
        "law": {"name": s.law_name, "fixed": plain(law_fixed)},
        "probability": probability_spec(probability),
        "method": s.method,
        "seed": s.seed,
        "n_samples": s.n_samples,
        "chunk_size": chunk_size,
        "t_end": s.t_end,
        "dt_out": s.dt_out,
    }
    spec = json.loads(json.dumps(spec, allow_nan=True))  # the form it has when read back from manifest.json
    bounds = [(a, min(a + chunk_size, s.n_samples)) for a in range(0, s.n_samples, chunk_size)]
    return Plan(spec, spec_hash(spec), s.times, probability.names, params, bounds, sim_args, law_args, model)
