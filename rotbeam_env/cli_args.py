"""The K=V lists of the `rotbeam` command line (--set, --law-param) and its CONFIG positional.

`--set` and `--law-param` take several pairs each (nargs="+", action="extend"): a list takes every
argument up to the next option, so a config file goes before them. A CONFIG positional that looks
like K=V (a pair after another option, which argparse hands to the positional) and is not a file
is refused, and so are an item without '=' and a key given twice: each a UsageError naming the flag.
"""

from __future__ import annotations

import argparse
from pathlib import Path


class UsageError(ValueError):
    """A bad command-line value; reported without a traceback."""


def beam_arguments(p: argparse.ArgumentParser, lists: str = "--set") -> None:
    """Add the CONFIG positional and --set KEY=VALUE ... to a beam command's parser (`lists`: the K=V
    options of that command, for the help text)."""
    p.add_argument(
        "config",
        nargs="?",
        default=None,
        help=f"YAML beam config file (default: the paper's beam, configs/paper.yaml); give it before "
        f"{lists}: a K=V list takes every argument up to the next option",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        nargs="+",
        action="extend",
        default=[],
        metavar="KEY=VALUE",
        help="override config keys, e.g. --set beam.elements=40 beam.length=2 (repeatable)",
    )


def pairs(flag: str, items: list[str]) -> list[tuple[str, str]]:
    """(key, value) of K=V items; an item without '=' or a key given twice is a UsageError naming `flag`."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError(
                f"{flag} {item!r} is not of the form K=V (a config file goes before {flag}: "
                f"{flag} takes every argument up to the next option)"
            )
        if key in out:
            raise UsageError(f"{flag} {key} is given twice ({key}={out[key]} and {item}): give each key once")
        out[key] = value
    return list(out.items())


def law_params(items: list[str]) -> dict[str, float]:
    """--law-param K=V ... as {K: float(V)}."""
    out = {}
    for key, value in pairs("--law-param", items):
        try:
            out[key] = float(value)
        except ValueError:
            raise UsageError(f"--law-param {key} = {value!r} is not a number") from None
    return out


def beam_config(args) -> tuple[str | None, list[str]]:
    """(config file, --set overrides) of a beam command. A CONFIG positional that looks like K=V and
    is not a file is refused: it is a --set or --law-param item that argparse took for the config."""
    config = args.config
    if config is not None and "=" in config and not Path(config).exists():
        raise UsageError(
            f"CONFIG {config!r} looks like a K=V pair, not a config file: give config keys as "
            "--set KEY=VALUE ... and law parameters as --law-param K=V ... (each list takes every "
            "K=V that follows it)"
        )
    pairs("--set", args.overrides)
    return config, list(args.overrides)
