"""The configuration files shipped with the package (`configs/` of the repository).

In a wheel they are package data of `rotbeam_env.configs` (setuptools maps the repository's
top-level `configs/` folder there); in a source tree without an install they are read from that
folder directly. Either way `configs()` is a real directory, so that a config file can name
another one relative to itself (a study names its beam file).
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path


@cache
def configs() -> Path:
    """The folder of the shipped configs (paper.yaml, envs/, studies/, agents/)."""
    try:
        root = Path(str(resources.files("rotbeam_env.configs")))
    except ModuleNotFoundError:  # a source tree on sys.path, not installed
        root = Path(__file__).resolve().parent.parent / "configs"
    return root


def config_path(*parts: str) -> Path:
    """A path inside the shipped configs, e.g. config_path("envs", "slew.yaml")."""
    return configs().joinpath(*parts)
