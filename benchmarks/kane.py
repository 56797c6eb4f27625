"""Kane, Ryan & Banerjee's (1987) spin-up with the co-rotational energy: mesh convergence and integrators.

The beam of configs/kane.yaml (10 m, Euler-Bernoulli, rigid hub) spun up to omega_s = 6 rad/s in
t_s = 15 s, 20 s in all. Prints, per mesh (10, 20, 40 elements):
  * scipy Radau (rotbeam_env.reference.radau, rtol 1e-7) on the undamped beam, Kane's problem:
    peak tip lag, its instant, the observed order log2(|p_n - p_2n| / |p_2n - p_4n|), wall time;
  * the exponential modal integrator (simulate, numpy path) with the config's trace of stiffness-
    proportional damping, against Radau on the same damped beam at 10 elements, and its wall time;
  * the `full` moderate-rotation energy at the same mesh, for contrast;
  * the validity record (largest element strain and chord-relative rotation).
First, a static check of the same element at large deflection: the tip of a cantilever under a dead
transverse tip load P L^2 / EI = 1 (30 % of L) against the elastica (Bisshopp & Drucker 1945), for
both energies (EA L^2 / EI = 1e7, about Kane's beam's 2e5 times 50).
Radau at 40 elements takes several minutes. Run:
    ROTBEAM_KERNEL=numpy python benchmarks/kane.py [--elements 10 20 40] [--skip-full]
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

from rotbeam_env import simulate
from rotbeam_env.config import load_config
from rotbeam_env.fem import corotational
from rotbeam_env.fem.model import build_model, internal_force, stiffness, tangent
from rotbeam_env.laws import make_law
from rotbeam_env.reference import radau
from rotbeam_env.section.constants import direct_section

KANE = Path(__file__).resolve().parents[1] / "configs" / "kane.yaml"
LAW = {"omega_s": 6.0, "t_s": 15.0}
T_END, DT_OUT = 20.0, 0.01


def peak(v: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    i = int(np.nanargmin(v))  # the beam lags the accelerating hub: the peak is the most negative v
    return float(v[i]), float(t[i])


def elastica_tip(a: float) -> tuple[float, float]:
    """Tip (u/L, v/L) of the inextensible elastica under a dead transverse tip load, a = P L^2 / EI (shooting)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    def shoot(k0):
        rhs = lambda s, y: [y[1], -a * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]  # noqa: E731
        return solve_ivp(rhs, (0.0, 1.0), [0.0, k0, 0.0, 0.0], rtol=1e-12, atol=1e-14).y[:, -1]

    y = shoot(brentq(lambda k: shoot(k)[1], 0.0, a, xtol=1e-15))
    return y[2] - 1.0, y[3]


def static_tip(n: int, strain: str, a: float = 1.0) -> tuple[float, float, int]:
    """FE tip (u/L, v/L) of the unit cantilever (EI = 1) under the tip load a, by Newton with 20 load steps;
    and the largest Newton iteration count of a load step (40: not converged)."""
    model = build_model(
        sections=direct_section(EA=1e7, EI=1.0, GAs=np.inf, rhoA=1.0, rhoI=0.0),
        length=1.0,
        hub_radius=0.0,
        n_elem=n,
        rigid_hub=True,
        strain=strain,
    )
    K = stiffness(model, 0.0, 0.0)
    p = np.zeros((1, model.n))
    p[0, model.tip_v] = a
    q, worst = np.zeros_like(p), 0
    for lam in np.linspace(0.0, 1.0, 21)[1:]:
        iterations = 0
        while iterations < 40:
            R = np.einsum("bij,bj->bi", K, q) + internal_force(model, q) - lam * p
            dq = np.linalg.solve(K + tangent(model, q), R[..., None])[..., 0]
            q = q - dq
            iterations += 1
            if np.abs(dq).max() <= 1e-10 * np.abs(q).max():
                break
        worst = max(worst, iterations)
    return float(q[0, model.tip_u]), float(q[0, model.tip_v]), worst


def run_radau(config):
    t = DT_OUT * np.arange(int(round(T_END / DT_OUT)) + 1)
    start = time.perf_counter()
    r = radau(config, make_law("spinup", **LAW), T_END, t, rtol=1e-7, atol_q=1e-10, atol_v=1e-8)
    model = simulate.model_from_config(config)
    strain, rotation = corotational.validity(model, r["q"]) if model.strain == "corotational" else (np.nan, np.nan)
    return t, r["tip_v"], time.perf_counter() - start, np.max(strain), np.max(rotation)


def run_stepper(config):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (the moderate model's validity warning)
        sim = simulate.simulate(config, make_law("spinup", **LAW), T_END, DT_OUT, progress=False)
    return sim.t, sim.tip_v[:, 0], sim.wall_s, bool(sim.failed[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elements", type=int, nargs="+", default=[10, 20, 40])
    ap.add_argument("--skip-full", action="store_true", help="do not run the `full` energy for contrast")
    args = ap.parse_args()
    cfg = lambda n, *more: load_config(KANE, [f"beam.elements={n}", *more])  # noqa: E731
    zeta = load_config(KANE).damping.zeta

    u_ex, v_ex = elastica_tip(1.0)
    print(f"Static: cantilever, tip load P L^2/EI = 1; elastica tip u/L = {u_ex:.6f}, v/L = {v_ex:.6f}")
    print(f"  {'elements':>8} {'strain':>13} {'u/L':>10} {'v/L':>10} {'|error|/L':>10} {'Newton its':>10}")
    for strain in ("corotational", "full"):
        for n in (5, 10, 20):
            u, v, its = static_tip(n, strain)
            print(
                f"  {n:8d} {strain:>13} {u:10.6f} {v:10.6f} {np.hypot(u - u_ex, v - v_ex):10.2e} {its:10d}", flush=True
            )

    print("Radau (rtol 1e-7), undamped co-rotational: Kane's problem")
    print(
        f"  {'elements':>8} {'peak [m]':>12} {'at [s]':>7} {'order':>6} {'max strain':>11} {'max |t_i|':>10} {'wall [s]':>9}"
    )
    peaks = []
    for n in args.elements:
        t, v, wall, strain, rot = run_radau(cfg(n, "damping.zeta=[0, 0]"))
        p, tp = peak(v, t)
        peaks.append(p)
        order = f"{np.log2(abs(peaks[-3] - peaks[-2]) / abs(peaks[-2] - peaks[-1])):6.2f}" if len(peaks) >= 3 else ""
        print(f"  {n:8d} {p:12.7f} {tp:7.2f} {order:>6} {strain:11.2e} {rot:10.4f} {wall:9.1f}", flush=True)
    spread = (max(peaks) - min(peaks)) / abs(peaks[-1])
    print(f"  peaks within {100 * spread:.3f} % of each other")

    print(f"Exponential modal integrator (numpy path, dt auto), damping zeta = {list(zeta)} as configs/kane.yaml")
    n0 = args.elements[0]
    t, ref, wall_r, _, _ = run_radau(cfg(n0))
    p_ref, _ = peak(ref, t)
    print(f"  Radau on the same damped beam at {n0} elements: peak {p_ref:.7f} m ({wall_r:.1f} s)")
    print(f"  {'elements':>8} {'peak [m]':>12} {'at [s]':>7} {'max|v - Radau|/peak':>20} {'wall [s]':>9} {'failed':>7}")
    for n in args.elements:
        t, v, wall, failed = run_stepper(cfg(n))
        p, tp = peak(v, t)
        err = f"{np.nanmax(np.abs(v - ref)) / abs(p_ref):20.2e}" if n == n0 else ""
        print(f"  {n:8d} {p:12.7f} {tp:7.2f} {err:>20} {wall:9.1f} {failed!s:>7}", flush=True)

    if not args.skip_full:
        print("The moderate-rotation `full` energy, same integrator and damping")
        for n in args.elements[:2]:
            t, v, wall, failed = run_stepper(cfg(n, "model.strain=full"))
            p, tp = peak(v, t)
            print(
                f"  {n:8d} {p:12.7f} {tp:7.2f} {'':>20} {wall:9.1f} {failed!s:>7}  "
                f"({100 * (p / peaks[-1] - 1):+.1f} % against the finest co-rotational peak)",
                flush=True,
            )


if __name__ == "__main__":
    main()
