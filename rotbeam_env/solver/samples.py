"""Replacing samples of a running Stepper by new plants at rest (the resets of a vector environment)."""

from __future__ import annotations

import numpy as np

from rotbeam_env.fem.modal import ModalSystem
from rotbeam_env.fem.model import BeamModel
from rotbeam_env.solver.state import StepperState

#: The per-sample arrays of a model (S = B sections) that a reset rewrites
MODEL_ARRAYS = ("M", "K0", "G", "rhoA", "strain_map")
SECTION_CONSTANTS = ("EA", "EI", "EI4", "GA", "GI")


def replace_model_rows(model: BeamModel, idx, new: BeamModel, B: int) -> None:
    """The sections of samples idx of a per-sample model (S = B) set to those of `new`, in place."""
    if model.S != B:
        raise ValueError(f"reset_samples: a per-sample model needs a Stepper model with S = B = {B} sections")
    for name in MODEL_ARRAYS:
        getattr(model, name)[idx] = getattr(new, name)
    if model.rotary_mass is not None:  # (the co-rotational model's, with the sample's own J_p)
        model.rotary_mass[idx] = new.rotary_mass
    for mine, part in zip(model.loads, new.loads):
        mine[idx] = part
    for name in SECTION_CONSTANTS:
        getattr(model.constants, name)[idx] = getattr(new.constants, name)


def replace_plants(
    system: ModalSystem, model: BeamModel, idx, new_system: ModalSystem, new_model: BeamModel | None, B: int
) -> None:
    """Samples idx of a modal system (and of a per-sample model, given `new_model`) set to the new
    plants' (len(idx) samples), in place."""
    for mine, new in zip(system, new_system):
        mine[idx] = new
    if new_model is not None:
        replace_model_rows(model, idx, new_model, B)


def reset_state(state: StepperState, idx, g1: np.ndarray) -> None:
    """Samples idx at rest, with the hub at rest (rho = 0: no rotation terms, f_nl(0) = 0; nothing
    to extrapolate), clean records and no chord matrix; g1 (len(idx), k) their low modes' g - 1."""
    state.low.reset(idx, g1)
    state.modal.reset(idx)
    state.records.reset(idx)
    state.chord.reset(idx)
    state.history.reset(idx)
    state.hub.reset(idx)
    state.stats.reset(idx)
