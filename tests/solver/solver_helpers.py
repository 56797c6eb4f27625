"""Shared helpers of the solver tests (test_integrator*.py, test_kernels*.py): configurations, the
relative error of a history, and the two kernel paths of one run.

Every expected value stays in the test modules (closed forms, scipy, invariants, another path);
these only build the cases and measure differences.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rotbeam_env.config import load_config

KANE = Path(__file__).resolve().parents[2] / "configs" / "kane.yaml"

#: configs/kane.yaml as the integrator tests use it: the moderate-rotation `full` energy, undamped (the file
#: itself runs the co-rotational energy with a trace of damping: tests/fem/test_corotational.py covers that)
KANE_FULL = ["model.strain=full", "damping.zeta=[0, 0]"]
#: The Kane, Ryan & Banerjee spin-up (omega_s [rad/s], t_s [s]).
SPINUP = {"omega_s": 6.0, "t_s": 15.0}
ELEMENTS = 6  # coarse but enough for bounded / diverging; mesh study in test_kane_full_model_stays_bounded


def rel_max(x, ref) -> float:
    """max |x - ref| / max |ref| over a history."""
    return float(np.max(np.abs(np.asarray(x) - ref)) / np.max(np.abs(ref)))


def rel_nanmax(x, ref) -> float:
    """rel_max ignoring NaN (the outputs of a failed sample after its failure)."""
    return float(np.nanmax(np.abs(np.asarray(x) - ref)) / np.nanmax(np.abs(ref)))


def paper(*overrides):
    """The paper's beam (configs/paper.yaml) with "SECTION.KEY=VALUE" overrides."""
    return load_config(overrides=list(overrides))


def kane(*overrides):
    """configs/kane.yaml with KANE_FULL, then `overrides`."""
    return load_config(KANE, [*KANE_FULL, *overrides])
