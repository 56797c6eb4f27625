"""Shared test fixtures."""
from __future__ import annotations

import pytest

TINY_STUDY = """name: {name}
description: "tiny Eq. 39 study"
config: beam.yaml
law: eq39
law_params: {{psi0: 2.0, T0: 0.3}}
t_end: 0.4
dt_out: 0.01
samples: 6
seed: {seed}
level: 0.95
variables:
  V3: {{mean: 0.1, delta: 0.05}}
  V5: {{mean: 0.3, delta: 0.05}}
  V6: {{mean: 2.0, delta: 0.05}}
{extra}"""


@pytest.fixture
def tiny_study(tmp_path):
    """Factory of short Eq. 39 study files on a coarse (6-element) beam, in the schema of configs/studies."""

    def write(name="tiny", seed=3, extra=""):
        (tmp_path / "beam.yaml").write_text("beam:\n  elements: 6\n")
        path = tmp_path / f"{name}.yaml"
        path.write_text(TINY_STUDY.format(name=name, seed=seed, extra=extra))
        return path

    return write
