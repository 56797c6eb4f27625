"""Which path steps a Stepper: the numpy reference or the compiled kernels (numba).

The one module of the numpy side that reaches into `solver.compiled`: it makes a Stepper's
compiled stepper (`compiled.bridge.CompiledStepper`) and answers what the rest of the package
asks about the compiled path (enabled, loaded, cached, the threads a batch is shared out over).
"""

from __future__ import annotations

import os
import sys

from rotbeam_env.solver.compiled import bridge, sharing, step
from rotbeam_env.solver.compiled.jit import AVAILABLE

#: Stepper.kernel's values
KERNELS = ("auto", "numba", "numpy")

_NOTICE_GIVEN = False  # the first-compilation notice is printed once per process


def compiled_enabled() -> bool:
    """Whether the compiled kernels are used by default (numba importable and ROTBEAM_KERNEL != 'numpy')."""
    return AVAILABLE and os.environ.get("ROTBEAM_KERNEL", "numba").lower() != "numpy"


def compiled_loaded() -> bool:
    """Whether the compiled step's machine code is loaded in this process (its first call compiles
    or loads it from the disk cache)."""
    return AVAILABLE and bool(step.step_serial.signatures)


def compiled_cached() -> bool:
    """Whether machine code of the compiled step is on disk (False: the first call compiles, about 45 s)."""
    return step.cached()


def threads() -> int:
    """The threads a large batch is shared out over (ROTBEAM_THREADS, else the cores this process may use)."""
    return sharing.threads()


def use_compiled(kernel: str, model=None) -> bool:
    """Whether a Stepper with `kernel` ("auto", "numba" or "numpy") on `model` takes the compiled path;
    prints a notice on a terminal before the first compilation on this machine. Every model runs on
    both paths (`model` is accepted for the callers' sake; no model needs the numpy path)."""
    global _NOTICE_GIVEN
    if kernel not in KERNELS:
        raise ValueError(f"Stepper.kernel: {kernel!r} is not one of 'auto', 'numba', 'numpy'")
    if kernel == "numba" and not AVAILABLE:
        raise ValueError("Stepper.kernel: 'numba' asked for, but numba is not importable")
    use = kernel == "numba" or (kernel == "auto" and compiled_enabled())
    if use and not _NOTICE_GIVEN and sys.stderr.isatty() and not compiled_cached():
        print(
            "rotbeam_env: compiling the integrator's kernels (first run on this machine: about a minute; "
            "cached afterwards)",
            file=sys.stderr,
            flush=True,
        )
        _NOTICE_GIVEN = True
    return use


def compiled_stepper(stepper, required: bool = False) -> bridge.CompiledStepper:
    """The compiled stepper of a Stepper (its model, system, propagators, dense output and tolerances);
    `required`: asked for explicitly (Stepper.compiled = True), so numba must be importable."""
    if required and not AVAILABLE:
        raise ValueError("Stepper.compiled: True asked for, but numba is not importable")
    return bridge.CompiledStepper(
        stepper.model,
        stepper.system,
        stepper.props,
        stepper.dense,
        max_fixed_point=stepper.max_fixed_point,
        rtol=stepper.rtol,
        max_newton=stepper.max_newton,
        rebasing=stepper.rebasing,
    )
