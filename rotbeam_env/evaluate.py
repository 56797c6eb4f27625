"""Evaluate a policy on a registered environment: many episodes in batches, the environment's metrics.

Episode i (0-based) is seeded `seed + i`: a batch starting at episode b0 resets the natively
vectorised env with seed = seed + b0, which seeds its sub-environment j with seed + b0 + j.
So the per-episode results do not depend on the batch size.

Policies come by name from the entry-point group rotbeam_env.policies (rotbeam_env.policy_registry),
by the path of a saved run folder, or as any object with the Stable-Baselines3 `predict`. A policy
that records the env id it was trained on (`trained_on`) warns when evaluated on another id.

Summaries are over the non-diverged episodes: the sample mean of each metric and the 95 %
confidence interval of the mean from Student's t (mean -+ t_{0.975, n-1} s / sqrt(n), s the
sample standard deviation with ddof = 1; undefined, NaN, for n < 2).
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rotbeam_env.envs.config import EnvConfig
from rotbeam_env.envs.core import METRICS
from rotbeam_env.envs.randomize import derived_names
from rotbeam_env.envs.registration import ENVS

#: Units of the metrics (core.Core.metrics).
UNITS = {
    "final_angle_error": "rad",
    "final_rate_error": "rad/s",
    "residual_rms": "m",
    "residual_peak": "m",
    "peak_tip_deflection": "m",
    "peak_root_strain": "-",
    "settling_time": "s",
    "constraint_violations": "-",
}
#: Success: at rest on the target at the episode end (and not diverged).
SUCCESS_ANGLE = 1e-3  # [rad]
SUCCESS_RATE = 1e-3  # [rad/s]
LEVEL = 0.95
INTERVAL = "95 % confidence interval of the mean, Student t (mean -+ t_0.975,n-1 s/sqrt(n)), over non-diverged episodes"


class EvaluationError(ValueError):
    """A bad argument of evaluate (environment id, policy, counts); reported by the CLI without a traceback."""


# -- inputs ------------------------------------------------------------------------------------------
def resolve_env(env_id_or_config: str | EnvConfig) -> tuple[str, EnvConfig]:
    """(label, EnvConfig) from a registered id (rotbeam_env/...-v0) or an EnvConfig."""
    from rotbeam_env.envs.config import load_env_config

    if isinstance(env_id_or_config, EnvConfig):
        return "custom EnvConfig", env_id_or_config
    if isinstance(env_id_or_config, str) and env_id_or_config in ENVS:
        return env_id_or_config, load_env_config(ENVS[env_id_or_config])
    raise EvaluationError(f"environment {env_id_or_config!r} is unknown; registered ids: {', '.join(ENVS)}")


def resolve_policy(policy: Any, config: EnvConfig) -> tuple[str, Any]:
    """(label, object with predict) from a policy object, a registered policy name (entry-point group
    rotbeam_env.policies, `rotbeam evaluate --list-policies`) or the path of a saved run folder."""
    from rotbeam_env.policy_registry import PolicyError
    from rotbeam_env.policy_registry import resolve_policy as resolve

    try:
        return resolve(policy, config)
    except PolicyError as err:
        raise EvaluationError(str(err)) from None


def _count(name: str, value, low: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise EvaluationError(f"{name} = {value!r} is not admissible: must be an integer >= {low}")
    return int(value)


# -- statistics --------------------------------------------------------------------------------------
def mean_ci(x, level: float = LEVEL) -> dict[str, float]:
    """Mean and Student-t confidence interval of the mean of the finite values of x (NaN interval for n < 2)."""
    from scipy import stats

    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = x.size
    if n == 0:
        return {"mean": math.nan, "ci_low": math.nan, "ci_high": math.nan, "std": math.nan, "n": 0}
    m = float(x.mean())
    if n < 2:
        return {"mean": m, "ci_low": math.nan, "ci_high": math.nan, "std": math.nan, "n": 1}
    s = float(x.std(ddof=1))
    h = float(stats.t.ppf(0.5 + level / 2.0, n - 1)) * s / math.sqrt(n)
    return {"mean": m, "ci_low": m - h, "ci_high": m + h, "std": s, "n": int(n)}


def _plain(obj):
    """JSON-safe: NaN/inf -> None, numpy scalars -> Python."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


# -- result ------------------------------------------------------------------------------------------
@dataclass
class EvaluationResult:
    """Per-episode outcomes of `episodes` episodes (arrays (E,)), tip histories (steps + 1, E)."""

    env: str
    policy: str
    seed: int
    batch: int
    metrics: dict[str, np.ndarray]  # METRICS -> (E,), at each episode's end
    diverged: np.ndarray  # (E,) bool
    valid: np.ndarray  # (E,) bool
    params: dict[str, np.ndarray]  # drawn parameters (info keys: task.psi0, hub.k_v, ...) -> (E,)
    seeds: np.ndarray  # (E,) each episode's seed
    T0: np.ndarray  # (E,) manoeuvre end [s]
    target: np.ndarray  # (E,) psi* [rad]
    steps: np.ndarray  # (E,) control intervals until the episode ended
    t: np.ndarray  # (S + 1,) [s], 0 at reset
    tip_v: np.ndarray  # (S + 1, E) tip lateral displacement [m]; NaN after an episode's end
    wall_s: float = 0.0
    config: dict = field(default_factory=dict)

    @property
    def episodes(self) -> int:
        return int(self.diverged.size)

    @property
    def success(self) -> np.ndarray:
        m = self.metrics
        return (~self.diverged) & (m["final_angle_error"] < SUCCESS_ANGLE) & (m["final_rate_error"] < SUCCESS_RATE)

    @property
    def settled(self) -> np.ndarray:
        """(E,) episodes that did not diverge and settled (finite settling_time)."""
        return (~self.diverged) & np.isfinite(self.metrics["settling_time"])

    def counts(self) -> dict[str, int]:
        return {
            "episodes": self.episodes,
            "diverged": int(self.diverged.sum()),
            "valid": int(self.valid.sum()),
            "success": int(self.success.sum()),
            "never_settled": int(((~self.diverged) & ~np.isfinite(self.metrics["settling_time"])).sum()),
        }

    def summary(self) -> dict:
        """{metric: {mean, ci_low, ci_high, std, n}} over non-diverged episodes (INTERVAL), plus "counts".

        settling_time is summarised over the episodes that settled only (`n` says how many); the
        others are counted apart, as counts["never_settled"]."""
        ok = ~self.diverged
        out: dict[str, Any] = {
            k: mean_ci(self.metrics[k][self.settled if k == "settling_time" else ok]) for k in METRICS
        }
        out["counts"] = self.counts()
        return out

    def table(self) -> str:
        """Fixed-width text table of the summary with units."""
        s = self.summary()
        c = s["counts"]
        n = c["episodes"] - c["diverged"]
        lines = [
            f"{self.env}, policy {self.policy}: {c['episodes']} episodes (seeds {self.seed}..{self.seed + c['episodes'] - 1}), "
            f"{c['diverged']} diverged, {c['valid']} valid, {c['success']} succeeded "
            f"(angle < {SUCCESS_ANGLE:g} rad and rate < {SUCCESS_RATE:g} rad/s), "
            f"{c['never_settled']} never settled (settling_time over the settled ones)",
            f"mean and 95 % confidence interval of the mean (Student t) over the {n} non-diverged episodes",
            f"{'metric':<21} {'unit':<6} {'mean':>11} {'ci_low':>11} {'ci_high':>11}",
        ]
        fmt = lambda v: f"{v:11.4e}" if math.isfinite(v) else f"{'-':>11}"  # noqa: E731
        for k in METRICS:
            d = s[k]
            lines.append(f"{k:<21} {UNITS[k]:<6} {fmt(d['mean'])} {fmt(d['ci_low'])} {fmt(d['ci_high'])}")
        return "\n".join(lines)

    def to_json(self) -> dict:
        """The metrics.json content: summary, interval, units and the run's identity."""
        return _plain(
            {
                **self.summary(),
                "interval": INTERVAL,
                "units": UNITS,
                "env": self.env,
                "policy": self.policy,
                "seed": self.seed,
                "episodes": self.episodes,
                "batch": self.batch,
                "wall_s": self.wall_s,
                "success_rule": {"final_angle_error_below": SUCCESS_ANGLE, "final_rate_error_below": SUCCESS_RATE},
            }
        )

    def save(self, out_dir: str | Path) -> list[Path]:
        """Write metrics.json, episodes.npz and tip_bands.png into out_dir (atomically); return the paths."""
        from rotbeam_env.atomic import atomic_write

        out = Path(out_dir)
        paths = [out / "metrics.json", out / "episodes.npz", out / "tip_bands.png"]
        meta = self.to_json()
        meta["config"] = self.config
        atomic_write(paths[0], lambda f: f.write(json.dumps(_plain(meta), indent=2, default=str).encode()))
        arrays = {
            **{k: v for k, v in self.metrics.items()},
            **{f"param:{k}": v for k, v in self.params.items()},
            "diverged": self.diverged,
            "valid": self.valid,
            "success": self.success,
            "seeds": self.seeds,
            "T0": self.T0,
            "target": self.target,
            "steps": self.steps,
            "t": self.t,
            "tip_v": self.tip_v,
            "meta": np.array(json.dumps(_plain(meta), default=str)),
        }
        atomic_write(paths[1], lambda f: np.savez(f, **arrays))
        fig = tip_bands(self)
        try:
            atomic_write(paths[2], lambda f: fig.savefig(f, dpi=120, format="png"))
        finally:
            import matplotlib.pyplot as plt

            plt.close(fig)
        return paths


def tip_bands(res: EvaluationResult):
    """Tip displacement [mm] across the non-diverged episodes: mean, 5-95 % band, mean T0."""
    from rotbeam_env.plots import plt

    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    ok = ~res.diverged
    v = 1e3 * res.tip_v[:, ok]
    if v.shape[1] > 0:
        low, high = np.nanquantile(v, [0.05, 0.95], axis=1)
        ax.fill_between(res.t, low, high, color="C0", alpha=0.3, lw=0, label="5-95 % band")
        ax.plot(res.t, np.nanmean(v, axis=1), color="C0", lw=0.9, label="mean")
    T0 = float(np.mean(res.T0))
    ax.axvline(T0, color="k", ls="--", lw=0.8, label=f"mean T0 = {T0:.3g} s")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tip lateral displacement v(L, t) [mm]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    c = res.counts()
    ax.set_title(
        f"{res.env}, policy {res.policy}: {c['episodes'] - c['diverged']} of {c['episodes']} episodes "
        f"(seed {res.seed})",
        fontsize=9,
    )
    return fig


# -- evaluation --------------------------------------------------------------------------------------
def _run_batch(env, policy, seed: int) -> dict[str, np.ndarray]:
    """One batch of env.num_envs episodes from reset(seed=seed), each kept up to its own end."""
    b, S = env.num_envs, env.max_episode_steps
    obs, info = env.reset(seed=int(seed))
    param_keys = [k for k in env.core.params if k in info]
    tip = np.full((S + 1, b), np.nan)
    tip[0] = info["tip_v"]
    done = np.zeros(b, bool)
    final = {k: np.full(b, np.nan) for k in METRICS}
    final.update(diverged=np.zeros(b, bool), valid=np.zeros(b, bool), steps=np.zeros(b, int))
    params = {k: np.asarray(info[k], float).copy() for k in param_keys}
    T0, target = np.asarray(info["T0"], float).copy(), np.asarray(info["target"], float).copy()
    if getattr(policy, "oracle", False):  # the privileged interface: the episodes' true plant parameters
        derived = derived_names(env.core.cfg)  # (they follow from the drawn ones: a reset refuses them)
        policy.set_plant({k: v.copy() for k, v in params.items() if k not in derived})
    state, start = None, np.ones(b, bool)
    for k in range(S):
        actions, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        actions = np.asarray(actions, np.float32).reshape(b, 1)
        obs, _, terminated, truncated, info = env.step(actions)
        start = np.zeros(b, bool)
        live = ~done
        tip[k + 1, live] = info["tip_v"][live]
        end = live & (terminated | truncated)
        if k == S - 1:
            end = live.copy()
        for key in METRICS:
            final[key][end] = info[key][end]
        final["diverged"][end] = info["diverged"][end]
        final["valid"][end] = info["valid"][end]
        final["steps"][end] = k + 1
        done |= end
        if done.all():
            break
    return {**final, "params": params, "T0": T0, "target": target, "tip": tip}


def evaluate(
    env_id_or_config: str | EnvConfig, policy, episodes: int, seed: int, batch: int = 64, progress: bool | None = None
) -> EvaluationResult:
    """Run `episodes` episodes of `policy` (an object with SB3-style predict, a registered policy name,
    or the path of a saved run) on the env (a registered id or an EnvConfig), in batches of at most `batch`.

    Episode i has seed seed + i whatever the batch size. progress: a tqdm bar over the batches
    (default: when stderr is a terminal). Warns (PolicyEnvWarning) if the policy was trained on
    another registered id than `env_id_or_config`.

    Privileged interface (oracles): a policy whose attribute `oracle` is true is handed each batch's
    true plant parameters right after its reset, as `policy.set_plant(params)` with `params` the
    episodes' drawn parameters ({key: (B,) array}, the keys of `info` that the reset drew, e.g.
    `payload.mass`, `hub.k_v`; not the derived ones, such as `task.T0` of a `task.T0_ratio` task, which
    follow from them and which `reset(options={"params": ...})` refuses). Such a policy is an upper bound for controllers that do not know the
    plant, not a competitor; tables label it as it is named (e.g. `mpc-oracle`)."""
    from rotbeam_env.envs.vector_env import RotbeamVectorEnv
    from rotbeam_env.policy_registry import check_trained_on

    episodes = _count("episodes", episodes)
    batch = _count("batch", batch)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise EvaluationError(f"seed = {seed!r} is not admissible: must be an integer >= 0")
    seed = int(seed)
    label, cfg = resolve_env(env_id_or_config)
    policy_label, pol = resolve_policy(policy, cfg)
    check_trained_on(pol, policy_label, label if label in ENVS else None)
    if progress is None:
        progress = sys.stderr.isatty()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=episodes, unit="episode", desc=f"evaluate {policy_label}", leave=False)
    t_start = time.perf_counter()
    envs: dict[int, RotbeamVectorEnv] = {}
    parts = []
    try:
        for b0 in range(0, episodes, batch):
            b = min(batch, episodes - b0)
            if b not in envs:
                envs[b] = RotbeamVectorEnv(num_envs=b, config=cfg)
            parts.append(_run_batch(envs[b], pol, seed + b0))
            if bar is not None:
                bar.update(b)
    finally:
        if bar is not None:
            bar.close()
    env0 = next(iter(envs.values()))
    S = env0.max_episode_steps
    cat = lambda key: np.concatenate([p[key] for p in parts])  # noqa: E731
    return EvaluationResult(
        env=label,
        policy=policy_label,
        seed=seed,
        batch=batch,
        metrics={k: cat(k) for k in METRICS},
        diverged=cat("diverged"),
        valid=cat("valid"),
        params={k: np.concatenate([p["params"][k] for p in parts]) for k in parts[0]["params"]},
        seeds=seed + np.arange(episodes),
        T0=cat("T0"),
        target=cat("target"),
        steps=cat("steps"),
        t=cfg.control.dt * np.arange(S + 1),
        tip_v=np.concatenate([p["tip"] for p in parts], axis=1),
        wall_s=time.perf_counter() - t_start,
        config=_plain(cfg.to_dict()),
    )
