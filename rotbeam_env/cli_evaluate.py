"""The evaluate command of `rotbeam`: a policy run for many episodes of a registered environment, each
metric's mean reported with its 95 % confidence interval, and its parser.

It runs rotbeam_env.evaluate (policies by name from rotbeam_env.policy_registry); rotbeam_env.cli
assembles it with the beam commands (rotbeam_env.cli_beam) and the study commands
(rotbeam_env.cli_studies).
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings

from rotbeam_env.cli_args import UsageError

__all__ = ["add_parser", "cmd_evaluate"]


def cmd_evaluate(args) -> int:
    from rotbeam_env.envs.registration import ENVS

    if args.list_policies:
        from rotbeam_env.policy_registry import list_policies

        for name, desc in list_policies():
            print(f"{name}  {desc}" if desc else name)
        return 0
    missing = [
        flag
        for flag, v in (
            ("--env", args.env),
            ("--policy", args.policy),
            ("--episodes", args.episodes),
            ("--seed", args.seed),
        )
        if v is None
    ]
    if missing:
        raise UsageError(f"evaluate: {', '.join(missing)} required (or --list-policies)")
    from rotbeam_env.evaluate import evaluate
    from rotbeam_env.policy_registry import PolicyEnvWarning

    if args.env not in ENVS:
        raise UsageError(f"--env {args.env!r} is unknown; registered ids: {', '.join(ENVS)}")
    if args.episodes < 1:
        raise UsageError(f"--episodes = {args.episodes} is not admissible: must be an integer >= 1")
    if args.batch < 1:
        raise UsageError(f"--batch = {args.batch} is not admissible: must be an integer >= 1")
    if args.seed < 0:
        raise UsageError(f"--seed = {args.seed} is not admissible: must be an integer >= 0")
    with warnings.catch_warnings(record=True) as caught:  # a bad policy name or path fails before any episode
        warnings.simplefilter("always", PolicyEnvWarning)
        res = evaluate(args.env, args.policy, args.episodes, args.seed, batch=args.batch, progress=None)
    for w in caught:
        if issubclass(w.category, PolicyEnvWarning):
            print(f"rotbeam: warning: {w.message}", file=sys.stderr)
        else:  # not ours: as Python shows it
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    written = res.save(args.out) if args.out else []
    if args.json:
        print(json.dumps(res.to_json()))
        return 0
    print(res.table())
    print(f"{res.episodes} episodes in {res.wall_s:.1f} s (batches of {min(args.batch, args.episodes)})")
    for path in written:
        print(f"wrote {path}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the evaluate subcommand to the subparsers `sub`."""
    ev = sub.add_parser(
        "evaluate",
        help="run a policy for many episodes of an environment: metrics with 95 %% intervals",
        description="Run a policy for N episodes of a registered environment (episode i seeded S + i, "
        "stepped B at a time) and report each metric's mean with its 95 %% confidence interval "
        "(Student t, over the non-diverged episodes). Policies: rotbeam evaluate --list-policies.",
    )
    ev.add_argument(
        "--list-policies", action="store_true", help="list the registered policies, one a line, name first, and exit"
    )
    ev.add_argument("--env", metavar="ID", help="registered environment id, e.g. rotbeam_env/SlewFlexible-v2")
    ev.add_argument(
        "--policy",
        metavar="NAME_OR_PATH",
        help="a registered policy (rule laws eq38, eq39, cycloidal, bangbang, zv, zvd; the baseline lqr; "
        "shipped learned ones such as slew-flexible-ppo: see --list-policies) or the path of a saved "
        "run folder written by rotbeam train",
    )
    ev.add_argument("--episodes", type=int, metavar="N", help="number of episodes (episode i is seeded S + i)")
    ev.add_argument("--seed", type=int, metavar="S", help="seed of episode 0")
    ev.add_argument(
        "--batch",
        type=int,
        default=64,
        metavar="B",
        help="episodes stepped together (default 64; results do not depend on it)",
    )
    ev.add_argument(
        "--out", default=None, metavar="DIR", help="write metrics.json, episodes.npz and tip_bands.png into DIR"
    )
    ev.add_argument(
        "--json",
        action="store_true",
        help="print JSON: per metric mean, ci_low, ci_high (Student t, non-diverged episodes); counts, env, policy, seed",
    )
    ev.set_defaults(func=cmd_evaluate)
