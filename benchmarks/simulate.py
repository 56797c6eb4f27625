"""Benchmark: the paper's Eq. 38 case several ways in one process.

1. this integrator, one sample (mean model);
2. this integrator, a batch of 400 samples with parameters drawn from the maximum-entropy
   model (k_v, k_theta gamma; alpha, A uniform; dispersion 0.05; seeded), on all the threads
   the solver may use (ROTBEAM_THREADS or the available cores) and on one: the scaling;
3. scipy solve_ivp Radau (rtol 1e-4, analytic Jacobian) on the same equations (`reference`);
4. this integrator, one sample, on the numpy path (ROTBEAM_KERNEL=numpy): what the compiled
   step (rotbeam_env.solver.compiled.step) buys.
Accuracy: max |tip_v - ref| / max |ref| against a tight Radau run (rtol 1e-8).
Then Kane, Ryan & Banerjee's spin-up (configs/kane.yaml: the co-rotational energy, 20 elements, the hub
spun up to 6 rad/s in 15 s, 20 s simulated) with this integrator at its defaults against Radau at rtol
1e-4 and 1e-8 on the same equations: wall times, their ratio, and the peak tip lag's error.
Prints wall times (medians of repeats), real-time factors and ratios. Run:
    python benchmarks/simulate.py [--repeats 3] [--skip-tight] [--strain full] [--skip-kane]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

from rotbeam_env.config import load_config
from rotbeam_env.laws import make_law
from rotbeam_env.reference import radau
from rotbeam_env.simulate import model_from_config, simulate, springs
from rotbeam_env.solver.compiled import sharing

T_END, DT_OUT, N_BATCH, DELTA = 6.0, 1e-3, 400, 0.05
KANE = Path(__file__).resolve().parents[1] / "configs" / "kane.yaml"


def median_wall(fn, repeats):
    walls, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-tight", action="store_true", help="skip the rtol 1e-8 reference (about a minute)")
    ap.add_argument(
        "--strain",
        choices=("corotational", "full", "cubic"),
        default=None,
        help="strain energy (default: the config's)",
    )
    ap.add_argument("--skip-kane", action="store_true", help="skip Kane's spin-up")
    args = ap.parse_args()
    over = [] if args.strain is None else [f"model.strain={args.strain}"]
    cfg = load_config(None, ["damping.zeta=[0.01, 0.01]", "beam.elements=20", *over])
    model = model_from_config(cfg)
    kv, kt = springs(cfg, model)
    t_out = DT_OUT * np.arange(int(round(T_END / DT_OUT)) + 1)
    law1 = make_law("eq38", A=5.0)

    simulate(cfg, law1, 0.1, DT_OUT, model=model, progress=False)  # load the compiled kernels (compile on a first run)
    w1, sim1 = median_wall(lambda: simulate(cfg, law1, T_END, DT_OUT, model=model, progress=False), args.repeats)
    os.environ["ROTBEAM_KERNEL"] = "numpy"
    w1n, sim1n = median_wall(lambda: simulate(cfg, law1, T_END, DT_OUT, model=model, progress=False), args.repeats)
    del os.environ["ROTBEAM_KERNEL"]
    rng = np.random.default_rng(2026)
    s = 1.0 / DELTA**2
    draws = {  # Eqs. 33-34: gamma (shape 1/delta^2, scale delta^2 mean), uniform mean (1 +- sqrt(3) delta)
        "k_v": rng.gamma(s, kv / s, N_BATCH),
        "k_theta": rng.gamma(s, kt / s, N_BATCH),
        "alpha": rng.uniform(1 - np.sqrt(3) * DELTA, 1 + np.sqrt(3) * DELTA, N_BATCH) * cfg.beam.clamp_angle,
        "A": rng.uniform(1 - np.sqrt(3) * DELTA, 1 + np.sqrt(3) * DELTA, N_BATCH) * 5.0,
    }
    lawB = make_law("eq38", A=draws["A"])

    def batch():
        return simulate(
            cfg,
            lawB,
            T_END,
            DT_OUT,
            k_v=draws["k_v"],
            k_theta=draws["k_theta"],
            alpha=draws["alpha"],
            model=model,
            progress=False,
        )

    threads = sharing.threads()
    wB, simB = median_wall(batch, 1)
    sharing.set_threads(1)
    try:
        wB1, simB1 = median_wall(batch, 1)
    finally:
        sharing.set_threads(None)
    wR, ref4 = median_wall(lambda: radau(cfg, law1, T_END, t_out, rtol=1e-4, atol_q=1e-10, atol_v=1e-7), 1)
    peak = lambda x: np.abs(x).max()  # noqa: E731
    print(
        f"Eq. 38 case: {cfg.model.strain}, {model.n_elem} elements, {T_END:g} s simulated, zeta {cfg.damping.zeta}, "
        f"output every {DT_OUT * 1e3:g} ms"
    )
    print(
        f"  integrator, 1 sample   : {w1:8.3f} s wall (median of {args.repeats})  real-time factor {T_END / w1:8.1f}  step {sim1.dt * 1e3:g} ms"
    )
    print(
        f"  integrator, {N_BATCH} samples: {wB:8.3f} s wall  aggregate real-time factor {N_BATCH * T_END / wB:8.1f}  failed {int(simB.failed.sum())}"
        f"  ({threads} threads)"
    )
    print(
        f"  integrator, {N_BATCH} samples: {wB1:8.3f} s wall  aggregate real-time factor {N_BATCH * T_END / wB1:8.1f}  (1 thread; "
        f"scaling {wB1 / wB:.2f}x; same numbers: {bool(np.array_equal(simB1.tip_v, simB.tip_v, equal_nan=True))})"
    )
    print(
        f"  Radau rtol 1e-4        : {wR:8.3f} s wall  real-time factor {T_END / wR:8.2f}  ({ref4['nfev']} rhs evaluations)"
    )
    print(
        f"  integrator, 1 sample, numpy path: {w1n:8.3f} s wall; compiled step gain {w1n / w1:.1f}x; "
        f"max |difference| / peak {peak(sim1n.tip_v - sim1.tip_v) / peak(sim1.tip_v):.1e}"
    )
    print(f"  speed ratio Radau / integrator (1 sample): {wR / w1:8.1f}   (target >= 100)")
    print(
        f"  batch of {N_BATCH}: {wB:.2f} s (target <= 10 s); per sample {wB / N_BATCH * 1e3:.2f} ms vs single {w1 * 1e3:.1f} ms"
    )
    # accuracy of the batch's first sample against its own single run (batched = loop)
    if not args.skip_tight:
        wT, ref = median_wall(lambda: radau(cfg, law1, T_END, t_out, rtol=1e-8), 1)
        err = peak(sim1.tip_v[:, 0] - ref["tip_v"]) / peak(ref["tip_v"])
        err4 = peak(ref4["tip_v"] - ref["tip_v"]) / peak(ref["tip_v"])
        print(f"  tight Radau rtol 1e-8  : {wT:8.3f} s wall")
        print(
            f"  accuracy max|tip_v - ref|/max|ref|: integrator {err:.2e} (target <= 5e-3), Radau rtol 1e-4 {err4:.2e}"
        )
    if not args.skip_kane:
        kane(args.repeats, args.skip_tight)


def kane(repeats: int, skip_tight: bool) -> None:
    """Kane's spin-up: the integrator at its defaults against Radau (rtol 1e-4, and 1e-8 as the reference)."""
    cfg = load_config(KANE)
    law = make_law("spinup", omega_s=6.0, t_s=15.0)
    t_end, dt_out = 20.0, 0.01
    t_out = dt_out * np.arange(int(round(t_end / dt_out)) + 1)
    simulate(cfg, law, 0.1, dt_out, progress=False)  # (the kernels' one-time load)
    w, sim = median_wall(lambda: simulate(cfg, law, t_end, dt_out, progress=False), repeats)
    wR, ref4 = median_wall(lambda: radau(cfg, law, t_end, t_out, rtol=1e-4, atol_q=1e-9, atol_v=1e-7), 1)
    lag = float(np.min(sim.tip_v[:, 0]))
    print(
        f"Kane spin-up: {cfg.model.strain}, {cfg.beam.elements} elements, {t_end:g} s simulated, output every "
        f"{dt_out * 1e3:g} ms"
    )
    print(f"  integrator             : {w:8.3f} s wall (median of {repeats})  peak tip lag {lag:.5f} m")
    print(f"  Radau rtol 1e-4        : {wR:8.3f} s wall  speed ratio Radau / integrator {wR / w:.1f}")
    if not skip_tight:
        wT, ref = median_wall(lambda: radau(cfg, law, t_end, t_out, rtol=1e-8, atol_q=1e-11, atol_v=1e-9), 1)
        peak = float(np.min(ref["tip_v"]))
        rel = lambda x: np.max(np.abs(x - ref["tip_v"])) / abs(peak)  # noqa: E731
        print(f"  tight Radau rtol 1e-8  : {wT:8.3f} s wall  peak tip lag {peak:.5f} m")
        print(
            f"  accuracy max|tip_v - ref|/|peak|: integrator {rel(sim.tip_v[:, 0]):.2e}, Radau rtol 1e-4 "
            f"{rel(ref4['tip_v']):.2e}; peak lag error {(lag - peak) / abs(peak):+.2e}"
        )


if __name__ == "__main__":
    main()
