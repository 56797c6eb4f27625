"""Benchmark: environment steps per second and real-time factors of every registered env.

For each id (or --env ID):
  (a) one environment, gym.make(id), random actions at 0.3 of the range, --steps steps;
  (b) 64 environments batched, gym.make_vec(id, num_envs=64, vectorization_mode="vector_entry_point"),
      --steps steps of the batch: aggregate real-time factor over all 64 episodes, on all the
      threads the solver may use ((b), ROTBEAM_THREADS or the available cores) and on one
      ((b1)): the ratio (b) / (b1) is the scaling over the cores;
  (c) 64 single environments (gym.make) stepped one after the other in this process, fewer steps:
      the ratio (b) / (c) is what batching buys per environment step;
  (d) one environment on the numpy path (ROTBEAM_KERNEL=numpy): the ratio (a) / (d) is what the
      compiled step (rotbeam_env.solver.compiled.step) buys;
  (e) with --numpy-batched, (b) on the numpy path: the ratio (b) / (e) is what the compiled step
      buys a batch.
"(b) kernel" is the share of (b)'s wall time spent in the compiled step (rotbeam_env.solver.compiled.step.step,
timed in one more run); the rest is the env's numpy side and the resets. "(b) steal" is the share
of the machine's CPU time the hypervisor took during (b) (/proc/stat): on a shared VM it is what
makes the batched figure vary by 2x from minute to minute.
--sharing: (b) again with the batch shared out by helper threads instead of OpenMP
(sharing.MODE = "pool"), alternately, and the ratio (the OpenMP sharing's gain).
Episodes that end are reset inside the timed loop (as in training). Real-time factor = simulated
seconds (config.control.dt per step) / wall seconds. Medians of --repeats. Targets: on
SlewFlexible-v0 one env >= 50x real time, 64 batched envs >= 1000x real time aggregate. Run:
    python benchmarks/env.py [--steps 400] [--repeats 3] [--env ID] [--quick] [--sharing] [--numpy-batched]
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import rotbeam_env  # noqa: F401  (registers the ids)
from rotbeam_env.envs.registration import ENVS
from rotbeam_env.solver.compiled import sharing
from rotbeam_env.solver.compiled import step as kernels

N_BATCH, SCALE = 64, 0.3
TARGETS = {"rotbeam_env/SlewFlexible-v0": (50.0, 1000.0)}  # (one env, 64 batched aggregate) real-time factors


def cpu_jiffies():
    """(all, steal) CPU time of the machine so far, in clock ticks (Linux /proc/stat), or None.

    Steal is the time the hypervisor ran something else on this VM's vCPUs; a batched step needs
    both vCPUs at once, so its real-time factor falls with it. Printed with (b) so that a reader
    can tell a busy host from a slow program."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return sum(v[:8]), (v[7] if len(v) > 7 else 0)


def steal_share(before, after) -> float:
    """The share of the machine's CPU time taken as steal between two cpu_jiffies() (NaN: unknown)."""
    if before is None or after is None or after[0] <= before[0]:
        return float("nan")
    return (after[1] - before[1]) / (after[0] - before[0])


def median_wall(fn, repeats):
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls)


@contextlib.contextmanager
def kernel(name):
    """Steppers built inside use the given path ('numba' or 'numpy')."""
    old = os.environ.get("ROTBEAM_KERNEL")
    os.environ["ROTBEAM_KERNEL"] = name
    try:
        yield
    finally:
        if old is None:
            del os.environ["ROTBEAM_KERNEL"]
        else:
            os.environ["ROTBEAM_KERNEL"] = old


def bench_single(env_id, steps, repeats, rng, path="numba"):
    with kernel(path):
        env = gym.make(env_id)
    env.reset(seed=0)
    actions = SCALE * rng.uniform(-1.0, 1.0, (steps, 1)).astype(np.float32)
    env.step(actions[0])  # warm-up

    def run():
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()

    wall = median_wall(run, repeats)
    dt = env.unwrapped.config.control.dt
    env.close()
    return steps / wall, steps * dt / wall, dt


def bench_batched(env_id, steps, repeats, rng, threads=None, path="numba"):
    """(b) on `threads` threads (None: the solver's default), on the compiled path or the numpy one."""
    sharing.set_threads(threads)
    try:
        return _bench_batched(env_id, steps, repeats, rng, path)
    finally:
        sharing.set_threads(None)


def _bench_batched(env_id, steps, repeats, rng, path):
    with kernel(path):
        envs = gym.make_vec(env_id, num_envs=N_BATCH, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    actions = SCALE * rng.uniform(-1.0, 1.0, (steps, N_BATCH, 1)).astype(np.float32)
    envs.step(actions[0])  # warm-up

    def run():
        for a in actions:
            envs.step(a)  # NEXT_STEP autoreset: ended episodes reset inside step

    j0 = cpu_jiffies()
    wall = median_wall(run, repeats)
    steal = steal_share(j0, cpu_jiffies())
    # one more run with the compiled step timed inside: its share of the batched step
    spent = [0.0]
    real = kernels.step

    def timed(*args, **kw):
        t0 = time.perf_counter()
        real(*args, **kw)
        spent[0] += time.perf_counter() - t0

    kernels.step = timed
    try:
        t0 = time.perf_counter()
        run()
        share = spent[0] / (time.perf_counter() - t0)
    finally:
        kernels.step = real
    dt = envs.unwrapped.config.control.dt
    envs.close()
    return N_BATCH * steps / wall, N_BATCH * steps * dt / wall, share, steal


def bench_loop(env_id, steps, repeats, rng):
    envs = [gym.make(env_id) for _ in range(N_BATCH)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    actions = SCALE * rng.uniform(-1.0, 1.0, (steps, N_BATCH, 1)).astype(np.float32)
    for e, a in zip(envs, actions[0]):
        e.step(a)  # warm-up

    def run():
        for row in actions:
            for e, a in zip(envs, row):
                _, _, term, trunc, _ = e.step(a)
                if term or trunc:
                    e.reset()

    wall = median_wall(run, repeats)
    dt = envs[0].unwrapped.config.control.dt
    for e in envs:
        e.close()
    return N_BATCH * steps / wall, N_BATCH * steps * dt / wall


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=400, help="steps of (a) and (b); (c) takes a tenth (>= 5)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--env", choices=list(ENVS), default=None, help="one id only (default: every registered id)")
    ap.add_argument("--quick", action="store_true", help="--steps 60 --repeats 2")
    ap.add_argument(
        "--sharing", action="store_true", help="also (b) with helper threads instead of OpenMP, alternately: the ratio"
    )
    ap.add_argument(
        "--numpy-batched", action="store_true", help="also (e): (b) on the numpy path, and the ratio (b) / (e)"
    )
    args = ap.parse_args()
    if args.quick:
        args.steps, args.repeats = 60, 2
    ids = [args.env] if args.env else list(ENVS)
    loop_steps = max(5, args.steps // 10)
    print(
        f"rotbeam_env env benchmark: actions uniform in +-{SCALE} of the range, "
        f"(a) {args.steps} steps, (b) {N_BATCH} envs x {args.steps} steps, (c) {N_BATCH} single envs x {loop_steps} steps, "
        f"medians of {args.repeats}"
    )
    print(f"(b) on {sharing.threads()} threads (ROTBEAM_THREADS or the available cores), (b1) on one")
    head = (
        f"{'env':30s} {'dt[s]':>6s} {'(a) steps/s':>12s} {'(a) RT':>8s} {'(b) steps/s':>12s} {'(b) RT agg':>11s} "
        f"{'(b1) RT agg':>11s} {'(b)/(b1)':>8s} {'(b) kernel':>10s} {'(b) steal':>9s} {'(c) steps/s':>12s} {'(c) RT agg':>11s} {'(b)/(c)':>8s} {'(d) RT':>7s} {'(a)/(d)':>8s}"
    )
    print(head)
    print("-" * len(head))
    rows = []
    for env_id in ids:
        rng = np.random.default_rng(0)
        sa, rta, dt = bench_single(env_id, args.steps, args.repeats, rng)
        same = copy.deepcopy(rng)  # (b1): the actions of (b)
        sb, rtb, share, steal = bench_batched(env_id, args.steps, args.repeats, rng)
        _, rtb1, _, _ = bench_batched(env_id, args.steps, args.repeats, same, threads=1)
        sc, rtc = bench_loop(env_id, loop_steps, args.repeats, rng)
        sd, rtd, _ = bench_single(env_id, loop_steps * 2, args.repeats, rng, path="numpy")
        rows.append((env_id, rta, rtb, steal))
        numpy_batched = ""
        if args.numpy_batched:
            _, rte, _, _ = bench_batched(env_id, loop_steps * 2, args.repeats, rng, path="numpy")
            numpy_batched = f"   (e) RT agg {rte:.0f}  (b)/(e) {rtb / rte:.1f}"
        print(
            f"{env_id:30s} {dt:6.3f} {sa:12.0f} {rta:8.1f} {sb:12.0f} {rtb:11.0f} {rtb1:11.0f} {rtb / rtb1:8.2f} {share:10.0%} {steal:9.0%} {sc:12.0f} {rtc:11.1f} {sb / sc:8.1f} "
            f"{rtd:7.1f} {sa / sd:8.1f}" + numpy_batched,
            flush=True,
        )
    if args.sharing:
        print(
            f"\n(b) by how the batch is shared out, alternately, {args.repeats} runs each (aggregate real-time factors):"
        )
        for env_id in ids:
            got = {"auto": [], "pool": []}
            for _ in range(args.repeats):
                for mode in got:
                    sharing.MODE = mode
                    got[mode].append(bench_batched(env_id, args.steps, 1, np.random.default_rng(0))[1])
            sharing.MODE = "auto"
            a, p = statistics.median(got["auto"]), statistics.median(got["pool"])
            print(f"{env_id:30s} OpenMP {a:7.0f}x  helper threads {p:7.0f}x  ratio {a / p:5.2f}", flush=True)
    print()
    for env_id, rta, rtb, steal in rows:
        if env_id in TARGETS:
            ta, tb = TARGETS[env_id]
            print(
                f"targets on {env_id}: one env >= {ta:g}x real time: {rta:.1f}x ({'met' if rta >= ta else 'NOT met'}); "
                f"{N_BATCH} batched envs >= {tb:g}x aggregate: {rtb:.0f}x ({'met' if rtb >= tb else 'NOT met'})"
                + (f"; the host took {steal:.0%} of the CPU as steal during (b)" if steal > 0.02 else "")
            )


if __name__ == "__main__":
    main()
