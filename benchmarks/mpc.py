"""The linear MPC (agents.mpc) against LQR and the shapers: time per step, OSQP iterations, an evaluation table.

    python benchmarks/mpc.py [--episodes 64] [--seed 2000000] [--env ID] [--strain-limit 3e-5]

(a) Time of MPCPolicy.predict per env-step (median over the steps of a closed-loop evaluation,
    64 environments in one batch, so per env-step = per batch step / 64), and the OSQP iterations
    per solve, with and without the root-strain limit, warm ("previous") and cold starts.
(b) The product metrics of rotbeam_env.evaluate.evaluate (means over the episodes, held-out seeds
    seed + i) for lqr, zvd, the robust shapers zvdd / ei / si (agents.robust, range 1.6x about the
    nominal first frequency), the MPC without and with the strain limit, and the oracle MPC. The
    oracle needs each episode's plant: here a stand-in for the evaluator's side draws the same
    parameters (a vector env reset with the batch's seed, as evaluate does) and hands them to
    set_plant at every new batch.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from baselines import fmt  # the mean ± half-interval cell of benchmarks/baselines.py

from agents.mpc import MPCPolicy, OracleMPCPolicy  # noqa: E402
from agents.robust import EIPolicy, SIPolicy, ZVDDPolicy  # noqa: E402
from rotbeam_env.envs.config import load_env_config  # noqa: E402
from rotbeam_env.envs.registration import ENVS  # noqa: E402
from rotbeam_env.envs.vector_env import RotbeamVectorEnv  # noqa: E402
from rotbeam_env.evaluate import evaluate  # noqa: E402


class Timed:
    """A policy whose predict calls are timed (and, for an MPC, its OSQP iterations kept)."""

    def __init__(self, policy):
        self.policy, self.times, self.iterations = policy, [], []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        t = time.perf_counter()
        out = self.policy.predict(observation, state, episode_start, deterministic)
        self.times.append(time.perf_counter() - t)
        if hasattr(self.policy, "iterations"):
            self.iterations.append(np.asarray(self.policy.iterations).copy())
        return out


class WithPlant:
    """The evaluator's side for an oracle: at each new batch (every episode starting), the batch's
    episode parameters, drawn as evaluate draws them (a vector env reset with seed + b0)."""

    def __init__(self, policy, config, seed: int, batch: int):
        self.policy, self.config, self.seed, self.batch, self.b0 = policy, config, seed, batch, 0

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if episode_start is not None and np.all(episode_start):
            n = np.asarray(observation).reshape(-1, self.policy.obs_size).shape[0]
            _, info = RotbeamVectorEnv(num_envs=n, config=self.config).reset(seed=self.seed + self.b0)
            self.policy.set_plant(MPCPolicy.plant_parameters(self.config, info))
            self.b0 += self.batch
        return self.policy.predict(observation, state, episode_start, deterministic)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=2_000_000)
    default_env = next((k for k, v in ENVS.items() if v == "slew_flexible"), "rotbeam_env/SlewFlexible-v0")
    ap.add_argument("--env", default=default_env, help=f"env id (default {default_env}, the slew_flexible preset)")
    ap.add_argument("--strain-limit", type=float, default=3e-5, help="root strain allowable of the constrained MPC [-]")
    args = ap.parse_args(argv)
    cfg = load_env_config(ENVS[args.env])
    E, seed, lim = args.episodes, args.seed, args.strain_limit
    batch = min(E, 64)

    print(f"(a) MPC time per env-step and OSQP iterations, {args.env}, {E} episodes in batches of {batch}")
    print(
        "| MPC | warm start | per env-step, median [ms] | per batch step, median [ms] | evaluation [s] | iterations median / mean / max |"
    )
    print("|---|---|---|---|---|---|")
    for label, kw in (("no strain limit", {"strain_limit": None}), (f"strain <= {lim:g}", {"strain_limit": lim})):
        for warm in ("previous", "cold"):
            pol = Timed(MPCPolicy(cfg, warm=warm, **kw))
            t0 = time.perf_counter()
            evaluate(cfg, pol, E, seed, batch=batch, progress=False)
            wall = time.perf_counter() - t0
            it = np.concatenate(pol.iterations)
            med = float(np.median(pol.times))
            print(
                f"| {label} | {warm} | {1e3 * med / batch:.3f} | {1e3 * med:.1f} | {wall:.1f} | "
                f"{np.median(it):.0f} / {it.mean():.1f} / {it.max()} |",
                flush=True,
            )
    one = Timed(MPCPolicy(cfg, strain_limit=lim))
    evaluate(cfg, one, 2, seed, batch=1, progress=False)
    print(
        f"one environment (batch 1), strain limit: {1e3 * np.median(one.times):.3f} ms per step (median)\n", flush=True
    )

    print(f"(b) {args.env}: {E} episodes, seeds {seed}..{seed + E - 1}; mean ± 95 % half-width")
    print(
        "| policy | success | residual RMS [mm] | residual peak [mm] | peak tip [mm] | peak root strain [1e-6] | "
        "max peak root strain [1e-6] | final angle error [mrad] | evaluation [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    policies = [
        ("lqr", "lqr"),
        ("zvd", "zvd"),
        ("zvdd (1.6x)", ZVDDPolicy(cfg)),
        ("ei (1.6x)", EIPolicy(cfg)),
        ("si (1.6x, 5 %)", SIPolicy(cfg)),
        ("mpc, no strain limit", MPCPolicy(cfg, strain_limit=None)),
        (f"mpc, strain <= {lim:g}", MPCPolicy(cfg, strain_limit=lim)),
        (f"mpc-oracle, strain <= {lim:g}", WithPlant(OracleMPCPolicy(cfg, strain_limit=lim), cfg, seed, batch)),
    ]
    for label, pol in policies:
        t0 = time.perf_counter()
        res = evaluate(cfg, pol, E, seed, batch=batch, progress=False)
        s, c = res.summary(), res.counts()
        print(
            f"| {label} | {c['success']}/{c['episodes']} | {fmt(s, 'residual_rms', 1e3)} | {fmt(s, 'residual_peak', 1e3)} | "
            f"{fmt(s, 'peak_tip_deflection', 1e3)} | {fmt(s, 'peak_root_strain', 1e6)} | "
            f"{1e6 * np.nanmax(res.metrics['peak_root_strain']):.3g} | {fmt(s, 'final_angle_error', 1e3)} | "
            f"{time.perf_counter() - t0:.1f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
