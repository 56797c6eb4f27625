"""The `rotbeam train` subcommand, added to the rotbeam command line through the entry-point group
rotbeam_env.commands (pyproject.toml), so that rotbeam_env never imports agents.

Only argparse is imported here: the training code (agents.train) and the RL stack are imported
when the command runs.
"""

from __future__ import annotations

import argparse
import json
import sys


def add_train_command(subparsers) -> None:
    """Add `train` to the rotbeam subparsers (the rotbeam_env.commands entry point)."""
    tr = subparsers.add_parser(
        "train",
        help="train a Stable-Baselines3 agent (PPO, SAC or RecurrentPPO) on an environment (needs the rl extra)",
        description="Train a Stable-Baselines3 agent on the natively vectorised env. Hyperparameters come from "
        "configs/agents/ALGO.yml (rl-zoo3 layout, one mapping per env id) or --config. Writes into OUT: model.zip "
        "(the best model on held-out seeds), vecnormalize.pkl, run.yaml (algo, env id, env config, "
        "hyperparameters, seed), train.json, checkpoints/, tb/ (tensorboard), eval/. An interrupted run resumes "
        "from its last checkpoint in OUT unless --restart. Needs the rl extra: pip install 'rotbeam-env[rl]'.",
    )
    tr.add_argument(
        "--algo",
        required=True,
        choices=["ppo", "sac", "recurrentppo"],
        help="the algorithm: ppo, sac or recurrentppo (an LSTM policy, sb3-contrib)",
    )
    tr.add_argument("--env", required=True, metavar="ID", help="registered env id, e.g. rotbeam_env/SlewFlexible-v1")
    tr.add_argument(
        "--config",
        default=None,
        metavar="FILE",
        help="hyperparameter YAML in the rl-zoo3 layout (default configs/agents/ALGO.yml)",
    )
    tr.add_argument(
        "--timesteps",
        type=int,
        default=None,
        metavar="N",
        help="total environment steps (default: n_timesteps of the hyperparameters)",
    )
    tr.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="training seed (default 0; held-out evaluation seeds start at 1000000)",
    )
    tr.add_argument("--out", default=None, metavar="DIR", help="run folder (default runs/ENV_ALGO_sSEED)")
    tr.add_argument(
        "--n-envs",
        type=int,
        default=None,
        metavar="N",
        help="environments stepped together (default: n_envs of the hyperparameters)",
    )
    tr.add_argument(
        "--eval-episodes", type=int, default=32, metavar="N", help="held-out episodes per evaluation (default 32)"
    )
    tr.add_argument(
        "--threads", type=int, default=None, metavar="N", help="torch threads (default: torch's; 1 on a shared machine)"
    )
    tr.add_argument("--restart", action="store_true", help="ignore the checkpoints in OUT and start again")
    tr.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=None, help="progress bar (default: on a terminal)"
    )
    tr.set_defaults(func=cmd_train)


def cmd_train(args) -> int:
    """Run `rotbeam train`; errors are ValueErrors (TrainingError), reported by rotbeam in one line."""
    from .train import TrainingError, load_hyperparams, train

    out = args.out or f"runs/{args.env.split('/')[-1]}_{args.algo}_s{args.seed}"
    try:
        load_hyperparams(args.algo, args.env, args.config)  # validate before building anything
        summary = train(
            args.algo,
            args.env,
            timesteps=args.timesteps,
            seed=args.seed,
            out=out,
            config=args.config,
            progress=sys.stderr.isatty() if args.progress is None else args.progress,
            resume=not args.restart,
            n_envs=args.n_envs,
            eval_episodes=args.eval_episodes,
            threads=args.threads,
        )
    except ImportError as err:  # the RL stack is the optional rl extra
        raise TrainingError(
            f"training needs the rl extra: pip install torch, then pip install 'rotbeam-env[rl]' ({err})"
        ) from None
    print(json.dumps({"out": str(out), **summary}))
    return 0
