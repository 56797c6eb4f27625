"""Chunked, resumable Monte Carlo runs of the simulator over the random parameters V1..V6.

All N samples are drawn up front from np.random.default_rng(seed), so the numbers never depend
on the chunking; the samples are then simulated chunk by chunk (one chunk's full histories in
memory at a time). With `out_dir`, every finished chunk is written atomically to
out_dir/chunks/chunk_{i:05d}.npz next to a manifest.json describing the run; a rerun with the
same manifest loads the finished chunks and simulates only the missing ones.
"""
from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rotbeam_env.uq import statistics
from rotbeam_env.atomic import atomic_write
from rotbeam_env.config import Config
from rotbeam_env.laws import LAWS, law_from_spec
from rotbeam_env.uq.probability import ProbabilityModel
from rotbeam_env.simulate import model_from_config, simulate, springs

#: Version of the on-disk layout (manifest + chunk files).
FORMAT_VERSION = 1

#: Simulator argument of each variable: ("sim", keyword of simulate) or ("law", law parameter).
TARGETS: dict[str, tuple[str, str]] = {
    "V1": ("sim", "k_v"),
    "V2": ("sim", "k_theta"),
    "V3": ("sim", "alpha"),
    "V4": ("law", "A"),
    "V5": ("law", "T0"),
    "V6": ("law", "psi0"),
}

#: Per-sample arrays of a chunk file besides tip_v: name -> dtype.
_SCALARS = {"failed": bool, "max_slope": float, "q_norm2_integral": float, "peak_tip_v": float}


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


def _plain(value):
    """JSON-safe copy of a law parameter / option (numpy scalars and arrays to floats and lists)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, str | bool) or value is None:
        return value
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, int | np.integer):
        return int(value)
    try:
        return float(value)
    except (TypeError, ValueError):
        return str(value)


def _spec_hash(spec: dict) -> str:
    text = json.dumps(spec, sort_keys=True, allow_nan=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _differences(old, new, prefix: str = "") -> list[str]:
    """Dotted keys where two nested plain structures differ."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new), key=str):
            key = f"{prefix}.{k}" if prefix else str(k)
            if k not in old or k not in new:
                out.append(f"{key} ({'absent' if k not in old else old[k]!r} -> {'absent' if k not in new else new[k]!r})")
            else:
                out.extend(_differences(old[k], new[k], key))
        return out
    same = old == new or (isinstance(old, float) and isinstance(new, float) and math.isnan(old) and math.isnan(new))
    return [] if same else [f"{prefix} ({old!r} -> {new!r})"]


def chunk_path(out_dir: Path, i: int) -> Path:
    return Path(out_dir) / "chunks" / f"chunk_{i:05d}.npz"


def _load_chunk(path: Path, n: int, K: int, t: np.ndarray, params: np.ndarray) -> dict:
    """Read a chunk file and check it against the run (n samples, K outputs); ValueError naming the file."""
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: np.array(z[k]) for k in ("t", "tip_v", "params", *_SCALARS)}
    except Exception as exc:  # noqa: BLE001  (zip, pickle, key and OS errors all mean a bad file)
        raise ValueError(f"chunk file {str(path)!r} is corrupted or unreadable ({type(exc).__name__}: {exc}); "
                         "delete it to have the chunk simulated again") from None
    expect = {"t": (K,), "tip_v": (n, K), "params": params.shape, **{k: (n,) for k in _SCALARS}}
    for k, shape in expect.items():
        if data[k].shape != shape:
            raise ValueError(f"chunk file {str(path)!r} is corrupted: {k} has shape {data[k].shape}, expected {shape}; "
                             "delete it to have the chunk simulated again")
    if not (np.array_equal(data["t"], t) and np.array_equal(data["params"], params)):
        raise ValueError(f"chunk file {str(path)!r} does not belong to this run (its output times or drawn "
                         "parameters differ); delete it to have the chunk simulated again")
    return data


# -- the run ---------------------------------------------------------------------------------------

def _check_inputs(law_name, n_samples, seed, t_end, dt_out, chunk_size) -> None:
    if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer) or n_samples < 2:
        raise ValueError(f"n_samples = {n_samples!r} is not admissible: must be an integer >= 2")
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int | np.integer) or chunk_size < 1:
        raise ValueError(f"chunk_size = {chunk_size!r} is not admissible: must be an integer >= 1")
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
    chunk_size: int = 100,
    out_dir: Path | str | None = None,
    progress: Callable[[int, int], None] | None = None,
    method: str = "mc",
    scheduler=None,
) -> MonteCarloResult:
    """Simulate n_samples draws of `probability` (seeded by `seed`) over [0, t_end] [s], output every dt_out [s].

    Variables map to the simulator as V1 -> k_v, V2 -> k_theta, V3 -> alpha (simulate keywords) and
    V4 -> A, V5 -> T0, V6 -> psi0 (parameters of the law `law_name`); a variable of the model
    overrides the same law parameter in `law_fixed`. Variables absent from the model take the
    config's means (springs(config, model), beam.clamp_angle) and `law_fixed` (law parameters and
    options such as eq39 `variant`). A variable whose target the law does not have -> ValueError.

    `out_dir`: checkpoint folder (manifest.json + chunks/chunk_{i:05d}.npz, each written atomically).
    An existing manifest must match this run (else ValueError naming the differences); its complete
    chunks are loaded and only the missing ones simulated, with bit-identical results.
    `progress(done, total)` is called with sample counts after every chunk (loaded or simulated).
    `method`: sampler of ProbabilityModel.sample ("mc", "lhs", "sobol").
    `scheduler`: address of an existing dask.distributed scheduler (or a Client): the missing
    chunks run on its workers (the model code is unchanged; results are identical to a local run).
    """
    _check_inputs(law_name, n_samples, seed, t_end, dt_out, chunk_size)
    n_samples, chunk_size, seed = int(n_samples), int(chunk_size), int(seed)
    t_end, dt_out = float(t_end), float(dt_out)
    if not isinstance(probability, ProbabilityModel):
        raise ValueError(f"probability = {probability!r} is not a ProbabilityModel")
    law_fixed = dict(law_fixed or {})
    names = probability.names
    check_targets(law_name, names)

    # Draw everything first: the numbers do not depend on chunk_size or on resuming.
    params = probability.sample(n_samples, np.random.default_rng(seed), method)

    model = model_from_config(config)
    sim_args, law_args = simulator_arguments(config, model, law_name, law_fixed, names, params)
    law_from_spec(law_name, law_args, batch_size=n_samples)  # validates every sample's parameters up front

    t = dt_out * np.arange(int(np.floor(t_end / dt_out + 1e-9)) + 1)
    K = t.size
    starts = list(range(0, n_samples, chunk_size))
    n_chunks = len(starts)

    spec = {
        "format": FORMAT_VERSION,
        "config": config.to_dict(),
        "law": {"name": law_name, "fixed": _plain(law_fixed)},
        "probability": probability_spec(probability),
        "method": method,
        "seed": seed,
        "n_samples": n_samples,
        "chunk_size": chunk_size,
        "t_end": t_end,
        "dt_out": dt_out,
    }
    spec = json.loads(json.dumps(spec, allow_nan=True))  # the form it has when read back from manifest.json
    digest = _spec_hash(spec)

    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        (out / "chunks").mkdir(parents=True, exist_ok=True)
        manifest = out / "manifest.json"
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise ValueError(f"manifest {str(manifest)!r} is unreadable ({exc}); remove {str(out)!r} or use another out_dir") from None
            if not isinstance(old, dict) or old.get("hash") != digest or old.get("spec") != spec:
                diff = _differences(old.get("spec", {}) if isinstance(old, dict) else {}, spec) or ["hash"]
                raise ValueError(f"out_dir {str(out)!r} holds a different run (manifest {str(manifest)!r}); differs in: "
                                 + "; ".join(diff) + ". Results are never mixed: use another out_dir or delete it")
        else:
            text = json.dumps({"hash": digest, "spec": spec}, indent=2, sort_keys=True, allow_nan=True)
            atomic_write(manifest, lambda f: f.write(text.encode("utf-8")))

    tip_v = np.full((n_samples, K), np.nan)
    scalars = {k: np.zeros(n_samples, dt) for k, dt in _SCALARS.items()}
    loaded = simulated = 0
    bounds = [(a, min(a + chunk_size, n_samples)) for a in starts]

    def chunk_args(a, b):
        law_chunk = {k: (v[a:b] if isinstance(v, np.ndarray) else v) for k, v in law_args.items()}
        return (spec["config"], law_name, law_chunk, {k: v[a:b] for k, v in sim_args.items()}, t_end, dt_out, params[a:b])

    def store(i, data):
        a, b = bounds[i]
        path = chunk_path(out, i) if out is not None else None
        if path is not None:
            atomic_write(path, lambda f, d=data: np.savez(f, **d))
        tip_v[a:b] = data["tip_v"]
        for k in _SCALARS:
            scalars[k][a:b] = data[k]

    todo = []
    for i, (a, b) in enumerate(bounds):
        path = chunk_path(out, i) if out is not None else None
        if path is not None and path.exists():
            data = _load_chunk(path, b - a, K, t, params[a:b])
            tip_v[a:b] = data["tip_v"]
            for k in _SCALARS:
                scalars[k][a:b] = data[k]
            loaded += 1
            if progress is not None:
                progress(b, n_samples)
        else:
            todo.append(i)
    if scheduler is None:
        for i in todo:
            a, b = bounds[i]
            store(i, simulate_chunk(*chunk_args(a, b), model=model))
            simulated += 1
            if progress is not None:
                progress(b, n_samples)
    else:
        # Chunks are pure functions of their arguments: any worker gives the same numbers.
        try:
            from dask.distributed import Client, as_completed
        except ImportError:
            raise ImportError("--scheduler needs dask.distributed: pip install 'rotbeam-env[dask]'") from None
        client = scheduler if hasattr(scheduler, "submit") else Client(scheduler)
        futures = {client.submit(simulate_chunk, *chunk_args(*bounds[i]), pure=False): i for i in todo}
        done = loaded * chunk_size
        for fut in as_completed(futures):
            i = futures[fut]
            store(i, fut.result())
            simulated += 1
            done = min(done + bounds[i][1] - bounds[i][0], n_samples)
            if progress is not None:
                progress(done, n_samples)
        if client is not scheduler:
            client.close()

    return MonteCarloResult(
        t=t, tip_v=tip_v, params=params, names=names, failed=scalars["failed"],
        q_norm2_integral=scalars["q_norm2_integral"], max_slope=scalars["max_slope"],
        peak_tip_v=scalars["peak_tip_v"], seed=seed, chunk_size=chunk_size,
        chunks_loaded=loaded, chunks_simulated=simulated,
        meta={"hash": digest, "n_chunks": n_chunks, "law": law_name, "method": method,
              "out_dir": None if out is None else str(out)},
    )
