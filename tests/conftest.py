"""Shared test fixtures."""

from __future__ import annotations

import math

import pytest

from rotbeam_env.config import load_config, section_properties
from rotbeam_env.fem.model import build_model
from rotbeam_env.section.constants import direct_section

# ------------------------------------------------ finite-element helpers (test_element, test_model, test_frequencies)
# Every expected value in those modules is a closed form or an independent computation done in the tests
# (exact cantilever frequency equations, static beam formulas, Green-Lagrange strain energy, Southwell
# coefficients), never a number produced by the package itself.

# The paper's beam (docs/model.md, {0/0/0/0}): the box section of load_config() defaults.
PAPER = section_properties(load_config())
# Its Euler-Bernoulli counterpart: same EA, EI, rhoA; no shear flexibility, no rotary inertia.
EB = direct_section(EA=PAPER.EA, EI=PAPER.EI, GAs=math.inf, rhoA=PAPER.rhoA, rhoI=0.0, EI4=PAPER.EI4)


def cantilever(section, n_elem, *, L=1.0, R0=0.0, **kw):
    """Beam clamped at the root (rigid hub: u = v = theta = 0 at x = 0)."""
    return build_model(sections=section, length=L, hub_radius=R0, n_elem=n_elem, rigid_hub=True, **kw)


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


def both(monkeypatch, run):
    """(numpy result, compiled result) of run(), ROTBEAM_KERNEL set to numpy then numba."""
    monkeypatch.setenv("ROTBEAM_KERNEL", "numpy")
    ref = run()
    monkeypatch.setenv("ROTBEAM_KERNEL", "numba")
    return ref, run()
