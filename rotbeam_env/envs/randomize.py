"""Per-episode draws of plant and task parameters from the maximum-entropy laws (Eqs. 33-34).

One function draws every random parameter of a batch of episodes, batch first, from the
environment's generator; fixed ones take their configured (mean) values. `check_params` is the
edge validation of `reset(options={"params": ...})`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from rotbeam_env.envs.config import EnvConfig


def parameter_names(cfg: EnvConfig) -> tuple[str, ...]:
    """Keys an episode is drawn (or set) by: the task's, the hub's, and every random section and payload key."""
    T0 = "task.T0" if cfg.task.T0_ratio is None else "task.T0_ratio"
    task = ("task.A",) if cfg.task.kind == "eq38" else ("task.psi0", T0)
    return task + ("hub.k_v", "hub.k_theta", "beam.clamp_angle") + cfg.section_keys + cfg.payload_keys


def derived_names(cfg: EnvConfig) -> tuple[str, ...]:
    """Keys computed from the drawn ones (`derive`): T0 from T0_ratio, the payload inertia from its mass."""
    return (("task.T0",) if cfg.task.T0_ratio is not None else ()) + (
        ("payload.inertia",) if cfg.payload_gyration is not None else ()
    )


def derive(cfg: EnvConfig, p: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The derived parameters of episodes p (each (n,)): T0 = T0_ratio 2 sqrt(psi0 / max_accel) [s] and
    J_p = m_p k^2 [kg m^2] (k = payload_gyration)."""
    out = {}
    if cfg.task.T0_ratio is not None:
        out["task.T0"] = p["task.T0_ratio"] * cfg.min_time(p["task.psi0"])
    if cfg.payload_gyration is not None:
        m = p["payload.mass"] if "payload.mass" in p else np.full(len(next(iter(p.values()))), cfg.mean("payload.mass"))
        out["payload.inertia"] = m * cfg.payload_gyration**2
    return out


def means(cfg: EnvConfig, k_auto: float) -> dict[str, float]:
    """Mean of every parameter (springs 'auto' -> k_auto, 10^2 max K_ii; 'rigid' -> 0), and the derived
    parameters of the means (the nominal T0 and payload inertia)."""
    out = {}
    for key in parameter_names(cfg):
        m = cfg.mean(key)
        out[key] = k_auto if (key in ("hub.k_v", "hub.k_theta") and math.isinf(m)) else m
    out.update({k: float(v[0]) for k, v in derive(cfg, {k: np.array([v]) for k, v in out.items()}).items()})
    return out


def laws(cfg: EnvConfig, k_auto: float) -> list[tuple[str, str, float, float]]:
    """Every parameter's law as (key, kind, a, b): ("fixed", m, m), ("gamma", shape, scale) or
    ("uniform", lo, hi), in the order `draw` takes them from a generator."""
    out = []
    mean = means(cfg, k_auto)
    for key in parameter_names(cfg):
        m, d = mean[key], cfg.dispersion(key)
        if d is None or d.delta == 0.0:
            out.append((key, "fixed", m, m))
        elif d.law == "gamma":  # shape 1/delta^2, scale delta^2 mean: mean m, std delta m
            out.append((key, "gamma", 1.0 / d.delta**2, d.delta**2 * m))
        else:  # uniform on m (1 -+ sqrt(3) delta): mean m, std delta |m|
            out.append((key, "uniform", *d.bounds(m)))
    return out


def draw(
    cfg: EnvConfig,
    k_auto: float,
    n: int,
    rng: np.random.Generator,
    plan: list[tuple[str, str, float, float]] | None = None,
) -> dict[str, np.ndarray]:
    """n episodes' parameters, each (n,): gamma (Eq. 33) or uniform (Eq. 34) about the means.
    plan: `laws(cfg, k_auto)`, when the caller keeps it."""
    out = {}
    for key, kind, a, b in laws(cfg, k_auto) if plan is None else plan:
        if kind == "fixed":
            out[key] = np.full(n, a)
        elif kind == "gamma":
            out[key] = rng.gamma(a, b, size=n)
        else:
            out[key] = rng.uniform(a, b, size=n)
    return out


def draw_each(cfg: EnvConfig, k_auto: float, rngs, plan=None) -> dict[str, np.ndarray]:
    """One episode from each generator of `rngs`, each parameter (len(rngs),): the numbers of
    `draw(cfg, k_auto, 1, rng)` for each rng in turn (the laws resolved once)."""
    plan = laws(cfg, k_auto) if plan is None else plan
    draws = [draw(cfg, k_auto, 1, rng, plan) for rng in rngs]
    return {key: np.concatenate([d[key] for d in draws]) for key, *_ in plan}


def check_params(cfg: EnvConfig, k_auto: float, given: Mapping, n: int = 1) -> dict[str, np.ndarray]:
    """Validate exact parameters of reset(options={"params": {...}}); missing keys take the mean.

    Values must be finite, positive where the parameter is (springs, section constants, task),
    >= 0 for the payload, T0_ratio >= 1, and T0 (given or derived) must fit the episode; shape () or
    (n,). Derived parameters (`derived_names`) cannot be given; they are returned with the others.
    """
    if not isinstance(given, Mapping):
        raise ValueError(f"options['params'] must be a mapping of parameter -> value, got {given!r}")
    names = parameter_names(cfg)
    out = {}
    for key in given:
        if key in derived_names(cfg):
            raise ValueError(
                f"options['params'][{key!r}] cannot be set: it follows from "
                f"{'task.T0_ratio and task.psi0' if key == 'task.T0' else 'payload.mass (payload_gyration)'}"
            )
        if key not in names:
            raise ValueError(
                f"options['params']: unknown parameter {key!r}; this environment's parameters are {list(names)}"
            )
    mean = means(cfg, k_auto)
    for key in names:
        v = np.asarray(given.get(key, mean[key]), dtype=float)
        if v.ndim > 1 or (v.ndim == 1 and v.shape[0] != n):
            raise ValueError(f"options['params'][{key!r}] has shape {v.shape}: expected a number or ({n},)")
        v = np.broadcast_to(v, (n,)).astype(float)
        if not np.all(np.isfinite(v)):
            raise ValueError(f"options['params'][{key!r}] = {v.tolist()} is not admissible: must be finite")
        positive = key != "beam.clamp_angle" and not (key in ("hub.k_v", "hub.k_theta") and mean[key] == 0.0)
        if key in cfg.payload_keys:  # 0 is admissible: no payload
            if np.any(v < 0):
                raise ValueError(f"options['params'][{key!r}] = {v.tolist()} is not admissible: must be >= 0")
        elif positive and np.any(v <= 0):
            raise ValueError(f"options['params'][{key!r}] = {v.tolist()} is not admissible: must be > 0")
        if key == "task.T0_ratio" and np.any(v < 1.0):
            raise ValueError(
                f"options['params'][{key!r}] = {v.tolist()} is not admissible: must be >= 1 (bang-bang "
                "at control.max_accel is the fastest slew)"
            )
        out[key] = v
    out.update(derive(cfg, out))
    if "task.T0" in out and (cfg.task.T0_ratio is not None or cfg.dispersion("task.T0") is not None):
        hi = cfg.manoeuvre_time_max
        if np.any(out["task.T0"] > hi * (1 + 1e-12)):
            raise ValueError(
                f"options['params']: T0 = {out['task.T0'].tolist()} s is not admissible: the episode lasts "
                f"{cfg.episode_time} s, so T0 must be in (0, {hi}]"
            )
    return out
