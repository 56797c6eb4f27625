"""How a large batch is shared out over the cores: the thread count, GNU OpenMP's idle spin and
the helper threads.

Samples are independent, so a batch of at least PARALLEL_MIN_BATCH runs as one range of samples
per thread (`run`); each sample reads and writes only its own rows, so the numbers do not depend
on the way or the number of threads (tests/solver/test_kernels.py holds them equal bit for bit).

Settings, read from the environment when this module loads (and changeable at run time):

* ROTBEAM_THREADS: the threads a batch may use, a positive integer; by default the cores this
  process may run on (`os.sched_getaffinity`). The OpenMP ranges use at most numba's
  NUMBA_NUM_THREADS of them (numba launches that many and masks the rest out).
* ROTBEAM_SHARING: "auto" (numba's OpenMP threading layer where it loads, else helper threads),
  "pool" (helper threads) or "serial".
* ROTBEAM_SPIN_COUNT: the spins of GNU OpenMP's idle worker before it sleeps (default
  SPIN_COUNT); a GOMP_SPINCOUNT or OMP_WAIT_POLICY the user has set wins over both.
"""

from __future__ import annotations

import contextlib
import os
import threading
from concurrent.futures import ThreadPoolExecutor

from rotbeam_env.solver.compiled.jit import numba

#: Batches at least this large are shared out (`run`); below, one thread steps them.
PARALLEL_MIN_BATCH = 8

#: Default spins of GNU OpenMP's idle worker before it sleeps (GOMP_SPINCOUNT while the runtime
#: loads). The worker should spin through the caller's work between two batched steps (0.5 ms of
#: numpy at 64 envs) and sleep once the stepping stops: a sleeping worker wakes late (an empty
#: parallel region after 0.5 ms of other work took 47 us woken from sleep against 6 us spinning,
#: measured on a 2-core VM), and GNU's own default (300000) drew CPU steal on a shared host. The
#: time a spin takes depends on the machine (100000 spins were about 2-4 ms on that VM), hence
#: the override ROTBEAM_SPIN_COUNT.
SPIN_COUNT = 100000

#: The ways of sharing out a batch (`run`).
MODES = ("auto", "pool", "serial")


def _positive_int(name: str, text: str, minimum: int) -> int:
    """`text` of the environment variable `name` as an integer >= minimum, or a ValueError naming both."""
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or value < minimum:
        raise ValueError(f"{name} = {text!r} is not admissible: must be an integer >= {minimum}")
    return value


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the platform tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def threads_from_environment(environ=os.environ) -> int:
    """ROTBEAM_THREADS (a positive integer), else the available cores."""
    text = environ.get("ROTBEAM_THREADS")
    return available_cores() if text is None else _positive_int("ROTBEAM_THREADS", text, 1)


def spin_count_from_environment(environ=os.environ) -> int:
    """ROTBEAM_SPIN_COUNT (an integer >= 0), else SPIN_COUNT."""
    text = environ.get("ROTBEAM_SPIN_COUNT")
    return SPIN_COUNT if text is None else _positive_int("ROTBEAM_SPIN_COUNT", text, 0)


def _mode_from_environment(environ=os.environ) -> str:
    mode = environ.get("ROTBEAM_SHARING", "auto")
    if mode not in MODES:
        raise ValueError(f"ROTBEAM_SHARING = {mode!r} is not admissible: must be one of {', '.join(MODES)}")
    return mode


_threads = threads_from_environment()
#: How a batch is shared out, one of MODES (ROTBEAM_SHARING; tests and benchmarks set it).
MODE = _mode_from_environment()


def threads() -> int:
    """The threads a large batch is shared out over (ROTBEAM_THREADS, `set_threads`)."""
    return _threads


def set_threads(n: int | None) -> None:
    """Share a batch over n threads from now on (None: ROTBEAM_THREADS or the available cores)."""
    global _threads
    if n is None:
        _threads = threads_from_environment()
    elif isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"threads = {n!r} is not admissible: must be an integer >= 1 (or None: the default)")
    else:
        _threads = n


def openmp_threads() -> int:
    """The threads of an OpenMP launch: `threads()`, at most the NUMBA_NUM_THREADS numba launched."""
    return max(1, min(_threads, numba.config.NUMBA_NUM_THREADS)) if numba is not None else 1


@contextlib.contextmanager
def bounded_spin():
    """GOMP_SPINCOUNT = ROTBEAM_SPIN_COUNT (default SPIN_COUNT) while the OpenMP runtime loads, unless
    the user has set a wait policy or a spin count; removed again afterwards, so that runtimes
    loaded later, and child processes, do not see it.

    Measured with SPIN_COUNT on a 2-core VM, the 64-env benchmark, alternate runs: a passive wait
    gave 826x and 632x real time against 950x and 898x with this spin on the same minutes (on a
    quiet stretch, 963x against 1031-1152x for spin counts of 30000 to 3000000)."""
    if "OMP_WAIT_POLICY" in os.environ or "GOMP_SPINCOUNT" in os.environ:
        yield
        return
    os.environ["GOMP_SPINCOUNT"] = str(spin_count_from_environment())
    try:
        yield
    finally:
        os.environ.pop("GOMP_SPINCOUNT", None)


_omp = None  # (pid, usable) once this process has launched the OpenMP ranges
_team = None  # (pid, n): numba's thread count this module last set for the main thread
_pool = None  # (pid, workers, ThreadPoolExecutor) of the helper threads


def _omp_usable() -> bool:
    """Whether this process may share a batch by OpenMP: numba's OpenMP layer is the one that
    loads (its native threads wait on a futex, with no GIL to hand over; numba's work queue is
    not safe from several threads), and this process is not a fork of one that launched it (GNU
    OpenMP does not survive a fork)."""
    if _omp is None:
        return True  # not yet launched here: the first launch tells (`run`)
    return _omp[0] == os.getpid() and _omp[1]


def _helpers(workers: int) -> ThreadPoolExecutor:
    """The pool of workers - 1 helper threads of this process (a forked child inherits none)."""
    global _pool
    if _pool is None or _pool[0] != os.getpid() or _pool[1] != workers:
        if _pool is not None and _pool[0] == os.getpid():
            _pool[2].shutdown(wait=False)
        _pool = (os.getpid(), workers, ThreadPoolExecutor(workers - 1, thread_name_prefix="rotbeam-kernel"))
    return _pool[2]


def _set_team(n: int) -> None:
    """numba's thread count of the calling (main) thread set to n, the team of the next parallel
    launch (numba masks the other launched threads out, so they do not spin). Set only when it
    changes: a call costs about 4 us, a batched step some hundreds."""
    global _team
    if _team != (os.getpid(), n):
        numba.set_num_threads(n)
        _team = (os.getpid(), n)


def run(serial, ranges, args: tuple, B: int) -> None:
    """serial(*args, lo, hi) over the samples 0 <= b < B: on one thread, or, for a batch of at least
    PARALLEL_MIN_BATCH called from the main thread, as one range of samples per thread.

    `ranges(args, chunks, B)` is the OpenMP form (numba's parallel loop over `chunks` equal
    ranges); its idle worker spins a bounded time before it sleeps (`bounded_spin`). Where
    OpenMP is not usable (no OpenMP runtime; a child forked from a process that used it) the
    main thread steps the first range and helper threads the others; a helper thread needs the
    GIL at both ends of a step, and on a 2-core VM it woke 0.1-0.7 ms late each time. Measured
    there, 64 slender arms (SlewFlexible), alternate runs on quiet minutes with 0.7 ms of other
    work between steps: serial 2.92 ms, helper threads 3.15 ms, OpenMP spinning 2.04 ms. A
    caller that runs its own threads (simulate's chunks, a threaded dask worker) is left alone:
    its calls are serial."""
    global _omp
    workers = _threads
    if (
        B < PARALLEL_MIN_BATCH
        or workers < 2
        or MODE == "serial"
        or threading.current_thread() is not threading.main_thread()
    ):
        serial(*args, 0, B)
        return
    chunks = openmp_threads()
    if MODE != "pool" and chunks >= 2 and _omp_usable():
        if _omp is None:  # the first launch loads the OpenMP runtime, which reads its settings then
            with bounded_spin():
                _set_team(chunks)
                ranges(args, chunks, B)
            _omp = (os.getpid(), numba.threading_layer() == "omp")
        else:
            _set_team(chunks)
            ranges(args, chunks, B)
        return
    cuts = [B * i // workers for i in range(workers + 1)]
    helpers = [_helpers(workers).submit(serial, *args, lo, hi) for lo, hi in zip(cuts[1:-1], cuts[2:])]
    serial(*args, cuts[0], cuts[1])
    for f in helpers:
        f.result()
