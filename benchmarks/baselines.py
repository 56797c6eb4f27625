"""Every baseline policy on every registered env: the reward-independent metrics as a Markdown table (docs/environments.md).

    python benchmarks/baselines.py [--episodes 64] [--seed 2000000] [--policy PATH ...] [--env ID ...]

Held-out seeds (episode i has seed S + i; training uses small seeds, its evaluation 1000000+).
Means with 95 % Student-t intervals over the non-diverged episodes; success = final angle error
< 1e-3 rad and final rate error < 1e-3 rad/s.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rotbeam_env.envs.registration import ENVS  # noqa: E402
from rotbeam_env.evaluate import evaluate  # noqa: E402

POLICIES = {
    "rotbeam_env/Eq38-v0": ["eq38"],  # lqr tracks the slew (cycloidal) reference
    "rotbeam_env/Slew-v0": ["eq39", "cycloidal", "bangbang", "zv", "zvd", "lqr"],
    "rotbeam_env/SlewFlexible-v2": ["eq39", "cycloidal", "bangbang", "zv", "zvd", "zvdd", "ei", "lqr", "mpc"],
}


def fmt(s: dict, key: str, scale: float = 1.0) -> str:
    m = s[key]
    return f"{m['mean'] * scale:.3g} ± {(m['ci_high'] - m['mean']) * scale:.2g}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=2_000_000)
    ap.add_argument("--env", action="append", default=None, help="env id (repeatable; default: all)")
    ap.add_argument(
        "--policy", action="append", default=[], help="extra policy: a name or a saved model path (repeatable)"
    )
    args = ap.parse_args(argv)
    print(
        "| env | policy | success | residual RMS [mm] | residual peak [mm] | peak tip [mm] | peak root strain [1e-6] | final angle error [mrad] | final rate error [mrad/s] | diverged |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for env_id in args.env or list(ENVS):
        for policy in POLICIES[env_id] + args.policy:
            t0 = time.perf_counter()
            try:
                res = evaluate(env_id, policy, args.episodes, args.seed, progress=False)
            except ValueError as err:
                print(f"| {env_id.split('/')[-1]} | {policy} | not applicable: {err} |||||||| ")
                continue
            s = res.summary()
            c = s["counts"]
            print(
                f"| {env_id.split('/')[-1]} | {Path(policy).name if '/' in policy else policy} | {c['success']}/{c['episodes']} | "
                f"{fmt(s, 'residual_rms', 1e3)} | {fmt(s, 'residual_peak', 1e3)} | {fmt(s, 'peak_tip_deflection', 1e3)} | "
                f"{fmt(s, 'peak_root_strain', 1e6)} | {fmt(s, 'final_angle_error', 1e3)} | {fmt(s, 'final_rate_error', 1e3)} | "
                f"{c['diverged']} |",
                flush=True,
            )
            print(f"  ({policy} on {env_id}: {time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
