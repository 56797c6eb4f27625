"""Benchmark: the Fig. 4 study end to end (sampling, 400 simulations, statistics, plots).

Prints the wall time (target 15 s on the 2-core machine) and the ratio to 400 sequential scipy
Radau runs (rtol 1e-4, analytic Jacobian), estimated from `--radau-runs` measured ones. Run:
    python benchmarks/study.py [--radau-runs 1]
"""

from __future__ import annotations

import argparse
import statistics as st
import tempfile
import time

import numpy as np

from rotbeam_env.config import load_config
from rotbeam_env.laws import make_law
from rotbeam_env.reference import radau
from rotbeam_env.uq.study import load_study, run_study


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radau-runs", type=int, default=1)
    args = ap.parse_args()
    spec = load_study("fig4")
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        meta = run_study(spec, out_dir=out)
        wall = time.perf_counter() - t0
    cfg = load_config(None)
    t = spec.dt_out * np.arange(int(round(spec.t_end / spec.dt_out)) + 1)
    walls = []
    for _ in range(args.radau_runs):
        t1 = time.perf_counter()
        radau(cfg, make_law(spec.law, **spec.law_params), spec.t_end, t, rtol=1e-4, atol_q=1e-10, atol_v=1e-7)
        walls.append(time.perf_counter() - t1)
    est = spec.samples * st.median(walls)
    print(
        f"Fig. 4 study, {spec.samples} samples, {spec.t_end:g} s each: {wall:.1f} s wall end to end "
        f"(target <= 15 s), {meta['failures']} failed"
    )
    print(
        f"  400 sequential Radau runs (rtol 1e-4), estimated from {args.radau_runs}: {est:.0f} s; ratio {est / wall:.0f}"
    )


if __name__ == "__main__":
    main()
