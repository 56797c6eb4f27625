"""Convergence study of the exponential modal integrator (justifies the scheme and its default step).

Error = max |tip_v - ref| / max |ref| over the whole history against Radau (rtol 1e-8), for the
Eq. 38 case (6 s) and the Eq. 39 case (4 s), over steps 20 ... 1.25 ms; prints the error, the
observed order log2(e(2h)/e(h)), the wall time and the real-time factor. Run:
    python benchmarks/convergence.py
"""

from __future__ import annotations

import time

import numpy as np

from rotbeam_env.config import load_config
from rotbeam_env.laws import make_law
from rotbeam_env.reference import radau
from rotbeam_env.simulate import simulate

CASES = {"eq38": (make_law("eq38", A=5.0), 6.0), "eq39": (make_law("eq39", psi0=2.0, T0=2.0), 4.0)}
STEPS = [0.02, 0.01, 0.005, 0.0025, 0.00125]


def main():
    for name, (law, t_end) in CASES.items():
        base = load_config(None)
        t = 1e-3 * np.arange(int(round(t_end / 1e-3)) + 1)
        t0 = time.perf_counter()
        ref = radau(base, law, t_end, t, rtol=1e-8)["tip_v"]
        print(
            f"{name}: reference Radau rtol 1e-8 in {time.perf_counter() - t0:.1f} s; peak |tip_v| {np.abs(ref).max():.4e} m"
        )
        print(f"  {'step [ms]':>9} {'error':>10} {'order':>6} {'wall [s]':>9} {'real-time':>10}")
        prev = None
        for h in STEPS:
            cfg = load_config(None, [f"integrator.dt={h}"])
            sim = simulate(cfg, law, t_end, 1e-3, progress=False)
            err = np.abs(sim.tip_v[:, 0] - ref).max() / np.abs(ref).max()
            order = f"{np.log2(prev / err):6.2f}" if prev else "      "
            print(f"  {h * 1e3:9.3g} {err:10.2e} {order} {sim.wall_s:9.3f} {t_end / sim.wall_s:10.1f}")
            prev = err


if __name__ == "__main__":
    main()
