"""numba's just-in-time compilation as the kernels use it: the decorator, its fast-math flags, and
the guard that drops stale cached machine code.

Every compiled module of the package (`solver.compiled.*`, `envs.kernels`) decorates its kernels
with `jit`. Where numba is missing (`AVAILABLE` false) `jit` returns the plain Python function and
the numpy reference path runs instead.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

try:  # numba is a dependency; the numpy path remains for platforms without it
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover
    numba = None
    AVAILABLE = False


#: LLVM may reassociate sums (so that the dot products vectorise) and fuse multiply-adds; it may
#: not assume finite values: the step tests for NaN and inf to flag diverging samples.
FASTMATH = {"reassoc", "contract", "nsz"}


#: The kernels' source files, fingerprinted together by `guard_cache`.
KERNEL_SOURCES = (
    "solver/compiled/strain.py",
    "solver/compiled/corotational.py",
    "solver/compiled/model.py",
    "solver/compiled/propagator.py",
    "solver/compiled/lu.py",
    "solver/compiled/step.py",
    "solver/compiled/dense.py",
    "envs/kernels.py",
)


def guard_cache(root: Path | None = None) -> None:
    """Delete the kernels' cached machine code when any of their sources has changed.

    numba keys a cached function by its own source file only, so a cached step kernel would keep
    running its compiled copy of a helper from another file after the helper has changed (numba's
    documented limitation: callees in other files are not tracked). The sources are fingerprinted
    together; on a new fingerprint the cache files (`*.nbi`, `*.nbc`) beside every kernel source go,
    before any is loaded. `root` is the package folder (tests pass a scratch one). Where the package
    is read-only, numba caches elsewhere and the installed sources cannot change anyway."""
    root = Path(__file__).resolve().parents[2] if root is None else root
    sources = [root / name for name in KERNEL_SOURCES]
    try:
        digest = hashlib.sha256(b"".join(f.read_bytes() for f in sources)).hexdigest()
        stamp = root / "__pycache__" / "rotbeam_kernels.fingerprint"
        if stamp.exists() and stamp.read_text() == digest:
            return
        for cache in sorted({f.parent / "__pycache__" for f in sources}):
            for f in cache.glob("*.nb[ic]") if cache.exists() else ():
                f.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{stamp.name}.{os.getpid()}.tmp")
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError:
        pass


if AVAILABLE:
    guard_cache()


def jit(inline: bool = False):
    """numba.njit, cached on disk (the first call on a machine compiles, about 45 s for the step),
    GIL released; the plain Python function where numba is missing. `inline`: inlined into its
    callers by numba itself: the small helpers of the point loops, whose row views cost a
    reference count each when called, and rho, the norms and the LU solve of the Newton loop,
    whose calls pass up to twenty arrays (serial kernel, with `_dot` vectorised: SlewFlexible
    -7 %, the paper beam -21 %, measured; the first compilation takes 35 s longer)."""

    def wrap(f):
        if not AVAILABLE:
            return f
        return numba.njit(
            cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH, inline="always" if inline else "never"
        )(f)

    return wrap
