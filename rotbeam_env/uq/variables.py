"""The random variables V1..V6 and the simulator: which argument each one drives, and how a drawn
batch becomes simulate keywords and law parameters.

Used by rotbeam_env.uq.plan (a run's samples), rotbeam_env.uq.sensitivity (one-at-a-time runs) and
rotbeam_env.uq.montecarlo (which re-exports these names).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from rotbeam_env.config import Config
from rotbeam_env.laws import LAWS
from rotbeam_env.simulate import springs
from rotbeam_env.uq.probability import ProbabilityModel

__all__ = ["TARGETS", "check_targets", "probability_spec", "simulator_arguments"]

#: Simulator argument of each variable: ("sim", keyword of simulate) or ("law", law parameter).
TARGETS: dict[str, tuple[str, str]] = {
    "V1": ("sim", "k_v"),
    "V2": ("sim", "k_theta"),
    "V3": ("sim", "alpha"),
    "V4": ("law", "A"),
    "V5": ("law", "T0"),
    "V6": ("law", "psi0"),
}


def check_targets(law_name: str, names) -> None:
    """Every variable's target must exist: a law parameter of `law_name` or a simulate keyword."""
    law_cls = LAWS[law_name]
    for name in names:
        kind, target = TARGETS[name]
        if kind == "law" and target not in law_cls.param_names:
            raise ValueError(
                f"variable {name} ({target}) is not a parameter of law {law_name!r} "
                f"(its parameters: {', '.join(law_cls.param_names)})"
            )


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
        raise ValueError(
            f"law {law_name!r}: parameters {missing} are neither in law_fixed nor in the probability model"
        )
    return sim_args, law_args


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
