"""`rotbeam` command line: modes, simulate, campbell, study, sensitivity, report, evaluate (and the
commands of installed plugins, entry-point group rotbeam_env.commands: `train` from agents).

Every command takes --help. modes, simulate and campbell take an optional beam CONFIG file and
--set KEY=VALUE ... overrides; study and sensitivity take a study name or file; evaluate an env id.

The commands live in rotbeam_env.cli_beam (modes, simulate, campbell), rotbeam_env.cli_studies
(study, sensitivity, report) and rotbeam_env.cli_evaluate (evaluate); this module assembles their
parsers with the plugins' and runs the chosen one, reporting bad input without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from importlib import metadata

from rotbeam_env import cli_beam, cli_evaluate, cli_studies
from rotbeam_env.cli_args import UsageError
from rotbeam_env.config import ConfigError

#: Entry-point group of plugin subcommands: each a callable(subparsers) adding its parser (agents: train).
COMMANDS_GROUP = "rotbeam_env.commands"


def _plugin_commands(sub) -> None:
    """Subcommands of installed packages (entry-point group rotbeam_env.commands)."""
    seen = set()
    for ep in metadata.entry_points(group=COMMANDS_GROUP):
        if ep.name in seen:
            continue
        seen.add(ep.name)
        try:
            ep.load()(sub)
        except Exception as exc:  # a broken plugin must not take the other commands down
            print(
                f"rotbeam: warning: command {ep.name!r} ({ep.value}) is not available: {type(exc).__name__}: {exc}",
                file=sys.stderr,
            )


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="rotbeam",
        description="Rotating non-linear thin-walled composite beam (Piovan & Sampaio): "
        "modal analysis, transient simulation under a hub law, Campbell diagrams, the paper's "
        "uncertainty studies, and policies evaluated (and trained) on the Gymnasium environments. "
        "SI units.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    cli_beam.add_parsers(sub)
    cli_studies.add_parsers(sub)
    cli_evaluate.add_parser(sub)
    _plugin_commands(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, UsageError, ValueError) as err:
        print(f"rotbeam: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
