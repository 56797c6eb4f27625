"""Chunked, resumable Monte Carlo runs of the simulator over the random parameters V1..V6.

All N samples are drawn up front from np.random.default_rng(seed), so the numbers never depend
on the chunking; the samples are then simulated chunk by chunk (one chunk's full histories in
memory at a time). With `out_dir`, every finished chunk is written atomically to
out_dir/chunks/chunk_{i:05d}.npz next to a manifest.json describing the run; a rerun with the
same manifest loads the finished chunks and simulates only the missing ones (the file layout:
rotbeam_env.uq.checkpoint).

run_monte_carlo reads as its stages: check the inputs, _plan (draw, map onto the simulator, split
into chunks, describe the run), check_manifest (resume check), _Samples.load_finished, simulate the
missing chunks (locally or on dask workers), _result.
"""
from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rotbeam_env.config import Config
from rotbeam_env.laws import LAWS, law_from_spec
from rotbeam_env.simulate import model_from_config, simulate, springs
from rotbeam_env.uq import statistics
from rotbeam_env.uq.checkpoint import (
    FORMAT_VERSION,
    SCALARS,
    check_manifest,
    chunk_path,
    load_chunk,
    plain,
    spec_hash,
    write_chunk,
)
from rotbeam_env.uq.probability import ProbabilityModel

__all__ = ["MonteCarloResult", "RunOptions", "TARGETS", "FORMAT_VERSION", "chunk_path", "check_targets",
           "probability_spec", "run_monte_carlo", "simulate_chunk", "simulator_arguments"]

#: Simulator argument of each variable: ("sim", keyword of simulate) or ("law", law parameter).
TARGETS: dict[str, tuple[str, str]] = {
    "V1": ("sim", "k_v"),
    "V2": ("sim", "k_theta"),
    "V3": ("sim", "alpha"),
    "V4": ("law", "A"),
    "V5": ("law", "T0"),
    "V6": ("law", "psi0"),
}


@dataclass
class MonteCarloResult:
    """N Monte Carlo samples: tip histories tip_v (N, K) [m] at t (K,) [s], drawn params (N, n_vars) (columns `names`).

    Per-sample scalars (N,): failed, q_norm2_integral [m^2 s] (Eq. 37 integrand, full dof vector),
    max_slope [rad], peak_tip_v = max_t |tip_v| [m] (NaN only if no output survived). Statistics use
    the non-failed samples only (a failed sample's history is NaN after its failure time).
    """

    t: np.ndarray
    tip_v: np.ndarray
    params: np.ndarray
    names: tuple[str, ...]
    failed: np.ndarray
    q_norm2_integral: np.ndarray
    max_slope: np.ndarray
    peak_tip_v: np.ndarray
    seed: int
    chunk_size: int
    chunks_loaded: int = 0  # chunks read back from out_dir (resume)
    chunks_simulated: int = 0  # chunks simulated by this call
    meta: dict = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        return int(self.failed.size)

    @property
    def n_failed(self) -> int:
        """Number of samples whose integration failed (Newton did not converge or the motion diverged)."""
        return int(self.failed.sum())

    def _ok(self, what: str) -> np.ndarray:
        ok = ~self.failed
        if ok.sum() < 2:
            raise ValueError(f"{what}: only {int(ok.sum())} of {self.n_samples} samples did not fail; needs at least 2")
        return ok

    def mean(self) -> np.ndarray:
        """Sample mean of tip_v over the non-failed samples, (K,) [m]."""
        return statistics.mean_std(self.tip_v[self._ok("mean")])[0]

    def std(self) -> np.ndarray:
        """Sample standard deviation (ddof = 1) of tip_v over the non-failed samples, (K,) [m]."""
        return statistics.mean_std(self.tip_v[self._ok("std")])[1]

    def band(self, level: float = 0.98) -> tuple[np.ndarray, np.ndarray]:
        """Pointwise quantile band (low, high) of level `level` of tip_v over the non-failed samples, each (K,) [m]."""
        return statistics.quantile_band(self.tip_v[self._ok("band")], level)

    def convergence(self) -> np.ndarray:
        """Eq. 37 over the non-failed samples in drawing order: conv(m), m = 1..N_ok, [m s^0.5]."""
        return statistics.convergence(self.q_norm2_integral[self._ok("convergence")])


# -- specification and manifest ------------------------------------------------------------------

def probability_spec(probability: ProbabilityModel) -> dict:
    """Plain-dict spec of a probability model (inverse of ProbabilityModel.from_spec)."""
    out = {}
    idx = {rv.name: rv for rv in probability.random}
    for name in probability.names:
        if name in idx:
            rv = idx[name]
            out[name] = {"mean": float(rv.mean), "delta": float(rv.delta), "law": rv.law}
        else:
            out[name] = {"mean": float(probability.fixed[name])}
    return out


# -- the run: options, plan, resume, chunks, result ------------------------------------------------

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


def _check_inputs(law_name, n_samples, seed, t_end, dt_out) -> None:
    if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer) or n_samples < 2:
        raise ValueError(f"n_samples = {n_samples!r} is not admissible: must be an integer >= 2")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise ValueError(f"seed = {seed!r} is not admissible: must be an integer (the run must be reproducible)")
    for name, v in (("t_end", t_end), ("dt_out", dt_out)):
        try:
            ok = math.isfinite(float(v)) and float(v) > 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f"{name} = {v!r} is not admissible: must be a finite number > 0")
    if not float(dt_out) <= float(t_end):
        raise ValueError(f"dt_out = {dt_out!r} is not admissible: must not exceed t_end = {t_end!r}")
    if law_name not in LAWS:
        raise ValueError(f"law_name = {law_name!r} is not admissible: known laws are {sorted(LAWS)}")


def check_targets(law_name: str, names) -> None:
    """Every variable's target must exist: a law parameter of `law_name` or a simulate keyword."""
    law_cls = LAWS[law_name]
    for name in names:
        kind, target = TARGETS[name]
        if kind == "law" and target not in law_cls.param_names:
            raise ValueError(f"variable {name} ({target}) is not a parameter of law {law_name!r} "
                             f"(its parameters: {', '.join(law_cls.param_names)})")


def simulator_arguments(config: Config, model, law_name: str, law_fixed: Mapping, names, params: np.ndarray):
    """Map drawn variables (n, len(names)) onto simulate keywords and law parameters.

    Returns (sim_args, law_args): sim_args k_v, k_theta, alpha, each (n,), from V1-V3 or the
    config's means; law_args from law_fixed overridden by V4-V6 ((n,) arrays).
    """
    check_targets(law_name, names)
    n = params.shape[0]
    kv0, kt0 = springs(config, model)
    sim_default = {"k_v": kv0, "k_theta": kt0, "alpha": float(config.beam.clamp_angle)}
    sim_args = {k: np.full(n, v, float) for k, v in sim_default.items()}
    law_args = dict(law_fixed)
    for j, name in enumerate(names):
        kind, target = TARGETS[name]
        (sim_args if kind == "sim" else law_args)[target] = params[:, j].copy()
    missing = [p for p in LAWS[law_name].param_names if p not in law_args]
    if missing:
        raise ValueError(f"law {law_name!r}: parameters {missing} are neither in law_fixed nor in the probability model")
    return sim_args, law_args


def simulate_chunk(config_dict: dict, law_name: str, law_args: dict, sim_args: dict, t_end: float, dt_out: float,
                   params: np.ndarray, model=None) -> dict:
    """Simulate one chunk of samples; a pure function of its arguments (shipped to dask workers as is).

    Returns the chunk record: t (K,), tip_v (n, K), params, and the per-sample scalars.
    """
    config = Config.from_dict(config_dict)
    model = model if model is not None else model_from_config(config)
    n = params.shape[0]
    law = law_from_spec(law_name, law_args, batch_size=n)
    sim = simulate(config, law, t_end, dt_out, k_v=sim_args["k_v"], k_theta=sim_args["k_theta"],
                   alpha=sim_args["alpha"], model=model, progress=False)
    tv = np.ascontiguousarray(sim.tip_v.T, dtype=np.float64)  # (n, K)
    return {
        "t": np.asarray(sim.t, float), "tip_v": tv, "params": params,
        "failed": np.asarray(sim.failed, bool), "max_slope": np.asarray(sim.max_slope, float),
        "q_norm2_integral": np.asarray(sim.q_norm2_integral, float),
        "peak_tip_v": np.fmax.reduce(np.abs(tv), axis=1),
    }


@dataclass(frozen=True, slots=True)
class _Plan:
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

    def chunk_args(self, i: int) -> tuple:
        """Positional arguments of simulate_chunk for chunk i."""
        a, b = self.bounds[i]
        law = {k: (v[a:b] if isinstance(v, np.ndarray) else v) for k, v in self.law_args.items()}
        sim = {k: v[a:b] for k, v in self.sim_args.items()}
        spec = self.spec
        return spec["config"], spec["law"]["name"], law, sim, spec["t_end"], spec["dt_out"], self.params[a:b]


def _plan(config: Config, law_name: str, law_fixed: dict, probability: ProbabilityModel, *, n_samples: int,
          seed: int, t_end: float, dt_out: float, method: str, chunk_size: int) -> _Plan:
    """Draw every sample first (so the numbers depend neither on chunk_size nor on resuming) and split the run."""
    params = probability.sample(n_samples, np.random.default_rng(seed), method)
    model = model_from_config(config)
    sim_args, law_args = simulator_arguments(config, model, law_name, law_fixed, probability.names, params)
    law_from_spec(law_name, law_args, batch_size=n_samples)  # validates every sample's parameters up front
    spec = {"format": FORMAT_VERSION, "config": config.to_dict(),
            "law": {"name": law_name, "fixed": plain(law_fixed)}, "probability": probability_spec(probability),
            "method": method, "seed": seed, "n_samples": n_samples, "chunk_size": chunk_size,
            "t_end": t_end, "dt_out": dt_out}
    spec = json.loads(json.dumps(spec, allow_nan=True))  # the form it has when read back from manifest.json
    t = dt_out * np.arange(int(np.floor(t_end / dt_out + 1e-9)) + 1)
    bounds = [(a, min(a + chunk_size, n_samples)) for a in range(0, n_samples, chunk_size)]
    return _Plan(spec, spec_hash(spec), t, probability.names, params, bounds, sim_args, law_args, model)


class _Samples:
    """The run's per-sample outputs, tip_v (N, K) and the scalars of SCALARS (N,), filled chunk by chunk."""

    def __init__(self, plan: _Plan, out: Path | None):
        n = plan.params.shape[0]
        self.plan, self.out = plan, out
        self.tip_v = np.full((n, plan.t.size), np.nan)
        self.scalars = {k: np.zeros(n, dt) for k, dt in SCALARS.items()}

    def put(self, i: int, data: dict) -> None:
        a, b = self.plan.bounds[i]
        self.tip_v[a:b] = data["tip_v"]
        for k in SCALARS:
            self.scalars[k][a:b] = data[k]

    def load_finished(self, progress) -> list[int]:
        """Load the chunks already in out_dir; returns the indices of the chunks still to simulate."""
        todo = []
        for i, (a, b) in enumerate(self.plan.bounds):
            path = chunk_path(self.out, i) if self.out is not None else None
            if path is None or not path.exists():
                todo.append(i)
                continue
            self.put(i, load_chunk(path, b - a, self.plan.t.size, self.plan.t, self.plan.params[a:b]))
            if progress is not None:
                progress(b, self.plan.params.shape[0])
        return todo

    def store(self, i: int, data: dict) -> None:
        """A simulated chunk: its checkpoint file (if out_dir), then its samples."""
        if self.out is not None:
            write_chunk(self.out, i, data)
        self.put(i, data)


def _simulate_local(samples: _Samples, todo: list[int], progress) -> None:
    n = samples.plan.params.shape[0]
    for i in todo:
        samples.store(i, simulate_chunk(*samples.plan.chunk_args(i), model=samples.plan.model))
        if progress is not None:
            progress(samples.plan.bounds[i][1], n)


def _simulate_dask(samples: _Samples, todo: list[int], progress, scheduler, done: int) -> None:
    """The chunks on dask workers: pure functions of their arguments, so any worker gives the same numbers."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ImportError("--scheduler needs dask.distributed: pip install 'rotbeam-env[dask]'") from None
    plan, n = samples.plan, samples.plan.params.shape[0]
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


def _result(plan: _Plan, samples: _Samples, loaded: int, simulated: int, opts: RunOptions) -> MonteCarloResult:
    """Assemble the MonteCarloResult of a finished run."""
    s = samples.scalars
    return MonteCarloResult(
        t=plan.t, tip_v=samples.tip_v, params=plan.params, names=plan.names, failed=s["failed"],
        q_norm2_integral=s["q_norm2_integral"], max_slope=s["max_slope"], peak_tip_v=s["peak_tip_v"],
        seed=plan.spec["seed"], chunk_size=opts.chunk_size, chunks_loaded=loaded, chunks_simulated=simulated,
        meta={"hash": plan.digest, "n_chunks": len(plan.bounds), "law": plan.spec["law"]["name"],
              "method": plan.spec["method"], "out_dir": None if opts.out_dir is None else str(opts.out_dir)},
    )


def run_monte_carlo(config: Config, law_name: str, law_fixed: Mapping, probability: ProbabilityModel, *,
                    n_samples: int, seed: int, t_end: float, dt_out: float, method: str = "mc",
                    options: RunOptions | None = None, **execution) -> MonteCarloResult:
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
    _check_inputs(law_name, n_samples, seed, t_end, dt_out)
    if not isinstance(probability, ProbabilityModel):
        raise ValueError(f"probability = {probability!r} is not a ProbabilityModel")
    check_targets(law_name, probability.names)
    plan = _plan(config, law_name, dict(law_fixed or {}), probability, n_samples=int(n_samples), seed=int(seed),
                 t_end=float(t_end), dt_out=float(dt_out), method=method, chunk_size=opts.chunk_size)
    if opts.out_dir is not None:
        check_manifest(opts.out_dir, plan.spec, plan.digest)
    samples = _Samples(plan, opts.out_dir)
    todo = samples.load_finished(opts.progress)
    loaded = len(plan.bounds) - len(todo)
    if opts.scheduler is None:
        _simulate_local(samples, todo, opts.progress)
    else:
        _simulate_dask(samples, todo, opts.progress, opts.scheduler, done=loaded * opts.chunk_size)
    return _result(plan, samples, loaded, len(todo), opts)
