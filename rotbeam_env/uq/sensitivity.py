"""Global sensitivity analysis of the tip response to the random parameters V1..V6 (Sobol' indices via SALib).

`sobol_indices` is a thin wrapper of SALib: a Saltelli/Sobol' design in the unit hypercube
(`SALib.sample.sobol.sample`, first and total order only), mapped through a user transform,
ONE batched call of the model, then `SALib.analyze.sobol.analyze` per quantity of interest.
`study_sensitivity` applies it to a study's random variables with scalar quantities of the tip
history; `one_at_a_time` is the cheap complement (each variable alone, the others at their means).

Confidence intervals ("S1_conf", "ST_conf") are SALib's: HALF-widths of the bootstrap interval
of level `conf` (S1 +- S1_conf), from `n_boot` resamples of the design's base rows.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from rotbeam_env.config import load_config
from rotbeam_env.laws import law_from_spec
from rotbeam_env.simulate import model_from_config, simulate
from rotbeam_env.uq.montecarlo import RunOptions, run_monte_carlo, simulator_arguments
from rotbeam_env.uq.probability import ProbabilityModel
from rotbeam_env.uq.study import StudySpec, beam_config_path, load_study, probability_model

#: Scalar quantities of interest of `study_sensitivity`, in output order.
QOIS = ("peak_abs_tip_v", "rms_tip_v_after", "final_tip_v")
CHUNK = 400  # samples per batched simulate call (bounds the memory of the full histories)
_U_EPS = 1e-12  # unit points are clipped to [eps, 1 - eps] (an inverse CDF of a gamma law is inf at 1)


def _analyze_seed(seed: int) -> int:
    # SALib's analyze seeds its bootstrap only `if seed:` (0 means unseeded): shift to stay reproducible.
    return int(seed) + 1 if int(seed) >= 0 else int(seed)


def sobol_indices(
    func: Callable[[np.ndarray], np.ndarray],
    problem_names: Sequence[str],
    bounds_or_ppf,
    n_base: int,
    rng_seed: int,
    *,
    n_boot: int = 200,
    conf: float = 0.95,
    qoi_names: Sequence[str] | None = None,
    return_samples: bool = False,
) -> dict:
    """First-order and total Sobol' indices of every output of `func` with respect to `problem_names`.

    bounds_or_ppf: a sequence of (low, high) per variable (independent uniforms), or a callable
    mapping unit points u (n, d) in (0, 1) to inputs X (n, d) (e.g. `ProbabilityModel.from_unit`).
    The design has n_base * (d + 2) points (SALib Saltelli scheme, no second order; n_base a power of
    two for the Sobol' balance properties); `func(X)` is called ONCE on all of them and returns
    Y of shape (n,) or (n, n_qoi). Quantities are named `qoi_names` (default "Y0", "Y1", ...).

    Returns {qoi: {var: {"S1", "S1_conf", "ST", "ST_conf"}}} of plain floats, where *_conf are the
    half-widths of SALib's bootstrap confidence interval of level `conf` (`n_boot` resamples).
    A quantity with a non-finite value at any design point gets NaN indices (SALib's behaviour).
    With return_samples=True returns (indices, X, Y).
    """
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    names = [str(n) for n in problem_names]
    d = len(names)
    if d < 1 or len(set(names)) != d:
        raise ValueError(f"problem_names = {problem_names!r} is not admissible: needs >= 1 distinct names")
    if isinstance(n_base, bool) or not isinstance(n_base, int | np.integer) or n_base < 2:
        raise ValueError(f"n_base = {n_base!r} is not admissible: must be an integer >= 2")
    if not 0.0 < float(conf) < 1.0:
        raise ValueError(f"conf = {conf!r} is not admissible: must be in (0, 1)")
    if callable(bounds_or_ppf):
        transform = bounds_or_ppf
    else:
        b = np.asarray(bounds_or_ppf, dtype=float)
        if b.shape != (d, 2) or not np.all(np.isfinite(b)) or not np.all(b[:, 1] > b[:, 0]):
            raise ValueError(
                f"bounds = {bounds_or_ppf!r} is not admissible: needs finite (low < high) for each of {d} variables"
            )
        transform = lambda u: b[:, 0] + u * (b[:, 1] - b[:, 0])  # noqa: E731

    problem = {"num_vars": d, "names": names, "bounds": [[0.0, 1.0]] * d}
    u = sobol_sample.sample(problem, int(n_base), calc_second_order=False, seed=int(rng_seed))
    u = np.clip(u, _U_EPS, 1.0 - _U_EPS)
    X = np.asarray(transform(u), dtype=float)
    if X.shape != u.shape:
        raise ValueError(f"transform returned shape {X.shape}, expected {u.shape}")
    Y = np.asarray(func(X), dtype=float)
    if Y.ndim == 1:
        Y = Y[:, None]
    if Y.ndim != 2 or Y.shape[0] != X.shape[0]:
        raise ValueError(f"func returned shape {Y.shape}, expected ({X.shape[0]},) or ({X.shape[0]}, n_qoi)")
    qnames = [f"Y{k}" for k in range(Y.shape[1])] if qoi_names is None else [str(q) for q in qoi_names]
    if len(qnames) != Y.shape[1]:
        raise ValueError(f"qoi_names has {len(qnames)} names for {Y.shape[1]} outputs")

    out: dict = {}
    for k, q in enumerate(qnames):
        y = np.ascontiguousarray(Y[:, k])
        if not np.all(np.isfinite(y)) or np.ptp(y) == 0.0:
            out[q] = {v: {"S1": math.nan, "S1_conf": math.nan, "ST": math.nan, "ST_conf": math.nan} for v in names}
            continue
        res = sobol_analyze.analyze(
            problem,
            y,
            calc_second_order=False,
            num_resamples=int(n_boot),
            conf_level=float(conf),
            print_to_console=False,
            seed=_analyze_seed(rng_seed),
        )
        out[q] = {
            v: {
                "S1": float(res["S1"][j]),
                "S1_conf": float(res["S1_conf"][j]),
                "ST": float(res["ST"][j]),
                "ST_conf": float(res["ST_conf"][j]),
            }
            for j, v in enumerate(names)
        }
    return (out, X, Y) if return_samples else out


def _spec(name_or_file) -> StudySpec:
    return name_or_file if isinstance(name_or_file, StudySpec) else load_study(name_or_file)


def _simulate_params(
    spec: StudySpec, config, model, names, params: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simulate every row of params (n, len(names)) in chunks of CHUNK; -> t (K,), tip_v (n, K), end of manoeuvre (n,)."""
    n = params.shape[0]
    sim_args, law_args = simulator_arguments(config, model, spec.law, spec.law_params, names, params)
    law_all = law_from_spec(spec.law, law_args, batch_size=n)
    t_man = np.asarray(law_all.end_of_manoeuvre(), float)
    parts, t = [], None
    for a in range(0, n, CHUNK):
        idx = np.arange(a, min(a + CHUNK, n))
        sim = simulate(
            config,
            law_all.take(idx),
            spec.t_end,
            spec.dt_out,
            k_v=sim_args["k_v"][idx],
            k_theta=sim_args["k_theta"][idx],
            alpha=sim_args["alpha"][idx],
            model=model,
            progress=False,
        )
        t = np.asarray(sim.t, float)
        parts.append(np.ascontiguousarray(sim.tip_v.T, dtype=float))
        del sim
    return t, np.concatenate(parts, axis=0), t_man


def tip_quantities(t: np.ndarray, tip_v: np.ndarray, t_man: np.ndarray) -> np.ndarray:
    """Scalar quantities (n, 3) in the order of QOIS from histories tip_v (n, K) [m] at t (K,) [s].

    peak_abs_tip_v: max |tip_v| over t <= t_man (end of manoeuvre, per sample) [m];
    rms_tip_v_after: RMS of tip_v over t_man < t <= t_end [m] (NaN if no output there);
    final_tip_v: tip_v at t_end [m]. A failed sample (NaN history) gives NaN.
    """
    during = t[None, :] <= t_man[:, None]
    after = ~during
    with np.errstate(invalid="ignore", divide="ignore"):
        peak = np.where(during, np.abs(tip_v), -np.inf).max(axis=1)
        peak = np.where(np.isnan(tip_v).any(axis=1) | ~during.any(axis=1), np.nan, peak)
        n_after = after.sum(axis=1)
        rms = np.sqrt(np.where(after, tip_v**2, 0.0).sum(axis=1) / n_after)
        rms = np.where(n_after > 0, rms, np.nan)
    return np.column_stack([peak, rms, tip_v[:, -1]])


def study_sensitivity(
    name_or_file: str | Path | StudySpec, *, n_base: int = 128, seed: int = 0, n_boot: int = 200, conf: float = 0.95
) -> dict:
    """Sobol' indices of QOIS with respect to a study's random variables (named V1..V6).

    The study's probability model maps the Sobol' design (inverse CDFs, Eqs. 33-34); the
    n_base * (d + 2) points are simulated in batched calls of CHUNK samples over [0, t_end];
    the end of the manoeuvre is the law's (4 s for eq38, T0 of each sample for eq39).
    Returns {"indices": {qoi: {var: {"S1", "S1_conf", "ST", "ST_conf"}}}, "n_evaluations", "n_failed",
    "wall_s", "study", "n_base", "seed", "variables"}; *_conf are SALib's half-widths (level conf).
    """
    spec = _spec(name_or_file)
    start = time.perf_counter()
    config = load_config(beam_config_path(spec))
    model = model_from_config(config)
    prob = probability_model(spec, model.k_auto)
    names = prob.names  # every study variable is random: columns = random_names, canonical order
    info: dict = {}

    def func(X):
        t, tip_v, t_man = _simulate_params(spec, config, model, names, X)
        info["n_failed"] = int(np.isnan(tip_v).any(axis=1).sum())
        return tip_quantities(t, tip_v, t_man)

    idx = sobol_indices(func, names, prob.from_unit, int(n_base), int(seed), n_boot=n_boot, conf=conf, qoi_names=QOIS)
    return {
        "indices": idx,
        "n_evaluations": int(n_base) * (len(names) + 2),
        "n_failed": info["n_failed"],
        "wall_s": time.perf_counter() - start,
        "study": spec.name,
        "n_base": int(n_base),
        "seed": int(seed),
        "variables": list(names),
    }


def one_at_a_time(name_or_file: str | Path | StudySpec, *, samples: int = 100, seed: int = 0) -> dict:
    """Each random variable alone (the others fixed at their study means): Monte Carlo of `samples` draws.

    Returns {var: {"std_mean": time average of the pointwise std of tip_v [m],
    "band_width_mean": time average of the width of the pointwise band of the study's level [m]}}.
    Variable i uses seed `seed + i` (i its position among the study's variables).
    """
    spec = _spec(name_or_file)
    config = load_config(beam_config_path(spec))
    model = model_from_config(config)
    prob = probability_model(spec, model.k_auto)
    means = dict(zip(prob.names, prob.means()))
    out = {}
    for i, rv in enumerate(prob.random):
        single = ProbabilityModel(random=(rv,), fixed={k: v for k, v in means.items() if k != rv.name})
        res = run_monte_carlo(
            config,
            spec.law,
            spec.law_params,
            single,
            n_samples=int(samples),
            seed=int(seed) + i,
            t_end=spec.t_end,
            dt_out=spec.dt_out,
            method="mc",
            options=RunOptions(chunk_size=CHUNK),
        )
        low, high = res.band(spec.level)
        out[rv.name] = {"std_mean": float(np.mean(res.std())), "band_width_mean": float(np.mean(high - low))}
    return out
